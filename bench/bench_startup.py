"""What a fresh process pays for its first run, against fmpy's in the same conditions (targets of
issue 18, printed with "met" or "NOT met"; medians of interleaved repeats):

1. ``pvard_cosim.cosimulate("CompliantSDS", stop_time=1.0)`` <= 2x ``fmpy.simulate_fmu`` of the
   system FMU (also with ``as_frame=False``: the same columns as fmpy's structured array; and
   the floor of a DataFrame result: fmpy's run turned into one, which pays pandas' import);
2. ``pvard-cosim simulate CompliantSDS --stop-time 1`` <= 2x ``fmpy simulate`` of the same FMU;
3. running imports no sympy;

and, with --profile, the cProfile of a first ``cosimulate`` in a fresh process (top 15 by
cumulative time).

    python bench/bench_startup.py [--repeats 7] [--profile]
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pvard_cosim.catalog import FMUS

SYSTEM_FMU = str(FMUS / "CompliantSDS.fmu")
BIN = Path(sys.executable).parent
CASES = {
    "fmpy.simulate_fmu": [sys.executable, "-c", f"import fmpy; fmpy.simulate_fmu({SYSTEM_FMU!r}, stop_time=1.0)"],
    # what fmpy pays for the same DataFrame: the floor of a frame's first run
    "fmpy.simulate_fmu + DataFrame": [sys.executable, "-c", f"import fmpy, pandas; "
                                      f"pandas.DataFrame(fmpy.simulate_fmu({SYSTEM_FMU!r}, stop_time=1.0))"],
    "cosimulate": [sys.executable, "-c", "import pvard_cosim; pvard_cosim.cosimulate('CompliantSDS', stop_time=1.0)"],
    "cosimulate(as_frame=False)": [sys.executable, "-c", "import pvard_cosim; "
                                   "pvard_cosim.cosimulate('CompliantSDS', stop_time=1.0, as_frame=False)"],
    "fmpy simulate": [str(BIN / "fmpy"), "simulate", SYSTEM_FMU, "--stop-time", "1", "--output-file", "{out}/fmpy.csv"],
    "pvard-cosim simulate": [str(BIN / "pvard-cosim"), "simulate", "CompliantSDS", "--stop-time", "1", "--out",
                             "{out}/ours.csv"],
}


def wall(command, out):
    started = time.perf_counter()
    subprocess.run([part.format(out=out) for part in command], check=True, capture_output=True)
    return time.perf_counter() - started


def verdict(ok):
    return "met" if ok else "NOT met"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as out:
        for command in CASES.values():  # warm the file cache: every case reads the same files
            wall(command, out)
        times = {name: [] for name in CASES}
        for _ in range(args.repeats):
            for name, command in CASES.items():
                times[name].append(wall(command, out))
    median = {name: statistics.median(values) for name, values in times.items()}
    for name, value in median.items():
        print(f"{name:30s} {value:6.3f} s (median of {args.repeats}; min {min(times[name]):.3f} s)")
    for ours, theirs in (("cosimulate", "fmpy.simulate_fmu"), ("cosimulate(as_frame=False)", "fmpy.simulate_fmu"),
                         ("pvard-cosim simulate", "fmpy simulate")):
        ratio = median[ours] / median[theirs]
        print(f"{ours} / {theirs}: {ratio:.2f} (<= 2): {verdict(ratio <= 2)}")
    floor = median["fmpy.simulate_fmu + DataFrame"] / median["fmpy.simulate_fmu"]
    print(f"(a DataFrame's floor, fmpy's run made a frame / fmpy's run: {floor:.2f}; cosimulate / fmpy's run made a "
          f"frame: {median['cosimulate'] / median['fmpy.simulate_fmu + DataFrame']:.2f})")
    probe = subprocess.run([sys.executable, "-c", "import sys, pvard_cosim; pvard_cosim.cosimulate('CompliantSDS', "
                            "stop_time=0.1); print('sympy' in sys.modules)"], capture_output=True, text=True, check=True)
    print(f"running imports no sympy: {verdict(probe.stdout.strip() == 'False')}")
    pandas = subprocess.run([sys.executable, "-c", "import time; t = time.perf_counter(); import pandas; "
                             "print(time.perf_counter() - t)"], capture_output=True, text=True, check=True)
    print(f"(import pandas alone in a fresh process: {float(pandas.stdout):.3f} s)")
    if args.profile:
        code = ("import cProfile, pstats; cProfile.run(\"import pvard_cosim; pvard_cosim.cosimulate('CompliantSDS', "
                "stop_time=1.0)\", 'first.prof'); "
                "pstats.Stats('first.prof').sort_stats('cumulative').print_stats(15)")
        with tempfile.TemporaryDirectory() as folder:
            print(subprocess.run([sys.executable, "-c", code], cwd=folder, capture_output=True, text=True).stdout)


if __name__ == "__main__":
    main()
