"""Master costs, pinned to one core (os.sched_setaffinity; libcosim's worker threads unpinned
are about ten times slower on a 2-core machine).

(a) microseconds per coupled macro step of the four component FMUs of CompliantSDS at 1e-4 s:
    our Jacobi master against libcosim stepping the same FMUs (our SSP export), same result
    checked; the FMUs' own fmi2DoStep time is inside both.
(b) the flat-stack case (amplitude 2 mm, 3 s): wall time to reach a 1 % error of the top
    amplitude over the last second, our adaptive and iterative masters against libcosim's
    fixed step (the largest of 1e-4 ... 4e-3 s that reaches it, if any).

    python bench/bench_master.py
"""

import os
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from pvard_cosim import cosimulate, reference
from pvard_cosim.master import export_ssp
from pvard_cosim.validation import amplitude

FMUS = Path(__file__).resolve().parents[1] / "fmus"
FLAT = {"amplitude": 2e-3}


def libcosim_run(ssp, step, stop):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(ssp_path=str(ssp), step_size=int(round(step * 1e9)))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    top = execution.slave_index_from_instance_name("top")
    s = {v.name: v.valueReference for v in read_model_description(str(FMUS / "TopDrive.fmu")).modelVariables}["s"]
    steps = int(round(stop / step))
    x_top = np.empty(steps)
    start = time.perf_counter()
    for k in range(steps):
        execution.step(step_count=1)
        x_top[k] = observer.last_real_values(slave_index=top, variable_references=[s])[0]
    return time.perf_counter() - start, np.arange(1, steps + 1) * step, x_top


def main():
    os.sched_setaffinity(0, {0})
    folder = Path(tempfile.mkdtemp())
    step, stop = 1e-4, 1.0
    ssp = export_ssp("CompliantSDS", folder / "sds.ssp")
    cosimulate("CompliantSDS", master="jacobi", step=step, stop_time=0.01)  # load the FMUs once
    ours = cosimulate("CompliantSDS", master="jacobi", step=step, stop_time=stop)
    theirs, _, x_top = libcosim_run(ssp, step, stop)
    per_ours = ours.attrs["master"]["wall_time"] / ours.attrs["master"]["steps"] * 1e6
    per_theirs = theirs / len(x_top) * 1e6
    same = np.max(np.abs(x_top - ours["x_top"].to_numpy()[1:]))
    print(f"(a) CompliantSDS, 4 component FMUs, H = {step:g} s, {stop:g} s, one core")
    print(f"    ours (jacobi): {per_ours:7.1f} us per macro step")
    print(f"    libcosim:      {per_theirs:7.1f} us per macro step   ours/libcosim = {per_ours / per_theirs:.2f}")
    print(f"    same result: max |x_top difference| = {same:.1e} m")

    print("\n(b) flat stack (amplitude 2 mm), 3 s: time to a 1 % top-amplitude error")
    ref = reference.solve("CompliantSDS", stop_time=3.0, parameters=FLAT)
    target = amplitude(ref, 2.0)
    flat_ssp = export_ssp("CompliantSDS", folder / "flat.ssp", FLAT)
    best_libcosim = None
    for h in (4e-3, 2e-3, 1e-3, 5e-4, 2e-4, 1e-4):
        seconds, times, x = libcosim_run(flat_ssp, h, 3.0)
        late = times >= 2.0
        err = abs(np.ptp(x[late]) / 2 - target) / target
        print(f"    libcosim   H = {h:g} s: {seconds:6.2f} s, amplitude error {err:.2%}")
        if err <= 0.01:
            best_libcosim = seconds
            break
    best_ours = None
    for master, h, tolerance in (("adaptive", 1e-3, 1e-3), ("adaptive", 1e-3, 1e-4), ("iterative", 5e-4, 1e-6),
                                 ("iterative", 2e-4, 1e-6)):
        run = cosimulate("CompliantSDS", master=master, step=h, stop_time=3.0, parameters=FLAT, tolerance=tolerance)
        err = abs(amplitude(run, 2.0) - target) / target
        seconds = run.attrs["master"]["wall_time"]
        print(f"    {master:10s} H = {h:g} s, tolerance {tolerance:g}: {seconds:6.2f} s, amplitude error {err:.2%}")
        if err <= 0.01 and (best_ours is None or seconds < best_ours):
            best_ours = seconds
    if best_libcosim and best_ours:
        print(f"    libcosim / ours (best that reach 1 %) = {best_libcosim / best_ours:.1f}")
    else:
        print(f"    reached 1 %: ours {best_ours}, libcosim {best_libcosim}")


if __name__ == "__main__":
    main()
