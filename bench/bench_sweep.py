"""Sweep costs and accuracy on this machine, for the study's Figure 33 (6 damping ratios x 61
speeds, 0-600 rpm at 10 rpm; I = 20, J = 1, no plates, a = 0.5 mm), each target printed with "met" or
"NOT met" from ratios measured in this one run:

1. the full figure co-simulated on the default local process pool: <= 60 s wall, and <= 5x the
   same points run on the system FMU alone with the same stopping rule (the physical floor);
2. the reference ODE against the co-simulation on a sample of the points (every 60 rpm: the
   reference's Python right-hand side under Radau at rtol 1e-9 is slow): >= 20x, and every
   sampled point within 1 % of the reference amplitude (2 % where the stack goes flat);
3. fmi2DoStep calls per FMU per macro step over the figure: <= 3; the DrillString FMU's RODAS4
   steps against the system FMU's on the sampled points: <= 3x;
4. simulated seconds per point, and a Dask LocalCluster with 1 worker against 2.

    python bench/bench_sweep.py                 # the whole figure
    python bench/bench_sweep.py --speeds 13     # 0, 50, ..., 600 rpm only
"""

import argparse
import ctypes
import logging
import re
import time

import numpy as np

from pvard_cosim import sweep
from pvard_cosim.master import cosimulate, simulate_system_fmu
from pvard_cosim.master.algorithms import DEFAULT as MASTER
from pvard_cosim.master.excitation import sampling_step
from pvard_cosim.master.plan import plan, system_plan
from pvard_cosim.master.instances import slave
from pvard_cosim.modes import periodic_start

ZETAS = [0.05, 0.1, 0.15, 0.3, 0.5, 1.0]
BASE = {"I": 20, "J": 1, "plates": 0, "amplitude": 0.5e-3}  # the study's operating point (pvard-cosim study)


def timed(grid, **options):
    """A sweep's wall time and table; the bistable judgement (a continuation of each setting that
    can fold, the same on every engine) is timed apart: ``bistable=True`` in ``options``."""
    start = time.perf_counter()
    table = sweep.run("CompliantSDS", grid, base=BASE, progress=False, **{"bistable": False, **options})
    return time.perf_counter() - start, table


def verdict(ok):
    return "met" if ok else "NOT met"


def accepted_steps(instance):
    """RODAS4 steps the instance took since it was last started (its fmi2Terminate statistics)."""
    instance.call("fmi2SetDebugLogging", 1, 1, (ctypes.c_char_p * 1)(b"logStatistics"))
    instance.call("fmi2Terminate")
    return int(re.search(r"(\d+) accepted steps", instance.message()).group(1))


def integrator_steps(rows):
    """RODAS4 steps of the DrillString FMU co-simulated and of the system FMU, summed over the
    sweep's rows, each point rerun in this process for as long as the sweep ran it."""
    drill_fmu = slave(str(plan("CompliantSDS").components["drill"]))
    system_fmu = slave(str(system_plan("CompliantSDS").components["system"]))
    drill = system = 0
    for _, row in rows.iterrows():
        point = {**BASE, "zeta": row["zeta"], "rpm": row["rpm"]}
        interval = sampling_step(60 / point["rpm"], 1e-3)
        given = {**point, **periodic_start("CompliantSDS", point)}
        cosimulate("CompliantSDS", parameters=given, step=interval, stop_time=row["simulated_time"])
        drill += accepted_steps(drill_fmu)
        simulate_system_fmu("CompliantSDS", parameters=given, output_interval=interval, stop_time=row["simulated_time"])
        system += accepted_steps(system_fmu)
    return drill, system


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--speeds", type=int, default=61, help="rotary speeds between 0 and 600 rpm (default 61)")
    parser.add_argument("--zetas", type=int, default=len(ZETAS))
    parser.add_argument("--save", action="store_true", help="write the measured cost per point into the estimate a "
                        "sweep prints before it starts (pvard_cosim/sweep/costs.json)")
    args = parser.parse_args()
    grid = {"zeta": ZETAS[: args.zetas], "rpm": np.linspace(0, 600, args.speeds).tolist()}
    points = args.zetas * args.speeds
    print(f"Figure 33: {args.zetas} zeta x {args.speeds} speeds = {points} points, default master ({MASTER}), "
          f"2-core local process pool")

    cosim, table = timed(grid)
    system, system_table = timed(grid, engine="fmu")
    print(f"  co-simulated (4 component FMUs): {cosim:6.1f} s wall   {verdict(cosim <= 60)} (<= 60 s)")
    print(f"  system FMU, same rule:           {system:6.1f} s wall   co-simulation / system FMU = "
          f"{cosim / system:.2f}   {verdict(cosim / system <= 5)} (<= 5)")
    failed = int(sweep.failed(table).sum())
    print(f"  failed or flagged rows: {failed}; unsettled (not periodic within {sweep.MAX_TIME:g} s): "
          f"{int((~table['converged']).sum()) - failed}")
    excited = table["rpm"] > 0
    difference = np.nanmax(np.abs(table["x_top_amplitude"] / system_table["x_top_amplitude"] - 1)[excited])
    print(f"  largest amplitude difference co-simulation vs system FMU: {difference:.2e}")

    excited = table[excited]
    fmus = 4
    per_step = excited["fmu_steps"].sum() / (fmus * excited["macro_steps"].sum())
    print(f"  fmi2DoStep per FMU per macro step: {per_step:.2f}   {verdict(per_step <= 3)} (<= 3)")
    print(f"  simulated seconds: {table['simulated_time'].sum():.0f} in all, {table['simulated_time'].mean():.2f} per "
          f"point (median {table['simulated_time'].median():.2f}, largest {table['simulated_time'].max():.1f})")
    from pvard_cosim.sweep.bistable import judge

    started = time.perf_counter()
    judged = judge("CompliantSDS", table)
    bistable = time.perf_counter() - started
    followed = judged.attrs["bistable"]
    print(f"  bistable judgement (the sweep's default; left out above): {len(followed)} of {len(grid['zeta'])} curves "
          f"followed in speed, {int(judged['bistable'].fillna(False).sum())} rows with two stable orbits, "
          f"{bistable:.1f} s wall ({bistable / cosim:.2f} of the co-simulated sweep)")

    sample_speeds = [r for r in grid["rpm"] if r % 60 == 0]
    sample = {"zeta": grid["zeta"], "rpm": sample_speeds}
    co_sample, co_rows = timed(sample)
    ref_sample, ref_rows = timed(sample, engine="reference")
    print(f"\n  sample ({len(co_rows)} points, every 60 rpm): reference ODE {ref_sample:.1f} s, co-simulation "
          f"{co_sample:.1f} s   reference / co-simulation = {ref_sample / co_sample:.1f}   "
          f"{verdict(ref_sample / co_sample >= 20)} (>= 20)")
    error = np.abs(co_rows["x_top_amplitude"] / ref_rows["x_top_amplitude"] - 1)
    excited_sample = co_rows["rpm"] > 0
    limit = np.where(ref_rows["flat"] | co_rows["flat"], 0.02, 0.01)
    worst = error[excited_sample].idxmax()
    print(f"  amplitude error against the reference: largest {error[worst]:.2%} (zeta {co_rows['zeta'][worst]:g}, "
          f"{co_rows['rpm'][worst]:g} rpm)   {verdict(bool(np.all(error[excited_sample] <= limit[excited_sample])))} "
          "(1 %, 2 % where flat)")

    drill, system_steps = integrator_steps(co_rows[co_rows["rpm"] > 0])
    print(f"  RODAS4 steps on the sample: DrillString FMU {drill}, system FMU {system_steps}   ratio "
          f"{drill / system_steps:.2f}   {verdict(drill / system_steps <= 3)} (<= 3)")

    if args.save:
        save_costs(points, len(co_rows), cosim, system, ref_sample)

    small = {"zeta": grid["zeta"], "rpm": [r for r in grid["rpm"] if r % 100 == 0]}
    one, _ = timed(small, scheduler=_cluster(1))
    two, _ = timed(small, scheduler=_cluster(2))
    print(f"\n  Dask LocalCluster on {len(small['zeta']) * len(small['rpm'])} points: 1 worker {one:.1f} s, 2 workers "
          f"{two:.1f} s, speed-up {one / two:.2f}")


def save_costs(points, sampled, cosim, system, reference):
    """Seconds of one core per point on each engine, from this run's wall times on the local pool
    (one worker per core), into the file the sweep's estimate reads."""
    import json
    import os

    from pvard_cosim.sweep.runner import COSTS

    cores = os.cpu_count() or 1
    seconds = {"cosimulation": cosim * cores / points, "fmu": system * cores / points,
               "reference": reference * cores / sampled}
    COSTS.write_text(json.dumps({
        "about": f"Seconds of one core per point at the inferred operating point, for the estimate a sweep prints "
                 f"before it starts; written by `python bench/bench_sweep.py --save` from its Figure 33 run on a "
                 f"{cores}-core machine ({points} points: {cosim:.1f} s co-simulated, {system:.1f} s system FMU; the "
                 f"reference {reference:.0f} s for {sampled} points).",
        "core_seconds": {engine: float(f"{value:.2g}") for engine, value in seconds.items()}}, indent=2) + "\n")
    print(f"  saved {COSTS}: " + ", ".join(f"{e} {v:.2g} s" for e, v in seconds.items()))


def _cluster(workers):
    from dask.distributed import LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, silence_logs=logging.ERROR)
    _CLUSTERS.append(cluster)
    return cluster.scheduler_address


_CLUSTERS = []

if __name__ == "__main__":
    main()
    for c in _CLUSTERS:
        c.close()
