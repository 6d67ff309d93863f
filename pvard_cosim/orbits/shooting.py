"""Periodic orbits by shooting: the state x at the start of a revolution with P(x) = x, P the
one-revolution map (:mod:`.maps`), found by Newton's method from any start (a settled run, the
linearised orbit, a neighbour's orbit), and their stability from the monodromy matrix
dP/dx (its eigenvalues are the Floquet multipliers).

The monodromy matrix is measured by forward differences of the map, one run per state, each
perturbed by ``STEP`` of the state's scale. Where the orbit crosses a kink (the stack lifts off
or lands, goes flat, the bit leaves the rock) the map stays smooth as long as the crossing does
(the perturbed runs cross it too, a little earlier or later: the difference is the saltation's
secant); at a grazing orbit it is not, and Newton's steps there are damped. Newton's iteration
matrix is updated by Broyden's rank-one rule between measurements, so a start near the orbit
costs one run per iteration; the multipliers are always from a fresh measurement at the
accepted orbit. An orbit is accepted when the map moves its state by less than ``TOLERANCE``
of the state's scale; one that is not reached is reported as not converged, never as a result.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import PvardError

# accepted: max |P(x) - x| / scale. Ten times the FMU map's integrator tolerance: asked for its
# own rtol (1e-8), Newton chased the integrator's noise where an orbit crosses a kink (44 of 152
# corrections failed on Figure 34's 1.4 mm curve, and each failure halved the step); at 1e-7, 15
# of 96 did, in 0.69 of the revolutions, the folds the same to 1e-3 rpm, the stable amplitudes to
# 0.2 % (`python bench/bench_orbits.py --only tolerance`)
TOLERANCE = 1e-7
STEP = 1e-4        # finite-difference step of the monodromy matrix, of the state's scale
MAX_ITERATIONS = 12
MAX_DAMPING = 6    # halvings of a Newton step whose residual grows
UNIT = 1.0 + 1e-3  # a multiplier within 1e-3 of the unit circle is marginal: the differences' accuracy


class NotConverged(PvardError, ArithmeticError):
    """Shooting did not reach a periodic orbit."""


@dataclass
class Orbit:
    """A periodic orbit at ``rpm``: ``state`` at the start of a revolution (the rock at its mean
    position, moving down), the Floquet ``multipliers`` (largest modulus first), the
    ``residual`` it was accepted at, what it cost, and one ``revolution`` sampled."""

    rpm: float
    state: np.ndarray
    multipliers: np.ndarray
    residual: float
    iterations: int
    revolution: object = None
    monodromy: np.ndarray = field(default=None, repr=False)
    end: np.ndarray = field(default=None, repr=False)  # P(state): the state one revolution later

    @property
    def multiplier(self):
        """The largest modulus of the Floquet multipliers: < 1 stable."""
        return float(np.abs(self.multipliers[0]))

    @property
    def stable(self):
        return self.multiplier < 1.0

    @property
    def bifurcation(self):
        """Which way the orbit is near losing stability: "fold" (a real multiplier near +1),
        "period doubling" (near -1), "torus" (a complex pair near the unit circle), or ""."""
        near = [m for m in self.multipliers if abs(abs(m) - 1.0) < UNIT - 1.0]
        if not near:
            return ""
        m = near[0]
        if abs(m.imag) > 1e-6:
            return "torus"
        return "fold" if m.real > 0 else "period doubling"


def monodromy(period_map, rpm, x, end=None):
    """dP/dx at ``x`` by forward differences (``end`` = P(x), if known): n runs (n + 1 without it)."""
    scale = period_map.scale(rpm)
    end = period_map(rpm, x) if end is None else end
    columns = []
    for j, s in enumerate(scale):
        dx = np.zeros_like(x)
        dx[j] = STEP * s
        columns.append((period_map(rpm, x + dx) - end) / dx[j])
    return np.column_stack(columns)


def multipliers_of(matrix):
    values = np.linalg.eigvals(matrix)
    return values[np.argsort(-np.abs(values))]


def shoot(period_map, rpm, guess, matrix=None, tolerance=None, max_iterations=MAX_ITERATIONS):
    """The periodic orbit at ``rpm`` nearest ``guess`` (Newton from it), as an :class:`Orbit`.
    ``matrix``: a monodromy matrix to start Newton's iteration with (a neighbour's), else one
    is measured at the guess. ``tolerance``: the acceptance, default ``TOLERANCE``. Raises
    :class:`NotConverged` with the residual reached."""
    tolerance = TOLERANCE if tolerance is None else tolerance
    scale = period_map.scale(rpm)
    x = np.asarray(guess, dtype=float).copy()
    end, revolution = period_map(rpm, x, record=True)
    residual = (end - x) / scale
    jacobian = None if matrix is None else _scaled(matrix, scale) - np.eye(len(x))
    for iteration in range(max_iterations + 1):
        size = float(np.max(np.abs(residual)))
        if size < tolerance:
            matrix = monodromy(period_map, rpm, x, end)
            return Orbit(float(rpm), x, multipliers_of(matrix), size, iteration, revolution, matrix, end)
        if iteration == max_iterations:
            break
        if jacobian is None:
            jacobian = _scaled(monodromy(period_map, rpm, x, end), scale) - np.eye(len(x))
        step = np.linalg.solve(jacobian, -residual)
        for _ in range(MAX_DAMPING + 1):  # a step whose residual grows is halved
            trial = x + step * scale
            trial_end, trial_revolution = period_map(rpm, trial, record=True)
            trial_residual = (trial_end - trial) / scale
            if np.max(np.abs(trial_residual)) < size:
                break
            step = step / 2
        else:
            jacobian = None  # no descent along Newton's direction: measure the matrix afresh
            continue
        change = trial_residual - residual
        jacobian = jacobian + np.outer(change - jacobian @ step, step) / (step @ step)  # Broyden
        x, end, revolution, residual = trial, trial_end, trial_revolution, trial_residual
    raise NotConverged(f"{period_map.system} at {rpm:g} rpm: no periodic orbit reached from the start given "
                       f"(residual {np.max(np.abs(residual)):.2g} of the state's scale after {max_iterations} "
                       f"iterations; accepted below {tolerance:g})")


def _scaled(matrix, scale):
    """dP/dx in the coordinates x / scale."""
    return matrix * scale[np.newaxis, :] / scale[:, np.newaxis]


def linear_start(system, parameters, rpm):
    """The linearised system's periodic orbit at ``rpm`` as a state vector (the usual first guess)."""
    from ..modes import periodic_start

    return np.array(list(periodic_start(system, {**parameters, "rpm": rpm}).values()))


def linear_monodromy(system, parameters, rpm):
    """e^(A T): the monodromy matrix of the linearisation at rest over one revolution, Newton's
    first iteration matrix from the linearised orbit (free, where measuring one costs n runs)."""
    from scipy.linalg import expm

    from ..lumped import make

    model = make(system, {**parameters, "rpm": rpm})
    n = len(model.nominal)
    period = 2 * math.pi / model.rock.omega
    return expm(model.jacobian(0.0, np.zeros(n), sliding=False) * period)

