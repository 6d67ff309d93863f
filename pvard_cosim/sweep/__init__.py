"""Parameter sweeps: full-factorial grids, each point run to periodic steady state and reduced to
metrics, on a local process pool (default), a Dask LocalCluster ("local") or a Dask cluster
(its scheduler address), optionally into a resumable store.

    pvard_cosim.sweep.run("CompliantSDS", {"zeta": [0.05, 0.15], "rpm": [100, 200, 300]})
"""

import itertools
import math
import multiprocessing.util
import os
import sys
import warnings
from collections.abc import Iterable
from pathlib import Path
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import pandas as pd
from fmpy.fmi1 import FMICallException

from ..engines import SWEEP
from ..master.algorithms import DEFAULT as MASTER
from ..master.excitation import SAMPLES, sampling_step
from ..modes import modes, periodic_start
from ..interrupted import Interrupted
from ..progress import bar as progress_bar
from ..parameters import MAX_ROWS, check_grid, check_points, check_system, check_time, shown
from ..lumped import DEFAULTS, make, start_names
from ..travel import OutsideTravel, strokes_of
from ..analysis.steady_state import CYCLES_SETTLED, METRICS, persistence, settled_time, stalled, steady_state
from ..analysis.duty import disc_duty
from .store import FLAGS, Store, key, made_by

ENGINES = SWEEP
STARTS = ("periodic", "rest")  # on the linearised periodic response, or at static equilibrium
# s, or the revolutions the settle rule needs: a point not settled by then is unsettled (one whose
# transient measurably cannot settle by then stops sooner: metrics.stalled)
MAX_TIME = 40.0
STATIC_TIME = 1.0  # s: an unexcited point stays at its static equilibrium; this long shows it
CHECK_EVERY = 0.1  # s of simulated time between two checks of the settle rule, at most (whole revolutions)
MAX_POINTS = 1_000_000  # a larger grid is split by the user: its points alone take gigabytes
LARGE = 200  # points: a sweep this large says what it will cost before it starts
# Seconds of one core per point at the inferred operating point, from bench/bench_sweep.py on
# this 2-core machine (Figure 33, 366 points: 10.0 s co-simulated, 8.4 s system FMU on 2
# workers; reference 129 s for 66 points): for the estimate printed before a large sweep.
CORE_SECONDS = {"cosimulation": 0.11, "fmu": 0.092, "reference": 3.9}


def points_of(system, grid, base=None):
    """The full factorial of ``grid`` over ``base`` and the defaults; refused before any work when
    a name is unknown or a value invalid (:func:`pvard_cosim.parameters.check_points`)."""
    check_system(system)
    lists = check_grid(grid, MAX_POINTS)
    if base is not None and not isinstance(base, dict):
        raise ValueError(f"base = {shown(base)} must be a table of parameter -> value")
    points = [dict(base or {}, **dict(zip(lists, combination))) for combination in itertools.product(*lists.values())]
    return check_points(system, points)


def simulate_point(system, point, master=MASTER, step=None, engine="cosimulation", start="periodic", replace=None):
    """One point run until periodic steady state (or ``MAX_TIME``, or until it cannot settle by
    then: :func:`~pvard_cosim.analysis.steady_state.stalled`): its metrics and grid values.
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
    try:
        if rpm > 0 and amplitude != 0:
            period = 60.0 / rpm / int(parameters["lobes"])  # of the excitation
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
            if engine == "reference":
                frame = reference.solve(system, parameters=given, output_interval=interval, **options)
            elif engine == "fmu":
                frame = simulate_system_fmu(system, parameters=given, output_interval=interval, **options)
            else:
                frame = cosimulate(system, master=master, step=interval, parameters=given, replace=replace, **options)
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
    return {**point, **metrics, **_cost(frame), "error": problem, "point_key": key(point)}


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


def run(system, grid, *, base=None, master=MASTER, step=None, engine="cosimulation", start="periodic",
        scheduler=None, store=None, progress=True, bistable=True, replace=None):
    """A DataFrame with one row per grid point: the grid columns and the metrics of
    :func:`~pvard_cosim.analysis.steady_state.steady_state`. ``engine``: "cosimulation" (the component
    FMUs, by ``master`` at ``step``: defaults that meet the validation targets), "fmu" (the
    system FMU) or "reference" (the reference ODE); ``start``: "periodic" or "rest". With
    ``bistable`` (the default) each row also says whether another stable orbit coexists at its
    point, and that orbit's amplitude (:mod:`.bistable`); ``bistable="screen"`` only screens: a
    row whose setting may fold gets an unknown ``bistable`` (NA), without the continuation that
    would tell. ``replace``: user FMUs in place of
    components, as :func:`~pvard_cosim.master.cosimulate` takes them (co-simulated only, without
    the bistable judgement, which follows the system FMU; a store holds one replacement's rows:
    name it for it, as the command line does)."""
    return run_points(system, points_of(system, grid, base), master=master, step=step, engine=engine, start=start,
                      scheduler=scheduler, store=store, progress=progress, bistable=bistable, replace=replace)


def run_points(system, points, *, master=MASTER, step=None, engine="cosimulation", start="periodic", scheduler=None,
               store=None, progress=True, bistable=True, replace=None, enough=None):
    """As :func:`run`, for a list of points (each a dict of parameter values) instead of a grid.
    ``enough=(group, test)``: ``group(point)`` names a point's group and ``test(row)`` whether a
    row answers its group; the points then run in the order given, one per worker at a time, and
    a group's points not started when one of its rows (or a stored one) passes are not run (the
    table holds the rows run or stored)."""
    from ..master.algorithms import master_class

    master_class(master)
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
        from ..master.coupling import plan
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
        follow = bistable and bistable != "screen" and enough is None and "rpm" in names \
            and all(len(p) == len(names) for p in points)
        curves = judging.Curves(Path(store) if store else None) if follow else None
        with Workers(scheduler) as workers:  # a Ctrl-C anywhere in the loop ends them
            answered = None
            if follow:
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
                              follow=bistable != "screen", curves=curves)
        if results:
            results.judged(table)
    return table


def _table(rows, names):
    return pd.DataFrame(rows).sort_values(names).reset_index(drop=True) if rows else pd.DataFrame()


def estimate(total, todo, engine, scheduler):
    """What a sweep is about to cost, said before it starts."""
    workers = os.cpu_count() if scheduler in (None, "local") else None
    seconds = todo * CORE_SECONDS[engine] / (workers or 1)
    on = f"{workers} local workers" if workers else "the cluster (1 worker assumed)"
    return (f"sweep: {total} points, {todo} to run, about {seconds / 60:.3g} min on {on} "
            f"({CORE_SECONDS[engine]:g} s of one core per point, measured: bench/bench_sweep.py)")


class Workers:
    """Processes that run calls: a local process pool (``scheduler`` None), a Dask LocalCluster
    ("local") or the Dask scheduler at an address; started at the first call and kept for every
    batch of a job (a worker pays its imports and unpacked FMUs once), stopped on leaving. Enter it
    around the loop that consumes :meth:`run`: a Ctrl-C anywhere in the loop then ends the workers
    (a generator that held them would stay suspended in the traceback, its workers running)."""

    def __init__(self, scheduler):
        self.scheduler, self.pool, self.client, self.cluster = scheduler, None, None, None

    def __enter__(self):
        return self

    def __exit__(self, kind, *exception):
        if self.pool is not None:  # on Ctrl-C too: cancel what has not started, do not wait for a long point
            workers = list(self.pool._processes.values())  # Python 3.14 has pool.terminate_workers()
            self.pool.shutdown(wait=False, cancel_futures=True)
            if kind is not None:
                # the workers ignore Ctrl-C (worker_start), and the interpreter's exit would wait for
                # the points they run (seconds near a flat stack): end them now
                for worker in workers:
                    worker.terminate()
                for worker in workers:
                    worker.join(timeout=1.0)
                    if worker.exitcode is None:  # the pool's own shutdown would spin on it forever
                        worker.kill()
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        from ..master.instances import remove_orphans

        remove_orphans()  # what workers that are already gone left (the rest goes at exit)
        return False

    def run(self, function, calls):
        """``(call, function(*call))`` for every call, as they complete."""
        if not calls:
            return
        if self.scheduler is None:
            if self.pool is None:
                self.pool = ProcessPoolExecutor(max_workers=os.cpu_count(), initializer=worker_start)
            futures = {self.pool.submit(function, *call): call for call in calls}
            for future in as_completed(futures):
                try:
                    yield futures[future], future.result()
                except BrokenProcessPool as died:
                    yield futures[future], died
            return
        from dask.distributed import as_completed as dask_completed

        if self.client is None:
            self._connect()
        futures = self.client.map(function, *zip(*calls), pure=False)
        of = dict(zip((f.key for f in futures), calls))
        for future in dask_completed(futures):
            try:
                yield of[future.key], future.result()
            except Exception as died:  # the worker was lost (a KilledWorker), not the point's own failure
                yield of[future.key], died

    def stream(self, function, supply):
        """``(call, function(*call))`` as they complete, one call in flight per worker (per thread
        of a Dask cluster): each time one completes, ``supply()`` gives the next calls until every
        worker has one (None: none now), so that they can depend on the results so far (a bound;
        a result may make new calls: the caller handles it before the next are asked for)."""
        width = os.cpu_count() or 1
        if self.scheduler is None:
            if self.pool is None:
                self.pool = ProcessPoolExecutor(max_workers=width, initializer=worker_start)
            submit = lambda call: self.pool.submit(function, *call)
        else:
            if self.client is None:
                self._connect()
            # one call per thread of the cluster (at least the local cores: workers may join later)
            width = max(sum(self.client.nthreads().values()), os.cpu_count() or 1)
            submit = lambda call: self.client.submit(function, *call, pure=False)
        pending, dead = {}, []

        def launch():  # calls in flight up to the width; once a worker died the pool takes none: each is dead
            while len(pending) < width and (call := supply()) is not None:
                try:
                    pending[submit(call)] = call
                except BrokenProcessPool as died:
                    dead.append((call, died))

        launch()
        while pending or dead:
            if dead:
                call, result = dead.pop(0)
            else:
                done = next(iter(_completed(pending, self.scheduler is None)))
                call = pending.pop(done)
                try:
                    result = done.result()
                except Exception as died:  # the worker died (the calls catch their own failures)
                    result = died
            yield call, result
            launch()

    def _connect(self):
        import logging

        from dask.distributed import Client, LocalCluster

        if self.scheduler == "local":
            # its worker processes start with Ctrl-C ignored (a started process keeps an ignored
            # signal): a Ctrl-C to the terminal's group stops this sweep, which closes the
            # cluster, instead of printing every worker's traceback
            import signal

            before = signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                self.cluster = LocalCluster(n_workers=os.cpu_count(), threads_per_worker=1, processes=True,
                                            silence_logs=logging.ERROR)
            finally:
                signal.signal(signal.SIGINT, before)
            self.client = Client(self.cluster)
        else:
            self.client = connect(self.scheduler)


CONNECT_TIMEOUT = 5.0  # s: a scheduler that has not answered by then is not one


def connect(address):
    """A Dask Client of the scheduler at ``address``, or, within CONNECT_TIMEOUT, a ValueError
    naming it: a refused port, and a listener that is no Dask scheduler (one that never answers
    the handshake, one whose reply Dask reads as a frame of exabytes), alike."""
    import threading

    from dask.distributed import Client

    if not isinstance(address, str) or "://" not in address:
        raise ValueError(f"--scheduler {shown(address)}: a Dask scheduler's address is tcp://HOST:PORT (or 'local')")
    outcome = {}

    def attempt():  # in a thread: the handshake with a listener that never answers does not time out
        try:
            outcome["client"] = Client(address, timeout=0.8 * CONNECT_TIMEOUT)  # its own retries end first
        except BaseException as error:  # MemoryError included: a reply that was no Dask frame
            outcome["error"] = error

    thread = threading.Thread(target=attempt, daemon=True, name=f"connect {address}")
    thread.start()
    thread.join(CONNECT_TIMEOUT)
    if "client" in outcome:
        return outcome["client"]
    error = outcome.get("error")
    why = "no answer" if error is None else f"{type(error).__name__}: {str(error)[:120]}"
    raise ValueError(f"--scheduler {address}: no Dask scheduler answered there within {CONNECT_TIMEOUT:g} s ({why})")


def _completed(pending, local):
    """The futures of ``pending`` that are done, waiting for the first."""
    if local:
        from concurrent.futures import FIRST_COMPLETED, wait

        return wait(pending, return_when=FIRST_COMPLETED).done
    from dask.distributed import wait as dask_wait

    return dask_wait(list(pending), return_when="FIRST_COMPLETED").done


def worker_start():
    """In each pool worker: die with the sweep (Linux), and remove the FMUs it unpacked on exit
    (a pool worker ends without running atexit handlers)."""
    import signal

    from ..master.instances import remove_unpacked

    # A Ctrl-C is the sweep's, which ends its workers with SIGTERM: a worker ignores the Ctrl-C
    # (it would see it only when its FMU's step returns, and the command's handler it inherits
    # would then ignore the SIGTERM too) and just ends on SIGTERM (the parent removes what it
    # unpacked, by its name)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    multiprocessing.util.Finalize(None, remove_unpacked, exitpriority=10)

