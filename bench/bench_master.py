"""Master costs, pinned to one core (os.sched_setaffinity; libcosim's worker threads unpinned
are about ten times slower on a 2-core machine). Both targets print "met" or "NOT met".

(a) per coupled macro step of the four component FMUs of CompliantSDS at 1e-4 s: our Jacobi
    master against libcosim stepping the same FMUs (our SSP export) with the same scheme, same
    result checked. The FMUs' own work is the same in both: timed inside our loop (its calls
    to the FMUs), it leaves each master's overhead; ours must be <= libcosim's.
(b) the flat-stack case (amplitude 2 mm, 3 s): wall time to reach a 1 % error of the top
    amplitude over the last second; our default master against libcosim's fixed step (the
    largest of 4e-3 ... 1e-5 s that reaches it): ours >= 5x faster.

    python bench/bench_master.py
"""

import os
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import read_model_description

from pvard_cosim import reference
from pvard_cosim.master import export_ssp, plan
from pvard_cosim.master.algorithms import Jacobi
from pvard_cosim.master import cosimulate
from pvard_cosim.master.stepper import LIBRARY
from pvard_cosim.validation import amplitude

from pvard_cosim.catalog import FMUS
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


def ours_jacobi(step, stop):
    """Our Jacobi master's wall time, and the part of it spent inside the FMUs' calls."""
    master = Jacobi(plan("CompliantSDS"), step)
    LIBRARY.stepper_profile(master.coupled.handle, 1)
    times, rows = master.run(stop)
    inside = LIBRARY.stepper_profile(master.coupled.handle, 0)
    return master.wall_time, inside, rows[1:, master.coupled.recorded.index(("top", "s"))]


def verdict(ok):
    return "met" if ok else "NOT met"


def main():
    os.sched_setaffinity(0, {0})
    folder = Path(tempfile.mkdtemp())
    step, stop = 1e-4, 1.0
    ssp = export_ssp("CompliantSDS", folder / "sds.ssp")
    ours_jacobi(step, 0.01)  # load the FMUs once
    wall, inside, x_ours = ours_jacobi(step, stop)
    theirs, _, x_top = libcosim_run(ssp, step, stop)
    steps = len(x_top)
    per_ours, per_theirs, per_fmus = (1e6 * value / steps for value in (wall, theirs, inside))
    overhead_ours, overhead_theirs = per_ours - per_fmus, per_theirs - per_fmus
    same = np.max(np.abs(x_top - x_ours))
    print(f"(a) CompliantSDS, 4 component FMUs, Jacobi at H = {step:g} s, {stop:g} s, one core")
    print(f"    ours:     {per_ours:7.2f} us per macro step, of which the FMUs' calls {per_fmus:.2f}: "
          f"overhead {overhead_ours:.2f} us")
    print(f"    libcosim: {per_theirs:7.2f} us per macro step, the same FMU work: overhead {overhead_theirs:.2f} us")
    print(f"    overhead ours / libcosim = {overhead_ours / overhead_theirs:.3f}   "
          f"{verdict(overhead_ours <= overhead_theirs)} (<= 1); whole step ours / libcosim = {per_ours / per_theirs:.3f}")
    print(f"    same result: max |x_top difference| = {same:.1e} m")

    print("\n(b) flat stack (amplitude 2 mm), 3 s: time to a 1 % top-amplitude error")
    ref = reference.solve("CompliantSDS", stop_time=3.0, parameters=FLAT)
    target = amplitude(ref, 2.0)
    flat_ssp = export_ssp("CompliantSDS", folder / "flat.ssp", FLAT)
    best_libcosim = None
    for h in (4e-3, 2e-3, 1e-3, 5e-4, 2e-4, 1e-4, 5e-5, 2e-5, 1e-5):
        seconds, times, x = libcosim_run(flat_ssp, h, 3.0)
        late = times >= 2.0
        err = abs(np.ptp(x[late]) / 2 - target) / target
        print(f"    libcosim H = {h:g} s: {seconds:6.2f} s, amplitude error {err:.2%}")
        if err <= 0.01:
            best_libcosim = seconds
            break
    run = cosimulate("CompliantSDS", stop_time=3.0, parameters=FLAT)
    err = abs(amplitude(run, 2.0) - target) / target
    seconds = run.attrs["master"]["wall_time"]
    print(f"    ours (default: {run.attrs['master']['name']}, H = {run.attrs['master']['step']:g} s): {seconds:6.2f} s, "
          f"amplitude error {err:.2%}")
    if best_libcosim and err <= 0.01:
        print(f"    libcosim / ours (each the fastest that reaches 1 %) = {best_libcosim / seconds:.1f}   "
              f"{verdict(best_libcosim / seconds >= 5)} (>= 5)")
    else:
        print(f"    reached 1 %: ours {err <= 0.01}, libcosim {best_libcosim is not None}   NOT met")


if __name__ == "__main__":
    main()
