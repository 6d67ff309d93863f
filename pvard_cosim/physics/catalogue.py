"""Disc springs of the study by name: the SDS p-VARD spring and the four LDS springs (Table 6)."""

from .disc import DiscSpring
from .units import INCH


def _inch(od, id_, t, H):
    return DiscSpring(od * INCH, id_ * INCH, t * INCH, H * INCH)


SPRINGS = {
    "9712K86": _inch(1.5, 0.755, 0.045, 0.093),  # McMaster-Carr 9712K86, the SDS p-VARD spring [38]
    "LDS-1": _inch(2.0, 1.0, 0.065, 0.130),
    "LDS-2": _inch(2.0, 1.0, 0.084, 0.136),
    "LDS-3": _inch(2.0, 1.0, 0.097, 0.145),
    "LDS-4": _inch(2.0, 1.0, 0.142, 0.177),
}

LDS_SPRINGS = [SPRINGS[f"LDS-{n}"] for n in range(1, 5)]  # by Table 6 number - 1

_ALIASES = {"SDS": "9712K86", "MCMASTER9712K86": "9712K86"}


def spring(name):
    """The catalogue disc called ``name`` (case, spaces, '#' and '-' ignored: "lds #1" works)."""
    key = str(name).upper().replace(" ", "").replace("#", "").replace("-", "")
    for canonical in SPRINGS:
        if key == canonical.replace("-", ""):
            return SPRINGS[canonical]
    if key in _ALIASES:
        return SPRINGS[_ALIASES[key]]
    raise ValueError(f"spring {name!r} is not in the catalogue; known: {', '.join(SPRINGS)} (or SDS)")
