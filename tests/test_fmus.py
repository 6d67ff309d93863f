"""Tests of the committed FMUs (pvard_cosim/fmus, built by pvard_cosim.fmu) as importers see them."""

# The committed FMUs, as importers see them: fmpy (validate, simulate, CS and ME), libcosim,
# FMU state, bad parameters, and the physics at rest.

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmu_helpers import COMPONENT_FMUS, FMUS, SYSTEM_FMUS, fmu_path
from pvard_cosim.cli import main
from pvard_cosim.fmu.build import build
from pvard_cosim.models.fmus import ALL
from pvard_cosim.models.systems import SDS_SPRING
from pvard_cosim.modes import periodic_start
from pvard_cosim.physics import LDS_SPRINGS
from pvard_cosim.physics import DrillString, SpringStack, weight_on_bit
from pvard_cosim.physics.rig import OPERATING_PLATES  # the FMUs' default plates
from pvard_cosim.physics.units import G

LOWER_BODY = 10.0  # kg, Table 2
BIT = DrillString.sds().lumped_mass


@pytest.mark.parametrize("name", SYSTEM_FMUS + COMPONENT_FMUS)
def test_fmpy_validates_every_fmu(name):
    assert validate_fmu(str(fmu_path(name))) == []


@pytest.mark.parametrize("name", SYSTEM_FMUS)
def test_fmpy_simulate_command_runs_each_system(name, tmp_path):
    out = tmp_path / "result.csv"
    fmpy = Path(sys.executable).with_name("fmpy")
    done = subprocess.run([str(fmpy), "simulate", str(fmu_path(name)), "--output-file", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    header, *rows = out.read_text().splitlines()
    assert "x_top" in header and "F_bit" in header
    assert len(rows) > 100


# CS (our RODAS4 at rtol 1e-9) against ME (fmpy's CVODE at rtol 1e-8). The bit force is the
# formation's stiffness times the bit's position (1.2e9 N/m): CVODE's 1e-9 m at rtol 1e-6 would be
# 1 N, 2 % of the rigid string's 50 N swing; at 1e-8 both outputs agree to 1e-3 of their range.
@pytest.mark.parametrize("name", SYSTEM_FMUS)
def test_co_simulation_and_model_exchange_agree(name):
    tolerance = {"x_top": 1e-3, "F_bit": 1e-3}
    common = dict(stop_time=1.0, output_interval=1e-3, output=list(tolerance))
    cs = simulate_fmu(str(fmu_path(name)), fmi_type="CoSimulation", start_values={"rtol": 1e-9, "atol": 1e-9}, **common)
    me = simulate_fmu(str(fmu_path(name)), fmi_type="ModelExchange", relative_tolerance=1e-8, **common)
    for output, relative in tolerance.items():
        on_cs_grid = np.interp(cs["time"], me["time"], me[output])  # ME adds rows at events
        assert np.max(np.abs(cs[output] - on_cs_grid)) <= relative * np.ptp(cs[output]), output


def static_run(name, **parameters):
    return simulate_fmu(str(fmu_path(name)), stop_time=0.5, output_interval=1e-3, start_values={"amplitude": 0.0, **parameters},
                        output=["x_top", "delta_stack", "F_bit"])


@pytest.mark.parametrize("I, J, plates", [(20, 1, 2), (10, 2, 5), (25, 2, 0)])
def test_sds_starts_at_the_static_compression_and_stays_there(I, J, plates):
    result = static_run("CompliantSDS", I=I, J=J, plates=plates)
    load = weight_on_bit(plates)
    expected = SpringStack(SDS_SPRING, I, J).static_deflection(load)
    assert result["delta_stack"][0] == pytest.approx(expected, rel=1e-9)
    # no drop transient: at rest the stack and the top mass do not move
    assert np.max(np.abs(result["delta_stack"] - expected)) <= 1e-12
    assert np.max(np.abs(result["x_top"])) <= 1e-12
    assert result["F_bit"][-1] == pytest.approx(load + (LOWER_BODY + BIT) * G, rel=1e-9)


@pytest.mark.parametrize("number, series", [(1, 20), (2, 20), (3, 20), (4, 15)])
def test_lds_starts_at_the_static_compression_of_its_table_6_spring(number, series):
    # spring #4 fits the 5 in of stack space 15 high in pairs
    wob = 5e3
    result = static_run("CompliantLDS", spring=number, I=series, wob=wob)
    expected = SpringStack(LDS_SPRINGS[number - 1], series, 2).static_deflection(wob)
    assert result["delta_stack"][0] == pytest.approx(expected, rel=1e-9)
    assert np.max(np.abs(result["x_top"])) <= 1e-12


def test_restoring_a_saved_state_reproduces_the_trajectory_exactly(instance):
    fmu = instance("CompliantSDS")
    fmu.initialize(amplitude=2e-3)
    step, t = 1e-3, 0.0
    for _ in range(300):
        fmu.fmu.doStep(t, step)
        t += step
    saved = fmu.fmu.getFMUstate()
    serialized = fmu.fmu.serializeFMUstate(saved)

    def run():
        values = []
        for k in range(200):
            fmu.fmu.doStep(t + k * step, step)
            values.append(fmu.get("x_top", "delta_stack", "F_bit"))
        return np.array(values)

    first = run()
    fmu.fmu.setFMUstate(saved)
    again = run()
    fmu.fmu.setFMUstate(fmu.fmu.deSerializeFMUstate(serialized))
    from_bytes = run()
    assert np.array_equal(first, again) and np.array_equal(first, from_bytes)
    fmu.fmu.freeFMUstate(saved)


# Each component FMU under constant inputs, stepped by libcosim (a C++ master) and by fmpy:
# the same code with the same steps must give the same outputs.
COMPONENT_INPUTS = {
    "TopDrive": {"flange_b.f": -weight_on_bit(OPERATING_PLATES) - 50.0},
    "PVARDTool": {"flange_a.v": -0.01, "flange_b.v": 0.02},
    "DrillString": {"flange_a.f": 1200.0, "flange_b.v": 0.005},
    "BitRock": {"flange.f": 0.0},
}


@pytest.mark.parametrize("name", COMPONENT_FMUS)
def test_libcosim_steps_each_component_like_fmpy(name, instance):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    inputs, steps, step = COMPONENT_INPUTS[name], 100, 1e-3
    fmu = instance(name)
    outputs = [v.name for v in fmu.description.modelVariables if v.causality == "output"]
    fmu.initialize(**inputs)
    for k in range(steps):
        fmu.fmu.doStep(k * step, step)
    expected = fmu.get(*outputs)

    execution = CosimExecution.from_step_size(step_size=int(step * 1e9))
    index = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(fmu_path(name)), instance_name=name))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    override = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=override)
    for input_name, value in inputs.items():
        assert execution.real_initial_value(index, fmu.vr[input_name], value)
    assert execution.step(step_count=steps)
    got = observer.last_real_values(slave_index=index, variable_references=[fmu.vr[o] for o in outputs])
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


def test_top_drive_accelerates_by_newtons_law(instance):
    fmu = instance("TopDrive")
    push = 50.0  # N beyond the static weight, upwards
    fmu.initialize(**{"flange_b.f": -weight_on_bit(OPERATING_PLATES) - push})
    for k in range(100):
        fmu.fmu.doStep(k * 1e-3, 1e-3)
    (v,) = fmu.get("flange_b.v")
    assert v == pytest.approx(-push / (weight_on_bit(OPERATING_PLATES) / G) * 0.1, rel=1e-9)


@pytest.mark.parametrize("name, values, message", [
    ("CompliantSDS", {"I": 0}, 'variable "I" = 0 is outside the allowed range [1, inf]'),
    ("CompliantSDS", {"plates": -1}, 'variable "plates" = -1 is outside the allowed range [0, inf]'),
    ("CompliantSDS", {"zeta": -0.1}, 'variable "zeta" = -0.1 is outside the allowed range [0, 100]'),
    ("CompliantSDS", {"mu_e": 1.5}, 'variable "mu_e" = 1.5 is outside the allowed range [0, 1]'),
    ("CompliantLDS", {"wob": 2e5}, 'variable "wob" = 200000 is outside the allowed range [0, 100000]'),
    ("CompliantLDS", {"spring": 5}, 'variable "spring" = 5 is outside the allowed range [1, 4]'),
])
def test_bad_parameters_are_refused_with_the_variable_named(name, values, message, instance):
    fmu = instance(name)
    fmu.fmu.setupExperiment(startTime=0.0)
    with pytest.raises(FMICallException):
        fmu.set(**values)
    assert any(message in m for m in fmu.messages), fmu.messages


def test_a_zero_mass_is_refused_at_initialisation(instance):
    fmu = instance("CompliantSDS")
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set(**{"drill.lower.m": 0.0})
    with pytest.raises(FMICallException):
        fmu.fmu.exitInitializationMode()
    assert any('"drill.lower.m" = 0 is outside the allowed range (0, inf]' in m for m in fmu.messages), fmu.messages


@pytest.mark.parametrize("name", ["CompliantLDS", "LDSPVARDTool"])
def test_an_lds_stack_longer_than_the_tool_is_refused_at_initialisation(name, instance):
    # Table 6 spring #4, I = 20 x J = 2: 20 (0.035 + 2 x 0.142) in = 0.162 m > the 5 in = 0.127 m
    fmu = instance(name)
    fmu.fmu.setupExperiment(startTime=0.0)
    fmu.fmu.enterInitializationMode()
    fmu.set(spring=4)
    with pytest.raises(FMICallException):
        fmu.fmu.exitInitializationMode()
    assert any("the stack of I = 20 x J = 2 springs is 0.162052 m long; the LDS tool holds 0.127 m (5 in)" in m
               for m in fmu.messages), fmu.messages


def test_the_component_fmus_open_the_bit_rock_contact_like_the_reference():
    # the rigid string near its resonance pulls the bit with a bilateral formation; with
    # contact = 1 the bit leaves the rock: co-simulated and reference agree on the motion
    from pvard_cosim import cosimulate, reference

    point = {"rpm": 10000.0, "contact": 1}
    ref = reference.solve("RigidSDS", stop_time=0.1, parameters=point, output_interval=5e-5)
    run = cosimulate("RigidSDS", stop_time=0.1, parameters=point, step=5e-5)
    assert run["F_bit"].min() >= -1e-6 * run["F_bit"].max() and (run["F_bit"] <= 1e-6 * run["F_bit"].max()).any()
    late = ref["time"] >= 0.05
    assert np.ptp(run.loc[late, "x_top"]) == pytest.approx(np.ptp(ref.loc[late, "x_top"]), rel=0.01)


def test_the_tools_rubbers_push_only_while_the_stack_is_compressed(instance):
    # the rings lie loose between the plates the discs press: lifted off 0.1 mm and parting,
    # the PVARDTool FMU carries nothing; pressed at rest and parting, the stack's load less b v
    # (the reference's law, tests/test_reference.py)
    from pvard_cosim.lumped import make

    model = make("CompliantSDS", {})  # the FMU's defaults: I = 20, J = 1, no plates, zeta = 0.15
    moving = {"flange_a.v": -0.01, "flange_b.v": 0.02}  # the plates part at 0.03 m/s
    for offset, expected in ((model.delta0 + 1e-4, 0.0),
                             (0.0, float(model.stack.load(model.delta0, -1.0)) + model.b * -0.03)):
        fmu = instance("PVARDTool")
        fmu.initialize(s_rel_offset=offset, sprung_mass=model.m_top, **moving)  # the system binds the top mass
        (force,) = fmu.get("flange_b.f")
        assert abs(force) == pytest.approx(abs(expected), rel=1e-12, abs=1e-12), offset


def test_two_builds_give_identical_archives(tmp_path):
    first = build(ALL["CompliantSDS"], tmp_path / "a", cross=False).read_bytes()
    second = build(ALL["CompliantSDS"], tmp_path / "b", cross=False).read_bytes()
    assert first == second


@pytest.mark.slow
def test_build_check_passes_on_the_committed_fmus_and_catches_a_stale_one(tmp_path, capsys):
    assert main(["build", "--check", "--out", str(FMUS)]) == 0
    stale = tmp_path / "fmus"
    shutil.copytree(FMUS, stale)
    with zipfile.ZipFile(FMUS / "BitRock.fmu") as original, zipfile.ZipFile(stale / "BitRock.fmu", "w") as edited:
        for item in original.infolist():
            data = original.read(item)
            edited.writestr(item, data.replace(b"rotary speed", b"spin") if item.filename == "modelDescription.xml" else data)
    with pytest.raises(SystemExit, match="1 stale file"):
        main(["build", "--check", "--out", str(stale)])
    assert "BitRock.fmu: differs in modelDescription.xml" in capsys.readouterr().err
    shutil.copy(FMUS / "BitRock.fmu", stale / "BitRock.fmu")
    coupling = stale / "CompliantSDS.json"
    coupling.write_text(coupling.read_text().replace('"sign": -1.0', '"sign": 1.0', 1))
    with pytest.raises(SystemExit, match="1 stale file"):
        main(["build", "--check", "--out", str(stale)])
    assert "CompliantSDS.json: differs from the system's model" in capsys.readouterr().err


def test_regularised_friction_traces_the_chapter_5_hysteresis_loop():
    """In steady vibration the stack's force-compression loop encloses the energy friction takes
    per cycle: the area of the quasi-static loop of the physics library over the same swing.
    Without friction the loop closes (what is left of the start, on the linearised periodic
    response, is < 5 % here)."""
    start = periodic_start("CompliantSDS", {"rpm": 300.0})

    def last_cycle(mu):
        result = simulate_fmu(str(fmu_path("CompliantSDS")), stop_time=6.0, output_interval=2e-4,
                              start_values={"mu_e": mu, "rpm": 300.0, "ramp": 0.0, **start},  # on the orbit: no ramp
                              output=["delta_stack", "pvard.stack.f"])
        cycle = result["time"] >= 6.0 - 60 / 300  # the last revolution
        return result["delta_stack"][cycle], -result["pvard.stack.f"][cycle]

    delta, load = last_cycle(0.1)
    area = np.trapezoid(load, delta)
    stack = SpringStack(SDS_SPRING, 20, 1, mu_edge=0.1)
    swing = np.linspace(delta.min(), delta.max(), 400)
    quasi_static = np.trapezoid(stack.load(swing, +1) - stack.load(swing, -1), swing)
    assert area == pytest.approx(quasi_static, rel=0.02)
    delta, load = last_cycle(0.0)
    assert abs(np.trapezoid(load, delta)) < 0.05 * area


def test_a_step_below_the_clocks_resolution_is_taken(tmp_path):
    # doStep(0, 5e-324) failed: the implicit step's 1/h overflowed; an Euler step is exact there
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = os.path.join(os.path.dirname(__file__), "..", "pvard_cosim", "fmus", "CompliantSDS.fmu")
    description = read_model_description(path)
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(path, str(tmp_path)), instanceName="tiny",
                    modelIdentifier=description.coSimulation.modelIdentifier)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 5e-324)  # fmpy raises on fmi2Error
    fmu.doStep(5e-324, 1e-3)
    fmu.terminate()
    fmu.freeInstance()
