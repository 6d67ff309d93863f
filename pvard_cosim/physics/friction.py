"""Friction geometry of a disc and the friction load of a stack (study chapter 5).

The disc section rotates about its neutral point (Almen–László's assumption). At the flat
position the edge has slid by u_e over its support (eq. xviii) and two nested discs have slid by
u_s over each other (eq. xx); in between both grow linearly with the deflection, over
[0, H - t cos(phi)] (Tables 3-5).

Two friction laws (``friction_law``; derivation in docs/friction.md):

- ``ENERGY`` (0, the default): an energy balance over a compression d(delta) = I d(delta_bar)
  of the whole stack. Every cut through a group of J nested discs carries the group's whole
  load J P_m (the discs above it are in equilibrium under that load), so each of its J - 1
  nested interfaces is pressed by J P_m cos(phi') and dissipates J P_m cos(phi') mu_s du_s, as
  DIN EN 16984 and the makers' handbooks count it (the force of a parallel set grows by mu_M
  per interface of the set's load); the edges slide only at the stack's two ends (in series,
  mirrored edges meet edge to edge and move together), carrying the J P_m of a group. Per
  series disc: Delta P = J P_m [2 mu_e u_e / I + (J - 1) cos(phi') mu_s u_s] / travel.
- ``STUDY`` (1): eq. xxi-xxv as written, Delta P = P_m [2 mu_e u_e + I (J - 1) cos(phi') mu_s u_s]
  / travel: the whole stack's surface energy over one disc's deflection, so it grows with I
  without bound (at I = 20, J = 2, mu_s = 0.3 a third of the load).
"""

import math
from dataclasses import dataclass

import numpy as np

from .backend import NUMPY


@dataclass(frozen=True)
class FrictionGeometry:
    phi: float          # spring angle [rad], eq. xvi
    theta: float        # neutral-line angle [rad], eq. xix
    travel: float       # H - t cos(phi) [m]: deflection over which the sliding is interpolated
    edge_slip: float    # u_e at the flat position [m], eq. xviii
    surface_slip: float # u_s at the flat position [m], eq. xx

    @classmethod
    def of(cls, disc):
        H, t, width = disc.height, disc.thickness, disc.r2 - disc.r1
        # eq. xvi: tan(phi) = (H - t cos phi) / (r2 - r1 - t sin phi); the residual is negative at
        # phi = 0 (H > t) and positive near pi/2 (width > t), so the root is bracketed.
        residual = lambda phi: math.tan(phi) * (width - t * math.sin(phi)) - (H - t * math.cos(phi))
        phi = _bisect(residual, 0.0, math.pi / 2 - 1e-9)
        theta = math.atan(H / (width - 2 * t * math.sin(phi)))  # eq. xix
        # eq. xviii (Table 3 misprints "2 tan(phi)" for "2 t sin(phi)")
        edge = (t / math.tan(theta - phi) - width + 2 * t * math.sin(phi)) / 2
        return cls(phi, theta, H - t * math.cos(phi), edge, t * math.sin(phi))

    def spring_angle(self, deflection):
        """phi' (Table 5): the instantaneous angle, phi at rest, 0 at the end of the travel."""
        return self.phi * (1 - deflection / self.travel)


def _bisect(f, low, high):
    """The root of ``f`` bracketed by [low, high] (f(low) < 0 < f(high)), to adjacent floats.
    Plain bisection: no scipy.optimize to import for a geometry that every run's check builds."""
    while True:
        middle = (low + high) / 2
        if not low < middle < high:
            return middle
        value = f(middle)
        if value == 0:
            return middle
        low, high = (middle, high) if value < 0 else (low, middle)


ENERGY, STUDY = 0, 1  # the friction laws, by their number (the FMUs' Integer friction_law)
FRICTION_LAWS = {ENERGY: "energy-consistent", STUDY: "the study's eq. xxv as written"}


def _counts(series, parallel, law, xp):
    """How the edge and the surface terms scale with the stacking, by law (see the module)."""
    study = xp.equal(law, STUDY)
    return xp.where(study, 1.0, parallel / series), xp.where(study, series, parallel)


def friction_factor(deflection, series, parallel, mu_edge, mu_surface, geometry, law=ENERGY, xp=NUMPY):
    """Delta P / P_m for one series disc at ``deflection`` (eq. xxi-xxv; ``law`` ENERGY or STUDY).

    With linear interpolation dU/d(delta) is the slip at the end of the travel over the travel.
    """
    g = geometry
    edge, surfaces = _counts(series, parallel, law, xp)
    surface = surfaces * (parallel - 1) * xp.cos(g.spring_angle(deflection)) * mu_surface * g.surface_slip
    return (2 * mu_edge * g.edge_slip * edge + surface) / g.travel


def friction_factor_slope(deflection, series, parallel, mu_surface, geometry, law=ENERGY):
    """d(friction_factor)/d(deflection) (numpy): only the surface term changes, through phi'."""
    g = geometry
    _, surfaces = _counts(series, parallel, law, NUMPY)
    sin_angle = np.sin(g.spring_angle(deflection))
    return surfaces * (parallel - 1) * mu_surface * g.surface_slip * sin_angle * g.phi / g.travel**2
