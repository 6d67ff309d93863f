"""The nonlinear frequency response of a system: every periodic orbit over a speed range, its
stability, the folds where the rig jumps, and what a rig that ramps its speed up or down sees.

    frequency_response("CompliantSDS", rpm=(200, 400), parameters={"plates": 0, "amplitude": 1.4e-3})

Branches come from pseudo-arclength continuation (:mod:`.continuation`) started at the low end
of the range on the orbit the linearisation predicts there. The up-sweep and the down-sweep of
a rig follow a stable branch in speed until it ends at a fold; there the orbit the rig jumps to
is found the way the rig finds it: revolutions run on from the last orbit, a little past the
fold, until they settle, then polished by shooting. An orbit landed on that no branch holds
yet (an isolated branch) is continued too.
"""

import math
import time as clock

import numpy as np
import pandas as pd

from ..errors import Interrupted
from ..parameters import check, check_flag, check_speed_range, check_whole
from ..lumped import DEFAULTS
from ..analysis.duty import disc_duty
from ..analysis.steady_state import window_metrics
from .continuation import Continuation
from .period_map import ENGINES, period_map
from .shooting import NotConverged, linear_monodromy, linear_start, shoot

SETTLE = 1e-3       # a landing has settled when a revolution moves the state by less than this of its scale
MAX_REVOLUTIONS = 400
PAST_FOLD = 2e-3    # a jump is run this far (of the speed) beyond the fold it starts from
# A landing is on the stable branch whose orbit at its speed is nearest in amplitude, if within
# SAME of it (the branch is interpolated between its orbits, some rpm apart).
SAME = 0.1
ROW = ("rpm", "branch", "continuation", "stable", "multiplier", "bifurcation", "x_top_amplitude", "delta_stack_min", "delta_stack_max",
       "F_bit_min", "F_bit_mean", "F_bit_max", "stroke_used", "flat", "lift_off", "energy_dissipated_per_cycle",
       "stress_max", "stress_range", "cycles_to_failure", "hours_to_failure", "long_life", "residual")


def frequency_response(system, rpm=(200.0, 400.0), parameters=None, engine="fmu", paths=True, max_points=200):
    """One row per periodic orbit found over ``rpm`` = (low, high): ``rpm``, ``branch`` (a
    stretch of one stability between bifurcations, numbered along the continuations),
    ``continuation``, ``stable``, ``multiplier`` (the largest Floquet multiplier's modulus),
    ``bifurcation`` (near a fold, a period doubling or a torus), the sweep's metrics of its
    revolution, the disc duty, ``residual``, and the orbit's state at the start of a revolution
    as start parameters (``top.s_start``, ...: a run with them and ``ramp`` = 0 starts on it).
    ``attrs``: ``folds`` (rpm, amplitude, kind), ``up`` and ``down`` (the paths of a rig
    ramping its speed, ``jump`` marking where it jumps), ``segments`` (each branch's curve, to
    its folds), ``ended`` (why each continuation stopped), ``covered`` (the speeds the branches
    span: a continuation from the low end that turns back or stops is met by one from the high
    end), ``cost``. ``engine``: "fmu" (the
    system FMU) or "reference" (the reference ODE). ``max_points``: the orbits one continuation
    follows at most; the branches the up- and down-sweeps land on share as many between them."""
    started = clock.perf_counter()
    low, high = check_speed_range(rpm)
    check_whole("max_points", max_points)
    check_flag("paths", paths)
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} is not one of {', '.join(ENGINES)}")
    given = dict(parameters or {})
    if "rpm" in given:
        raise ValueError("rpm is the continuation's parameter: give the range as rpm=(low, high), not in parameters")
    values = check(system, given)
    pmap = period_map(system, values, engine)
    continuation = Continuation(pmap, low, high, max_points=max_points)
    try:
        branches = [continuation.follow(continuation.start(first_orbit(pmap, system, values, low)))]
        if not _reaches(branches, high):  # the branch from below turned back or stopped: follow one from above too
            branches.append(continuation.follow(continuation.start(first_orbit(pmap, system, values, high),
                                                                   upward=False)))
        response = Response(system, {**DEFAULTS[system], **values}, pmap, continuation, branches)
        up, down = (response.path(upward=True), response.path(upward=False)) if paths else (None, None)
        table = response.table()
    except KeyboardInterrupt:  # as every long run: what stops it is an Interrupted (nothing is kept here)
        raise Interrupted(f"frequency_response interrupted after {pmap.evaluations} revolutions; nothing is kept "
                          "(a response is whole or not at all)", None) from None
    ended = [b.ended for b in response.branches] + ([response.spent] if response.spent else [])
    table.attrs.update(system=system, engine=engine, parameters=values, rpm=(low, high), folds=response.bifurcations,
                       up=up, down=down, ended=ended, covered=response.covered(),
                       cost={"revolutions": pmap.evaluations, "simulated_time": pmap.simulated,
                             "wall_time": clock.perf_counter() - started})
    return table


def _reaches(branches, rpm):
    return any(abs(point.orbit.rpm - rpm) <= 1e-9 * rpm for branch in branches for point in branch.points)


def first_orbit(pmap, system, parameters, rpm):
    """The orbit at ``rpm`` from the linearised one, or, where shooting does not reach it from
    there, from where revolutions run from it settle."""
    guess = linear_start(system, parameters, rpm)
    try:
        return shoot(pmap, rpm, guess, matrix=linear_monodromy(system, parameters, rpm))
    except (NotConverged, ArithmeticError, np.linalg.LinAlgError):
        return land(pmap, rpm, guess)


def land(pmap, rpm, state):
    """The orbit the system settles on at ``rpm`` from ``state``: revolutions run until one
    moves the state by less than ``SETTLE`` of its scale, then shooting from there."""
    scale = pmap.scale(rpm)
    x = np.asarray(state, dtype=float)
    for _ in range(MAX_REVOLUTIONS):
        end = pmap(rpm, x)
        moved = float(np.max(np.abs((end - x) / scale)))
        x = end
        if moved < SETTLE:
            return shoot(pmap, rpm, x)
    raise NotConverged(f"{pmap.system} at {rpm:g} rpm: the response did not settle to an orbit of one revolution "
                       f"in {MAX_REVOLUTIONS} revolutions (a longer period, or no period)")


class Segment:
    """A stretch of one stability along a continuation: its orbits in order, and the curve a
    plot and a lookup use (the orbits' speeds and amplitudes, with the bifurcation points that
    bound it, so that a stable stretch reaches its fold)."""

    def __init__(self, continuation, orbits, stable):
        self.continuation, self.orbits, self.stable = continuation, orbits, stable
        self.rpm = [o.rpm for o in orbits]
        self.amplitude = [amplitude(o) for o in orbits]

    def add(self, orbit):
        self.orbits.append(orbit)
        self.rpm.append(orbit.rpm)
        self.amplitude.append(amplitude(orbit))

    def bound(self, rpm, amplitude_at, at_end):
        if at_end:
            self.rpm.append(rpm)
            self.amplitude.append(amplitude_at)
        else:
            self.rpm.insert(0, rpm)
            self.amplitude.insert(0, amplitude_at)

    def at(self, rpm):
        """The amplitude of this stretch's orbit at ``rpm`` (interpolated), or None."""
        for (r0, a0), (r1, a1) in zip(zip(self.rpm, self.amplitude), zip(self.rpm[1:], self.amplitude[1:])):
            if min(r0, r1) <= rpm <= max(r0, r1):
                return a0 if r1 == r0 else a0 + (a1 - a0) * (rpm - r0) / (r1 - r0)
        return None


class Response:
    """The branches found so far and what is read off them: the stretches of one stability
    (``segments``, numbered over all branches), the bifurcations between them (``folds``)."""

    def __init__(self, system, parameters, pmap, continuation, branches):
        self.system, self.parameters, self.map, self.continuation = system, parameters, pmap, continuation
        self.branches = branches
        self.landings = []
        # The up- and down-sweeps continue the branches they land on that no continuation found:
        # all of them together get as many orbits as one continuation (impacting orbits, where
        # the stack goes flat, are followed in small steps and would otherwise cost the most).
        self.path_budget, self.spent = continuation.max_points, None
        self.update()

    def update(self):
        """Segments and bifurcations of the branches (again, after a branch was added). A
        stability change bounds two segments at the fold measured there (or one orbit apart:
        the multipliers and the tangent are measured at the orbits, the fold lies between)."""
        self.segments, rows = [], []
        for b, branch in enumerate(self.branches):
            points = branch.points
            pairs = list(zip(points, points[1:]))
            folds = {k: self._turning_point(p, q) for k, (p, q) in enumerate(pairs)
                     if np.sign(p.tangent[-1]) != np.sign(q.tangent[-1])}
            rows += [{"rpm": r, "x_top_amplitude": a, "kind": "fold", "continuation": b} for r, a in folds.values()]
            current = Segment(b, [points[0].orbit], points[0].orbit.stable)
            for k, (p, q) in enumerate(pairs):
                if p.orbit.stable == q.orbit.stable:
                    current.add(q.orbit)
                    continue
                near = [j for j in folds if abs(j - k) <= 1]
                if near:
                    rpm_at, amplitude_at = folds[near[0]]
                else:
                    rpm_at, amplitude_at = (p.orbit.rpm + q.orbit.rpm) / 2, (amplitude(p.orbit) + amplitude(q.orbit)) / 2
                    rows.append({"rpm": rpm_at, "x_top_amplitude": amplitude_at,
                                 "kind": _crossing_kind(p.orbit, q.orbit), "continuation": b})
                current.bound(rpm_at, amplitude_at, at_end=True)
                self.segments.append(current)
                current = Segment(b, [q.orbit], q.orbit.stable)
                current.bound(rpm_at, amplitude_at, at_end=False)
            self.segments.append(current)
        unique = []  # a branch continued from a landing both ways may retrace another's bifurcations
        for row in rows:
            if not any(row["kind"] == u["kind"] and abs(row["rpm"] - u["rpm"]) <= 1e-3 * u["rpm"]
                       and abs(row["x_top_amplitude"] - u["x_top_amplitude"]) <= 1e-3 * u["x_top_amplitude"]
                       for u in unique):
                unique.append(row)
        self.bifurcations = pd.DataFrame(unique, columns=["rpm", "x_top_amplitude", "kind", "continuation"])

    def covered(self):
        """The speed intervals the branches span, merged: outside them no orbit was looked at."""
        spans = sorted((min(o.rpm for o in b.orbits), max(o.rpm for o in b.orbits)) for b in self.branches if b.points)
        merged = []
        for lo, hi in spans:
            if merged and lo <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], hi)
            else:
                merged.append([lo, hi])
        return merged

    def stable_at(self, rpm):
        """[(segment index, amplitude)] of the stable segments that hold an orbit at ``rpm``."""
        return [(index, found) for index, segment in enumerate(self.segments)
                if segment.stable and (found := segment.at(rpm)) is not None]

    def path(self, upward):
        """What a rig ramping its speed sees: the stable orbits it rides, in speed order, and the
        jumps between them (each landing found by running on past the fold)."""
        low, high = self.continuation.low, self.continuation.high
        rows, rpm = [], low if upward else high
        segment = self._segment_holding(rpm, None)
        for _ in range(4 * len(self.segments) + 4):  # each jump leaves a stable segment for good
            if segment is None:
                break
            orbits = self.segments[segment].orbits
            ridden = sorted((o for o in orbits if (o.rpm >= rpm if upward else o.rpm <= rpm)),
                            key=lambda o: o.rpm, reverse=not upward)
            rows += [_path_row(o, segment, False) for o in ridden]
            if not ridden:
                break
            last = ridden[-1]
            if (upward and last.rpm >= high * (1 - 1e-9)) or (not upward and last.rpm <= low * (1 + 1e-9)):
                break
            rpm = last.rpm * (1 + PAST_FOLD if upward else 1 - PAST_FOLD)
            try:
                landed = land(self.map, rpm, last.state)
            except (NotConverged, ArithmeticError) as failure:
                rows.append({"rpm": rpm, "x_top_amplitude": math.nan, "segment": -1, "jump": True,
                             "note": str(failure)})
                break
            self.landings.append(landed)
            segment = self._segment_holding(rpm, landed)
            rows.append(_path_row(landed, segment, True))
        return pd.DataFrame(rows, columns=["rpm", "x_top_amplitude", "segment", "jump", "note"])

    def _segment_holding(self, rpm, orbit):
        """The stable segment that holds ``orbit`` at ``rpm`` (or the first one there, without an
        orbit); an orbit no branch holds is continued both ways as a new branch."""
        held = self.stable_at(rpm)
        if orbit is None:
            return held[0][0] if held else None
        a = amplitude(orbit)
        nearest = min(held, key=lambda h: abs(h[1] - a), default=None)
        if nearest is not None and abs(nearest[1] - a) <= SAME * a:
            return nearest[0]
        c = self.continuation
        for upward in (True, False):
            if self.path_budget < 2:
                self.spent = (f"the up- and down-sweeps' budget of {c.max_points} orbits was spent: the branch "
                              f"landed on at {rpm:.5g} rpm ({a * 1e3:.4g} mm) is not followed "
                              f"{'up' if upward else 'down'} in speed")
                break
            branch = c.follow(c.start(orbit, upward=upward), max_points=self.path_budget)
            self.path_budget -= len(branch.points)
            self.branches.append(branch)
        self.update()
        nearest = min(self.stable_at(rpm), key=lambda h: abs(h[1] - a), default=None)
        return nearest[0] if nearest is not None and abs(nearest[1] - a) <= SAME * a else None

    def _turning_point(self, p, q):
        c = self.continuation
        up, uq = c._u(p.orbit.state, p.orbit.rpm), c._u(q.orbit.state, q.orbit.rpm)
        length = float(np.linalg.norm(uq - up))
        # rpm(s) on [0, length] as the cubic with the end values and slopes (Hermite)
        r0, r1, d0, d1 = p.orbit.rpm, q.orbit.rpm, p.tangent[-1] * c.unit, q.tangent[-1] * c.unit
        a = (2 * (r0 - r1) + length * (d0 + d1)) / length**3
        b = (3 * (r1 - r0) - length * (2 * d0 + d1)) / length**2
        roots = [s.real for s in np.roots([3 * a, 2 * b, d0]) if abs(s.imag) < 1e-12 and 0 <= s.real <= length]
        s = roots[0] if roots else length * d0 / (d0 - d1)
        weight = s / length
        return (r0 + d0 * s + b * s**2 + a * s**3,
                (1 - weight) * amplitude(p.orbit) + weight * amplitude(q.orbit))

    def table(self):
        rows = [{"rpm": orbit.rpm, "branch": index, "continuation": segment.continuation, **self.metrics(orbit),
                 **dict(zip(self.map.names, orbit.state))}
                for index, segment in enumerate(self.segments) for orbit in segment.orbits]
        table = pd.DataFrame(rows, columns=list(ROW) + self.map.names)
        table.attrs["segments"] = [{"branch": index, "stable": segment.stable, "rpm": segment.rpm,
                                    "x_top_amplitude": segment.amplitude}
                                   for index, segment in enumerate(self.segments)]
        return table

    def metrics(self, orbit):
        return orbit_metrics(self.system, self.parameters, self.map, orbit)


def orbit_metrics(system, parameters, pmap, orbit):
    """The sweep's metrics of ``orbit``'s revolution, its disc duty, its stability."""
    from ..travel import strokes_of

    revolution = orbit.revolution
    if "delta_stack" not in revolution:
        revolution = revolution.assign(delta_stack=math.nan)
    found = window_metrics(revolution, [np.arange(len(revolution))], orbit.rpm * pmap.lobes, pmap.amplitude,
                           *strokes_of(system, parameters))
    found.pop("energy_error")
    duty = disc_duty(system, {**parameters, "rpm": orbit.rpm}, found)
    return {"stable": orbit.stable, "multiplier": orbit.multiplier, "bifurcation": orbit.bifurcation, **found,
            **duty, "residual": orbit.residual}


def stable_orbits(table, rpm):
    """Every stable orbit of a :func:`frequency_response` at ``rpm`` itself, by shooting from
    the state interpolated between the two orbits of its branch either side."""
    attrs = table.attrs
    pmap = period_map(attrs["system"], attrs["parameters"], attrs["engine"])
    names = pmap.names
    found = []
    for branch, rows in table[table["stable"].astype(bool)].groupby("branch"):
        speeds = rows["rpm"].to_numpy()
        for k in range(len(rows) - 1):
            if min(speeds[k], speeds[k + 1]) <= rpm <= max(speeds[k], speeds[k + 1]):
                weight = 0.0 if speeds[k + 1] == speeds[k] else (rpm - speeds[k]) / (speeds[k + 1] - speeds[k])
                state = (1 - weight) * rows[names].iloc[k].to_numpy() + weight * rows[names].iloc[k + 1].to_numpy()
                found.append(shoot(pmap, rpm, state))
                break
    return found


def stable_amplitudes(segments, rpm):
    """The amplitudes of the stable orbits at ``rpm`` of a :func:`frequency_response`'s
    ``attrs["segments"]`` (or the table itself)."""
    found = []
    for segment in getattr(segments, "attrs", {}).get("segments", segments):
        if segment["stable"]:
            curve = Segment(None, [], True)
            curve.rpm, curve.amplitude = list(segment["rpm"]), list(segment["x_top_amplitude"])
            if (value := curve.at(rpm)) is not None:
                found.append(float(value))
    return found


def amplitude(orbit):
    return float(np.ptp(orbit.revolution["x_top"])) / 2


def _path_row(orbit, segment, jump):
    return {"rpm": orbit.rpm, "x_top_amplitude": amplitude(orbit), "segment": segment, "jump": jump, "note": ""}


def _crossing_kind(p, q):
    """How stability changed between two orbits: the multiplier that crossed the unit circle."""
    outside = lambda o: [m for m in o.multipliers if abs(m) > 1]
    crossed = outside(p) or outside(q)
    m = crossed[-1] if crossed else 1.0
    if abs(np.imag(m)) > 1e-6:
        return "torus"
    return "fold" if np.real(m) > 0 else "period doubling"
