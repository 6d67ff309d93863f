"""Tests of the FMI 2.0 C runtime's derivatives on the fixture model: directional, output and input derivatives."""

from ctypes import c_double

import numpy as np
import pytest

from runtime_helpers import (
    D2, DERIVATIVES, F_CONST, F_RAMP, G, K2, KC, M1, OUTPUTS, STATES, VR, co_simulate, fails, initialized,
    set_states,
)

CONTACT_STATES = [-0.01, -0.5, -0.01 + 2e-8, -0.49]
EPS = np.finfo(float).eps


def contact_point(me):
    """ME instance in continuous-time mode at a point in contact (x1 < 0), off the kink."""
    me.newDiscreteStates()
    me.enterContinuousTimeMode()
    me.setTime(0.2)
    set_states(me, CONTACT_STATES)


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
