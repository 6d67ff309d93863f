"""Parameter sweeps: full-factorial grids, each point run to periodic steady state and reduced to
metrics, on a local process pool (default), a Dask LocalCluster ("local") or a Dask cluster
(its scheduler address), optionally into a resumable store.

    pvard_cosim.sweep.run("CompliantSDS", {"zeta": [0.05, 0.15], "rpm": [100, 200, 300]})
"""

import itertools
import math
import os
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np
import pandas as pd
from fmpy.fmi1 import FMICallException

from ..master.algorithms import DEFAULT as MASTER
from ..modes import modes, periodic_start
from ..reference.systems import DEFAULTS, make
from .metrics import CYCLES_SETTLED, METRICS, persistence, settled_time, steady_state
from .store import Store, key

ENGINES = ("cosimulation", "fmu", "reference")  # component FMUs co-simulated, the system FMU, the reference ODE
STARTS = ("periodic", "rest")  # on the linearised periodic response, or at static equilibrium
MAX_TIME = 40.0  # s, or the revolutions the settle rule needs: a point not settled by then is unsettled
STATIC_TIME = 1.0  # s: an unexcited point stays at its static equilibrium; this long shows it
# Samples per revolution, at least: the peak between two samples is missed by at most
# 1 - cos(pi / SAMPLES) of the amplitude (0.05 %).
SAMPLES = 100


def points_of(system, grid, base=None):
    """The full factorial of ``grid`` over ``base`` and the defaults; refused before any work when
    a name is unknown or a value invalid."""
    if system not in DEFAULTS:
        raise ValueError(f"system {system!r} is not one of {sorted(DEFAULTS)}")
    names = list(grid)
    unknown = sorted((set(names) | set(base or {})) - set(DEFAULTS[system]))
    if unknown:
        raise ValueError(f"{system} has no parameter {', '.join(unknown)}; it has {', '.join(DEFAULTS[system])}")
    for name, values in grid.items():
        if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__") or len(list(values)) == 0:
            raise ValueError(f"grid[{name!r}] = {values!r} must be a non-empty list of values")
    points = [dict(base or {}, **dict(zip(names, combination)))
              for combination in itertools.product(*(list(grid[n]) for n in names))]
    for point in points:
        make(system, point)  # the physics constructors refuse bad values with the range
    return points


def simulate_point(system, point, master=MASTER, step=None, engine="cosimulation", start="periodic"):
    """One point run until periodic steady state (or ``MAX_TIME``): its metrics and grid values.
    Excited, it starts on the linearised periodic response (``start="periodic"``) and is sampled
    at a whole number (>= ``SAMPLES``) of points per revolution, no coarser than ``step``. A run
    that fails (the co-simulation diverged, an FMU refused a step) gives a row with the message in
    ``error`` and NaN metrics; a run whose result fails a physical check keeps its metrics, says
    why in ``error`` and is not ``converged``: the rest of the sweep goes on either way."""
    from .. import cosimulate, reference
    from ..master import algorithms, simulate_system_fmu

    parameters = {**DEFAULTS[system], **point}
    rpm, amplitude = float(parameters["rpm"]), float(parameters["amplitude"])
    step = step or algorithms.master_class(master).default_step
    if rpm > 0 and amplitude != 0:
        period = 60.0 / rpm
        interval = sampling_step(period, step)
        persist = persistence(modes(system, point), period)
        options = dict(stop_time=max(MAX_TIME, (CYCLES_SETTLED + 1) * period), every=period,
                       until=lambda frame: not math.isnan(settled_time(frame, period, persist, latest=True)))
        begin = periodic_start(system, point) if start == "periodic" else {}
    else:
        interval, persist, options, begin = step, 1.0, dict(stop_time=STATIC_TIME), {}
    given = {**point, **begin}
    try:
        if engine == "reference":
            frame = reference.solve(system, parameters=given, output_interval=interval, **options)
        elif engine == "fmu":
            frame = simulate_system_fmu(system, parameters=given, output_interval=interval, **options)
        else:
            frame = cosimulate(system, master=master, step=interval, parameters=given, **options)
    except (RuntimeError, FMICallException) as failure:
        return {**point, **{m: math.nan for m in METRICS}, "converged": False, "flat": False, "lift_off": False,
                "simulated_time": math.nan, "macro_steps": math.nan, "fmu_steps": math.nan, "error": str(failure),
                "point_key": key(point)}
    if "delta_stack" not in frame:
        frame["delta_stack"] = math.nan
    metrics = steady_state(frame, rpm, amplitude, *strokes_of(system, parameters), persist=persist)
    problem = metrics.pop("problem")
    metrics["converged"] = metrics["converged"] and not problem
    return {**point, **metrics, **_cost(frame), "error": problem, "point_key": key(point)}


def sampling_step(period, step):
    """The step that puts a whole number of samples, at least SAMPLES, into each revolution and
    is no coarser than ``step``: every revolution then starts on a sample."""
    return period / max(SAMPLES, math.ceil(period / step - 1e-9))


def _cost(frame):
    """What a run cost: simulated seconds, macro steps and fmi2DoStep calls of all FMUs."""
    counters = frame.attrs.get("master", {})
    return {"simulated_time": float(frame["time"].iloc[-1]), "macro_steps": counters.get("steps", math.nan),
            "fmu_steps": sum(counters["do_steps"].values()) if "do_steps" in counters else math.nan}


def resonance_speeds(system, point, spacing):
    """Rotary speeds that resolve the resonance of ``point`` where a grid of ``spacing`` [rpm]
    cannot: around the linearised natural frequency, over three half-power bandwidths (2 zeta f)
    either side, a quarter bandwidth apart (a lightly damped peak is narrower than any grid).
    None where the grid already puts four points into the bandwidth."""
    mode = modes(system, point).iloc[0]
    band = 2 * mode["zeta"] * mode["rpm"]
    if band / 4 >= spacing:
        return []
    return [float(r) for r in mode["rpm"] + band / 4 * np.arange(-12, 13) if r > 0]


def with_resonances(system, points):
    """``points`` and, for each distinct setting of their other parameters, the
    :func:`resonance_speeds` that its rpm grid misses (judged by the grid's spacing around the
    natural frequency)."""
    settings = {}
    for point in points:
        setting = {n: v for n, v in point.items() if n != "rpm"}
        settings.setdefault(key(setting), (setting, []))[1].append(float(point.get("rpm", DEFAULTS[system]["rpm"])))
    extra = []
    for setting, speeds in settings.values():
        natural = modes(system, setting)["rpm"].iloc[0]
        speeds = np.unique(speeds)
        below, above = speeds[speeds <= natural], speeds[speeds > natural]
        spacing = (above[0] if len(above) else np.inf) - (below[-1] if len(below) else -np.inf)
        extra += [{**setting, "rpm": rpm} for rpm in resonance_speeds(system, setting, spacing)]
    seen, merged = set(), []
    for point in points + extra:
        if key(point) not in seen:
            seen.add(key(point))
            merged.append(point)
    return merged


def failed(table):
    """Which rows of a sweep table are failed runs (their ``error`` is not empty; a CSV store
    reads the empty messages back as missing)."""
    return table["error"].astype("string").fillna("") != ""


def strokes_of(system, parameters):
    """The stack's compression when flat (I h), and the travel the tool allows: the stack's own
    (SDS), or the LDS tool's 32 mm, which a stack of spring #1 (33 mm) reaches first."""
    model = make(system, parameters)
    if not hasattr(model, "stack"):
        return math.inf, math.inf
    if system == "CompliantLDS":
        from ..physics.rig import LDS_STROKE_LIMIT

        return model.stack.stroke, LDS_STROKE_LIMIT
    return model.stack.stroke, model.stack.stroke


def run(system, grid, *, base=None, master=MASTER, step=None, engine="cosimulation", start="periodic",
        scheduler=None, store=None, progress=True):
    """A DataFrame with one row per grid point: the grid columns and the metrics of
    :func:`~pvard_cosim.sweep.metrics.steady_state`. ``engine``: "cosimulation" (the component
    FMUs, by ``master`` at ``step``: defaults that meet the validation targets), "fmu" (the
    system FMU) or "reference" (the reference ODE); ``start``: "periodic" or "rest"."""
    return run_points(system, points_of(system, grid, base), master=master, step=step, engine=engine, start=start,
                      scheduler=scheduler, store=store, progress=progress)


def run_points(system, points, *, master=MASTER, step=None, engine="cosimulation", start="periodic", scheduler=None,
               store=None, progress=True):
    """As :func:`run`, for a list of points (each a dict of parameter values) instead of a grid."""
    from ..master.algorithms import master_class

    master_class(master)
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} is not one of {', '.join(ENGINES)}")
    if start not in STARTS:
        raise ValueError(f"start = {start!r} is not one of {', '.join(STARTS)}")
    if step is not None and not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
        raise ValueError(f"step = {step} must be > 0 s")
    for point in points:
        points_of(system, {n: [v] for n, v in point.items()})  # refused before any work
    names = sorted({n for p in points for n in p})
    results = Store(store) if store else None
    done = results.done(names) if results else set()
    todo = [p for p in points if key(p) not in done]
    rows = []
    bar = _progress(len(points), len(points) - len(todo), progress)
    for row in _execute(scheduler, simulate_point, [(system, p, master, step, engine, start) for p in todo]):
        if results:
            results.add(row)
        rows.append(row)
        bar.update(1)
    bar.close()
    table = pd.DataFrame(rows)
    if results:
        table = results.load()
    wanted = {key(p) for p in points}
    table = table[table["point_key"].isin(wanted)] if not table.empty else table
    return table.sort_values(names).reset_index(drop=True) if not table.empty else table


def _execute(scheduler, function, calls):
    """``function(*call)`` for every call, as they complete: on a local process pool (None), a
    Dask LocalCluster ("local") or the Dask scheduler at an address."""
    if not calls:
        return
    if scheduler is None:
        with ProcessPoolExecutor(max_workers=os.cpu_count()) as pool:
            futures = [pool.submit(function, *call) for call in calls]
            for future in as_completed(futures):
                yield future.result()
        return
    import logging

    from dask.distributed import Client, LocalCluster, as_completed as dask_completed

    cluster = (LocalCluster(n_workers=os.cpu_count(), threads_per_worker=1, processes=True, silence_logs=logging.ERROR)
               if scheduler == "local" else None)
    client = Client(cluster if cluster else scheduler)
    try:
        futures = client.map(function, *zip(*calls), pure=False)
        for future in dask_completed(futures):
            yield future.result()
    finally:
        client.close()
        if cluster:
            cluster.close()


def _progress(total, initial, enabled):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, disable=not enabled, unit="point", desc="sweep")
