"""Tests of pvard_cosim.reference, the independent reference ODE: physics at rest, agreement with the FMUs, refusals."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_helpers import fmu_path
from pvard_cosim import reference
from pvard_cosim.modes import modes
from pvard_cosim.physics import DrillString, SpringStack, formation_stiffness, spring, weight_on_bit
from pvard_cosim.physics.rig import OPERATING_PLATES  # the FMUs' default plates
from pvard_cosim.physics.units import G
from pvard_cosim.lumped import make


def test_at_rest_the_reference_stays_at_the_static_equilibrium():
    result = reference.solve("CompliantSDS", stop_time=0.2, parameters={"amplitude": 0.0, "plates": 4})
    load = weight_on_bit(4)
    assert np.max(np.abs(result["x_top"])) <= 1e-12  # round-off of the static force balance
    np.testing.assert_allclose(result["delta_stack"], SpringStack(spring("SDS"), 20, 1).static_deflection(load), rtol=1e-12)
    np.testing.assert_allclose(result["F_bit"], load + (10.0 + DrillString.sds().lumped_mass) * G, rtol=1e-12)


@pytest.mark.parametrize("system", ["RigidSDS", "CompliantSDS", "CompliantLDS"])
def test_the_system_fmus_reproduce_the_independent_reference(system):
    # two formulations (positions of the bodies here, element deflections in the FMUs) and two
    # integrators (Radau at 1e-9 here, RODAS4 at 1e-9 there): the top displacement agrees to
    # 1e-6 of its range, the bit force (with the string's 13 kHz ringing) to 1e-4
    ref = reference.solve(system, stop_time=0.5)
    fmu = simulate_fmu(str(fmu_path(system)), stop_time=0.5, output_interval=1e-3, start_values={"rtol": 1e-9, "atol": 1e-9},
                       output=["x_top", "F_bit"])
    for output, tolerance in (("x_top", 1e-6), ("F_bit", 1e-4)):
        assert np.max(np.abs(ref[output].to_numpy() - fmu[output])) <= tolerance * np.ptp(fmu[output]), output


@pytest.mark.parametrize("parameters, message", [
    ({"speed": 100.0}, "CompliantSDS has no parameter 'speed'"),
    ({"I": 0}, r"I = 0 is outside the allowed range \[1, 2147483647\]"),
    ({"zeta": -1.0}, r"zeta = -1 is outside the allowed range \[0, 100\]"),
    ({"rpm": -5.0}, r"rpm = -5 is outside the allowed range \[0, 20000\]"),
])
def test_bad_parameters_are_refused_before_any_work(parameters, message):
    with pytest.raises(ValueError, match=message):
        reference.solve("CompliantSDS", stop_time=1.0, parameters=parameters)


def test_the_reference_ends_at_the_first_check_its_until_accepts():
    ref = reference.solve("CompliantSDS", stop_time=1.0, every=0.02, until=lambda columns: columns["time"][-1] >= 0.05)
    assert ref["time"].iloc[-1] == pytest.approx(0.06)


def test_the_rigid_strings_damping_ratio_is_its_top_mass_modes():
    # the string's 0.01 is a modal ratio, referred to the top mass that vibrates on it; in series
    # with the stiffer formation the mode keeps (k_f / (k_s + k_f))^1.5 of it (the string's share
    # of the compliance, to the power 3/2), plus what the formation's parasitic damper adds
    string = DrillString.sds()
    k_s, k_f = string.stiffness, formation_stiffness()
    lowest = modes("RigidSDS").iloc[0]
    assert lowest["zeta"] == pytest.approx(0.01 * (k_f / (k_s + k_f)) ** 1.5, rel=0.05)
    assert lowest["omega"] == pytest.approx(np.sqrt(k_s * k_f / (k_s + k_f) / (weight_on_bit(OPERATING_PLATES) / G)), rel=0.01)


def test_a_unilateral_contact_lets_the_bit_leave_the_rock_where_the_spring_would_pull_it():
    # the rigid string near its resonance: the bilateral formation pulls the bit with hundreds of kN
    point = {"rpm": 10000.0, "contact": 0}
    bilateral = reference.solve("RigidSDS", stop_time=0.2, parameters=point, output_interval=5e-5)
    unilateral = reference.solve("RigidSDS", stop_time=0.2, parameters={**point, "contact": 1}, output_interval=5e-5)
    assert bilateral["F_bit"].min() < -1e5
    assert unilateral["F_bit"].min() == 0.0 and (unilateral["F_bit"] == 0.0).any()  # in the air, no force
    assert unilateral.attrs["events"] > 0  # each lift-off and landing located


def test_the_rubbers_carry_nothing_once_the_stack_has_lifted_off():
    # started with the plates parted (the stack 0.1 mm beyond free) and moving apart: no force
    model = make("CompliantSDS", {"drill.lower.s_start": 0.0})
    parted = np.zeros(6)
    parted[1] = model.delta0 + 1e-4   # the lower body 0.1 mm further down than the stack's length
    parted[4] = 0.05                  # and moving away
    tool, _, _ = model.forces(0.0, parted)
    assert tool == 0.0
    pressed = parted.copy()
    pressed[1] = 0.0
    tool, _, _ = model.forces(0.0, pressed)
    assert tool == pytest.approx(float(model.stack.load(model.delta0, -1.0)) + model.b * (0 - 0.05))


def test_an_lds_stack_longer_than_the_tool_is_refused_with_its_length():
    # Table 6 spring #4 in I = 20 x J = 2: 20 (0.035 + 2 x 0.142) in = 6.38 in > 5 in
    with pytest.raises(ValueError, match=r"I = 20 x J = 2 Table 6 springs #4 is 6\.38 in long; the LDS tool holds 5 in"):
        reference.solve("CompliantLDS", stop_time=0.1, parameters={"spring": 4})
    reference.solve("CompliantLDS", stop_time=0.01, parameters={"spring": 4, "I": 15})  # 4.79 in fits


def test_friction_leaves_the_tool_mode_in_the_linearisation():
    # the friction sign's regularisation would be a steep viscous term at rest: left out, the
    # modes with friction are those of the stick-free (frictionless) stack
    frictionless, rubbing = (modes("CompliantSDS", {"mu_e": mu, "mu_s": mu}).iloc[0] for mu in (0.0, 0.3))
    assert rubbing["rpm"] == pytest.approx(frictionless["rpm"]) and rubbing["zeta"] == pytest.approx(frictionless["zeta"])


@pytest.mark.parametrize("rtol", [math.nan, 0, -1, "1e-9", 1.0, 1e-20])
def test_the_reference_tolerance_must_keep_it_a_reference(rtol):
    with pytest.raises(ValueError, match=r"rtol = .* must be a number in \[1e-13, 1e-06\]"):
        reference.solve("CompliantSDS", stop_time=0.01, rtol=rtol)
