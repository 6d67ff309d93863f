"""Stresses and fatigue life of a disc spring, by the disc-spring standards' method.

Stresses (DIN 2092 / EN 16984, discs without contact flats, K4 = 1) at the points of the cross
section: OM (the rotation centre, diameter (De - Di)/ln(delta)), I (upper inner edge), II (lower
inner edge), III (lower outer edge), IV (upper outer edge); tension positive. With
delta = De/Di, u = h0/t - s/(2t) and a = -4E/(1 - nu^2) t^2/(K1 De^2) s/t:

    sigma_OM = a 3/pi          sigma_I  = a (K2 u + K3)          sigma_II = a (K2 u - K3)
    sigma_III = a/delta ((K2 - 2 K3) u - K3)                     sigma_IV = a/delta ((K2 - 2 K3) u + K3)
    K1 = 1/pi ((delta-1)/delta)^2 / ((delta+1)/(delta-1) - 2/ln delta)   (= M of Almen-Laszlo, eq. ii)
    K2 = 6/pi ((delta-1)/ln delta - 1)/ln delta,    K3 = 3/pi (delta-1)/ln delta

as the manufacturers' handbooks print them (Schnorr, "Disc springs handy for use", formulas 2-16;
SPIROL's design guide computes its tables "per DIN EN 16984").

Fatigue (DIN 2093 / EN 16983): a dynamically loaded disc cracks on its tensile underside, at
point II or III, whichever has the larger stress range (Schnorr, "Permissible stress for dynamic
loads"). The standard's fatigue diagrams give, per thickness group, the highest upper stress
sigma_o over the lower stress sigma_u for N = 1e5, 5e5 and 2e6 cycles. No public digitisation of
the figures exists; we use the closed form Machinery's Handbook (29th ed., "Disc springs") fits to
them, log10 N = A - B (sigma_o - sigma_u / 2), for groups 1 (t < 1.25 mm) and 2 (1.25 ... 6 mm),
valid for 1e4 <= N <= 2e6: its lines at 1e5, 5e5 and 2e6 are sigma_o = C + sigma_u / 2 with
C = 976, 847, 736 MPa (group 1) and 950, 820, 708 MPa (group 2), and between them the life is
interpolated log-linearly in C, which is the fit itself. Above the 2e6 line the standard calls the
disc fatigue resistant ("long life"): reported as such, never as a number of cycles. The handbook
gives no fit for group 3 (t > 6 mm, discs with contact flats): its life is not estimated.

A preload of 15-20 % of h0 keeps point I from cracking under dynamic load (the residual tensile
stress of presetting); ``PRELOAD_SHARE`` is the lower end.
"""

import math
import numbers
from dataclasses import dataclass

import numpy as np

MPA = 1e6
# Machinery's Handbook fit of the DIN 2093 diagrams: group -> (A, B [1/MPa]) of log10 N = A - B x
FATIGUE_FIT = {1: (10.29085532, 0.00542096), 2: (10.10734911, 0.00537616)}
FEWEST, LONG_LIFE = 1e4, 2e6  # the diagrams' range of cycles; at or above LONG_LIFE: fatigue resistant
PRELOAD_SHARE = 0.15  # of h0, at least: the standard's minimum preload for dynamic duty (0.15 ... 0.20)


def stress_constants(disc):
    """(K1, K2, K3) of ``disc`` from its diameter ratio."""
    d = disc.diameter_ratio
    log = math.log(d)
    k1 = ((d - 1) / d) ** 2 / ((d + 1) / (d - 1) - 2 / log) / math.pi
    k2 = 6 / math.pi * ((d - 1) / log - 1) / log
    k3 = 3 / math.pi * (d - 1) / log
    return k1, k2, k3


def stresses(disc, deflection):
    """``{"OM", "I", "II", "III", "IV"}`` stresses [Pa] of one disc at ``deflection`` [m]
    (0 ... h0; numpy arrays welcome), compression negative."""
    s = np.asarray(deflection, dtype=float)
    if not np.all(np.isfinite(s)) or np.any(s < 0) or np.any(s > disc.free_height * (1 + 1e-12)):
        raise ValueError(f"deflection = {deflection} is outside the allowed range [0, {disc.free_height:g}] m (0 ... h0)")
    k1, k2, k3 = stress_constants(disc)
    t, h0, gamma = disc.thickness, disc.free_height, disc.diameter_ratio
    a = -4 * disc.E / (1 - disc.nu**2) * t**2 / (k1 * disc.outer_diameter**2) * s / t
    u = h0 / t - s / (2 * t)
    return {"OM": a * 3 / math.pi, "I": a * (k2 * u + k3), "II": a * (k2 * u - k3),
            "III": a / gamma * ((k2 - 2 * k3) * u - k3), "IV": a / gamma * ((k2 - 2 * k3) * u + k3)}


def thickness_group(disc):
    """The standard's group by thickness: 1 (t < 1.25 mm), 2 (up to 6 mm), 3 (up to 14 mm)."""
    t = disc.thickness * 1e3
    return 1 if t < 1.25 else 2 if t <= 6.0 else 3


@dataclass(frozen=True)
class Life:
    """The fatigue life of a disc cycling between two deflections."""

    point: str            # "II" or "III": the critical point, the larger stress range
    lower: float          # sigma_u [Pa] there
    upper: float          # sigma_o [Pa]
    cycles: float         # N to failure; LONG_LIFE when fatigue resistant, NaN when not estimated
    long_life: bool       # at or above the 2e6 line: fatigue resistant by the standard
    note: str             # "" or why the life is not estimated (group 3, below 1e4 cycles)

    @property
    def stress_range(self):
        return self.upper - self.lower


def fatigue_life(disc, low, high):
    """The :class:`Life` of ``disc`` cycling between deflections ``low`` and ``high`` [m]."""
    if not low <= high:
        raise ValueError(f"the cycle's deflections must be ordered: low = {low:g} m > high = {high:g} m")
    at_low, at_high = stresses(disc, low), stresses(disc, high)
    point = max(("II", "III"), key=lambda p: abs(at_high[p] - at_low[p]))
    lower, upper = sorted((float(at_low[point]), float(at_high[point])))
    group = thickness_group(disc)
    if group not in FATIGUE_FIT:
        return Life(point, lower, upper, math.nan, False, f"no fatigue fit for group {group} (t > 6 mm)")
    a, b = FATIGUE_FIT[group]
    cycles = 10 ** (a - b * (upper - 0.5 * lower) / MPA)
    if cycles >= LONG_LIFE:
        return Life(point, lower, upper, LONG_LIFE, True, "")
    if cycles < FEWEST:
        return Life(point, lower, upper, math.nan, False, "below 1e4 cycles: outside the fatigue diagrams")
    return Life(point, lower, upper, float(cycles), False, "")


def preload_ok(disc, static_deflection):
    """Whether the static compression of one disc is the standard's minimum preload for dynamic duty."""
    if isinstance(static_deflection, bool) or not isinstance(static_deflection, numbers.Real) \
            or not 0 <= static_deflection <= disc.free_height * (1 + 1e-9):
        raise ValueError(f"static_deflection = {static_deflection!r} must be a deflection in [0, {disc.free_height:g}] m "
                         "(from unloaded to flat)")
    return bool(static_deflection >= PRELOAD_SHARE * disc.free_height)
