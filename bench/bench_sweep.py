"""Sweep costs on this machine: a Figure 33 sweep (6 damping ratios x N speeds; the full figure
is 61 speeds, --speeds 61) co-simulated on the default local process pool, its ratio to the same
sweep on the reference ODE, and a Dask LocalCluster with 1 worker against 2.

    python bench/bench_sweep.py --speeds 6

The reference ODE is slow (a Python right-hand side under Radau at rtol 1e-9), so the ratio is
measured on a subset of the figure's grid rather than on all 366 points.
"""

import argparse
import time

import numpy as np

from pvard_cosim import sweep

ZETAS = [0.05, 0.1, 0.15, 0.3, 0.5, 1.0]
BASE = {"I": 20, "J": 1, "amplitude": 0.5e-3}


def timed(**options):
    start = time.perf_counter()
    table = sweep.run("CompliantSDS", options.pop("grid"), base=BASE, progress=False, **options)
    return time.perf_counter() - start, table


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--speeds", type=int, default=6, help="rotary speeds between 0 and 600 rpm")
    parser.add_argument("--zetas", type=int, default=len(ZETAS))
    args = parser.parse_args()
    grid = {"zeta": ZETAS[: args.zetas], "rpm": np.linspace(0, 600, args.speeds).tolist()}
    points = args.zetas * args.speeds
    cosim, table = timed(grid=grid, master=sweep.MASTER, step=sweep.STEP)
    print(f"Figure 33 grid, {args.zetas} zeta x {args.speeds} speeds = {points} points, "
          f"{sweep.MASTER} master H = {sweep.STEP * 1e3:g} ms")
    print(f"  local process pool (2 cores): {cosim:7.1f} s  ({cosim / points:.2f} s per point; "
          f"the full 366-point figure extrapolates to {cosim / points * 366 / 60:.1f} min)")
    ref, ref_table = timed(grid=grid, reference=True)
    print(f"  reference ODE, same pool:      {ref:7.1f} s  reference / co-simulation = {ref / cosim:.1f}")
    error = np.max(np.abs(table["x_top_amplitude"] - ref_table["x_top_amplitude"]) / ref_table["x_top_amplitude"].clip(1e-9))
    print(f"  largest amplitude difference co-simulation vs reference: {error:.2%}")
    one, _ = timed(grid=grid, master=sweep.MASTER, step=sweep.STEP, scheduler=_cluster(1))
    two, _ = timed(grid=grid, master=sweep.MASTER, step=sweep.STEP, scheduler=_cluster(2))
    print(f"  Dask LocalCluster, 1 worker:   {one:7.1f} s")
    print(f"  Dask LocalCluster, 2 workers:  {two:7.1f} s  speed-up {one / two:.2f}")


def _cluster(workers):
    from dask.distributed import LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True)
    _CLUSTERS.append(cluster)
    return cluster.scheduler_address


_CLUSTERS = []

if __name__ == "__main__":
    main()
    for c in _CLUSTERS:
        c.close()
