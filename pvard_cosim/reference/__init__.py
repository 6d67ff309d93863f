"""The independent reference: each system as Newton's equations, integrated by scipy's Radau with
the analytic Jacobian, tight tolerances, and a restart at every kink (stack lift-off and flat)."""

import numbers

import numpy as np

from ..errors import Interrupted
from ..parameters import check_run, check_time, check_values
from ..travel import warn_outside
from ..lumped import make

RTOL = 1e-9
# rtol allowed: tighter than 1e-13 is below Radau's floor (scipy raises it to 100 machine
# epsilons); looser than 1e-6 the reference is no longer ten times tighter than the
# co-simulation's interface tolerance (1e-5) it judges.
RTOL_RANGE = (1e-13, 1e-6)
SLICE = 0.5  # s of simulated time per integration: a Ctrl-C keeps the rows sampled up to the last one


def solve(system, *, stop_time, parameters=None, output_interval=1e-3, rtol=RTOL, until=None, every=None):
    """Simulate ``system`` ("RigidSDS", "CompliantSDS", "CompliantLDS") from static equilibrium,
    or from the start state in ``parameters`` (``top.s_start``, ``drill.bit.v_start``, ...).

    Returns a DataFrame with ``time, x_top, delta_stack, F_bit`` (no delta_stack for the rigid
    system), ``v_top``, and ``stroke_used`` for the LDS: the names and meaning of the FMUs.
    The number of kinks crossed is ``result.attrs["events"]``. With ``until(columns) -> bool``,
    checked every ``every`` seconds on the run so far as {name: NumPy array}, the run ends at the
    first check that returns true.
    """
    import pandas as pd  # here: every run's parameter check builds a reference model, and needs no pandas

    stop_time, output_interval, _ = check_run(stop_time, output_interval)
    low, high = RTOL_RANGE
    if isinstance(rtol, bool) or not isinstance(rtol, numbers.Real) or not low <= rtol <= high:
        raise ValueError(f"rtol = {rtol!r} must be a number in [{low:g}, {high:g}] (the reference's relative tolerance)")
    if until is not None:
        check_time("every", every)
    model = make(system, check_values(system, parameters))
    grid = np.arange(0.0, stop_time + output_interval / 2, output_interval)
    options = dict(method="Radau", jac=model.jacobian, rtol=rtol, atol=rtol * model.nominal, dense_output=True)
    rows = []
    check = min(every, stop_time) if until else stop_time

    def sample(start, end, sol):
        for ti in grid[(grid >= start) & (grid <= end)]:
            if not rows or ti > rows[-1]["time"]:
                rows.append({"time": ti, **model.outputs(ti, sol(ti))})

    try:
        events = _integrate(system, model, stop_time, check, every, until, options, sample, rows)
    except KeyboardInterrupt:
        raise Interrupted(f"{system}: interrupted at t = {rows[-1]['time'] if rows else 0:g} s of {stop_time:g} s",
                          pd.DataFrame(rows)) from None
    frame = pd.DataFrame(rows)
    frame.attrs["events"] = events
    warn_outside(system, parameters or {}, frame)
    return frame


def _integrate(system, model, stop_time, check, every, until, options, sample, rows):
    """From the start state to ``stop_time`` or the first true ``until``, kink by kink (:func:`integrate`)."""
    t, y, events = 0.0, model.start.copy(), 0
    sides = model.sides_at(t, y)
    while t < stop_time:
        t, y, sides, crossed = segment(system, model, t, min(check, stop_time, t + SLICE), y, sides, options, sample)
        events += crossed
        if t >= check and t < stop_time:
            if until({name: np.array([row[name] for row in rows]) for name in rows[0]}):
                break
            check = min(check + every, stop_time)
    return events


def revolution(system, model, period, x, rtol, samples):
    """The state one ``period`` after ``x`` (from t = 0) of ``model``, by Radau at ``rtol`` across
    every kink, and the revolution at ``samples`` + 1 evenly spaced times (None for 0): the
    reference's one-revolution map (:class:`pvard_cosim.orbits.period_map.ReferenceMap`)."""
    import pandas as pd

    options = dict(method="Radau", jac=model.jacobian, rtol=rtol, atol=rtol * model.nominal, dense_output=bool(samples))
    grid = np.linspace(0.0, period, samples + 1) if samples else None
    rows = []

    def sample(start, end, sol):
        for t in grid[(grid >= start) & (grid <= end)]:
            if not rows or t > rows[-1]["time"]:
                rows.append({"time": t, **model.outputs(t, sol(t))})

    _, end, _, _ = segment(system, model, 0.0, period, x.copy(), model.sides_at(0.0, x), options,
                           sample if samples else None)
    if samples and len(rows) < len(grid):  # the last sample: at the end itself
        rows.append({"time": period, **model.outputs(period, end)})
    return end, (pd.DataFrame(rows) if samples else None)


def segment(system, model, t, end, y, sides, options, sample=None):
    """Integrate from (t, y) to ``end`` as a hybrid system: each kink of ``model`` splits the state
    space in two sides, and the vector field of the side the state is on (``model.switch``) is
    smooth, so that Radau never steps across a jump in a force (the rubbers' at lift-off). A
    crossing is located (a terminal event) and the side switched there; the event watches the
    state leave its side by more than round-off from where it starts, so a located crossing
    that lands a hair short of the kink is not found again, and a graze that turns straight back
    is. Returns (t, y, sides, kinks crossed)."""
    from scipy.integrate import solve_ivp  # here: checking a run's parameters builds the model, never integrates

    crossed = 0
    while t < end:
        model.switch(sides)
        watches = [_leaving(kink, side, t, y) for kink, side in zip(model.kinks, sides)]
        result = solve_ivp(model.rhs, (t, end), y, events=watches or None, **options)
        _check(system, result)
        if sample is not None:
            sample(t, result.t[-1], result.sol)
        t, y = result.t[-1], result.y[:, -1]
        if result.status == 1:
            for k, times in enumerate(result.t_events):
                if len(times):
                    sides[k] = not sides[k]
                    crossed += 1
    return t, y, sides, crossed


def _leaving(kink, side, t0, y0):
    """A terminal event that fires when the state leaves ``side`` of ``kink`` (its function > 0
    on the side ``True``), measured from a start that may lie a round-off beyond it."""
    sign = 1.0 if side else -1.0
    start = sign * kink.function(t0, y0)
    offset = kink.resolution - min(start, 0.0)

    def inside(t, y):
        return sign * kink.function(t, y) + offset

    inside.terminal, inside.direction = True, -1.0
    return inside


def _check(system, result):
    if result.status < 0:
        raise RuntimeError(f"{system}: the reference integration failed at t = {result.t[-1]:g}: {result.message}")


__all__ = ["solve", "revolution"]
