"""Where the tool's model holds: the stack between its flat length and separated by the tool's
travel. Beyond, the tool would have come apart or crushed, and a run's numbers are no longer
physics (a 1 m rock amplitude throws the top mass 20 m up): a sweep's row says so in ``error``,
a single run warns with :class:`OutsideTravel`."""

import math
import warnings

import numpy as np

from .errors import PvardWarning


class OutsideTravel(PvardWarning):
    """A run's stack went beyond what any tool allows."""


def strokes_of(system, parameters):
    """The stack's compression when flat (I h), and the travel the tool allows: the stack's own
    (SDS), or the LDS tool's 32 mm, which a stack of spring #1 (33 mm) reaches first."""
    from .lumped import make

    model = make(system, {n: v for n, v in parameters.items() if "." not in n})  # the stack's are top-level
    if not hasattr(model, "stack"):
        return math.inf, math.inf
    if system == "CompliantLDS":
        from .physics.rig import LDS_STROKE_LIMIT

        return model.stack.stroke, LDS_STROKE_LIMIT
    return model.stack.stroke, model.stack.stroke


def outside(low, high, flat_at, travel):
    """Why a stack compression ranging over [low, high] m is beyond the tool, or ""."""
    if not (math.isfinite(flat_at) and (high > flat_at + travel or low < -travel)):  # NaN: not known, not out
        return ""
    return (f"the stack compression ranges over [{low * 1e3:.3g}, {high * 1e3:.3g}] mm: beyond its flat length "
            f"({flat_at * 1e3:.3g} mm) or separated by more than the tool's travel ({travel * 1e3:.3g} mm), "
            "which no tool allows")


def warn_outside(system, parameters, result, stacklevel=3):
    """Warn when ``result``'s ``delta_stack`` (a frame or a structured array) leaves the tool."""
    names = result.dtype.names if isinstance(result, np.ndarray) else result.columns
    if "delta_stack" not in names or len(result) == 0:
        return
    delta = np.asarray(result["delta_stack"], dtype=float)
    why = outside(float(np.nanmin(delta)), float(np.nanmax(delta)), *strokes_of(system, parameters))
    if why:
        warnings.warn(f"{system}: {why}; the results beyond are not physics", OutsideTravel, stacklevel=stacklevel)
