"""The independent reference ODE: physics at rest, agreement with the FMUs, refusals."""

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_helpers import fmu_path
from pvard_cosim import reference
from pvard_cosim.physics import DrillString, SpringStack, spring, weight_on_bit
from pvard_cosim.physics.units import G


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


def test_defaults_are_the_fmus_defaults():
    from fmpy import read_model_description

    for system, defaults in reference.DEFAULTS.items():
        starts = {v.name: float(v.start) for v in read_model_description(str(fmu_path(system))).modelVariables
                  if v.causality == "parameter" and v.start is not None}
        assert {name: starts[name] for name in defaults} == pytest.approx(defaults), system


@pytest.mark.parametrize("parameters, message", [
    ({"speed": 100.0}, "CompliantSDS has no parameter speed"),
    ({"I": 0}, r"series \(I\) = 0 must be a whole number >= 1"),
    ({"zeta": -1.0}, r"zeta = -1 is outside the allowed range \[0, inf\]"),
    ({"rpm": -5.0}, r"rpm = -5 is outside the allowed range \[0, inf\]"),
])
def test_bad_parameters_are_refused_before_any_work(parameters, message):
    with pytest.raises(ValueError, match=message):
        reference.solve("CompliantSDS", stop_time=1.0, parameters=parameters)


def test_the_reference_ends_at_the_first_check_its_until_accepts():
    ref = reference.solve("CompliantSDS", stop_time=1.0, every=0.02, until=lambda frame: frame["time"].iloc[-1] >= 0.05)
    assert ref["time"].iloc[-1] == pytest.approx(0.06)
