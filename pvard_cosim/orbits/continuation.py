"""Branches of periodic orbits by pseudo-arclength continuation in the rotary speed (Keller's
method, as AUTO-07p and BifurcationKit.jl follow periodic orbits): the unknowns are the state at
the start of a revolution and the speed, u = (x / scale, rpm / unit); a step predicts along the
branch's tangent and corrects with Newton's method on

    P(x; rpm) - x = 0,    t . (u - u_predicted) = 0,

which stays regular where the branch turns back in speed (a fold: there the rig jumps). The
tangent is the null vector of [dP/dx - I, dP/drpm], measured by finite differences at every
accepted orbit (so each orbit also gets its Floquet multipliers); the corrector reuses it with
Broyden's updates, one revolution per iteration. The step grows where the corrector converges
at once and halves where it does not, or where the branch turns too sharply to follow.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from .shooting import STEP, TOLERANCE, Orbit, multipliers_of, monodromy

MAX_CORRECTIONS = 6
# Successive tangents turning more than ~26 degrees: the step was too long to follow the branch,
# unless it is already short. The tangent may jump there without the branch jumping: where a
# kink crossing passes the start of the revolution, dP/dx jumps by its saltation (a stiff body
# rings from a force's jump, or does not yet).
MIN_COSINE = 0.5
SHORT = 0.05        # of the scaled arclength: a step this short is taken whatever the turn
# The step is scaled so that the corrector moves the prediction by about DEVIATION of the step
# (the predictor's error grows with the square of the step), by at most GROW; a failure halves it.
DEVIATION, GROW, SHRINK = 0.1, 2.0, 0.5


@dataclass
class Point:
    """An accepted orbit on a branch, with the branch's tangent there (d rpm / ds is ``tangent[-1]``)."""

    orbit: Orbit
    tangent: np.ndarray
    jacobian: np.ndarray  # [dP/dx - I, dP/dp] in the continuation's coordinates


@dataclass
class Branch:
    """The orbits of a continuation in order of arclength, and why it ended."""

    points: list = field(default_factory=list)
    ended: str = ""

    @property
    def orbits(self):
        return [p.orbit for p in self.points]


class Continuation:
    """Follows the orbits of ``period_map`` in rpm over [low, high]; ``unit`` [rpm] weighs a
    change of speed against a change of state (scaled by the rock's amplitude) in the arclength."""

    def __init__(self, period_map, low, high, unit=None, max_step=None, max_points=400):
        if not (0 < low < high):
            raise ValueError(f"rpm = ({low:g}, {high:g}) must be a range 0 < low < high")
        self.map, self.low, self.high = period_map, float(low), float(high)
        self.unit = unit or (high - low) / 50
        self.max_rpm_step = max_step or (high - low) / 20
        self.max_points = max_points
        self.scale = period_map.scale(math.sqrt(low * high))  # fixed along the branch

    # coordinates
    def _u(self, x, rpm):
        return np.append(x / self.scale, rpm / self.unit)

    def _x(self, u):
        return u[:-1] * self.scale

    def _rpm(self, u):
        return u[-1] * self.unit

    def residual(self, u, record=False):
        rpm = self._rpm(u)
        x = self._x(u)
        if record:
            end, revolution = self.map(rpm, x, record=True)
            return (end - x) / self.scale, revolution
        return (self.map(rpm, x) - x) / self.scale

    def jacobian(self, orbit):
        """[dP/dx - I, dP/dp] at ``orbit`` (its monodromy matrix measured already), scaled."""
        n = len(orbit.state)
        scaled = orbit.monodromy * self.scale[np.newaxis, :] / self.scale[:, np.newaxis] - np.eye(n)
        drpm = STEP * orbit.rpm
        moved = self.map(orbit.rpm + drpm, orbit.state)
        column = (moved - orbit.end) / self.scale / (drpm / self.unit)
        return np.column_stack([scaled, column])

    @staticmethod
    def tangent(jacobian, previous=None):
        _, _, vt = np.linalg.svd(jacobian)
        t = vt[-1]
        if previous is not None and t @ previous < 0:
            t = -t
        return t

    def start(self, orbit, upward=True):
        """The first point of a branch from an accepted orbit, heading up (or down) in speed."""
        jacobian = self.jacobian(orbit)
        t = self.tangent(jacobian)
        if (t[-1] < 0) == upward:
            t = -t
        return Point(orbit, t, jacobian)

    def correct(self, point, ds):
        """Newton's corrector from the prediction ``ds`` along ``point``'s tangent; the accepted
        orbit, or None."""
        u0 = self._u(point.orbit.state, point.orbit.rpm)
        predicted = u0 + ds * point.tangent
        return self._newton(predicted, point.jacobian, point.tangent, lambda u: point.tangent @ (u - predicted))

    def deviation(self, point, orbit, ds):
        """How far the corrector moved the prediction, per unit of the step, measured by what the
        move changes one revolution later: a stiff body's correction is forgotten within it."""
        predicted = self._u(point.orbit.state, point.orbit.rpm) + ds * point.tangent
        moved = self._u(orbit.state, orbit.rpm) - predicted
        monodromy = point.jacobian[:, :-1] + np.eye(len(moved) - 1)
        return float(np.linalg.norm(np.append(monodromy @ moved[:-1], moved[-1]))) / ds

    def clamp(self, point, rpm):
        """The orbit at exactly ``rpm``, predicted from ``point`` along its tangent: the end of a branch."""
        u0 = self._u(point.orbit.state, point.orbit.rpm)
        ds = (rpm / self.unit - u0[-1]) / point.tangent[-1]
        predicted = u0 + ds * point.tangent
        row = np.zeros(len(u0))
        row[-1] = 1.0
        return self._newton(predicted, point.jacobian, row, lambda u: u[-1] - rpm / self.unit)

    def _residual_at(self, u):
        """(residual, revolution) at ``u``, or None where no revolution runs (a speed <= 0, a
        blow-up): the corrector then fails and the step is halved."""
        if not (self._rpm(u) > 0):
            return None
        try:
            return self.residual(u, record=True)
        except ArithmeticError:
            return None

    def _newton(self, u, jacobian, row, constraint):
        matrix = np.vstack([jacobian, row])
        found = self._residual_at(u)
        if found is None:
            return None
        f, revolution = found
        for iteration in range(MAX_CORRECTIONS):
            g = np.append(f, constraint(u))
            size = float(np.max(np.abs(f)))
            if size < TOLERANCE:
                rpm, x = self._rpm(u), self._x(u)
                end = x + f * self.scale
                measured = monodromy(self.map, rpm, x, end)
                return Orbit(rpm, x, multipliers_of(measured), size, iteration, revolution, measured, end)
            step = np.linalg.solve(matrix, -g)
            trial = u + step
            found = self._residual_at(trial)
            if found is None:
                return None
            trial_f, trial_revolution = found
            if np.max(np.abs(trial_f)) > 2 * size and size < 1e-2:  # diverging from near the branch
                return None
            # Broyden's update of the rows of the map (the constraint is linear)
            change = np.append(trial_f - f, 0.0) - matrix @ step
            matrix[:-1] += np.outer(change[:-1], step) / (step @ step)
            u, f, revolution = trial, trial_f, trial_revolution
        return None

    def follow(self, first, ds=1.0, bounds=True, max_points=None):
        """The branch from ``first`` (a :class:`Point`) until it leaves [low, high] (ending on the
        bound), holds ``max_points`` orbits (default: the continuation's), or the step falls
        below what can be followed."""
        branch = Branch([first])
        point, ds_min = first, 1e-4
        ds_max = self.max_rpm_step / self.unit * 4
        max_points = self.max_points if max_points is None else max_points
        while len(branch.points) < max_points:
            rpm_step = abs(ds * point.tangent[-1]) * self.unit
            if rpm_step > self.max_rpm_step:
                ds = ds * self.max_rpm_step / rpm_step
            orbit = self.correct(point, ds)
            if orbit is not None:
                jacobian = self.jacobian(orbit)
                tangent = self.tangent(jacobian, point.tangent)
                if tangent @ point.tangent < MIN_COSINE and ds > SHORT:
                    orbit = None  # the branch turned sharply inside the step: shorter
            if orbit is None:
                ds *= SHRINK
                if ds < ds_min:
                    branch.ended = (f"the branch could not be followed beyond {point.orbit.rpm:.4g} rpm "
                                    "(the corrector failed at the smallest step)")
                    return branch
                continue
            candidate = Point(orbit, tangent, jacobian)
            beyond = self.high if orbit.rpm > self.high else self.low if orbit.rpm < self.low else None
            if beyond is not None and bounds:
                end = self.clamp(point, beyond)
                if end is not None:
                    jacobian = self.jacobian(end)
                    branch.points.append(Point(end, self.tangent(jacobian, point.tangent), jacobian))
                    branch.ended = f"left the speed range at {beyond:g} rpm"
                else:
                    branch.ended = f"left the speed range near {beyond:g} rpm"
                return branch
            branch.points.append(candidate)
            point = candidate
            factor = math.sqrt(DEVIATION / max(self.deviation(branch.points[-2], orbit, ds), 1e-12))
            ds = min(ds * min(GROW, max(SHRINK, factor)), ds_max)
        branch.ended = f"stopped after {max_points} orbits"
        return branch
