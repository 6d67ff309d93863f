"""Tests of the FMI 2.0 C runtime (pvard_cosim/fmu/runtime) on the fixture model: simulation, status, logging."""

# Co-Simulation and Model Exchange against an independent reference, input extrapolation, steps
# below the clock's resolution, the stiff sub-system, status and logging, reset and initial
# unknowns, a model with zero counts, and the runtime under valgrind and zig's cross-compilers.
# The fixture model is described in runtime_helpers.py.

import importlib.util
import math
import re
import shutil
import sys
from ctypes import c_double

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2Discard, fmi2DoStepStatus, fmi2LastSuccessfulTime, fmi2Terminated
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from runtime_helpers import (
    CFLAGS, D2, DT, F_CONST, F_RAMP, FIXTURE, G, H0, K2, KC, M1, M2, ME_RTOL, MODEL_ID, RUNTIME, STATES, STOP,
    TESTS, TOL_FORCE, TOL_POSITION, VR, Log, build_binary, callbacks_for, co_simulate, fails, initialized,
    instantiate, run,
)


def rhs(t, x, force):
    x1, v1, x2, v2 = x
    fc = KC * max(0.0, -x1)
    fs = K2 * (x2 - x1) + D2 * (v2 - v1)
    return [v1, (fc + fs + force(t)) / M1 - G, v2, -fs / M2 - G]


def jacobian(t, x, force):
    dfc = -KC if x[0] < 0 else 0.0
    return [[0, 1, 0, 0], [(dfc - K2) / M1, -D2 / M1, K2 / M1, D2 / M1], [0, 0, 0, 1],
            [K2 / M2, D2 / M2, -K2 / M2, -D2 / M2]]


def reference(t_out, force):
    """Independent solution: scipy Radau at rtol 1e-10, restarted at every kink (x1 = 0)."""
    x = [H0, 0.0, H0 - M2 * G / K2, 0.0]
    t, direction = 0.0, -1.0
    states = np.empty((4, len(t_out)))
    while t < t_out[-1]:
        def contact(t, x, force):
            return x[0]
        contact.terminal, contact.direction = True, direction
        s = solve_ivp(rhs, (t, t_out[-1]), x, method="Radau", rtol=1e-10, atol=1e-12,
                      jac=jacobian, events=contact, dense_output=True, args=(force,))
        assert s.success, s.message
        inside = (t_out >= t) & (t_out <= s.t[-1])
        states[:, inside] = s.sol(t_out[inside])
        t, x, direction = s.t[-1], s.y[:, -1], -direction
    return states


def test_model_description_is_valid(fmu):
    assert validate_fmu(str(fmu[0])) == []


def grid():
    return np.arange(round(STOP / DT) + 1) * DT


def test_co_simulation_and_model_exchange_agree_with_the_reference(fmu):
    t = grid()
    x1 = reference(t, lambda t: F_CONST)[0]
    assert (x1 < 0).any(), "the scenario must pass kinks"
    common = dict(stop_time=STOP, output_interval=DT, start_values={"F": F_CONST},
                  output=["position", "force"])
    cs = simulate_fmu(str(fmu[0]), fmi_type="CoSimulation", **common)
    me = simulate_fmu(str(fmu[0]), fmi_type="ModelExchange", relative_tolerance=ME_RTOL,
                      record_events=False, **common)
    for result in (cs, me):
        np.testing.assert_allclose(result["time"], t, rtol=0, atol=1e-12)
        assert np.abs(result["position"] - x1).max() < TOL_POSITION
        assert np.abs(result["force"] - KC * np.maximum(0.0, -x1)).max() < TOL_FORCE
    assert np.abs(cs["position"] - me["position"]).max() < 2 * TOL_POSITION


def ramp_position(fmu, with_derivatives):
    """Position under the ramp input F = u0 + slope*t, set at every communication point like
    a master does (fmpy's set_input_derivatives fails for one input: fixed array size)."""
    u0, slope = F_RAMP
    cs = initialized(fmu, start={"F": u0})
    position = [H0]
    for k in range(round(STOP / DT)):
        t = k * DT
        cs.setReal([VR["F"]], [u0 + slope * t])
        if with_derivatives:
            cs.setRealInputDerivatives([VR["F"]], [1], [slope])
        cs.doStep(t, DT)
        position += cs.getReal([VR["position"]])
    return np.array(position)


def test_co_simulation_extrapolates_inputs_with_their_derivatives(fmu):
    u0, slope = F_RAMP
    x1 = reference(grid(), lambda t: u0 + slope * t)[0]
    assert np.abs(ramp_position(fmu, True) - x1).max() < TOL_POSITION
    # A held input lags the ramp by slope*DT/2 = 0.025 N: far more than the tolerance.
    assert np.abs(ramp_position(fmu, False) - x1).max() > TOL_POSITION


@pytest.mark.parametrize("tiny", [5e-324, 1e-300, 1e-16])
def test_a_step_below_the_clocks_resolution_moves_time_on(fmu, tiny):
    """A step too short for an implicit step (its 1/h overflows at 5e-324 s) is taken, and the
    run after it is the run without it: the states moved by f*h, below their tolerance."""
    plain, with_tiny = initialized(fmu, start={"F": F_CONST}), initialized(fmu, start={"F": F_CONST})
    with_tiny.doStep(0.0, tiny)  # fmpy raises on fmi2Error
    assert with_tiny.getRealStatus(fmi2LastSuccessfulTime) == tiny
    with_tiny.doStep(tiny, DT)
    plain.doStep(0.0, DT)
    moved, expected = (np.array(i.getReal(STATES)) for i in (with_tiny, plain))
    assert np.abs(moved - expected).max() < TOL_POSITION


def test_stiff_sub_system_takes_no_tiny_steps_and_kinks_are_located(fmu):
    messages = []
    simulate_fmu(str(fmu[0]), fmi_type="CoSimulation", stop_time=STOP, output_interval=DT,
                 start_values={"F": F_CONST}, debug_logging=True,
                 logger=lambda c, name, status, category, message:
                 messages.append((category.decode(), message.decode())))
    [statistics] = [m for c, m in messages if c == "logStatistics"]
    accepted, rejected, evaluations, events = map(int, re.fullmatch(
        r"fmi2Terminate: (\d+) accepted steps, (\d+) rejected steps, "
        r"(\d+) function evaluations, (\d+) located events", statistics).groups())
    steps = round(STOP / DT)
    # An explicit method would need h < 2/1e6 s, i.e. 500 steps per communication step.
    assert accepted + rejected < 5 * steps
    assert evaluations >= 6 * accepted  # six stages each
    x1 = reference(grid(), lambda t: F_CONST)[0]
    kinks = np.count_nonzero(np.diff(np.signbit(x1)))
    assert events == kinks
    assert len([m for c, m in messages if c == "logEvents"]) == kinks


def test_a_steps_extremes_between_two_samples_are_kept(fmu):
    # a contact lasts pi sqrt(m1 / kc) = 31 ms: samples 20 ms apart miss its peak (by 0.7 %), the
    # runtime's extremes over each step (every integrator step, just past each kink) keep it
    h = 20e-3
    run = simulate_fmu(str(fmu[0]), fmi_type="CoSimulation", stop_time=STOP, output_interval=h,
                       start_values={"F": F_CONST}, output=["force", "force.low", "force.high"])
    t = np.linspace(0.0, STOP, 400001)  # 2.5 us: the true peak to within the curvature over that
    true = np.max(KC * np.maximum(0.0, -reference(t, lambda t: F_CONST)[0]))
    assert np.max(run["force"]) < (1 - 3e-3) * true  # what the samples say
    # the integrator's step ends sample the peak: within its curvature over a step, and the tolerance
    assert np.max(run["force.high"]) == pytest.approx(true, rel=1e-3, abs=TOL_FORCE)
    assert np.all(run["force.low"] <= run["force"]) and np.all(run["force"] <= run["force.high"])
    assert np.min(run["force.low"]) == 0.0  # out of contact: no force, never a negative one


def test_status_functions(fmu):
    cs = initialized(fmu)
    cs.doStep(0.0, DT)
    assert cs.getRealStatus(fmi2LastSuccessfulTime) == DT
    assert cs.getBooleanStatus(fmi2Terminated) is False
    with pytest.raises(FMICallException) as error:
        cs.getStatus(fmi2DoStepStatus)  # never pending: not available
    assert error.value.status == fmi2Discard
    cs.doStep(DT, DT)  # a discarded status query leaves the instance usable


def test_boolean_and_string_access_without_variables_is_ok(fmu):
    cs = initialized(fmu)
    assert cs.getBoolean([]) == [] and cs.getString([]) == []
    cs.setBoolean([], [])
    cs.setString([], [])


def test_error_messages_always_reach_the_logger_debug_messages_only_when_enabled(fmu):
    cs = initialized(fmu, start={"F": F_CONST})
    co_simulate(cs, 0.0, 300)  # passes two kinks (0.16 s, 0.19 s)
    assert cs.log.messages == []
    cs.setDebugLogging(True, ["logEvents"])
    co_simulate(cs, 0.3, 300)  # two more (0.51 s, 0.55 s)
    events = cs.log.category("logEvents")
    assert len(events) == 2 and all(m.startswith("fmi2DoStep: kink located at t = ")
                                    for m in events)
    assert cs.log.category("logAll") == []
    cs.setDebugLogging(True, ["logAll"])
    cs.doStep(0.6, DT)
    assert cs.log.category("logAll") == ["fmi2DoStep", "fmi2DoStep: t = 0.59999999999999998, "
                                         "h = 0.001"]
    cs.setDebugLogging(False, [])
    cs.terminate()
    assert cs.log.category("logStatistics") == []
    fails(cs.doStep, 0.6, DT)
    assert cs.log.errors() == ["fmi2DoStep must not be called in state terminated"]


def test_reset_returns_to_the_start_values(fmu):
    fresh = initialized(fmu, start={"F": F_CONST})
    expected = co_simulate(fresh, 0.0, 200)
    cs = initialized(fmu, start={"F": F_CONST, "h0": 0.2})
    co_simulate(cs, 0.0, 100)
    cs.reset()
    cs.setupExperiment(startTime=0.0)
    cs.setReal([VR["F"]], [F_CONST])
    cs.enterInitializationMode()
    cs.exitInitializationMode()
    assert co_simulate(cs, 0.0, 200).tobytes() == expected.tobytes()


def test_initial_unknowns_are_computed_in_initialization_mode(fmu):
    me = instantiate(fmu, "me")
    me.setupExperiment(startTime=0.0)
    me.enterInitializationMode()
    me.setReal([VR["h0"]], [0.3])
    assert me.getReal([VR["x1"], VR["x2"], VR["kc"]]) == [0.3, 0.3 - M2 * G / K2, KC]
    me.exitInitializationMode()
    nominals = (c_double * 4)()
    me.getNominalsOfContinuousStates(nominals, 4)
    assert list(nominals) == [1.0] * 4


# A model with one state and no inputs, outputs, event indicators or Integers: the runtime
# must compile warning-free for zero counts, and report non-finite values. der(x) = -x/p.
ZERO_CONFIG = """
#define MODEL_IDENTIFIER decay
#define INSTANTIATION_TOKEN "{00000000-0000-0000-0000-000000000001}"
#define N_REALS 5
#define N_INTEGERS 0
#define N_STATES 1
#define N_INPUTS 0
#define N_OUTPUTS 0
#define N_EVENT_INDICATORS 0
#define N_TRACKED 0
#define VR_RTOL 1
#define VR_ATOL 2
"""
ZERO_MODEL = r"""
#include <math.h>
#include "model.h"
const VariableInfo REAL_VARIABLES[5] = {
    {"p", CAUSALITY_PARAMETER, -HUGE_VAL, HUGE_VAL},
    {"rtol", CAUSALITY_PARAMETER, 1e-12, 1.0},
    {"atol", CAUSALITY_PARAMETER, 1e-15, 1.0},
    {"x", CAUSALITY_LOCAL, -HUGE_VAL, HUGE_VAL},
    {"der(x)", CAUSALITY_LOCAL, -HUGE_VAL, HUGE_VAL}};
const VariableInfo INTEGER_VARIABLES[1] = {{"none", CAUSALITY_LOCAL, 0.0, 0.0}};
const unsigned STATE_VR[1] = {3};
const double STATE_NOMINAL[1] = {1.0};
const unsigned DERIVATIVE_VR[1] = {4};
const unsigned INPUT_VR[1] = {0};
const unsigned OUTPUT_VR[1] = {0};
const unsigned TRACKED_VR[1] = {0}, LOW_VR[1] = {0}, HIGH_VR[1] = {0};
void model_start_values(ModelData *m) { m->r[0] = 1.0; m->r[1] = 1e-6; m->r[2] = 1e-9; }
int model_check_parameters(const ModelData *m, char *msg, size_t size) {
    (void)m; (void)msg; (void)size; return 0; }
int model_initialize(ModelData *m, char *msg, size_t size) {
    (void)msg; (void)size; m->r[3] = 1.0; return 0; }
void model_evaluate(ModelData *m) { m->r[4] = -m->r[3] / m->r[0]; }
void model_jacobian(const ModelData *m, double *dfdx, double *dfdu, double *dydx,
                    double *dydu, double *dfdt, double *dydt) {
    (void)dfdu; (void)dydx; (void)dydu; (void)dydt;
    if (dfdx) dfdx[0] = -1.0 / m->r[0];
    if (dfdt) dfdt[0] = 0.0;
}
void model_event_indicators(const ModelData *m, double *z) { (void)m; (void)z; }
"""
ZERO_GUID = "{00000000-0000-0000-0000-000000000001}"


@pytest.fixture(scope="session")
def decay(tmp_path_factory):
    root = tmp_path_factory.mktemp("decay")
    (root / "config.h").write_text(ZERO_CONFIG)
    (root / "model.c").write_text(ZERO_MODEL)
    build_binary(root, root / "binaries" / "linux64" / "decay.so")
    return root


def decay_instance(root, cls, p):
    log = Log()
    callbacks = callbacks_for(log)
    instance = cls(guid=ZERO_GUID, unzipDirectory=str(root), modelIdentifier="decay",
                   instanceName="decay")
    instance.instantiate(callbacks=callbacks)
    instance.log = log
    instance.setupExperiment(startTime=0.0)
    instance.setReal([0], [p])
    instance.enterInitializationMode()
    instance.exitInitializationMode()
    return instance


def test_zero_counts_build_and_integrate(decay):
    cs = decay_instance(decay, FMU2Slave, 1.0)
    cs.doStep(0.0, 1.0)
    [x] = cs.getReal([3])
    assert abs(x - math.exp(-1.0)) < 1e-6  # the integrator's rtol


def test_non_finite_values_are_refused_with_the_variable_name(decay):
    me = decay_instance(decay, FMU2Model, 1e-300)
    me.enterContinuousTimeMode()
    me.setContinuousStates((c_double * 1)(1e10), 1)  # der(x) = -1e310
    fails(me.getReal, [4])
    fails(me.getDerivatives, (c_double * 1)(), 1)
    assert me.log.errors() == [
        'fmi2GetReal: variable "der(x)" is not finite (-inf)',
        'fmi2GetDerivatives: variable "der(x)" is not finite (-inf) at t = 0']


def test_a_start_that_computes_non_finite_values_fails_initialization(decay):
    log = Log()
    cs = FMU2Slave(guid=ZERO_GUID, unzipDirectory=str(decay), modelIdentifier="decay")
    cs.instantiate(callbacks=callbacks_for(log))
    cs.setupExperiment(startTime=0.0)
    cs.setReal([0], [0.0])
    cs.enterInitializationMode()
    fails(cs.exitInitializationMode)
    assert log.errors() == ['fmi2ExitInitializationMode: variable "der(x)" = -inf is not finite']


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_co_simulation_and_model_exchange_are_valgrind_clean(fmu, tmp_path):
    harness = tmp_path / "harness"
    run(["gcc", "-std=c99", "-D_POSIX_C_SOURCE=200809L", "-Wall", "-Wextra", "-Werror", "-g",
         f"-I{RUNTIME}", f"-I{FIXTURE}", TESTS / "harness.c", "-o", harness, "-ldl", "-lm"])
    binary = fmu[1] / "binaries" / "linux64" / f"{MODEL_ID}.so"
    result = run(["valgrind", "--error-exitcode=1", "--leak-check=full", harness, binary])
    assert "me events" in result.stdout


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("ziglang") is None,
                    reason="zig cc (PyPI package ziglang) is not installed")
@pytest.mark.parametrize("target", ["x86_64-windows-gnu", "x86_64-macos", "aarch64-macos"])
def test_runtime_cross_compiles_with_zig(tmp_path, target):
    run([sys.executable, "-m", "ziglang", "cc", "-target", target, *CFLAGS, f"-I{RUNTIME}",
         f"-I{FIXTURE}", FIXTURE / "model.c", RUNTIME / "fmi2.c", RUNTIME / "rosenbrock.c",
         "-o", tmp_path / MODEL_ID])
