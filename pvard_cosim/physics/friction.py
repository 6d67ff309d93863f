"""Friction geometry of a disc and the friction load of a stack (study chapter 5).

The disc section rotates about its neutral point (Almen–László's assumption). At the flat
position the edge has slid by u_e over its support (eq. xviii) and two nested discs have slid by
u_s over each other (eq. xx); in between both grow linearly with the deflection, over
[0, H - t cos(phi)] (Tables 3-5).
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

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
        phi = brentq(residual, 0.0, math.pi / 2 - 1e-9, xtol=1e-15)
        theta = math.atan(H / (width - 2 * t * math.sin(phi)))  # eq. xix
        # eq. xviii (Table 3 misprints "2 tan(phi)" for "2 t sin(phi)")
        edge = (t / math.tan(theta - phi) - width + 2 * t * math.sin(phi)) / 2
        return cls(phi, theta, H - t * math.cos(phi), edge, t * math.sin(phi))

    def spring_angle(self, deflection):
        """phi' (Table 5): the instantaneous angle, phi at rest, 0 at the end of the travel."""
        return self.phi * (1 - deflection / self.travel)


def friction_factor(deflection, series, parallel, mu_edge, mu_surface, geometry, xp=NUMPY):
    """Delta P / P_m of eq. xxiii-xxv for one series disc at ``deflection``.

    With linear interpolation dU/d(delta) is the slip at the end of the travel over the travel, so
    Delta P = P_m [2 mu_e u_e + I (J - 1) cos(phi') mu_s u_s] / (H - t cos phi).
    """
    g = geometry
    surface = series * (parallel - 1) * xp.cos(g.spring_angle(deflection)) * mu_surface * g.surface_slip
    return (2 * mu_edge * g.edge_slip + surface) / g.travel


def friction_factor_slope(deflection, series, parallel, mu_surface, geometry):
    """d(friction_factor)/d(deflection) (numpy): only the surface term changes, through phi'."""
    g = geometry
    sin_angle = np.sin(g.spring_angle(deflection))
    return series * (parallel - 1) * mu_surface * g.surface_slip * sin_angle * g.phi / g.travel**2
