"""Tests of the generated C and the masters' stepping loop under AddressSanitizer and UBSan."""

# The generated C of the real FMUs, and the masters' stepping loop, under AddressSanitizer and
# UndefinedBehaviorSanitizer: every system simulated as Co-Simulation and Model Exchange, through
# the flat stack and a refused parameter; every master through rollback, a refusal and a blow-up;
# any sanitizer report fails the run. (The runtime alone is also run under valgrind with a C
# importer in test_fmu_runtime.py.)

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from fmu_helpers import SANITIZE, libasan
from pvard_cosim.fmu.build import build
from pvard_cosim.fmu.build import RUNTIME
from pvard_cosim.models.fmus import ALL

pytestmark = pytest.mark.slow  # the whole file


DRIVER = textwrap.dedent("""
    import sys
    from fmpy import simulate_fmu
    path, extra = sys.argv[1], eval(sys.argv[2])
    for kind in ("CoSimulation", "ModelExchange"):
        simulate_fmu(path, fmi_type=kind, stop_time=0.3, output_interval=1e-3, start_values=extra)
    try:
        simulate_fmu(path, stop_time=0.1, start_values={"rtol": -1.0})
    except Exception:
        print("refused")
""")


# amplitude 2 mm at 200 rpm flattens the SDS stack with 2 plates (validation's flat-stack case)
@pytest.mark.skipif(libasan() is None, reason="gcc's libasan is not installed")
@pytest.mark.parametrize("name, extra", [("CompliantSDS", {"plates": 2, "rpm": 200.0, "amplitude": 2e-3}),
                                         ("CompliantLDS", {"spring": 3}), ("RigidSDS", {})])
def test_system_fmu_is_sanitizer_clean(name, extra, tmp_path):
    path = build(ALL[name], tmp_path, cross=False, extra_cflags=SANITIZE)
    env = {**os.environ, "LD_PRELOAD": libasan(), "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0",
           "UBSAN_OPTIONS": "print_stacktrace=1"}
    done = subprocess.run([sys.executable, "-c", DRIVER, str(path), repr(extra)], env=env, capture_output=True,
                          text=True, timeout=600)
    report = done.stderr
    assert done.returncode == 0, report[-3000:]
    assert "AddressSanitizer" not in report and "runtime error" not in report, report[-3000:]
    assert "refused" in done.stdout


MASTERS_DRIVER = textwrap.dedent("""
    from pvard_cosim import cosimulate
    from pvard_cosim.master import Diverged, master_class, plan
    from pvard_cosim.master.instances import FMUError
    for system in ("CompliantSDS", "RigidSDS", "CompliantLDS"):
        cosimulate(system, stop_time=0.3)
    FLAT = {"plates": 2, "rpm": 200.0, "amplitude": 2e-3}  # the stack goes flat at the crests
    cosimulate("CompliantSDS", stop_time=0.5, parameters=FLAT)  # rollback, Jacobians
    for master in ("jacobi", "gauss-seidel"):
        cosimulate("CompliantSDS", master=master, step=1e-3, stop_time=0.3, extrapolation="derivative")
    for refused in (dict(master="jacobi", step=1e-3, stop_time=3.0, parameters=FLAT),
                    dict(master="jacobi", step=2e-3, stop_time=3.0, parameters=FLAT)):
        try:
            cosimulate("CompliantSDS", **refused)
        except (Diverged, FMUError):
            print("refused")
    try:  # a value only the FMU refuses (cosimulate's own check would refuse it first)
        master_class("ijcsa")(plan("CompliantSDS", {"drill.lower.m": 0.0}), None, None, None, None).run(0.1)
    except FMUError:
        print("refused")
""")


@pytest.mark.skipif(libasan() is None, reason="gcc's libasan is not installed")
def test_the_stepping_loop_is_sanitizer_clean(tmp_path):
    source = Path(__file__).resolve().parents[1] / "pvard_cosim" / "master" / "stepper.c"
    library = tmp_path / "stepper.so"
    subprocess.run(["gcc", "-std=c11", *SANITIZE, "-fPIC", "-shared", f"-I{RUNTIME}", str(source), "-o", str(library),
                    "-lm"], check=True)
    env = {**os.environ, "LD_PRELOAD": libasan(), "PVARD_STEPPER": str(library),
           "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0", "UBSAN_OPTIONS": "print_stacktrace=1"}
    done = subprocess.run([sys.executable, "-c", MASTERS_DRIVER], env=env, capture_output=True, text=True, timeout=600,
                          cwd=tmp_path)  # the installed package, not a source checkout
    assert done.returncode == 0, done.stderr[-3000:]
    assert "AddressSanitizer" not in done.stderr and "runtime error" not in done.stderr, done.stderr[-3000:]
    assert done.stdout.count("refused") == 3
