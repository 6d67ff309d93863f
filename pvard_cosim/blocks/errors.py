from ..errors import PvardError


class StructuralError(PvardError, ValueError):
    """The equations cannot be ordered into an ODE: singular, higher index, or malformed."""
