"""Tests of the committed FMUs as another tool meets them first: ME defaults, old hosts, structure."""

# What another tool meets first: Model Exchange with the importer's own defaults, binaries that
# load on old Linux hosts, a model structure with the real initial dependencies.

import re
import shutil
import subprocess
import zipfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from fmu_helpers import COMPONENT_FMUS, SYSTEM_FMUS, fmu_path


def amplitude(result, last=0.6):
    tail = result["time"] >= result["time"][-1] - last  # three revolutions at the default 300 rpm
    return np.ptp(result["x_top"][tail]) / 2


@pytest.mark.parametrize("name", SYSTEM_FMUS)
def test_model_exchange_runs_with_fmpys_defaults_and_agrees_with_co_simulation(name):
    # no options: fmpy's CVODE, the DefaultExperiment's tolerance, 500 output points. The rock's
    # motion starts from rest (ramp, one revolution), so no 13 kHz ring has to be resolved.
    co = simulate_fmu(str(fmu_path(name)), fmi_type="CoSimulation", output=["x_top"])
    me = simulate_fmu(str(fmu_path(name)), fmi_type="ModelExchange", output=["x_top"])
    assert me["time"][-1] == pytest.approx(float(read_model_description(str(fmu_path(name))).defaultExperiment.stopTime))
    # within 1 % of the amplitude, of which up to 0.55 % is fmpy's sampling (30 points a revolution)
    assert amplitude(me) == pytest.approx(amplitude(co), rel=1e-2)


@pytest.mark.parametrize("rtol", [1e-6, 1e-7, 1e-8])
@pytest.mark.parametrize("name", SYSTEM_FMUS)
def test_model_exchange_runs_at_tight_tolerances(name, rtol):
    co = simulate_fmu(str(fmu_path(name)), fmi_type="CoSimulation", output=["x_top"], output_interval=1e-3)
    me = simulate_fmu(str(fmu_path(name)), fmi_type="ModelExchange", relative_tolerance=rtol, output=["x_top"],
                      output_interval=1e-3)
    assert amplitude(me) == pytest.approx(amplitude(co), rel=1e-3)


@pytest.mark.parametrize("name", SYSTEM_FMUS)
def test_the_impulsive_start_is_one_parameter_away_and_the_ramp_shortens_nothing_else(name):
    """ramp = 0 is the study's start; after the ramp the rock moves as a sin(omega t) exactly."""
    options = dict(fmi_type="CoSimulation", output=["x_top", "F_bit"], output_interval=1e-3)  # 5 s
    ramped = simulate_fmu(str(fmu_path(name)), **options)
    impulsive = simulate_fmu(str(fmu_path(name)), start_values={"ramp": 0.0}, **options)
    # the same steady state once both starts have died out (amplitudes of the last 0.6 s)
    assert amplitude(ramped) == pytest.approx(amplitude(impulsive), rel=2e-3)
    # and the ramped start rings less: its largest bit-force excursion is no larger
    assert np.ptp(ramped["F_bit"]) <= np.ptp(impulsive["F_bit"]) * 1.0001


def glibc_versions(library):
    symbols = subprocess.run(["objdump", "-T", str(library)], capture_output=True, text=True, check=True).stdout
    return {tuple(map(int, v.split("."))) for v in re.findall(r"GLIBC_(\d+(?:\.\d+)+)", symbols)}


@pytest.mark.skipif(shutil.which("objdump") is None, reason="objdump (binutils) reads the symbol versions")
@pytest.mark.parametrize("name", SYSTEM_FMUS + COMPONENT_FMUS)
def test_the_linux_binaries_need_no_glibc_newer_than_2_17(name, tmp_path):
    with zipfile.ZipFile(fmu_path(name)) as archive:
        archive.extract(f"binaries/linux64/{name}.so", tmp_path)
    versions = glibc_versions(tmp_path / "binaries" / "linux64" / f"{name}.so")
    assert versions and max(versions) <= (2, 17), sorted(versions)  # RHEL 7, manylinux2014


def test_initial_unknowns_carry_their_real_dependencies():
    root = ET.fromstring(zipfile.ZipFile(fmu_path("DrillString")).read("modelDescription.xml"))
    variables = root.find("ModelVariables").findall("ScalarVariable")
    name = {str(i): v.get("name") for i, v in enumerate(variables, 1)}
    unknowns = {name[u.get("index")]: {name[d] for d in u.get("dependencies").split()}
                for u in root.find("ModelStructure").find("InitialUnknowns")}
    assert all(u.get("dependencies") is not None for u in root.find("ModelStructure").find("InitialUnknowns"))
    # the force on the rock at t = 0: the static load through the formation and the rock's own
    # velocity; not the force from above (an absent list would make it depend on every input)
    inputs = {v.get("name") for v in variables if v.get("causality") == "input"}
    assert unknowns["flange_b.f"] & inputs == {"flange_b.v"}
    assert {"static_load", "formation.c", "bit.m", "bit.s_start"} <= unknowns["flange_b.f"]
    # a damping follows its spring and the mass it damps (a constant damping ratio)
    assert unknowns["formation.d"] == {"formation.c", "bit.m"} and unknowns["string.d"] == {"string.c", "lower.m"}
    # the top's velocity is its start value; a start position depends on its start parameter only
    assert unknowns["flange_a.v"] == {"lower.v_start"} and unknowns["lower.s"] == {"lower.s_start"}


@pytest.mark.parametrize("name", ["TopDrive", "CompliantSDS"])
def test_a_vanishing_last_step_advances_time(name, instance):
    # a master that accumulates time (t += h) ends ~1e-17 s short of the stop time; the step
    # that closes the gap is below the clock's resolution, and must still be taken
    cs, other = instance(name), instance(name)
    for fmu in (cs, other):
        fmu.initialize()
    t, h = 0.0, 1e-4
    for k in range(100):
        cs.fmu.doStep(t, h)
        other.fmu.doStep(k * h, h)
        t += h
    assert 0 < 0.01 - t < 1e-15
    cs.fmu.doStep(t, 0.01 - t)  # raised "the step size became too small" before
    outputs = [v.name for v in cs.description.modelVariables if v.causality == "output"]
    np.testing.assert_allclose(cs.get(*outputs), other.get(*outputs), rtol=1e-12, atol=1e-15)


def test_setting_a_stiffness_keeps_its_damping_ratio(instance):
    # d = 2 zeta sqrt(c m): four times the stiffness, twice the damping
    soft, stiff = instance("DrillString"), instance("DrillString")
    soft.initialize()
    c = soft.get("string.c")[0]
    stiff.initialize(**{"string.c": 4 * c, "formation.c": 4 * soft.get("formation.c")[0]})
    for name in ("string.d", "formation.d"):
        assert stiff.get(name)[0] == pytest.approx(2 * soft.get(name)[0], rel=1e-12)
