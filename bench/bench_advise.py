"""What a rig's advice costs: ``advise(system)`` with every default (the rig's own speeds, its
parts, the box with the stack's friction) against the advice the code before it gave over
250-350 rpm (its ``advise(system, rpm=(250, 350))`` with its defaults: the request the main job and
``pvard-cosim advise`` made before the advice was for a rig), both in this one run: the code before
is checked out of git (``--before``, default the last commit before issue 26) into a temporary
worktree and run in a subprocess. Each target is printed "met" or "NOT met":

- ``advise("CompliantSDS")`` within 3 min on 2 cores, ``advise("CompliantLDS")`` within 6 min;

and where the time went: points co-simulated, boxes screened (two runs each) and followed
(a continuation over the speed interval at each of the box's 18 samples).

    python bench/bench_advise.py                       # both rigs
    python bench/bench_advise.py --only CompliantSDS
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pvard_cosim
from pvard_cosim.advisor import advise

TARGETS = {"CompliantSDS": 180.0, "CompliantLDS": 360.0}  # s, issue 26
BEFORE = "71e86be"  # the last commit before the rig-aware advisor
# the code before, asked what it was asked then; prints its seconds and its best row
BEFORE_RUN = """
import json, sys, time
from pvard_cosim.advisor import advise
started = time.perf_counter()
table = advise(sys.argv[1], rpm=(250.0, 350.0))
best = table.iloc[0]
print(json.dumps({"seconds": time.perf_counter() - started, "settings": table.attrs["settings"],
                  "evaluated": table.attrs["evaluated"],
                  "best": {k: float(best[k]) for k in ("rpm", "index", "worst_index")}}))
"""


def timed(system):
    started = time.perf_counter()
    table = advise(system)
    return table, time.perf_counter() - started


def describe(table, seconds):
    counts = table.attrs
    print(f"  at the rig's {counts['rig']}: {seconds:.0f} s; {counts['evaluated']} points, {counts['screened']} "
          f"boxes screened, {counts['followed']} followed, {counts['neighbours']} neighbours")
    for verdict in counts["verdicts"]:
        print(f"    {verdict['text']}")


def before(system, tree):
    """The code before's advice over 250-350 rpm, run from ``tree`` (its compiled stepper copied in)."""
    environment = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run([sys.executable, "-c", BEFORE_RUN, system], env=environment, capture_output=True,
                          text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def worktree(commit, folder):
    root = Path(pvard_cosim.__file__).resolve().parent.parent
    subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach", str(folder), commit], check=True,
                   capture_output=True)
    stepper = next(Path(pvard_cosim.__file__).parent.glob("master/_stepper.*"))
    shutil.copy(stepper, folder / "pvard_cosim" / "master" / stepper.name)  # stepper.c is the same
    return root


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", choices=sorted(TARGETS))
    parser.add_argument("--before", default=BEFORE, help=f"the commit to compare with (default {BEFORE})")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        tree = Path(scratch) / "before"
        root = worktree(args.before, tree)
        try:
            for system in [args.only] if args.only else TARGETS:
                print(system)
                rig, rig_seconds = timed(system)
                describe(rig, rig_seconds)
                old = before(system, tree)
                print(f"  the code before ({args.before}) over 250-350 rpm: {old['seconds']:.0f} s; {old['settings']} "
                      f"settings, {old['evaluated']} points; its best {old['best']}")
                met = "met" if rig_seconds <= TARGETS[system] else "NOT met"
                print(f"  ratio, the rig's advice / the code before's: {rig_seconds / old['seconds']:.2f}; "
                      f"target {TARGETS[system]:.0f} s: {met}")
        finally:
            subprocess.run(["git", "-C", str(root), "worktree", "remove", "--force", str(tree)], capture_output=True)


if __name__ == "__main__":
    main()
