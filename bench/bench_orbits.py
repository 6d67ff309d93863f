"""Costs of the nonlinear response, each target printed with "met" or "NOT met" from ratios
measured in this one run:

1. Figure 34's largest curve (a = 1.4 mm, zeta = 0.15, I = 20, J = 1, no plates) over 200-400 rpm
   with both branches and its folds (``frequency_response``, the up- and down-sweep included)
   in no more simulated seconds than a sweep of the same speeds at 2 rpm spacing (co-simulated,
   the sweep's defaults, each point from the linearised periodic start to its settled orbit, the
   bistable judgement left out); wall times and the system-FMU sweep beside it;
2. the robust advisor on the SDS over 250-350 rpm (``advise``: tolerances, friction) within 2x of
   the advisor without them (nominal points only, frictionless: the advisor before the tolerances);

and, with ``--only tolerance``, what the shooting tolerance costs and changes: the same curve
over 0.6-1.6 of its natural frequency (the sweeps' window), its orbits accepted at 1e-8 (the
integrator's own rtol) and at ``TOLERANCE``: revolutions, wall, corrections that failed, folds, and the
largest difference of the stable amplitudes on a grid of 41 speeds.

    python bench/bench_orbits.py              # the targets
    python bench/bench_orbits.py --only response
"""

import argparse
import time

import numpy as np

from pvard_cosim.modes import modes
from pvard_cosim.orbits import continuation, shooting
from pvard_cosim.orbits.response import stable_amplitudes

from pvard_cosim import sweep
from pvard_cosim.advisor import advise
from pvard_cosim.orbits import frequency_response

FIGURE_34 = {"I": 20, "J": 1, "plates": 0, "zeta": 0.15, "amplitude": 1.4e-3}


def verdict(ok):
    return "met" if ok else "NOT met"


def response_against_sweep():
    started = time.perf_counter()
    response = frequency_response("CompliantSDS", rpm=(200.0, 400.0), parameters=FIGURE_34)
    response_wall = time.perf_counter() - started
    cost = response.attrs["cost"]
    speeds = list(np.arange(200.0, 400.0 + 1e-9, 2.0))
    walls, simulated = {}, {}
    for engine in ("cosimulation", "fmu"):
        started = time.perf_counter()
        table = sweep.run("CompliantSDS", {"rpm": speeds}, base=FIGURE_34, engine=engine, progress=False,
                          bistable=False)
        walls[engine], simulated[engine] = time.perf_counter() - started, float(table["simulated_time"].sum())
    folds = ", ".join(f"{r:.2f}" for r in response.attrs["folds"]["rpm"])
    print(f"response 200-400 rpm: {len(response)} orbits ({int((~response['stable']).sum())} unstable), folds at "
          f"{folds} rpm; {cost['revolutions']} revolutions, {cost['simulated_time']:.0f} s simulated, "
          f"{response_wall:.1f} s wall (one process)")
    for engine in walls:
        print(f"sweep at 2 rpm ({len(speeds)} points, {engine}): {simulated[engine]:.0f} s simulated, "
              f"{walls[engine]:.1f} s wall (2 workers)")
    ratio = cost["simulated_time"] / simulated["cosimulation"]
    print(f"target 1, simulated seconds response / co-simulated sweep: {ratio:.2f} (<= 1): {verdict(ratio <= 1)}; "
          f"wall ratio {response_wall / walls['cosimulation']:.2f}")


def robust_advisor():
    started = time.perf_counter()
    nominal = advise("CompliantSDS", rpm=(250, 350), hours=100, mu_range=(0.0, 0.0), robust=False)
    before = time.perf_counter() - started
    started = time.perf_counter()
    robust = advise("CompliantSDS", rpm=(250, 350), hours=100)
    after = time.perf_counter() - started
    print(f"advisor without tolerances: {before:.0f} s ({nominal.attrs['evaluated']} points)")
    print(f"robust advisor: {after:.0f} s ({robust.attrs['evaluated']} points, {robust.attrs['screened']} boxes "
          f"screened, {robust.attrs['followed']} followed)")
    names = ["I", "J", "plates", "zeta"]
    for label, table in (("before", nominal), ("after", robust)):
        best = table.iloc[0]
        worst = f", worst case {best['worst_index']:.3g} ({best['worst_case']})" if label == "after" else ""
        print(f"  best {label}: " + ", ".join(f"{n} = {best[n]:g}" for n in names)
              + f" at {best['rpm']:.1f} rpm, index {best['index']:.3g}{worst}")
    print(f"target 2, robust / before: {after / before:.2f} (<= 2): {verdict(after / before <= 2)}")


def tolerance():
    natural = float(modes("CompliantSDS", FIGURE_34)["rpm"].iloc[0])
    window = (0.6 * natural, 1.6 * natural)
    grid = np.linspace(*window, 41)
    newton, failed = continuation.Continuation._newton, []

    def counted(self, *args):
        orbit = newton(self, *args)
        failed[-1][orbit is None] += 1
        return orbit

    continuation.Continuation._newton = counted
    found, kept = {}, shooting.TOLERANCE
    try:
        for accepted in (1e-8, kept):
            shooting.TOLERANCE = continuation.TOLERANCE = accepted  # the first orbits, landings and corrector
            failed.append([0, 0])
            started = time.perf_counter()
            response = frequency_response("CompliantSDS", rpm=window, parameters=FIGURE_34)
            wall = time.perf_counter() - started
            found[accepted] = [sorted(stable_amplitudes(response, r)) for r in grid]
            folds = ", ".join(f"{r:.3f}" for r in response.attrs["folds"]["rpm"])
            print(f"accepted at {accepted:g}: {len(response)} orbits, {response.attrs['cost']['revolutions']} "
                  f"revolutions, {wall:.1f} s wall, {failed[-1][1]} of {sum(failed[-1])} corrections failed, folds "
                  f"at {folds} rpm")
    finally:
        continuation.Continuation._newton, shooting.TOLERANCE, continuation.TOLERANCE = newton, kept, kept
    tight, loose = found.values()
    same = all(len(a) == len(b) for a, b in zip(tight, loose))
    differ = max((abs(b / a - 1) for x, y in zip(tight, loose) for a, b in zip(x, y)), default=0.0)
    print(f"the same number of stable orbits at every speed: {same}; amplitudes differ by at most {differ:.2%} "
          "(between the orbits each continuation placed, the curve is interpolated)")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", choices=["response", "advisor", "tolerance"])
    args = parser.parse_args()
    if args.only in (None, "response"):
        response_against_sweep()
    if args.only in (None, "advisor"):
        robust_advisor()
    if args.only == "tolerance":
        tolerance()


if __name__ == "__main__":
    main()
