"""Parameter sweeps: full-factorial grids, each point run to periodic steady state and reduced to
metrics, on a local process pool (default), a Dask LocalCluster ("local") or a Dask cluster
(its scheduler address), optionally into a resumable store.

    pvard_cosim.sweep.run("CompliantSDS", {"zeta": [0.05, 0.15], "rpm": [100, 200, 300]})
"""

import itertools
import math
import os
from concurrent.futures import ProcessPoolExecutor, as_completed

import pandas as pd

from ..modes import modes
from ..reference.systems import DEFAULTS, make
from .metrics import METRICS, settled_time, steady_state
from .store import Store, key

MIN_TIME, MIN_CYCLES, MAX_TIME = 3.0, 12, 40.0  # s, revolutions, s
# No point counts as settled before this many time constants of its slowest mode: the start
# (from rest) has then decayed to 0.7 %, and a slow beat cannot pass for steady state.
DECAYS = 5
CHECK_CYCLES = 4  # revolutions between steady-state checks
MASTER, STEP = "iterative", 2e-3  # what the configs, the study and the maps use (validation.md)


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


def simulate_point(system, point, master, step, use_reference):
    """One point run until periodic steady state (or ``MAX_TIME``): its metrics and grid values.
    A run that fails (the co-simulation diverged, an FMU refused a step) gives a row with the
    message in ``error`` and NaN metrics, so the rest of the sweep goes on."""
    from .. import cosimulate, reference

    parameters = {**DEFAULTS[system], **point}
    rpm, amplitude = float(parameters["rpm"]), float(parameters["amplitude"])
    period = 60.0 / rpm if rpm > 0 else MIN_TIME
    slowest = modes(system, point).iloc[0]
    earliest = min(MAX_TIME, max(MIN_TIME, MIN_CYCLES * period, DECAYS / (slowest["zeta"] * slowest["omega"])))
    excited = rpm > 0 and amplitude != 0
    stop = MAX_TIME if excited else MIN_TIME  # unexcited, it stays at its static equilibrium
    check = dict(until=lambda frame: frame["time"].iloc[-1] >= earliest and not math.isnan(settled_time(frame, period)),
                 every=CHECK_CYCLES * period) if excited else {}
    try:
        if use_reference:
            frame = reference.solve(system, stop_time=stop, parameters=point, **check)
        else:
            frame = cosimulate(system, master=master, step=step, stop_time=stop, parameters=point, **check)
    except RuntimeError as failure:
        return {**point, **{m: math.nan for m in METRICS}, "converged": False, "flat": False, "lift_off": False,
                "error": str(failure), "point_key": key(point)}
    if "delta_stack" not in frame:
        frame["delta_stack"] = math.nan
    return {**point, **steady_state(frame, rpm, amplitude, *strokes_of(system, parameters), since=earliest), "error": "",
            "point_key": key(point)}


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


def run(system, grid, *, base=None, master="gauss-seidel", step=1e-3, scheduler=None, store=None, reference=False,
        progress=True):
    """A DataFrame with one row per grid point: the grid columns and the metrics of
    :func:`~pvard_cosim.sweep.metrics.steady_state`."""
    return run_points(system, points_of(system, grid, base), master=master, step=step, scheduler=scheduler,
                      store=store, reference=reference, progress=progress)


def run_points(system, points, *, master="gauss-seidel", step=1e-3, scheduler=None, store=None, reference=False,
               progress=True):
    """As :func:`run`, for a list of points (each a dict of parameter values) instead of a grid."""
    for point in points:
        points_of(system, {n: [v] for n, v in point.items()})  # refused before any work
    names = sorted({n for p in points for n in p})
    results = Store(store) if store else None
    done = results.done(names) if results else set()
    todo = [p for p in points if key(p) not in done]
    rows = []
    bar = _progress(len(points), len(points) - len(todo), progress)
    for row in _execute(scheduler, system, todo, master, step, reference):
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


def _execute(scheduler, system, points, master, step, reference):
    if not points:
        return
    if scheduler is None:
        with ProcessPoolExecutor(max_workers=os.cpu_count()) as pool:
            futures = [pool.submit(simulate_point, system, p, master, step, reference) for p in points]
            for future in as_completed(futures):
                yield future.result()
        return
    from dask.distributed import Client, LocalCluster, as_completed as dask_completed

    cluster = LocalCluster(n_workers=os.cpu_count(), threads_per_worker=1, processes=True) if scheduler == "local" else None
    client = Client(cluster if cluster else scheduler)
    try:
        futures = client.map(simulate_point, [system] * len(points), points, [master] * len(points),
                             [step] * len(points), [reference] * len(points), pure=False)
        for future in dask_completed(futures):
            yield future.result()
    finally:
        client.close()
        if cluster:
            cluster.close()


def _progress(total, initial, enabled):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, disable=not enabled, unit="point", desc="sweep")
