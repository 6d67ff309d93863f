"""Tests of the hand-written FMI 2.0 runtime (pvard_cosim/fmu/runtime) with the hand-written
fixture model in tests/runtime/fixture.

The fixture: m1 = 10 kg at height x1 on a unilateral contact spring kc = n*k1 = 1e5 N/m (force
only while x1 < 0: a kink, event indicator x1), carrying m2 = 0.1 kg through k2 = 1e8 N/m and
d2 = 1e5 N.s/m (eigenvalues about -1e6 and -1e3 1/s), gravity g, an input force F on m1.
It starts at rest at h0 = 0.1 m and bounces: three contact phases in one second.
"""
import importlib.util
import math
import re
import shutil
import subprocess
import sys
import zipfile
from ctypes import c_double, c_int, c_void_p
from pathlib import Path

import numpy as np
import pytest
from fmpy import calloc, free, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2DoStepStatus,
    fmi2Discard,
    fmi2Error,
    fmi2LastSuccessfulTime,
    fmi2Terminated,
)
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
RUNTIME = ROOT / "pvard_cosim" / "fmu" / "runtime"
TESTS = ROOT / "tests" / "runtime"
FIXTURE = TESTS / "fixture"
MODEL_ID = "runtime_fixture"
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-fPIC", "-shared",
          "-fvisibility=hidden"]

# Start values of the fixture (model.c, modelDescription.xml)
M1, M2, K1, K2, D2, G, H0 = 10.0, 0.1, 1e5, 1e8, 1e5, 9.81, 0.1
RTOL = 1e-6  # the fixture's Co-Simulation tolerance
KC = K1  # n = 1 contact spring

STOP = 1.0   # s: three contact phases
DT = 1e-3    # s: communication step, 1000 times the stiff time constant 1/1e6 s
F_CONST = 20.0            # N: constant input of the CS / ME / reference comparison
F_RAMP = (20.0, 50.0)     # N, N/s: ramp input F = 20 + 50 t of the input-derivative test

# Global position error allowed against the reference: the local tolerance at the scale of
# the motion, rtol*h0. The contact force error follows as kc times it.
TOL_POSITION = RTOL * H0
TOL_FORCE = KC * TOL_POSITION
# fmpy gives CVODE atol = rtol*nominal = rtol (in m, m/s) and BDF's global error grows
# through the contact phases: rtol = 1e-9 misses TOL_POSITION, 1e-11 meets it 25x over.
ME_RTOL = 1e-11

VR = {name: i for i, name in enumerate(
    ["m1", "m2", "k1", "k2", "d2", "g", "h0", "rtol", "atol", "kc", "F", "x1", "v1", "x2", "v2",
     "der(x1)", "der(v1)", "der(x2)", "der(v2)", "position", "force", "Fs", "acceleration"])}
STATES = [VR[n] for n in ("x1", "v1", "x2", "v2")]
DERIVATIVES = [VR[n] for n in ("der(x1)", "der(v1)", "der(x2)", "der(v2)")]
OUTPUTS = [VR[n] for n in ("position", "force", "acceleration")]


def run(args, **kwargs):
    result = subprocess.run([str(a) for a in args], capture_output=True, text=True, **kwargs)
    assert result.returncode == 0, f"{' '.join(map(str, args))}\n{result.stdout}\n{result.stderr}"
    return result


def build_binary(model_dir, target):
    target.parent.mkdir(parents=True, exist_ok=True)
    run(["gcc", *CFLAGS, f"-I{RUNTIME}", f"-I{model_dir}", model_dir / "model.c",
         RUNTIME / "fmi2.c", RUNTIME / "rosenbrock.c", "-o", target, "-lm"])
    return target


@pytest.fixture(scope="session")
def fmu(tmp_path_factory):
    """The fixture FMU: (path of the .fmu, its extracted folder)."""
    root = tmp_path_factory.mktemp("fmu")
    unzipped = root / MODEL_ID
    build_binary(FIXTURE, unzipped / "binaries" / "linux64" / f"{MODEL_ID}.so")
    shutil.copy(FIXTURE / "modelDescription.xml", unzipped)
    path = root / f"{MODEL_ID}.fmu"
    with zipfile.ZipFile(path, "w") as z:
        for f in unzipped.rglob("*"):
            z.write(f, f.relative_to(unzipped))
    return path, unzipped


class Log:
    """Collects the FMU's log messages as (status, category, message)."""

    def __init__(self):
        self.messages = []

    def __call__(self, env, name, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))

    def errors(self):
        return [m for s, c, m in self.messages if s == fmi2Error and c == "logStatusError"]

    def category(self, name):
        return [m for s, c, m in self.messages if c == name]


def callbacks_for(log):
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


def instantiate(fmu, kind="cs", logging_on=False):
    """A low-level fmpy instance whose log messages land in instance.log."""
    log = Log()
    callbacks = callbacks_for(log)
    cls = FMU2Slave if kind == "cs" else FMU2Model
    guid = read_model_description(fmu[0]).guid
    instance = cls(guid=guid, unzipDirectory=str(fmu[1]), modelIdentifier=MODEL_ID,
                   instanceName=kind)
    instance.instantiate(callbacks=callbacks, loggingOn=logging_on)
    instance.log = log
    return instance


def initialized(fmu, kind="cs", logging_on=False, start=None):
    instance = instantiate(fmu, kind, logging_on)
    instance.setupExperiment(startTime=0.0)
    for name, value in (start or {}).items():
        instance.setReal([VR[name]], [value])
    instance.enterInitializationMode()
    instance.exitInitializationMode()
    return instance


def fails(call, *args):
    """Calls an FMI function that must return fmi2Error."""
    with pytest.raises(FMICallException) as error:
        call(*args)
    assert error.value.status == fmi2Error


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


def co_simulate(instance, t0, n):
    """n communication steps from t0; all Real values after each step."""
    values = []
    for k in range(n):
        instance.doStep(t0 + k * DT, DT)
        values.append(instance.getReal(list(range(len(VR)))))
    return np.array(values)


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


def test_fmu_state_reproduces_the_trajectory_bitwise(fmu):
    cs = initialized(fmu, start={"F": F_CONST})
    cs.setRealInputDerivatives([VR["F"]], [1], [F_RAMP[1]])
    co_simulate(cs, 0.0, 300)
    state = cs.getFMUstate()
    first = co_simulate(cs, 0.3, 300)  # passes the kinks near 0.5 s
    cs.setFMUstate(state)
    second = co_simulate(cs, 0.3, 300)
    assert first.tobytes() == second.tobytes()
    cs.freeFMUstate(state)
    cs.terminate()
    cs.freeInstance()


def test_serialized_state_continues_bitwise_in_a_new_instance(fmu):
    a = initialized(fmu, start={"F": F_CONST})
    co_simulate(a, 0.0, 300)
    state = a.getFMUstate()
    data = a.serializeFMUstate(state)
    expected = co_simulate(a, 0.3, 300)

    b = instantiate(fmu)  # not even initialized: the state carries everything
    restored = b.deSerializeFMUstate(data)
    assert b.serializeFMUstate(restored) == data
    b.setFMUstate(restored)
    assert co_simulate(b, 0.3, 300).tobytes() == expected.tobytes()
    for instance, s in ((a, state), (b, restored)):
        instance.freeFMUstate(s)
        instance.terminate()
        instance.freeInstance()


# The header of a serialized state: magic (4 bytes), interface type (4), size (8), hash of
# the instantiation token (8, from byte 16), FNV-1a 64 checksum of the body (8, from byte 24);
# the body (the instance's snapshot) from byte 32 starts with the time (8) and the Reals (8 each).
BODY = 32


def real_at(name):
    return BODY + 8 + 8 * VR[name]


def fnv1a(data):
    h = 14695981039346656037
    for byte in data:
        h = ((h ^ byte) * 1099511628211) % 2**64
    return h


def forged(data, name, value):
    """The data with a Real overwritten and the checksum made to match."""
    at = real_at(name)
    body = data[BODY:at] + np.float64(value).tobytes() + data[at + 8:]
    return data[:24] + fnv1a(body).to_bytes(8, sys.byteorder) + body


@pytest.mark.parametrize("corrupt, message", [
    (lambda d: d[:-1], "the data has"),
    (lambda d: b"X" + d[1:], "the data is not an FMU state of this runtime"),
    (lambda d: d[:16] + bytes([d[16] ^ 1]) + d[17:], "belongs to another model"),
    (lambda d: d[:BODY + 40] + bytes(range(1, 41)) + d[BODY + 80:], "is corrupted (checksum mismatch)"),
    (lambda d: d[:-1] + bytes([d[-1] ^ 0x80]), "is corrupted (checksum mismatch)"),
    (lambda d: forged(d, "x1", np.nan), 'invalid FMU state: variable "x1" = nan is not finite'),
    (lambda d: forged(d, "m1", 0.0),
     'invalid FMU state: variable "m1" = 0 is outside the allowed range [0.001, inf]'),
    (lambda d: forged(d, "m2", 20.0), 'invalid FMU state: parameter "m2" = 20 must not exceed "m1" = 10'),
], ids=["size", "magic", "token", "body", "last byte", "NaN state", "parameter range", "parameters"])
def test_corrupt_serialized_state_is_refused(fmu, corrupt, message):
    cs = initialized(fmu)
    data = cs.serializeFMUstate(cs.getFMUstate())
    assert np.frombuffer(data, offset=real_at("x1"), count=1)[0] == H0  # the layout above
    fails(cs.deSerializeFMUstate, corrupt(data))
    [error] = cs.log.errors()
    assert error.startswith("fmi2DeSerializeFMUstate: ") and message in error


def test_state_of_the_other_interface_type_is_refused(fmu):
    cs = initialized(fmu)
    data = cs.serializeFMUstate(cs.getFMUstate())
    me = initialized(fmu, "me")
    fails(me.deSerializeFMUstate, data)
    assert me.log.errors() == [
        "fmi2DeSerializeFMUstate: the FMU state belongs to a Co-Simulation instance"]


@pytest.mark.parametrize("name, value, message", [
    ("m1", 0.0, 'variable "m1" = 0 is outside the allowed range [0.001, inf]'),
    ("g", 200.0, 'variable "g" = 200 is outside the allowed range [0, 100]'),
    ("g", math.nan, 'variable "g" = nan is not finite'),
    ("m1", math.inf, 'variable "m1" = inf is not finite'),  # its range is open upwards
    ("F", -2e4, 'variable "F" = -20000 is outside the allowed range [-10000, 10000]'),
    ("F", -math.inf, 'variable "F" = -inf is not finite'),
])
def test_real_outside_its_range_is_refused(fmu, name, value, message):
    cs = instantiate(fmu)
    fails(cs.setReal, [VR[name]], [value])
    assert cs.log.errors() == [f"fmi2SetReal: {message}"]


def test_integer_outside_its_range_is_refused(fmu):
    messages = []
    with pytest.raises(FMICallException):
        simulate_fmu(str(fmu[0]), fmi_type="CoSimulation", validate=False,
                     start_values={"n": 0},
                     logger=lambda c, name, status, category, message:
                     messages.append(message.decode()))
    assert messages == ['fmi2SetInteger: variable "n" = 0 is outside the allowed range [1, inf]']


def test_inconsistent_parameters_fail_initialization(fmu):
    cs = instantiate(fmu)
    cs.setupExperiment(startTime=0.0)
    cs.setReal([VR["m2"]], [20.0])
    cs.enterInitializationMode()
    fails(cs.exitInitializationMode)
    assert cs.log.errors() == [
        'fmi2ExitInitializationMode: parameter "m2" = 20 must not exceed "m1" = 10']


CONTACT_STATES = [-0.01, -0.5, -0.01 + 2e-8, -0.49]
EPS = np.finfo(float).eps


def contact_point(me):
    """ME instance in continuous-time mode at a point in contact (x1 < 0), off the kink."""
    me.newDiscreteStates()
    me.enterContinuousTimeMode()
    me.setTime(0.2)
    set_states(me, CONTACT_STATES)


def set_states(me, x):
    me.setContinuousStates((c_double * 4)(*x), 4)


def unknowns(me):
    dx = (c_double * 4)()
    me.getDerivatives(dx, 4)
    return np.array(list(dx) + me.getReal(OUTPUTS))


def test_directional_derivatives_match_central_differences(fmu):
    me = initialized(fmu, "me", start={"F": F_CONST})
    contact_point(me)
    x = np.array(CONTACT_STATES)
    knowns = STATES + [VR["F"]]
    exact = np.array([me.getDirectionalDerivative(DERIVATIVES + OUTPUTS, knowns, np.eye(5)[j])
                      for j in range(5)]).T
    point = np.append(x, F_CONST)
    # Steps small enough to stay in contact (x1 +- delta < 0)
    delta = np.array([1e-4, 1e-4, 1e-4, 1e-4, 1.0])
    differences = np.empty_like(exact)
    for j in range(5):
        values = []
        for sign in (1, -1):
            p = point + sign * delta[j] * np.eye(5)[j]
            set_states(me, p[:4])
            me.setReal([VR["F"]], [p[4]])
            values.append(unknowns(me))
        differences[:, j] = (values[0] - values[1]) / (2 * delta[j])
    # Central differences are exact for a function linear on each side of the kink: what is
    # left is rounding, a few eps times the terms of each row, |J_ik * p_k| + g, over delta.
    terms = np.abs(exact) @ np.abs(point) + G
    tolerance = 16 * EPS * np.outer(terms, 1 / delta)
    assert np.all(np.abs(exact - differences) <= tolerance)
    assert exact[5, 0] == -KC  # contact force


@pytest.mark.parametrize("unknown, known, message", [
    ("x1", "x1", 'unknown 11 ("x1") is neither a state derivative nor an output'),
    ("der(x1)", "m1", 'known 0 ("m1") is neither a state nor an input'),
])
def test_directional_derivative_of_other_variables_is_refused(fmu, unknown, known, message):
    me = initialized(fmu, "me")
    fails(me.getDirectionalDerivative, [VR[unknown]], [VR[known]], [1.0])
    assert me.log.errors() == [f"fmi2GetDirectionalDerivative: {message}"]


def test_output_derivatives_follow_the_chain_rule(fmu):
    slope = F_RAMP[1]
    cs = initialized(fmu, start={"F": F_CONST})
    cs.setRealInputDerivatives([VR["F"]], [1], [slope])
    co_simulate(cs, 0.0, 170)  # first contact at 0.16 s
    v = dict(zip(VR, cs.getReal(list(range(len(VR))))))
    assert v["x1"] < 0
    dfc = -KC * v["v1"]
    dfs = K2 * (v["v2"] - v["v1"]) + D2 * (v["der(v2)"] - v["der(v1)"])
    expected = np.array([v["v1"], dfc, (dfc + dfs + slope) / M1])
    # rounding: a few eps times the terms of each sum
    terms = np.array([abs(v["v1"]), abs(dfc), (abs(dfc) + K2 * (abs(v["v2"]) + abs(v["v1"]))
                      + D2 * (abs(v["der(v2)"]) + abs(v["der(v1)"])) + slope) / M1])
    derivatives = np.array(cs.getRealOutputDerivatives(OUTPUTS, [1, 1, 1]))
    assert np.all(np.abs(derivatives - expected) <= 16 * EPS * terms)

    cs.setReal([VR["F"]], [v["F"]])  # setting an input resets its derivative
    after = np.array(cs.getRealOutputDerivatives(OUTPUTS, [1, 1, 1]))
    assert np.all(np.abs(after - (expected - [0, 0, slope / M1])) <= 16 * EPS * terms)

    fails(cs.getRealOutputDerivatives, [VR["position"]], [2])
    assert cs.log.errors() == ['fmi2GetRealOutputDerivatives: order 2 of "position" is not '
                               'supported (maxOutputDerivativeOrder = 1)']


def test_output_derivatives_that_overflow_are_refused_also_in_the_error_state(fmu):
    cs = initialized(fmu, start={"m1": 1e-3, "m2": 1e-6})  # d(acceleration)/dF = 1/m1 = 1e3
    cs.setRealInputDerivatives([VR["F"]], [1], [1e308])
    fails(cs.getRealOutputDerivatives, [VR["acceleration"]], [1])
    assert cs.log.errors() == [
        'fmi2GetRealOutputDerivatives: the derivative of "acceleration" is not finite (inf)']
    assert cs.getRealOutputDerivatives([VR["position"]], [1]) == [0.0]  # finite: readable
    fails(cs.getRealOutputDerivatives, [VR["acceleration"]], [1])  # still refused


def test_input_derivatives_of_order_two_or_of_non_inputs_are_refused(fmu):
    cs = initialized(fmu)
    fails(cs.setRealInputDerivatives, [VR["F"]], [2], [1.0])
    cs.reset()
    fails(cs.setRealInputDerivatives, [VR["m1"]], [1], [1.0])
    assert cs.log.errors() == [
        'fmi2SetRealInputDerivatives: order 2 of "F" is not supported (only 1)',
        'fmi2SetRealInputDerivatives: 0 ("m1") is not an input']


def raw(instance, name, *args):
    """Calls an FMI function that fmpy does not offer for this interface type."""
    return getattr(instance.dll, name)(c_void_p(instance.component), *args)


WRONG_CALLS = {
    "doStep before initialization": (
        lambda f: instantiate(f), lambda i: i.doStep(0.0, DT),
        "fmi2DoStep must not be called in state instantiated"),
    "getReal before initialization": (
        lambda f: instantiate(f), lambda i: i.getReal([0]),
        "fmi2GetReal must not be called in state instantiated"),
    "exit without enter": (
        lambda f: instantiate(f), lambda i: i.exitInitializationMode(),
        "fmi2ExitInitializationMode must not be called in state instantiated"),
    "parameter after initialization": (
        lambda f: initialized(f), lambda i: i.setReal([VR["m1"]], [11.0]),
        'fmi2SetReal: parameter "m1" cannot be set in state stepComplete'),
    "output": (
        lambda f: initialized(f), lambda i: i.setReal([VR["position"]], [0.0]),
        'fmi2SetReal: variable "position" is an output and cannot be set'),
    "calculated parameter": (
        lambda f: instantiate(f), lambda i: i.setReal([VR["kc"]], [1.0]),
        'fmi2SetReal: variable "kc" is a calculated parameter and cannot be set'),
    "state": (
        lambda f: initialized(f), lambda i: i.setReal([VR["x1"]], [0.0]),
        'fmi2SetReal: variable "x1" is a local variable and cannot be set'),
    "unknown value reference": (
        lambda f: initialized(f), lambda i: i.getReal([len(VR)]),
        f"fmi2GetReal: unknown value reference {len(VR)}"),
    "communication point": (
        lambda f: initialized(f), lambda i: i.doStep(0.5, DT),
        "fmi2DoStep: currentCommunicationPoint = 0.5 is not the time of the instance, 0"),
    "step size": (
        lambda f: initialized(f), lambda i: i.doStep(0.0, -DT),
        "fmi2DoStep: communicationStepSize = -0.001 must be positive"),
    "infinite step size": (
        lambda f: initialized(f), lambda i: i.doStep(0.0, math.inf),
        "fmi2DoStep: communicationStepSize = inf is not finite"),
    "NaN communication point": (
        lambda f: initialized(f), lambda i: i.doStep(math.nan, DT),
        "fmi2DoStep: currentCommunicationPoint = nan is not finite"),
    "extrapolated input overflows": (
        lambda f: with_input_derivative(initialized(f), 1e308), lambda i: i.doStep(0.0, 10.0),
        'fmi2DoStep: input "F" extrapolated with its derivative 1e+308 to t = 10 is not finite'),
    "NaN start time": (
        lambda f: instantiate(f), lambda i: i.setupExperiment(startTime=math.nan),
        "fmi2SetupExperiment: startTime = nan is not finite"),
    "NaN stop time": (
        lambda f: instantiate(f), lambda i: i.setupExperiment(startTime=0.0, stopTime=math.nan),
        "fmi2SetupExperiment: stopTime = nan is not finite"),
    "NaN tolerance": (
        lambda f: instantiate(f), lambda i: i.setupExperiment(tolerance=math.nan, startTime=0.0),
        "fmi2SetupExperiment: tolerance = nan must be positive and finite"),
    "NaN state": (
        lambda f: continuous_time(initialized(f, "me")),
        lambda i: set_states(i, [0.0, math.nan, 0.0, 0.0]),
        'fmi2SetContinuousStates: state "v1" = nan is not finite'),
    "infinite time": (
        lambda f: initialized(f, "me"), lambda i: i.setTime(math.inf),
        "fmi2SetTime: time = inf is not finite"),
    "NaN directional derivative seed": (
        lambda f: initialized(f, "me"),
        lambda i: i.getDirectionalDerivative([VR["der(v1)"]], [VR["F"]], [math.nan]),
        'fmi2GetDirectionalDerivative: dvKnown of "F" = nan is not finite'),
    "finite parameters, infinite calculated parameter": (
        lambda f: instantiate(f), lambda i: initialize_with(i, k1=1e308, n=10),
        'fmi2ExitInitializationMode: variable "kc" = inf is not finite'),
    "status in the error state": (
        lambda f: in_error(initialized(f)), lambda i: i.getRealStatus(fmi2LastSuccessfulTime),
        "fmi2GetRealStatus must not be called in state error"),
    "setupExperiment after initialization": (
        lambda f: initialized(f), lambda i: i.setupExperiment(startTime=0.0),
        "fmi2SetupExperiment must not be called in state stepComplete"),
    "cancelStep": (
        lambda f: initialized(f), lambda i: i.cancelStep(),
        "fmi2CancelStep: fmi2DoStep never returns fmi2Pending (canRunAsynchronuously = false)"),
    "step past the stop time": (
        lambda f: with_stop_time(instantiate(f), DT), lambda i: i.doStep(0.0, 2 * DT),
        "fmi2DoStep: the step to t = 0.002 passes the stop time 0.001"),
    "doStep after terminate": (
        lambda f: terminated(initialized(f)), lambda i: i.doStep(0.0, DT),
        "fmi2DoStep must not be called in state terminated"),
    "Boolean variable": (
        lambda f: initialized(f), lambda i: i.getBoolean([0]),
        "fmi2GetBoolean: the model has no Boolean variables"),
    "String variable": (
        lambda f: instantiate(f), lambda i: i.setString([0], ["x"]),
        "fmi2SetString: the model has no String variables"),
    "unknown log category": (
        lambda f: instantiate(f), lambda i: i.setDebugLogging(True, ["logNothing"]),
        'fmi2SetDebugLogging: unknown log category "logNothing"'),
    "ME function on a CS instance": (
        lambda f: initialized(f), lambda i: check_error(raw(i, "fmi2SetTime", c_double(0.0))),
        "fmi2SetTime: only a Model Exchange instance provides this function"),
    "CS function on an ME instance": (
        lambda f: initialized(f, "me"),
        lambda i: check_error(raw(i, "fmi2DoStep", c_double(0.0), c_double(DT), c_int(1))),
        "fmi2DoStep: only a Co-Simulation instance provides this function"),
    "states in event mode": (
        lambda f: initialized(f, "me"), lambda i: set_states(i, [0.0] * 4),
        "fmi2SetContinuousStates must not be called in state eventMode"),
    "wrong number of states": (
        lambda f: continuous_time(initialized(f, "me")),
        lambda i: i.setContinuousStates((c_double * 3)(), 3),
        "fmi2SetContinuousStates: 3 states requested, the model has 4"),
}


def with_stop_time(instance, stop):
    instance.setupExperiment(startTime=0.0, stopTime=stop)
    instance.enterInitializationMode()
    instance.exitInitializationMode()
    return instance


def terminated(instance):
    instance.terminate()
    return instance


def with_input_derivative(instance, value):
    instance.setRealInputDerivatives([VR["F"]], [1], [value])
    return instance


def initialize_with(instance, k1, n):
    instance.setupExperiment(startTime=0.0)
    instance.setReal([VR["k1"]], [k1])
    instance.setInteger([0], [n])
    instance.enterInitializationMode()
    instance.exitInitializationMode()


def in_error(instance):
    """The instance after a refused call, its log emptied."""
    with pytest.raises(FMICallException):
        instance.doStep(0.5, DT)
    instance.log.messages.clear()
    return instance


def continuous_time(me):
    me.newDiscreteStates()
    me.enterContinuousTimeMode()
    return me


def check_error(status):
    if status != fmi2Error:
        raise AssertionError(f"status {status}, not fmi2Error")
    raise FMICallException("raw call", status)


@pytest.mark.parametrize("name", WRONG_CALLS)
def test_wrong_call_fails_with_a_message_and_reset_recovers(fmu, name):
    setup, call, message = WRONG_CALLS[name]
    instance = setup(fmu)
    fails(call, instance)
    assert instance.log.errors() == [message]
    instance.reset()
    instance.setupExperiment(startTime=0.0)
    instance.enterInitializationMode()
    instance.exitInitializationMode()
    assert instance.getReal([VR["x1"]]) == [H0]
    instance.freeInstance()


def test_calls_after_an_error_fail_until_reset(fmu):
    cs = initialized(fmu)
    fails(cs.doStep, 0.5, DT)
    fails(cs.doStep, 0.0, DT)
    assert cs.log.errors()[-1] == "fmi2DoStep must not be called in state error"
    assert cs.getReal([VR["x1"]]) == [H0]  # values stay readable for diagnostics
    cs.reset()
    cs.setupExperiment(startTime=0.0)
    cs.enterInitializationMode()
    cs.exitInitializationMode()
    cs.doStep(0.0, DT)


def test_integrator_failure_reports_time_and_reason(fmu):
    cs = initialized(fmu, start={"rtol": 1e-12, "atol": 1e-15})
    fails(cs.doStep, 0.0, 1e4)  # thousands of bounces: more than the step limit
    [message] = cs.log.errors()
    assert re.fullmatch(r"fmi2DoStep: at t = [0-9.e+-]+, too many steps", message), message
    # FMI 2.0 offers no status in the error state: the failure's time is in the message
    fails(cs.getRealStatus, fmi2LastSuccessfulTime)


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


def test_instantiation_with_a_foreign_token_fails_with_a_message(fmu):
    log = Log()
    callbacks = callbacks_for(log)
    cs = FMU2Slave(guid="{wrong}", unzipDirectory=str(fmu[1]), modelIdentifier=MODEL_ID)
    with pytest.raises(Exception, match="Failed to instantiate model"):
        cs.instantiate(callbacks=callbacks)
    guid = read_model_description(fmu[0]).guid
    assert log.errors() == [f'fmi2Instantiate: fmuGUID "{{wrong}}" is not {guid}']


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


@pytest.fixture(scope="session")
def rodas4_check(tmp_path_factory):
    target = tmp_path_factory.mktemp("rodas4") / "rodas4_check"
    run(["gcc", *CFLAGS[:6], f"-I{RUNTIME}", TESTS / "rodas4_check.c",
         RUNTIME / "rosenbrock.c", "-o", target, "-lm"])
    return target


def check_output(program, mode):
    return [line.split() for line in run([program, mode]).stdout.splitlines()]


def test_rodas4_has_order_four(rodas4_check):
    errors = {}
    for problem, n, error in check_output(rodas4_check, "order"):
        errors.setdefault(problem, []).append(float(error))
    for problem, e in errors.items():
        orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
        # The error falls 2^4 = 16x per halving of h; 0.3 leaves room for the
        # pre-asymptotic start (h = 0.1) of the nonlinear problem.
        assert np.all(np.abs(orders - 4.0) < 0.3), (problem, orders)


def test_rodas4_is_l_stable_on_very_stiff_problems(rodas4_check):
    result = {key: float(value) for key, value in check_output(rodas4_check, "stiff")}
    # Eigenvalues down to -1e9: explicitly stable steps would be < 2e-9 s, 5e5 per call.
    # L-stable: a few steps per call, limited by the smooth solution cos(t) only.
    assert result["accepted"] + result["rejected"] < 5 * result["calls"]
    assert result["error"] < 1e-6  # rtol of the check


def test_rodas4_locates_kinks_and_crossings(rodas4_check):
    result = {key: float(value) for key, value in check_output(rodas4_check, "kink")}
    rtol, atol, interval = 1e-6, 1e-9, 2.0
    tol_event = 1e-6 * interval  # location tolerance of the integrator
    assert result["events"] == 2
    # y crosses 0.25 at 1 - sqrt(1/2); the numerical y may be off by its tolerance, which
    # shifts the crossing by that over |y'| = sqrt(1/2)
    shift = (atol + rtol * 0.25) / math.sqrt(0.5)
    assert -shift <= result["first"] - (1.0 - math.sqrt(0.5)) <= tol_event + shift
    assert 0.0 <= result["second"] - 1.0 <= tol_event  # z = 1 - t: the secant is exact
    assert result["error"] < atol + rtol * 0.5


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="valgrind is not installed")
def test_co_simulation_and_model_exchange_are_valgrind_clean(fmu, tmp_path):
    harness = tmp_path / "harness"
    run(["gcc", "-std=c99", "-D_POSIX_C_SOURCE=200809L", "-Wall", "-Wextra", "-Werror", "-g",
         f"-I{RUNTIME}", f"-I{FIXTURE}", TESTS / "harness.c", "-o", harness, "-ldl", "-lm"])
    binary = fmu[1] / "binaries" / "linux64" / f"{MODEL_ID}.so"
    result = run(["valgrind", "--error-exitcode=1", "--leak-check=full", harness, binary])
    assert "me events" in result.stdout


@pytest.mark.skipif(importlib.util.find_spec("ziglang") is None,
                    reason="zig cc (PyPI package ziglang) is not installed")
@pytest.mark.parametrize("target", ["x86_64-windows-gnu", "x86_64-macos", "aarch64-macos"])
def test_runtime_cross_compiles_with_zig(tmp_path, target):
    run([sys.executable, "-m", "ziglang", "cc", "-target", target, *CFLAGS, f"-I{RUNTIME}",
         f"-I{FIXTURE}", FIXTURE / "model.c", RUNTIME / "fmi2.c", RUNTIME / "rosenbrock.c",
         "-o", tmp_path / MODEL_ID])
