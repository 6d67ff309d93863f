"""What the settle rule costs a sweep point, each change against what it replaced, in this one run
(single process, one point after the other):

1. the until check on the run's columns, against a DataFrame built for every check and read
   through pandas (what it was): Figure 33's zeta = 0.05 and 0.15 curves every 50 rpm;
2. a point that cannot settle stops at 15 s (``metrics.stalled``), against running it to 40 s:
   the study's unsettled points (an impacting flat stack, a locked response, a multiplier near
   -1) and its slowest settling ones, which must settle as before, at the same time.

    python bench/bench_settle.py
"""

import math
import time

import numpy as np
import pandas as pd

from pvard_cosim import sweep
from pvard_cosim.analysis import steady_state as metrics

SDS = {"I": 20, "J": 1, "plates": 0}
NEVER = [  # unsettled in the study: an impacting flat stack, a locked response, a multiplier near -1
    {**SDS, "plates": 3, "zeta": 0.15, "amplitude": 1.5e-3, "rpm": 179.162865},
    {**SDS, "zeta": 0.15, "amplitude": 1.486e-3, "rpm": 285.714286},
    {**SDS, "zeta": 0.15, "amplitude": 1.35e-3, "rpm": 300.0},
    {**SDS, "zeta": 0.15, "amplitude": 2e-3, "rpm": 600.0},
]
SLOW = [  # the study's slowest points that settle (22-27 s), one after growing first
    {**SDS, "zeta": 0.05, "amplitude": 0.5e-3, "rpm": 590.0},
    {**SDS, "zeta": 0.05, "amplitude": 0.5e-3, "rpm": 283.511457},
    {**SDS, "zeta": 0.15, "amplitude": 1.8e-3, "rpm": 580.0},
]


def run(points):
    start = time.perf_counter()
    rows = [sweep.simulate_point("CompliantSDS", p) for p in points]
    return time.perf_counter() - start, rows


def main():
    sweep.simulate_point("CompliantSDS", SLOW[0])  # FMUs loaded, first calls paid
    curves = [{**SDS, "zeta": z, "amplitude": 0.5e-3, "rpm": r} for z in (0.05, 0.15) for r in range(50, 601, 50)]
    columns, fast = run(curves)
    checked = sweep.settled_time
    sweep.settled_time = lambda frame, *a, **k: checked(pd.DataFrame(frame), *a, **k)  # as it was
    try:
        frames, slow = run(curves)
    finally:
        sweep.settled_time = checked
    same = all(a["x_top_amplitude"] == b["x_top_amplitude"] for a, b in zip(fast, slow))
    print(f"1. until check on columns: {columns:.2f} s, on a DataFrame per check {frames:.2f} s "
          f"({len(curves)} points): {frames / columns:.2f}x, the same rows: {same}")

    stop, stopped = run(NEVER + SLOW)
    metrics.STALL_FROM = math.inf
    try:
        full, ran = run(NEVER + SLOW)
    finally:
        metrics.STALL_FROM = 0.375
    print(f"2. stall rule: {stop:.2f} s, every unsettled point to 40 s {full:.2f} s: {full / stop:.2f}x")
    for point, a, b in zip(NEVER + SLOW, stopped, ran):
        print(f"   {point['rpm']:8.2f} rpm a = {point['amplitude'] * 1e3:.3g} mm plates {point['plates']}: "
              f"converged {a['converged']} / {b['converged']}, simulated {a['simulated_time']:.1f} / "
              f"{b['simulated_time']:.1f} s, amplitude {a['x_top_amplitude'] * 1e3:.4g} / {b['x_top_amplitude'] * 1e3:.4g} mm")
    settled = all(a["converged"] == b["converged"] and np.isclose(a["settled_time"], b["settled_time"], equal_nan=True)
                  for a, b in zip(stopped, ran))
    print(f"   every point's verdict and settling time the same: {settled}")


if __name__ == "__main__":
    main()
