"""One point of a sweep run to periodic steady state and reduced to its row of metrics."""

import math
import warnings

from fmpy.fmi1 import FMICallException

from .. import engines
from ..analysis.duty import disc_duty
from ..analysis.steady_state import CYCLES_SETTLED, METRICS, persistence, settled_time, stalled, steady_state
from ..lumped import DEFAULTS
from ..master.algorithms import DEFAULT as MASTER
from ..master.excitation import sampling_step
from ..modes import modes, periodic_start
from ..parameters import MAX_ROWS
from ..physics.excitation import period as excitation_period
from ..travel import OutsideTravel, strokes_of
from .store import FLAGS, key

# s, or the revolutions the settle rule needs: a point not settled by then is unsettled (one whose
# transient measurably cannot settle by then stops sooner: metrics.stalled)
MAX_TIME = 40.0
STATIC_TIME = 1.0  # s: an unexcited point stays at its static equilibrium; this long shows it
CHECK_EVERY = 0.1  # s of simulated time between two checks of the settle rule, at most (whole revolutions)
# A co-simulated row whose bit force, or stack compression, comes within MARGIN of its swing of
# the threshold a flag decides by (the bit leaves the rock, the stack lifts off, goes flat) is
# run again at a REFINE-th of the step, and that run is the row: at the default 1 ms step the
# co-simulation's extremes are within 0.54 % of the bit force's swing of the reference's where
# the stack lands every revolution (CompliantLDS at 604 rpm: 58 N of 10.8 kN, the bit's contact
# called on the wrong side of zero), at 0.2 ms within 0.07 % (tools/extremes_error.py).
MARGIN = 0.01
REFINE = 5


def simulate_point(system, point, master=MASTER, step=None, engine="cosimulation", start="periodic", replace=None,
                   refine=True):
    """One point run until periodic steady state (or ``MAX_TIME``, or until it cannot settle by
    then: :func:`~pvard_cosim.analysis.steady_state.stalled`): its metrics and grid values.
    Excited, it starts on the linearised periodic response (``start="periodic"``) and is sampled
    at a whole number (>= ``SAMPLES``) of points per revolution, no coarser than ``step``. A run
    that fails (the co-simulation diverged, an FMU refused a step) gives a row with the message in
    ``error`` and NaN metrics; a run whose result fails a physical check keeps its metrics, says
    why in ``error`` and is not ``converged``: the rest of the sweep goes on either way. A
    co-simulated row whose flags are decided within MARGIN of their threshold is run again at a
    REFINE-th of the step (``refine``)."""
    from ..master import algorithms

    parameters = {**DEFAULTS[system], **point}
    rpm, amplitude = float(parameters["rpm"]), float(parameters["amplitude"])
    step = step or algorithms.master_class(master).default_step
    try:
        if rpm > 0 and amplitude != 0:
            period = excitation_period(rpm, int(parameters["lobes"]))
            interval = sampling_step(period, step)
            persist = persistence(modes(system, point), period)
            # MAX_TIME, or less where it would record more than a run may (20000 rpm x 8 lobes at
            # 100 samples a lobe: 37 s): a point not settled by then is unsettled, not refused
            longest = min(MAX_TIME, 0.99 * MAX_ROWS * interval)
            # the settle rule is checked every revolution, or every whole number of them in
            # CHECK_EVERY: each check reads the whole run so far, so at 20000 rpm x 8 lobes a check
            # per revolution made the run's cost grow with its square (270 s for a point)
            every = period * max(1, math.floor(CHECK_EVERY / period))
            options = dict(stop_time=max(longest, (CYCLES_SETTLED + 1) * period), every=every,
                           until=lambda frame: not math.isnan(settled_time(frame, period, persist, latest=True))
                           or stalled(frame, period, persist, longest))
            # on the periodic orbit the rock is already in full motion: no ramp (unless asked for)
            begin = {"ramp": 0.0, **point, **periodic_start(system, point)} if start == "periodic" else {}
        else:
            interval, persist, options, begin = step, 1.0, dict(stop_time=STATIC_TIME), {}
        given = {**point, **begin}
        with warnings.catch_warnings():  # the row's error says it, with its numbers
            warnings.simplefilter("ignore", OutsideTravel)
            frame = engines.simulate(engine, system, parameters=given, output_interval=interval, master=master,
                                     replace=replace, **options)
    except Exception as failure:  # whatever stopped this point, the others go on and it is kept as failed
        return failed_row(point, failure if isinstance(failure, (RuntimeError, FMICallException))
                          else f"{type(failure).__name__}: {failure}")
    if "delta_stack" not in frame:
        frame["delta_stack"] = math.nan
    cycles_per_minute = rpm * int(parameters["lobes"])  # the excitation's: a steady state repeats with it
    metrics = steady_state(frame, cycles_per_minute, amplitude, *strokes_of(system, parameters), persist=persist)
    problem = metrics.pop("problem")
    metrics["converged"] = metrics["converged"] and not problem
    metrics.update(disc_duty(system, parameters, metrics))
    if refine and engine == "cosimulation" and not problem and near_a_threshold(metrics, strokes_of(system, parameters)[0]):
        return simulate_point(system, point, master, step / REFINE, engine, start, replace, refine=False)
    return {**point, **metrics, **_cost(frame), "error": problem, "point_key": key(point)}


def near_a_threshold(metrics, flat_at):
    """Whether the bit force's least value, or the stack's least or greatest compression, lies
    within MARGIN of its swing of zero (the bit leaves the rock, the stack lifts off) or of
    ``flat_at`` (the stack goes flat)."""
    force = metrics["F_bit_max"] - metrics["F_bit_min"]
    low, high = metrics["delta_stack_min"], metrics["delta_stack_max"]
    stack = high - low
    return bool(abs(metrics["F_bit_min"]) < MARGIN * force
                or (math.isfinite(stack) and (abs(low) < MARGIN * stack or abs(high - flat_at) < MARGIN * stack)))


def failed_row(point, why):
    """The row of a point that did not run to a result: NaN metrics and why in ``error``."""
    return {**point, **{m: math.nan for m in METRICS}, **dict.fromkeys(FLAGS, False),
            "simulated_time": math.nan, "macro_steps": math.nan, "fmu_steps": math.nan, "error": str(why),
            "point_key": key(point)}


def _cost(frame):
    """What a run cost: simulated seconds, macro steps and fmi2DoStep calls of all FMUs."""
    counters = frame.attrs.get("master", {})
    return {"simulated_time": float(frame["time"].iloc[-1]), "macro_steps": counters.get("steps", math.nan),
            "fmu_steps": sum(counters["do_steps"].values()) if "do_steps" in counters else math.nan}


def failed(table):
    """Which rows of a sweep table are failed runs (their ``error`` is not empty; a CSV store
    reads the empty messages back as missing)."""
    return table["error"].astype("string").fillna("") != ""
