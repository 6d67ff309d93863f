"""A stack of I discs in series and J in parallel (eq. v-vii), unilateral, stiffening when flat,
with the friction hysteresis of chapter 5 (eq. xxi-xxv)."""

from functools import lru_cache

import numpy as np

from .backend import NUMPY, SCALAR
from .checks import check_count, check_positive, check_range
from .disc import DiscSpring, almen_laszlo, almen_laszlo_slope
from .friction import ENERGY, FRICTION_LAWS, FrictionGeometry, friction_factor, friction_factor_slope
from .rig import DrillString


# In dynamics the friction's sign follows the compression rate, regularised as
# tanh(rate/FRICTION_RATE): smooth, so integrators see no chatter. The load is within 1 % of
# the full friction load above 2.6 FRICTION_RATE, a cycle's dissipation above a stroke-rate
# amplitude of about 7 FRICTION_RATE; the study's sweeps run at a median 40-53 (docs/friction.md).
FRICTION_RATE = 1e-3


def friction_direction(rate, xp=NUMPY):
    """The ``direction`` of :func:`stack_load` for a compression ``rate`` [m/s]."""
    return xp.tanh(rate / FRICTION_RATE)


def stack_length(disc, series, parallel):
    """Free length [m] of I groups of J nested discs: I (h + J t) (numpy or sympy)."""
    return series * (disc.free_height + parallel * disc.thickness)


def stack_load(delta, direction, disc, geometry, series, parallel, mu_edge, mu_surface, solid_stiffness,
               law=ENERGY, xp=NUMPY):
    """Load [N] of a stack compressed by ``delta`` [m] (the one formula behind every model).

    ``direction`` in [-1, 1] weights the friction: +1 compressing (loading curve), -1 relaxing;
    ``law`` is the friction law (:mod:`.friction`: ENERGY, the default, or STUDY).
    A stack does not pull (delta <= 0 gives 0). Once each series disc is flat (delta/I >= h) the
    stack is as stiff as ``solid_stiffness`` beyond the flat load. Plain arithmetic and ``xp``
    only, so the same code serves numpy arrays and sympy expressions.
    """
    h = disc.free_height

    def disc_stack(d):
        single = almen_laszlo(d, disc)
        friction = friction_factor(d, series, parallel, mu_edge, mu_surface, geometry, law, xp)
        return single * (parallel + direction * friction)

    compressed = xp.where(
        delta < series * h,
        disc_stack(delta / series),
        disc_stack(h) + solid_stiffness * (delta - series * h),
    )
    return xp.where(delta <= 0, 0.0, xp.maximum(compressed, 0.0))


class SpringStack:
    """I discs in series (``series``), J in parallel (``parallel``), edge and surface friction.

    ``solid_stiffness`` [N/m] is the stiffness of the flat stack; by default the SDS drill
    string's AE/l, as in the study (a flat stack is "as stiff as the drill string").
    ``friction_law``: ENERGY (0, the energy-consistent default) or STUDY (1, eq. xxv as written).
    """

    def __init__(self, disc, series=1, parallel=1, mu_edge=0.0, mu_surface=0.0, solid_stiffness=None,
                 friction_law=ENERGY):
        if not isinstance(disc, DiscSpring):
            raise ValueError(f"disc = {disc!r} must be a DiscSpring"
                             + (f" (the catalogue's: spring({disc!r}))" if isinstance(disc, str) else ""))
        self.disc = disc
        self.series = check_count("series (I)", series)
        self.parallel = check_count("parallel (J)", parallel)
        self.mu_edge = check_range("mu_edge", mu_edge, 0.0, 1.0)
        self.mu_surface = check_range("mu_surface", mu_surface, 0.0, 1.0)
        if friction_law not in FRICTION_LAWS:
            raise ValueError(f"friction_law = {friction_law!r} is not one of "
                             + ", ".join(f"{k} ({v})" for k, v in FRICTION_LAWS.items()))
        self.friction_law = friction_law
        if solid_stiffness is None:
            solid_stiffness = DrillString.sds().stiffness
        self.solid_stiffness = check_positive("solid_stiffness", solid_stiffness)
        self.geometry = FrictionGeometry.of(disc)

    def _identity(self):
        return (self.disc, self.series, self.parallel, self.mu_edge, self.mu_surface, self.solid_stiffness,
                self.friction_law)

    # equal stacks are one stack: its peak and static points are solved once per process, not once
    # per model built (a sweep builds one per point and per check: 21 ms of bisection each)
    def __eq__(self, other):
        return isinstance(other, SpringStack) and self._identity() == other._identity()

    def __hash__(self):
        return hash(self._identity())

    def __repr__(self):
        return (f"SpringStack({self.disc!r}, series={self.series}, parallel={self.parallel}, "
                f"mu_edge={self.mu_edge}, mu_surface={self.mu_surface}, friction_law={self.friction_law})")

    @property
    def stroke(self):
        """Deflection [m] at which the stack is flat: I h."""
        return self.series * self.disc.free_height

    @property
    def length(self):
        """Free length [m] of the stack: I groups of J nested discs, each h + J t long."""
        return stack_length(self.disc, self.series, self.parallel)

    def load(self, deflection, direction=1.0):
        """Load [N] at stack ``deflection`` [m]; ``direction`` +1 compressing, -1 relaxing,
        values in between weight the friction (a regularised sign in dynamics)."""
        direction = _check_direction(direction)
        return stack_load(_check_deflection(deflection), direction, self.disc, self.geometry,
                          self.series, self.parallel, self.mu_edge, self.mu_surface, self.solid_stiffness,
                          self.friction_law)

    def law(self, deflection, direction):
        """:meth:`load` of one float, unchecked: for an integrator's right-hand side."""
        return stack_load(deflection, direction, self.disc, self.geometry, self.series, self.parallel, self.mu_edge,
                          self.mu_surface, self.solid_stiffness, self.friction_law, SCALAR)

    def tangent_stiffness(self, deflection, direction=1.0):
        """d(load)/d(deflection) [N/m]."""
        direction = _check_direction(direction)
        delta = _check_deflection(deflection)
        d = np.clip(delta / self.series, 0.0, self.disc.free_height)
        friction = friction_factor(d, self.series, self.parallel, self.mu_edge, self.mu_surface, self.geometry,
                                   self.friction_law)
        friction_slope = friction_factor_slope(d, self.series, self.parallel, self.mu_surface, self.geometry,
                                               self.friction_law)
        rising = (almen_laszlo_slope(d, self.disc) * (self.parallel + direction * friction)
                  + almen_laszlo(d, self.disc) * direction * friction_slope) / self.series
        return np.where(delta <= 0, 0.0, np.where(delta < self.stroke, rising, self.solid_stiffness))

    def peak(self, direction=0.0):
        """(deflection, load) of the highest load before the stack is flat."""
        return _peak(self, float(direction))

    def _peak(self, direction):
        stroke = self.stroke
        grid = np.linspace(0.0, stroke, 2001)
        k = int(np.argmax(self.load(grid, direction)))
        if k == len(grid) - 1:
            return stroke, float(self.load(stroke, direction))
        from scipy.optimize import minimize_scalar  # here: scipy.optimize takes longer to import than a short run

        best = minimize_scalar(lambda x: -self.load(x, direction), bounds=(grid[max(k - 1, 0)], grid[k + 1]),
                               method="bounded", options={"xatol": stroke * 1e-12})
        return float(best.x), float(-best.fun)

    @property
    def capacity(self):
        """The highest static load [N] the stack carries before it is flat (frictionless)."""
        return self.peak()[1]

    def static_deflection(self, load, direction=0.0):
        """Deflection [m] under a static ``load`` [N]: the inverse of the load curve on its first
        rising branch (frictionless by default: the rest point of the dynamic model). Loads the
        stack cannot carry before it is flat are refused, with the limit."""
        load = np.asarray(load, dtype=float)
        if load.ndim == 0:  # a model's rest point: solved once per stack and load
            return np.asarray(_static_point(self, float(load), float(direction)))
        return self._static_deflection(load, direction)

    def _static_deflection(self, load, direction):
        load = np.asarray(load, dtype=float)
        top, capacity = self.peak(direction)
        if np.any(~np.isfinite(load)) or np.any(load < 0):
            raise ValueError(f"load = {load} must be finite and >= 0 N")
        if np.any(load > capacity):
            raise ValueError(
                f"load = {np.max(load):g} N exceeds what the stack carries before it is flat: "
                f"{capacity:g} N (I = {self.series}, J = {self.parallel}); allowed range [0, {capacity:g}] N"
            )
        low, high = np.zeros_like(load), np.full_like(load, top)
        for _ in range(100):  # bisection: the branch is monotone, 100 halvings reach round-off
            middle = 0.5 * (low + high)
            below = self.load(middle, direction) < load
            low, high = np.where(below, middle, low), np.where(below, high, middle)
        return 0.5 * (low + high)


_peak = lru_cache(maxsize=1024)(SpringStack._peak)


@lru_cache(maxsize=4096)
def _static_point(stack, load, direction):
    return float(stack._static_deflection(load, direction))


def _check_direction(direction):
    direction = np.asarray(direction, dtype=float)
    if np.any(~(np.abs(direction) <= 1.0)):
        raise ValueError(f"direction = {direction} is outside the allowed range [-1, 1]")
    return direction


def _check_deflection(deflection):
    deflection = np.asarray(deflection, dtype=float)
    if not np.all(np.isfinite(deflection)):
        raise ValueError(f"deflection = {deflection} must be finite [m]")
    return deflection
