"""A sweep's orchestration: its points checked before any work, run on the workers (or read back
from the store), each kept as it arrives, and judged for coexisting orbits."""

import itertools
import json
import os
import sys
from collections.abc import Iterable
from pathlib import Path

import pandas as pd

from ..engines import SWEEP as ENGINES
from ..execution.workers import Workers, connect
from ..errors import Interrupted
from ..lumped import DEFAULTS, start_names
from ..master.algorithms import DEFAULT as MASTER
from ..parameters import MAX_ROWS, check_flag, check_points, check_time, shown
from ..support.progress import bar as progress_bar
from .grid import MAX_POINTS, points_of
from .point import MAX_TIME, failed_row, simulate_point
from .store import JUDGED, Store, key, made_by

STARTS = ("periodic", "rest")  # on the linearised periodic response, or at static equilibrium
LARGE = 200  # points: a sweep this large says what it will cost before it starts
COSTS = Path(__file__).with_name("costs.json")  # what bench/bench_sweep.py --save measured

RESULTS = set(failed_row({}, "")) | set(JUDGED)  # the columns a run writes beside its point's parameters


def run(system, grid, *, base=None, master=MASTER, step=None, engine="cosimulation", start="periodic",
        scheduler=None, store=None, progress=True, bistable=True, follow=True, replace=None):
    """A DataFrame with one row per grid point: the grid columns and the metrics of
    :func:`~pvard_cosim.analysis.steady_state.steady_state`. ``engine``: "cosimulation" (the component
    FMUs, by ``master`` at ``step``: defaults that meet the validation targets), "fmu" (the
    system FMU) or "reference" (the reference ODE); ``start``: "periodic" or "rest". With
    ``bistable`` (the default) each row also says whether another stable orbit coexists at its
    point, and that orbit's amplitude (:mod:`.bistable`); with ``follow=False`` it only screens: a
    row whose setting may fold gets an unknown ``bistable`` (NA), without the continuation that
    would tell. ``replace``: user FMUs in place of
    components, as :func:`~pvard_cosim.master.cosimulate` takes them (co-simulated only, without
    the bistable judgement, which follows the system FMU; a store holds one replacement's rows:
    name it for it, as the command line does)."""
    return run_points(system, points_of(system, grid, base), master=master, step=step, engine=engine, start=start,
                      scheduler=scheduler, store=store, progress=progress, bistable=bistable, follow=follow,
                      replace=replace)


def run_points(system, points, *, master=MASTER, step=None, engine="cosimulation", start="periodic", scheduler=None,
               store=None, progress=True, bistable=True, follow=True, replace=None, enough=None):
    """As :func:`run`, for a list of points (each a dict of parameter values) instead of a grid.
    ``enough=(group, test)``: ``group(point)`` names a point's group and ``test(row)`` whether a
    row answers its group; the points then run in the order given, one per worker at a time, and
    a group's points not started when one of its rows (or a stored one) passes are not run (the
    table holds the rows run or stored)."""
    from ..master.algorithms import master_class

    master_class(master)
    check_flag("bistable", bistable)
    check_flag("follow", follow)
    if store is not None and not isinstance(store, (str, os.PathLike)):
        raise ValueError(f"store = {shown(store)} must be the path of a .csv file or a .parquet folder")
    if enough is not None and not (isinstance(enough, tuple) and len(enough) == 2 and all(map(callable, enough))):
        raise ValueError(f"enough = {shown(enough)} must be a pair (group, test) of functions: group(point) names a "
                         "point's group, test(row) whether a row is enough for it")
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} is not one of {', '.join(ENGINES)}")
    if start not in STARTS:
        raise ValueError(f"start = {start!r} is not one of {', '.join(STARTS)}")
    if step is not None:
        check_time("step", step)
        if MAX_TIME / step > MAX_ROWS:  # every point would fail on its row budget
            raise ValueError(f"step = {step:g} s: a point runs up to {MAX_TIME:g} s, {MAX_TIME / step:.3g} rows; at "
                             f"most {MAX_ROWS:.0e}: step >= {MAX_TIME / MAX_ROWS:g} s")
    if not isinstance(points, Iterable) or isinstance(points, (str, bytes, dict)):
        raise ValueError(f"points = {shown(points)} must be a list of points (parameter -> value)")
    points = list(itertools.islice(points, MAX_POINTS + 1))  # a generator is listed once, and no further
    if len(points) > MAX_POINTS:
        raise ValueError(f"more than {MAX_POINTS:.0e} points: split the sweep")
    points = check_points(system, points)  # refused before any work
    if step is not None:
        _check_step_is_used(system, points, step)
    own = set(DEFAULTS[system]) | set(start_names(system))
    foreign = sorted({n for p in points for n in p} - own)
    if foreign:  # else every point would fail in its first call of modes or periodic_start
        raise ValueError(f"{', '.join(foreign)}: a sweep starts each point from the linearised reference model "
                         f"(its natural frequencies, its periodic response), which models {system}'s top-level "
                         f"parameters ({', '.join(DEFAULTS[system])}) and start state only; a component's parameter "
                         "is set in cosimulate")
    starts = sorted({n for p in points for n in p} & set(start_names(system)))
    if starts and start == "periodic":
        raise ValueError(f"{', '.join(starts)}: the periodic start sets each point's start state; to start from "
                         "the given one, sweep with start='rest'")
    if replace:
        from ..master.plan import plan
        from ..master.replace import replaced

        if engine != "cosimulation" or bistable:
            raise ValueError("replace couples your FMU into the co-simulation: it needs engine='cosimulation' and "
                             "bistable=False (the bistable judgement follows the system FMU's orbits, not yours)")
        replaced(plan(system), replace)  # what the replacement lacks, refused before any point runs
    names = sorted({n for p in points for n in p})
    if scheduler not in (None, "local"):
        connect(scheduler).close()  # the address answers, before anything is made
    # writable, and not another sweep's, before the first point
    results = Store(store, made_by(system, engine, master, step, start, replace)) if store else None
    if results:
        results.check_parameters(names, RESULTS)
    done = results.done() if results else set()
    todo = [p for p in points if key(p) not in done]
    if progress and len(todo) >= LARGE:
        print(estimate(len(points), len(todo), engine, scheduler), file=sys.stderr)
    rows, lost = [], []
    bar = progress_bar(len(points), len(points) - len(todo), progress)
    try:
        calls = [(system, p, master, step, engine, start, replace) for p in todo]
        if bistable:
            from . import bistable as judging
        # settings followed as their points complete, where every point names the same parameters
        alongside = bistable and follow and enough is None and "rpm" in names \
            and all(len(p) == len(names) for p in points)
        curves = judging.FollowedCurves(Path(store) if store else None) if alongside else None
        with Workers(scheduler) as workers:  # a Ctrl-C anywhere in the loop ends them
            answered = None
            if alongside:
                stored = results.load() if results and done else pd.DataFrame()
                stored = stored[stored["point_key"].isin({key(p) for p in points})] if len(stored) else stored
                running = judging.alongside(workers, system, calls, names, stored, curves)
            elif enough is None:
                running = workers.run(simulate_point, calls)
            else:
                group, test = enough
                stored = results.load().set_index("point_key") if results and done else None
                answered = {group(p) for p in points if key(p) in done and test(stored.loc[key(p)])}
                queue = iter(calls)

                def supply():  # the next point of a group not answered yet; the others leave the count
                    for call in queue:
                        if group(call[1]) not in answered:
                            return call
                        bar.total -= 1
                    return None
                running = workers.stream(simulate_point, supply)
            for call, row in running:
                if isinstance(row, BaseException):  # the worker itself died: not a result, so not stored
                    lost.append((call[1], row))
                    continue
                if results:
                    results.add(row)
                rows.append(row)
                if answered is not None and test(row):
                    answered.add(group(call[1]))
                bar.update(1)
    except KeyboardInterrupt:
        bar.close()
        kept = f"; the {len(rows)} finished are in {store} and a rerun resumes" if results else ""
        raise Interrupted(f"interrupted after {len(rows)} of {len(todo)} points{kept}", _table(rows, names)) from None
    bar.close()
    table = _table(rows, names) if not results else results.load()
    wanted = {key(p) for p in points}
    table = table[table["point_key"].isin(wanted)].sort_values(names).reset_index(drop=True) if not table.empty else table
    if lost:
        point, why = lost[0]
        where = f" (the {len(rows)} finished are in {store}: a rerun computes only the missing)" if results else ""
        raise RuntimeError(f"{len(lost)} of {len(todo)} points were not run: their worker process died "
                           f"({type(why).__name__}: {why}; first at {point}){where}")
    if bistable and not table.empty:
        table = judging.judge(system, table, names, scheduler, Path(store) if store else None, progress,
                              follow=follow, curves=curves)
        if results:
            results.judged(table)
    return table


def _check_step_is_used(system, points, step):
    """Refuse a ``step`` coarser than every excited point samples: each would run at its own
    sampling step (:func:`~pvard_cosim.master.excitation.sampling_step`), and the store's record
    of what made its rows would say a step no row ran at."""
    from ..master.excitation import SAMPLES
    from ..physics.excitation import period

    excited = [{**DEFAULTS[system], **p} for p in points]
    excited = [p for p in excited if p["rpm"] > 0 and p["amplitude"] != 0]
    if excited:
        coarsest = max(period(p["rpm"] * p["lobes"]) / SAMPLES for p in excited)
        if step > coarsest:
            raise ValueError(f"step = {step:g} s is coarser than any point samples (at most {coarsest:.3g} s: "
                             f"{SAMPLES} samples a revolution): no point would run at it; give step <= "
                             f"{coarsest:.3g} s, or leave it to the master")


def _table(rows, names):
    return pd.DataFrame(rows).sort_values(names).reset_index(drop=True) if rows else pd.DataFrame()


def estimate(total, todo, engine, scheduler):
    """What a sweep is about to cost, said before it starts."""
    workers = os.cpu_count() if scheduler in (None, "local") else None
    core_seconds = json.loads(COSTS.read_text())["core_seconds"][engine]
    seconds = todo * core_seconds / (workers or 1)
    on = f"{workers} local workers" if workers else "the cluster (1 worker assumed)"
    return (f"sweep: {total} points, {todo} to run, about {seconds / 60:.3g} min on {on} "
            f"({core_seconds:g} s of one core per point, measured by bench/bench_sweep.py)")
