"""Units at the edges: the study gives dimensions in inches or millimetres, WOB in kN, speeds in
rpm. Everything inside is SI; convert once, here."""

MM = 1e-3
INCH = 25.4e-3
KN = 1e3
G = 9.80665  # standard gravity [m/s^2]

LENGTH_UNITS = {"m": 1.0, "mm": MM, "in": INCH}


def length(value, unit):
    """``value`` in ``unit`` (m, mm or in) as metres."""
    try:
        return value * LENGTH_UNITS[unit]
    except KeyError:
        raise ValueError(f"length unit {unit!r} is not one of {sorted(LENGTH_UNITS)}") from None

