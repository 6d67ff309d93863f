"""Rubber dampers of the p-VARD tool (chapter 4.2.3 ii): the lab rings of eq. xii, which every
system uses, and the field-scale law of eq. x-xi (Zhong 2015), kept as a law for a user's own
model. The field law had an equation block too, in no system and no FMU; it went with the
redesign: the study's systems are the lab's, and a block nothing builds is untested code."""

from .backend import NUMPY
from .checks import check_count, check_positive, check_range


def lab_damping_coefficient(zeta, stiffness, mass, rubbers, xp=NUMPY):
    """b/n = 2 zeta sqrt(k m)/n, unchecked: numpy or sympy (see :func:`lab_damping`)."""
    return 2 * zeta * xp.sqrt(stiffness * mass) / rubbers


def lab_damping(zeta, stiffness, mass, rubbers=3):
    """Damping coefficient [N s/m] of ``rubbers`` lab-scale neoprene rings in series (eq. xii).

    Each ring is an ideal damper b = 2 zeta sqrt(k m) (negligible stiffness); n in series give b/n.
    ``stiffness`` and ``mass`` are the "equivalent stiffness and mass": we use the stack's tangent
    stiffness at its static operating point and the top mass.
    """
    zeta = check_range("zeta", zeta, 0.0)
    stiffness = check_positive("stiffness", stiffness)
    mass = check_positive("mass", mass)
    return float(lab_damping_coefficient(zeta, stiffness, mass, check_count("rubbers", rubbers)))


def zhong_stiffness_kn_per_mm(a, f):
    """eq. x: a [mm], f [Hz] -> k [kN/mm] (plain arithmetic: numpy or sympy)."""
    return (0.43 * a**2 * f**2 - 9.22 * a**2 * f - 0.19 * a * f**2 + 45.75 * a**2 - 10.57 * a
            - 1.59 * f**2 + 43.87 * f - 224.7)


def zhong_damping_ns_per_mm(a, f):
    """eq. xi: a [mm], f [Hz] -> c [N s/mm]."""
    return (0.02 * a**2 * f**2 - 1.45 * a**2 * f + 0.15 * a * f**2 + 40.45 * a**2 - 90.09 * a
            - 0.70 * f**2 + 14.63 * f - 3.95)


def zhong_rubber(amplitude, frequency):
    """Stiffness [N/m] and damping [N s/m] of a field-scale Buna-N p-VARD rubber (Zhong 2015,
    eq. x-xi) at vibration ``amplitude`` [m] and ``frequency`` [Hz]. The fit is refused where it
    gives a stiffness or damping <= 0 (outside the range it was measured on)."""
    a = check_positive("amplitude", amplitude) / 1e-3
    f = check_positive("frequency", frequency)
    k, c = zhong_stiffness_kn_per_mm(a, f), zhong_damping_ns_per_mm(a, f)
    if k <= 0 or c <= 0:
        raise ValueError(
            f"Zhong's rubber law at amplitude = {a:g} mm, frequency = {f:g} Hz gives k = {k:g} kN/mm, "
            f"c = {c:g} N s/mm; both must be > 0: the fit does not hold there"
        )
    return k * 1e6, c * 1e3
