"""What a rig's advice costs: ``advise(system)`` with every default (the rig's own speeds, its
parts, the box with the stack's friction) against the advice over 250-350 rpm that the main job
and ``pvard-cosim advise`` searched before the advice was for a rig (``rpm=(250, 350)``, the same
parts and box), both in this one run, each target printed "met" or "NOT met":

- ``advise("CompliantSDS")`` within 3 min on 2 cores, ``advise("CompliantLDS")`` within 6 min;

and where the time went: points co-simulated, boxes screened (two runs each) and followed
(a continuation over the speed interval at each of the box's 8 corners).

    python bench/bench_advise.py                       # both rigs
    python bench/bench_advise.py --only CompliantSDS
"""

import argparse
import time
import warnings

from pvard_cosim.advisor import RigWarning, advise

TARGETS = {"CompliantSDS": 180.0, "CompliantLDS": 360.0}  # s, issue 26


def timed(system, **options):
    started = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RigWarning)  # 250-350 rpm is not an SDS speed: asked on purpose
        table = advise(system, **options)
    return table, time.perf_counter() - started


def describe(label, table, seconds):
    counts = table.attrs
    print(f"  {label}: {seconds:.0f} s; {counts['evaluated']} points, {counts['screened']} boxes screened, "
          f"{counts['followed']} followed, {counts['neighbours']} neighbours")
    for verdict in counts["verdicts"]:
        print(f"    {verdict['text']}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", choices=sorted(TARGETS))
    args = parser.parse_args()
    for system in [args.only] if args.only else TARGETS:
        print(system)
        rig, rig_seconds = timed(system)
        describe(f"at the rig's {rig.attrs['rig']}", rig, rig_seconds)
        before, before_seconds = timed(system, rpm=(250.0, 350.0))
        describe("over 250-350 rpm (the request before)", before, before_seconds)
        met = "met" if rig_seconds <= TARGETS[system] else "NOT met"
        print(f"  rig / 250-350 rpm: {rig_seconds / before_seconds:.2f}; target {TARGETS[system]:.0f} s: {met}")


if __name__ == "__main__":
    main()
