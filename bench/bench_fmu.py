"""Cost of simulating 10 s of CompliantSDS: our Co-Simulation interface (RODAS4 inside the FMU)
against fmpy's CVODE on the Model Exchange interface, at equal accuracy; and microseconds per
fmi2DoStep at a 1 ms communication step, as a ratio to fmi2GetReal of one variable (the
cheapest FMI call) timed in the same process.

Accuracy is the largest error of x_top against a Co-Simulation run at rtol = 1e-11.

    python bench/bench_fmu.py
"""

import ctypes
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

FMU = str(Path(__file__).resolve().parents[1] / "pvard_cosim" / "fmus" / "CompliantSDS.fmu")
# 1 ms outputs (at 10 ms, with the study's impulsive start, ramp = 0, fmpy's CVODE stops in the ring).
STOP, INTERVAL = 10.0, 1e-3


def run(kind, rtol):
    options = dict(stop_time=STOP, output_interval=INTERVAL, output=["x_top"])
    start = time.perf_counter()
    if kind == "CS":
        result = simulate_fmu(FMU, fmi_type="CoSimulation", start_values={"rtol": rtol, "atol": rtol}, **options)
    else:
        result = simulate_fmu(FMU, fmi_type="ModelExchange", relative_tolerance=rtol, **options)
    return time.perf_counter() - start, result


def per_call_costs(path=FMU, steps=10_000):
    description = read_model_description(path)
    vr = {v.name: v.valueReference for v in description.modelVariables}
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(path), modelIdentifier="CompliantSDS")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    refs, values = (ctypes.c_uint * 1)(vr["x_top"]), (ctypes.c_double * 1)()
    start = time.perf_counter()
    for _ in range(steps):
        fmu.fmi2GetReal(fmu.component, refs, 1, values)
    get_real = (time.perf_counter() - start) / steps
    start = time.perf_counter()
    for k in range(steps):
        fmu.fmi2DoStep(fmu.component, k * 1e-3, 1e-3, 1)
    do_step = (time.perf_counter() - start) / steps
    fmu.terminate()
    fmu.freeInstance()
    return get_real, do_step


def main():
    _, reference = run("CS", 1e-11)
    print(f"CompliantSDS, {STOP:g} s, outputs every {INTERVAL * 1e3:g} ms; error = max |x_top - reference|")
    print(f"{'interface':28s} {'rtol':>7s} {'wall [s]':>9s} {'error [m]':>10s}")
    rows = []
    for kind, label, tolerances in (("CS", "CS, RODAS4 in the FMU", (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)),
                                    ("ME", "ME, fmpy CVODE", (1e-4, 1e-5, 1e-6))):
        for rtol in tolerances:
            seconds, result = run(kind, rtol)
            error = float(np.max(np.abs(np.interp(reference["time"], result["time"], result["x_top"]) - reference["x_top"])))
            rows.append((kind, rtol, seconds, error))
            print(f"{label:28s} {rtol:7.0e} {seconds:9.3f} {error:10.2e}")
    cs = sorted((e, s) for k, _, s, e in rows if k == "CS")
    print("\nCS cost at the accuracy ME reaches (CS interpolated in log error):")
    for kind, rtol, seconds, error in rows:
        if kind == "ME":
            cs_seconds = np.interp(np.log(error), np.log([e for e, _ in cs]), [s for _, s in cs])
            print(f"  ME rtol {rtol:.0e}: error {error:.1e} m, ME {seconds:.3f} s, CS {cs_seconds:.3f} s, "
                  f"ME/CS = {seconds / cs_seconds:.0f}x")
    get_real, do_step = per_call_costs()
    print(f"\nfmi2GetReal (1 variable, baseline): {get_real * 1e6:.2f} us")
    print(f"fmi2DoStep (1 ms, default rtol 1e-6): {do_step * 1e6:.2f} us = {do_step / get_real:.0f} x baseline")
    print("\nCommon subexpressions named once in model.c (sympy.cse), against the same model without:")
    from pvard_cosim.fmu.build import build
    from pvard_cosim.models.fmus import ALL

    with tempfile.TemporaryDirectory() as folder:
        paths = {cse: build(ALL["CompliantSDS"], Path(folder) / str(cse), cross=False, cse=cse) for cse in (False, True)}
        runs = {False: [], True: []}
        for _ in range(5):  # interleaved, the fastest of each: the machine's noise is a few per cent
            for cse in (False, True):
                runs[cse].append(per_call_costs(paths[cse], steps=20_000)[1])
        costs = {cse: min(times) for cse, times in runs.items()}
    print(f"  fmi2DoStep without CSE {costs[False] * 1e6:.2f} us, with {costs[True] * 1e6:.2f} us: "
          f"with / without = {costs[True] / costs[False]:.2f}")


if __name__ == "__main__":
    main()
