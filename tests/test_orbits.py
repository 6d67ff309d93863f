"""Tests of pvard_cosim.orbits: periodic orbits by shooting, their branches by continuation, refusals."""

# Periodic orbits by shooting and their branches by continuation: fixed points of the
# one-revolution map, Floquet multipliers against the linear theory, the folds of Figure 34's
# largest curve located independently (a rig stepped in speed) and reproduced by the reference
# ODE, refusals.

import math

import numpy as np
import pytest

from pvard_cosim import cosimulate
from pvard_cosim.modes import modes
from pvard_cosim.orbits import NotConverged, frequency_response, period_map, shoot
from pvard_cosim.orbits.response import land, stable_orbits
from pvard_cosim.orbits.shooting import TOLERANCE, linear_start

# Figure 34's largest curve at the inferred operating point (docs/results.md): the stack lifts off at resonance
FIGURE_34 = {"I": 20, "J": 1, "plates": 0, "zeta": 0.15, "amplitude": 1.4e-3}
BAND = (255.0, 280.0)  # around its fold


@pytest.fixture(scope="module")
def figure34():
    return frequency_response("CompliantSDS", rpm=BAND, parameters=FIGURE_34)


def test_a_linear_systems_orbit_is_its_linear_response_and_its_multipliers_are_exp_lambda_t():
    # the rigid string with the bilateral contact is linear: the periodic orbit is the linearised
    # periodic response exactly, and Floquet's multipliers of a constant system are e^(lambda T)
    parameters, rpm = {"plates": 2}, 200.0
    pmap = period_map("RigidSDS", parameters)
    orbit = shoot(pmap, rpm, np.zeros(4))
    linear = linear_start("RigidSDS", parameters, rpm)
    assert np.max(np.abs((orbit.state - linear) / pmap.scale(rpm))) < 1e-6
    lowest = modes("RigidSDS", parameters).iloc[0]
    period = 60.0 / rpm
    assert orbit.multiplier == pytest.approx(math.exp(-lowest["zeta"] * lowest["omega"] * period), rel=1e-3)
    assert orbit.stable and orbit.residual < TOLERANCE


def test_an_accepted_orbit_is_a_fixed_point_of_the_revolution():
    pmap = period_map("CompliantSDS", FIGURE_34)
    orbit = shoot(pmap, 240.0, linear_start("CompliantSDS", FIGURE_34, 240.0))
    again = pmap(240.0, orbit.state)
    assert np.max(np.abs((again - orbit.state) / pmap.scale(240.0))) < TOLERANCE


def test_below_its_kinks_the_tools_multiplier_is_the_linearisations():
    # a = 0.05 mm: the stack swings +-0.1 mm about 8.6 mm, far from lift-off and flat; the
    # dominant multiplier is the tool mode's e^(-zeta omega T) (the disc's curvature aside)
    parameters, rpm = {**FIGURE_34, "amplitude": 0.05e-3}, 250.0
    pmap = period_map("CompliantSDS", parameters)
    orbit = shoot(pmap, rpm, linear_start("CompliantSDS", parameters, rpm))
    tool = modes("CompliantSDS", parameters).iloc[0]
    assert orbit.multiplier == pytest.approx(math.exp(-tool["zeta"] * tool["omega"] * 60.0 / rpm), rel=0.01)


@pytest.mark.slow
def test_figure_34s_largest_curve_folds_into_two_stable_orbits(figure34):
    folds = figure34.attrs["folds"]
    assert list(folds["kind"]) == ["fold", "fold"]
    down, up = sorted(folds["rpm"])
    assert BAND[0] < down < up < BAND[1]
    between = (down + up) / 2
    amplitudes = sorted(o.revolution["x_top"].pipe(np.ptp) / 2 for o in stable_orbits(figure34, between))
    assert len(amplitudes) == 2 and amplitudes[1] > 1.5 * amplitudes[0]
    assert not figure34[(figure34["rpm"] > down) & (figure34["rpm"] < up)]["stable"].all()  # the middle branch
    # the upper orbit lifts off every revolution, the lower does not
    upper = figure34[figure34["stable"] & (figure34["rpm"] > down) & (figure34["rpm"] < up)]
    assert upper["lift_off"].any() and (~upper["lift_off"]).any()


@pytest.mark.slow
def test_a_rig_stepped_in_speed_jumps_where_the_continuation_puts_the_folds(figure34):
    # independent of the continuation: each orbit run on from its neighbour's, 2 rpm apart
    down, up = sorted(figure34.attrs["folds"]["rpm"])
    pmap = period_map("CompliantSDS", FIGURE_34)

    def stepped(speeds, start):
        found, state = [], start
        for rpm in speeds:
            orbit = land(pmap, rpm, state)
            found.append(np.ptp(orbit.revolution["x_top"]) / 2)
            state = orbit.state
        return np.array(found)

    speeds = np.arange(math.floor(up) - 4, math.floor(up) + 3, 2.0)  # ..., below the fold, above it
    rising = stepped(speeds, linear_start("CompliantSDS", FIGURE_34, speeds[0]))
    jump = int(np.argmax(np.diff(rising)))
    assert speeds[jump] < up < speeds[jump + 1] and rising[jump + 1] > 1.2 * rising[jump]
    speeds = np.arange(math.ceil(down) + 4, math.ceil(down) - 3, -2.0)
    upper = stable_orbits(figure34, speeds[0])
    falling = stepped(speeds, max(upper, key=lambda o: np.ptp(o.revolution["x_top"])).state)
    jump = int(np.argmin(np.diff(falling)))
    assert speeds[jump + 1] < down < speeds[jump] and falling[jump + 1] < 0.8 * falling[jump]
    up_path, down_path = figure34.attrs["up"], figure34.attrs["down"]
    assert up_path["jump"].sum() == 1 and down_path["jump"].sum() == 1


@pytest.mark.slow
def test_the_reference_ode_holds_both_orbits_with_the_fmus_amplitudes_and_stability(figure34):
    # the independent model: Newton on the reference's own revolution map, from the FMU's orbit
    rpm = float(np.mean(sorted(figure34.attrs["folds"]["rpm"])))
    reference = period_map("CompliantSDS", FIGURE_34, engine="reference")
    for orbit in stable_orbits(figure34, rpm):
        checked = shoot(reference, rpm, orbit.state, matrix=orbit.monodromy)
        amplitude = lambda o: np.ptp(o.revolution["x_top"]) / 2
        # both integrators at their tolerances (RODAS4 1e-8, Radau 1e-9), both orbits accepted at 1e-7 of
        # the rock's amplitude (TOLERANCE): amplitudes to 1e-5
        assert amplitude(checked) == pytest.approx(amplitude(orbit), rel=1e-5)
        assert checked.stable and checked.multiplier == pytest.approx(orbit.multiplier, abs=1e-2)


@pytest.mark.slow
def test_the_co_simulation_started_on_the_upper_orbit_stays_there(figure34):
    # the component FMUs, coupled by the default master: the other engine keeps the orbit too
    rpm = float(np.mean(sorted(figure34.attrs["folds"]["rpm"])))
    upper = max(stable_orbits(figure34, rpm), key=lambda o: np.ptp(o.revolution["x_top"]))
    starts = dict(zip(period_map("CompliantSDS", FIGURE_34).names, upper.state))
    period = 60.0 / rpm
    run = cosimulate("CompliantSDS", stop_time=10 * period, parameters={**FIGURE_34, "rpm": rpm, "ramp": 0.0, **starts})
    last = run[run["time"] >= 9 * period]
    assert np.ptp(last["x_top"]) / 2 == pytest.approx(np.ptp(upper.revolution["x_top"]) / 2, rel=0.01)


def test_without_a_kink_the_response_does_not_fold():
    # the claim the sweeps rely on: at a = 0.5 mm, zeta = 0.15 no orbit touches a kink
    response = frequency_response("CompliantSDS", rpm=(200.0, 400.0), parameters={**FIGURE_34, "amplitude": 0.5e-3})
    assert response.attrs["folds"].empty and response["stable"].all()
    assert not response["lift_off"].any() and not response["flat"].any()


def test_shooting_that_does_not_converge_says_so():
    pmap = period_map("CompliantSDS", FIGURE_34)
    with pytest.raises(NotConverged, match=r"no periodic orbit reached .*\(residual [0-9.]+ of the state.s scale"):
        shoot(pmap, 266.0, 40 * linear_start("CompliantSDS", FIGURE_34, 266.0), max_iterations=1)


@pytest.mark.parametrize("options, message", [
    (dict(rpm=(400.0, 200.0)), r"rpm = \(400, 200\) must be a range 0 < low < high"),
    (dict(rpm=(0.0, 200.0)), r"rpm = \(0, 200\) must be a range 0 < low < high"),
    (dict(rpm=(19000.0, 30000.0)), r"rpm = \(19000, 30000\) must be a range 0 < low < high <= 20000"),
    (dict(rpm=300.0), r"rpm = 300.0 must be a range \(low, high\)"),
    (dict(parameters={"rpm": 300.0}), "rpm is the continuation's parameter"),
    (dict(engine="cvode"), r"engine = 'cvode' is not one of fmu, reference"),
    (dict(parameters={"zeta": -1.0}), r"zeta = -1 is outside the allowed range \[0, 100\]"),
])
def test_bad_input_to_the_response_is_refused_before_any_work(options, message):
    with pytest.raises(ValueError, match=message):
        frequency_response("CompliantSDS", **options)


@pytest.mark.parametrize("max_points", [0, -1, True, 2.5])
def test_the_orbit_budget_is_a_whole_number(max_points):
    with pytest.raises(ValueError, match=r"max_points = .* must be a whole number >= 1"):
        frequency_response("CompliantSDS", max_points=max_points)


def test_a_ctrl_c_stops_a_response_with_an_interrupted_as_every_long_run():
    import os
    import signal
    import threading

    from pvard_cosim.errors import Interrupted

    # Ctrl-C's own handler whatever the test run inherited (a job in the background ignores SIGINT)
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(Interrupted, match=r"frequency_response interrupted after \d+ revolutions"):
            frequency_response("CompliantSDS", rpm=(200.0, 400.0), parameters={"amplitude": 1.4e-3})
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, before)
