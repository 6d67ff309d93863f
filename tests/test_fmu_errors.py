"""Tests of the FMI 2.0 C runtime's refusals on the fixture model: ranges, calls out of order, the error state."""

import math
import re
from ctypes import c_double, c_int, c_void_p

import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2Error, fmi2LastSuccessfulTime

from runtime_helpers import (
    DT, H0, MODEL_ID, VR, Log, callbacks_for, fails, initialized, instantiate, set_states,
)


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


def test_instantiation_with_a_foreign_token_fails_with_a_message(fmu):
    log = Log()
    callbacks = callbacks_for(log)
    cs = FMU2Slave(guid="{wrong}", unzipDirectory=str(fmu[1]), modelIdentifier=MODEL_ID)
    with pytest.raises(Exception, match="Failed to instantiate model"):
        cs.instantiate(callbacks=callbacks)
    guid = read_model_description(fmu[0]).guid
    assert log.errors() == [f'fmi2Instantiate: fmuGUID "{{wrong}}" is not {guid}']


@pytest.mark.parametrize("name, start, capacity", [
    ("CompliantLDS", {"wob": 20e3}, "18035.4 N (J = 2 discs"),            # spring #3, J = 2: 18.0 kN before flat
    ("CompliantSDS", {"plates": 1000}, "N (J = 1 discs in parallel)"),    # 149 kN on a 9712K86 stack
])
def test_a_load_the_stack_cannot_carry_is_refused_by_the_fmu_itself(name, start, capacity):
    # a plain FMI importer (fmpy, with its own defaults) gets the refusal, not a stack flat at rest
    from pvard_cosim.catalog import FMUS

    said = []
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode failed"):
        simulate_fmu(str(FMUS / f"{name}.fmu"), start_values=start, stop_time=0.1,
                     logger=lambda *args: said.append(args[-1].decode()))
    assert any("is more than the stack carries before it is flat" in s and capacity in s for s in said), said
