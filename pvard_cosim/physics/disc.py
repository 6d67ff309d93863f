"""A single Belleville disc by Almen–László (study eq. i–iv)."""

import math
from dataclasses import dataclass, field

import numpy as np

from .backend import NUMPY
from .checks import check_positive, check_range

# Spring classes of chapter 2.3.1, told apart by how far the tangent stiffness falls over the
# stroke: k_min/k_0, the stiffness when flat over the initial stiffness (the tangent stiffness of
# eq. i falls monotonically on [0, h], so its minimum is at delta = h). Thresholds put the study's
# representative h/t of 0.5, 1, 1.4 and 2.4 (Figure 41) in the four classes: for M = N they are
# h/t = 0.71, 1.22 and 1.41.
SPRING_CLASSES = (
    (0.5, "high-load"),        # never softer than half its initial stiffness: nearly linear
    (0.1, "standard"),         # softens markedly ("cubical") but keeps a rising load
    (0.0, "force-limiting"),   # nearly flat load at the end of the stroke
    (-math.inf, "force-adjusting"),  # a falling branch: the load drops before the disc is flat
)


def almen_laszlo(deflection, disc):
    """Load of one disc at ``deflection`` (eq. i); plain arithmetic, so numpy or sympy."""
    d, h, t = deflection, disc.free_height, disc.thickness
    return disc.load_factor * d * ((h - d) * (h - d / 2) * t * disc.inv_M + t**3 * disc.inv_N)


def almen_laszlo_slope(deflection, disc):
    """d(load)/d(deflection) of eq. i."""
    d, h, t = deflection, disc.free_height, disc.thickness
    return disc.load_factor * (t * disc.inv_M * (1.5 * d**2 - 3 * h * d + h**2) + t**3 * disc.inv_N)


@dataclass(frozen=True)
class DiscSpring:
    """A Belleville disc. SI units: diameters, thickness and total height ``height`` (H) in m."""

    outer_diameter: float
    inner_diameter: float
    thickness: float
    height: float
    E: float = 200e9
    nu: float = 0.3
    inv_M: float = field(init=False, repr=False)
    inv_N: float = field(init=False, repr=False)

    def __post_init__(self):
        check_positive("outer_diameter", self.outer_diameter)
        check_range("inner_diameter", self.inner_diameter, 0.0, self.outer_diameter, low_open=True, high_open=True)
        check_positive("thickness", self.thickness)
        check_range("height", self.height, self.thickness, low_open=True)
        width = (self.outer_diameter - self.inner_diameter) / 2
        if width <= self.thickness:
            raise ValueError(
                f"annulus width (outer_diameter - inner_diameter)/2 = {width:g} m must exceed "
                f"thickness = {self.thickness:g} m for a disc spring"
            )
        check_positive("E", self.E)
        check_range("nu", self.nu, 0.0, 0.5, high_open=True)
        g = self.diameter_ratio
        ratio_sq = (g / (g - 1)) ** 2
        object.__setattr__(self, "inv_M", ((g + 1) / (g - 1) - 2 / math.log(g)) * math.pi * ratio_sq)  # eq. ii
        object.__setattr__(self, "inv_N", math.pi / 6 * math.log(g) * ratio_sq)  # eq. iii
        try:  # eq. i's numbers must exist: a disc given in mm as m, or 1e297 m across, has none
            numbers = (self.load_factor, self.initial_stiffness, self.flat_load)
        except (OverflowError, ZeroDivisionError):
            numbers = (math.inf,)
        if not all(math.isfinite(v) for v in numbers):
            raise ValueError(f"disc {self.outer_diameter:g} x {self.inner_diameter:g} x {self.thickness:g} m (H = "
                             f"{self.height:g} m): its load (eq. i) is beyond floating point; the lengths are in m")

    @property
    def r1(self):
        return self.inner_diameter / 2

    @property
    def r2(self):
        return self.outer_diameter / 2

    @property
    def diameter_ratio(self):
        """gamma = r2/r1 (eq. iv)."""
        return self.outer_diameter / self.inner_diameter

    @property
    def free_height(self):
        """h = H - t: the deflection at which the disc is flat."""
        return self.height - self.thickness

    @property
    def h_over_t(self):
        return self.free_height / self.thickness

    @property
    def load_factor(self):
        """E/((1 - nu^2) r2^2), the prefactor of eq. i."""
        return self.E / ((1 - self.nu**2) * self.r2**2)

    @property
    def initial_stiffness(self):
        return almen_laszlo_slope(0.0, self)

    @property
    def flat_load(self):
        return almen_laszlo(self.free_height, self)

    @property
    def spring_class(self):
        ratio = almen_laszlo_slope(self.free_height, self) / self.initial_stiffness
        return next(name for threshold, name in SPRING_CLASSES if ratio >= threshold)

    def load(self, deflection):
        """Load [N] at ``deflection`` [m] (numpy arrays welcome): eq. i up to flat (h), 0 where
        the disc is not pressed (deflection < 0). Beyond flat the disc bears solid on its seat
        and eq. i, extrapolated, would invent a load: refused, as is a deflection that is not finite."""
        deflection = self.on_stroke(deflection)
        return almen_laszlo(NUMPY.where(deflection < 0, 0.0, deflection), self)

    def stiffness(self, deflection):
        """d(load)/d(deflection) [N/m] of eq. i, up to flat."""
        return almen_laszlo_slope(self.on_stroke(deflection), self)

    def on_stroke(self, deflection):
        """``deflection`` if it is finite and not beyond flat (round-off aside), or ValueError."""
        values = np.asarray(deflection, dtype=float)
        if not np.all(np.isfinite(values)):
            raise ValueError(f"deflection = {deflection!r} must be a finite number [m]")
        if np.any(values > self.free_height * (1 + 1e-9)):
            raise ValueError(f"deflection = {np.max(values):g} m is beyond flat (h = {self.free_height:g} m): "
                             "eq. i holds up to flat, where the disc bears solid")
        return deflection

    def stresses(self, deflection):
        """``{"OM", "I", "II", "III", "IV"}``: the standard stresses [Pa] at ``deflection`` [m],
        compression negative (DIN 2092 / EN 16984; :mod:`.fatigue`)."""
        from .fatigue import stresses

        return stresses(self, deflection)
