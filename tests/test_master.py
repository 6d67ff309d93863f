"""Tests of pvard_cosim.master, the co-simulation masters: the coupling, the start, accuracy, refusals, SSP export."""

# The coupling derived from the model, consistent start, convergence to the reference, divergence
# reported, SSP export run by libcosim; the extreme physics of a run: the default step follows the
# excitation, a rock that tears the tool apart, the energy balance of a tiny amplitude.

import dataclasses
import warnings
import zipfile

import numpy as np
import pandas as pd
import pytest
from fmpy import simulate_fmu

from fmu_helpers import fmu_path
from pvard_cosim import cosimulate, reference, sweep, validation
from pvard_cosim.errors import Interrupted
from pvard_cosim.support.archives import check_members
from pvard_cosim.support.files import GrowingCSV
from pvard_cosim.master import Diverged, export_ssp, master_class, plan, simulate_system_fmu
from pvard_cosim.master.instances import FMUError
from pvard_cosim.validation import CASES, amplitude


def test_the_coupling_comes_from_the_connections_and_the_causality():
    links = {(l.source, l.output, l.target, l.input, l.sign) for l in plan("CompliantSDS").links}
    assert links == {
        ("top", "flange_b.v", "pvard", "flange_a.v", 1.0), ("pvard", "flange_a.f", "top", "flange_b.f", -1.0),
        ("drill", "flange_a.v", "pvard", "flange_b.v", 1.0), ("pvard", "flange_b.f", "drill", "flange_a.f", -1.0),
        ("rock", "flange.v", "drill", "flange_b.v", 1.0), ("drill", "flange_b.f", "rock", "flange.f", -1.0),
    }


def test_component_parameters_follow_the_system_bindings():
    parameters = plan("CompliantSDS", {"plates": 5, "I": 12}).parameters
    weight = 831.3 + 5 * 148.7
    assert parameters["top"]["plates"] == 5
    assert parameters["pvard"]["I"] == 12 and parameters["pvard"]["static_load"] == pytest.approx(weight)
    assert parameters["drill"]["static_load"] == pytest.approx(weight)


def test_a_start_off_equilibrium_deflects_the_stack_between_the_bodies_in_other_fmus():
    # the stack joins the top (TopDrive FMU) and the lower body (DrillString FMU): its start
    # elongation is bound to theirs, so the component FMUs start where the system FMU starts
    parameters = plan("CompliantSDS", {"top.s_start": 1e-3, "drill.lower.s_start": 3e-4}).parameters
    assert parameters["top"]["s_start"] == 1e-3 and parameters["drill"]["lower.s_start"] == 3e-4
    assert parameters["pvard"]["s_rel_offset"] == pytest.approx(3e-4 - 1e-3)


def test_co_simulation_starts_where_the_system_fmu_starts():
    first = cosimulate("CompliantSDS", master="jacobi", step=1e-3, stop_time=1e-3).iloc[0]
    monolithic = simulate_fmu(str(fmu_path("CompliantSDS")), stop_time=1e-3, output=["x_top", "delta_stack", "F_bit"])
    for name in ("x_top", "delta_stack", "F_bit"):
        assert first[name] == pytest.approx(monolithic[name][0], rel=1e-12, abs=1e-15)


@pytest.fixture(scope="module")
def compliant_reference():
    return reference.solve("CompliantSDS", stop_time=1.0)


def error(run, ref, output="x_top"):
    return np.max(np.abs(np.interp(ref["time"], run["time"], run[output]) - ref[output])) / np.ptp(ref[output])


@pytest.mark.parametrize("master", ["jacobi", "gauss-seidel"])
def test_fixed_step_masters_converge_at_first_order(master, compliant_reference):
    # inputs held over a step: the coupling error is O(H); halving H must about halve it
    coarse, fine = (error(cosimulate("CompliantSDS", master=master, step=h, stop_time=1.0), compliant_reference)
                    for h in (4e-4, 2e-4))
    order = np.log2(coarse / fine)
    assert 0.8 <= order <= 1.3


# the validation cases that co-simulate and integrate the reference for seconds at lift-off or a flat stack
SLOW_CASES = ("flat stack", "lift-off (Figure 33)", "lift-off (Figure 34)", "bistable, lower orbit",
              "bistable, upper orbit")


@pytest.mark.parametrize("case", [pytest.param(case, marks=pytest.mark.slow) if case.name in SLOW_CASES else case
                                  for case in CASES], ids=lambda case: case.name)
def test_the_default_master_meets_the_validation_target_of_every_case(case):
    # the default path is the product: no master, no step, no tolerance given
    parameters = case.run_parameters()  # the case's, on its periodic orbit where it starts on one
    ref = reference.solve(case.system, stop_time=case.stop_time, parameters=parameters)
    run = cosimulate(case.system, stop_time=case.stop_time, parameters=parameters)
    since = case.stop_time - min(1.0, case.stop_time / 3)
    assert abs(amplitude(run, since) / amplitude(ref, since) - 1) <= case.target


def test_the_interface_jacobian_master_costs_at_most_three_fmu_steps_per_macro_step(compliant_reference):
    # the cost target: a predictor pass and mostly one Newton correction, Jacobians
    # measured rarely; the rock (a source) steps once per macro step
    run = cosimulate("CompliantSDS", stop_time=1.0)
    counters = run.attrs["master"]
    assert sum(counters["do_steps"].values()) <= 3 * len(counters["do_steps"]) * counters["steps"]
    assert counters["do_steps"]["rock"] == counters["steps"]
    assert error(run, compliant_reference) < 1e-3


FLAT = {"plates": 2, "rpm": 200.0, "amplitude": 2e-3}  # the stack goes flat at the crests


@pytest.fixture(scope="module")
def flat_reference():
    ref = reference.solve("CompliantSDS", stop_time=1.2, parameters=FLAT)
    assert ref["delta_stack"].max() > 24.38e-3  # the stack does go flat (I h = 20 x 1.219 mm)
    return ref


def test_at_a_flat_stack_the_default_master_halves_the_steps_that_do_not_converge(flat_reference):
    run = cosimulate("CompliantSDS", stop_time=1.2, parameters=FLAT)
    counters = run.attrs["master"]
    assert counters["rejected"] > 0 and counters["jacobians"] > 1  # rolled back, Jacobians refreshed
    assert error(run, flat_reference) < 0.02


def test_a_coupling_that_creates_energy_no_source_explains_is_refused():
    # Jacobi at 1 ms through the flat stack: the explicit exchange pumps energy into the stiff
    # contact; the run is refused instead of returning metres of motion
    with pytest.raises(Diverged, match=r"diverged between t = [\d.]+ and [\d.]+ s: the coupling's energy residual is "
                                       r"[\d.e+]+ J \([\d.e+]+ J on the interface \w+\.flange_\w <-> \w+\.flange_\w\), "
                                       r"[\d.]+ times the [\d.e+]+ J the sources exchanged"):
        cosimulate("CompliantSDS", master="jacobi", step=1e-3, stop_time=3.0, parameters=FLAT)


@pytest.mark.parametrize("parameters, within", [
    ({"plates": 2, "rpm": 200.0}, 0.01),                                                   # was 6.7 % off
    ({"I": 20, "J": 1, "plates": 0, "zeta": 0.15, "amplitude": 0.5e-3, "rpm": 296.0}, 0.01),  # was 16 % off
    pytest.param(FLAT, 0.02, marks=pytest.mark.slow),                                      # was refused
], ids=["defaults", "near lift-off", "flat stack"])
def test_gauss_seidel_holds_what_is_known_at_its_new_value(parameters, within):
    # each FMU after the first takes its already-stepped sources' outputs at t + h, held over the
    # step (the semi-implicit Euler of the coupling, which keeps an oscillation's energy);
    # ramping to them from their value at t, against the later FMUs' values held at t, made the
    # loop gain or lose amplitude every period. The validation's 1 % target, 2 % at the flat stack.
    stop = 3.0
    reference_run = reference.solve("CompliantSDS", stop_time=stop, parameters=parameters)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the energy residual still warns: it is conservative for this scheme
        run = cosimulate("CompliantSDS", master="gauss-seidel", step=1e-3, stop_time=stop, parameters=parameters)
    late = lambda frame: np.ptp(frame.loc[frame["time"] >= stop - 1.0, "x_top"]) / 2
    assert late(run) == pytest.approx(late(reference_run), rel=within)


def test_a_blow_up_raises_with_the_time_and_the_interface():
    # Jacobi at 2 ms through the flat stack: metres of motion, refused
    with pytest.raises(Diverged, match=r"diverged (at t = [\d.]+ s|between t = [\d.]+ and [\d.]+ s)\b.* on the "
                                       r"interface \w+\.flange_\w <-> \w+\.flange"):
        cosimulate("CompliantSDS", master="jacobi", step=2e-3, stop_time=3.0, parameters=FLAT)


def test_an_fmu_that_refuses_a_value_says_so_in_its_own_words():
    # cosimulate refuses it first (the shared check); a master given the plan directly meets the
    # FMU's own refusal: the lower body's mass is the DrillString FMU's, and its message is reported
    with pytest.raises(ValueError, match=r"drill\.lower\.m = 0 is outside the allowed range \(0, inf\)"):
        cosimulate("CompliantSDS", stop_time=0.1, parameters={"drill.lower.m": 0.0})
    with pytest.raises(FMUError, match=r'DrillString: \w+ failed: .*"lower\.m" = 0 is outside the allowed range'):
        master_class("ijcsa")(plan("CompliantSDS", {"drill.lower.m": 0.0}), None, None, None, None).run(0.1)


@pytest.mark.parametrize("options, message", [
    ({"master": "euler"}, "master 'euler' is not one of ijcsa, jacobi, gauss-seidel"),
    ({"master": "iterative"}, "master 'iterative' was replaced by 'ijcsa'"),
    ({"step": 0.0}, "step = 0.0 must be a finite time > 0 s"),
    ({"step": 1e-3, "output_interval": 2.5e-3}, r"output_interval = 0.0025 s must be a whole multiple of the step"),
    ({"parameters": {"speed": 1.0}}, "CompliantSDS has no parameter 'speed'"),
])
def test_bad_requests_are_refused(options, message):
    with pytest.raises(ValueError, match=message):
        cosimulate("CompliantSDS", stop_time=0.1, **options)


# a setting that moves every component's static load away from the defaults: with only one
# component's values applied, the statics disagree and the response runs away to metres
SSP_SETTING = {"plates": 4, "J": 2, "amplitude": 1e-3}


def test_the_exported_ssp_has_one_parameter_set_a_stop_time_and_deflated_readable_entries(tmp_path):
    import xml.etree.ElementTree as ET

    path = export_ssp("CompliantSDS", tmp_path / "CompliantSDS.ssp", SSP_SETTING, stop_time=3.0)
    with zipfile.ZipFile(path) as archive:
        infos = archive.infolist()
        ssd = ET.fromstring(archive.read("SystemStructure.ssd"))
    assert all(i.compress_type == zipfile.ZIP_DEFLATED and (i.external_attr >> 16) & 0o444 == 0o444 for i in infos)
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    assert {s.get("name") for s in ssd.iterfind(".//ssv:ParameterSet", ns)} == {"parameters"}
    assert len(list(ssd.iterfind(".//ssv:ParameterSet", ns))) == 4  # one per component, all of the one name
    experiment = ssd.find("ssd:DefaultExperiment", ns)
    assert float(experiment.get("startTime")) == 0.0 and float(experiment.get("stopTime")) == 3.0


@pytest.mark.parametrize("signs", ["transformations", "outputs"])
def test_libcosim_runs_the_parameterised_ssp_like_our_jacobi_master_and_the_system_fmu(tmp_path, signs):
    from fmpy import read_model_description
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    from pvard_cosim.master import simulate_system_fmu

    log_output_level(CosimLogLevel.WARNING)
    step, steps = 1e-4, 3000
    path = export_ssp("CompliantSDS", tmp_path / "CompliantSDS.ssp", SSP_SETTING, signs=signs)
    execution = CosimExecution.from_ssp_file(ssp_path=str(path), step_size=int(step * 1e9))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    top = execution.slave_index_from_instance_name("top")
    s = {v.name: v.valueReference for v in read_model_description(str(fmu_path("TopDrive"))).modelVariables}["s"]
    x_top = []
    for _ in range(steps):
        execution.step(step_count=1)
        x_top.append(observer.last_real_values(slave_index=top, variable_references=[s])[0])
    ours = cosimulate("CompliantSDS", master="jacobi", step=step, stop_time=steps * step, parameters=SSP_SETTING)
    np.testing.assert_allclose(x_top, ours["x_top"].to_numpy()[1:], rtol=0, atol=1e-12 * np.ptp(ours["x_top"]))
    # and the monolithic system FMU: Jacobi at 0.1 ms is within 0.8 % of the reference on the
    # compliant case (docs/validation/validation.md, the worst-point column); 1 % of the swing here
    floor = simulate_system_fmu("CompliantSDS", stop_time=steps * step, parameters=SSP_SETTING, output_interval=step)
    assert np.max(np.abs(np.array(x_top) - floor["x_top"].to_numpy()[1:])) <= 1e-2 * np.ptp(floor["x_top"])


def test_ecos_runs_the_exported_ssp_at_its_parameters_with_its_own_defaults(tmp_path):
    # Ecos applies a parameter set only when init names it; with none named, the export's FMUs
    # default to its parameters (4 plates, J = 2), so its own defaults run it at them
    import ctypes
    import glob
    import sys

    for library in glob.glob(f"{sys.prefix}/lib/libtbb.so.12*")[:1]:  # pip's tbb, not on the loader's path
        ctypes.CDLL(library)
    from ecospy import EcosSimulation

    step, steps = 1e-4, 3000
    path = export_ssp("CompliantSDS", tmp_path / "CompliantSDS.ssp", SSP_SETTING)
    simulation = EcosSimulation(ssp_path=str(path), step_size=step)
    simulation.init(start_time=0.0)
    x_top = []
    for _ in range(steps):
        simulation.step()
        x_top.append(simulation.get_real("top::s"))
    plates = simulation.get_integer("top::plates")
    simulation.terminate()
    assert plates == SSP_SETTING["plates"]
    ours = cosimulate("CompliantSDS", master="jacobi", step=step, stop_time=steps * step, parameters=SSP_SETTING)
    np.testing.assert_allclose(x_top, ours["x_top"].to_numpy()[1:], rtol=0, atol=1e-12 * np.ptp(ours["x_top"]))


def test_archives_with_paths_outside_their_folder_are_refused(tmp_path):
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(bad, "w") as archive:
        archive.writestr("modelDescription.xml", "<x/>")
        archive.writestr("../../etc/evil", "boom")
    with pytest.raises(ValueError, match=r"entry '../../etc/evil' would be unpacked outside its folder"):
        check_members(bad)


def test_a_run_ends_at_the_first_check_its_until_accepts():
    run = cosimulate("CompliantSDS", master="gauss-seidel", step=1e-3, stop_time=1.0, every=0.02,
                     until=lambda columns: columns["time"][-1] >= 0.05)
    assert run["time"].iloc[-1] == pytest.approx(0.06)  # checks at 0.02, 0.04, 0.06 s
    with pytest.raises(ValueError, match="every = None must be a finite time > 0 s"):
        cosimulate("CompliantSDS", stop_time=1.0, until=lambda frame: True)


def test_a_run_hands_over_its_rows_as_it_goes_each_once_even_when_a_ctrl_c_cuts_a_stretch(tmp_path):
    # a long simulate writes its rows as they come (a Ctrl-C then has one stretch left to write);
    # the Ctrl-C may land while a stretch is being written: it comes again and is written once
    given, out = [], tmp_path / "rows.csv"
    rows = GrowingCSV(out)

    def sink(first, columns):
        given.append((first, len(columns["time"])))
        rows.append(first, columns)
        if len(given) == 3:
            rows.file.write(b"0.5,torn")  # a stretch cut short after its bytes went out
            raise KeyboardInterrupt

    with pytest.raises(Interrupted) as stopped:
        cosimulate("CompliantSDS", stop_time=5.0, on_rows=sink)
    rows.keep()
    done = stopped.value.result
    # contiguous stretches of whole slices of the loop, then the third again from where it began
    assert [first for first, _ in given[:3]] == [0, given[0][1], given[0][1] + given[1][1]]
    assert given[3][0] == given[2][0] and given[3][0] + given[3][1] == len(done)
    written = pd.read_csv(out)
    assert list(written) == list(done) and len(written) == len(done) and written["time"].is_monotonic_increasing
    assert np.array_equal(written.to_numpy(), done.to_numpy())  # repr of a double reads back the double


def test_growing_csv_is_whole_at_its_path_or_not_there(tmp_path):
    out = tmp_path / "x.csv"
    rows = GrowingCSV(out)
    rows.append(0, {"time": np.array([0.0, 0.1]), "v": np.array([1.0, 2.0])})
    assert not out.exists()  # until kept
    with pytest.raises(ValueError, match="rows 2 to 4 were never given"):
        rows.append(5, {"time": np.array([0.5]), "v": np.array([3.0])})
    rows.drop()
    assert list(tmp_path.iterdir()) == []


def test_a_component_parameter_follows_the_system_parameters_it_is_bound_to():
    # the p-VARD carries the top drive's weight (chapter 4.2.1: the mechanism, and each plate)
    from pvard_cosim.physics.rig import WOB_INTERCEPT, WOB_PER_PLATE

    weight = {plates: plan("CompliantSDS", {"plates": plates}).parameters["pvard"]["static_load"] for plates in (0, 2)}
    assert weight[0] == pytest.approx(WOB_INTERCEPT) and weight[2] - weight[0] == pytest.approx(2 * WOB_PER_PLATE)
    offset = plan("CompliantSDS", {"top.s_start": 1e-3, "drill.lower.s_start": 3e-3}).parameters["pvard"]["s_rel_offset"]
    assert offset == pytest.approx(2e-3)


# --- extreme physics: the default path gives the right answer or refuses -----------------

FAST = {"rpm": 20000.0, "lobes": 12, "plates": 0}  # a lobe passes every 0.25 ms


def swing(frame, since):
    return float(np.ptp(frame.loc[frame["time"] > since, "x_top"]))


def test_the_default_step_follows_the_excitation_and_matches_the_system_fmu():
    # at the master's 1 ms the bit's motion was sampled 4 times per lobe and aliased: x_top
    # swung by 0.24 m; at 100 samples per period the coupling is within the validation's 1 %
    cosim = cosimulate("CompliantSDS", stop_time=0.3, parameters=FAST)
    floor = simulate_system_fmu("CompliantSDS", stop_time=0.3, parameters=FAST)
    assert cosim.attrs["master"]["step"] <= 0.25e-3 / 100 and floor.attrs["master"]["step"] <= 0.25e-3 / 100
    assert swing(cosim, 0.2) == pytest.approx(swing(floor, 0.2), rel=0.01)


def test_a_step_too_coarse_for_the_excitation_is_refused_and_a_coarse_one_warned():
    with pytest.raises(ValueError, match=r"step = 0.001 s gives 0.25 samples per period of the rock's excitation "
                                         r"\(0.00025 s: 60 / rpm / lobes\); at least 10"):
        cosimulate("CompliantSDS", stop_time=0.01, parameters=FAST, step=1e-3)
    with pytest.raises(ValueError, match=r"output_interval = 0.001 s gives 0.25 samples"):
        simulate_system_fmu("CompliantSDS", stop_time=0.01, parameters=FAST, output_interval=1e-3)
    with pytest.warns(UserWarning, match=r"step = 1e-05 s gives 25 samples per period"):
        cosimulate("CompliantSDS", stop_time=0.01, parameters=FAST, step=1e-5)


def test_a_rock_that_tears_the_tool_apart_is_said_to_be_beyond_the_model():
    # a 1 m rock amplitude under a 26 mm stack: the top mass is thrown metres up; the numbers are
    # computed (the reference too: 1 s in about 9 s) but are not physics, and every run says so
    beyond = r"CompliantSDS: the stack compression ranges over \[-\d.*separated by more than the tool's travel"
    giant = {"amplitude": 1.0}
    for run in (lambda: cosimulate("CompliantSDS", stop_time=1.0, parameters=giant),
                lambda: simulate_system_fmu("CompliantSDS", stop_time=1.0, parameters=giant, as_frame=False),
                lambda: reference.solve("CompliantSDS", stop_time=0.5, parameters=giant)):
        with pytest.warns(UserWarning, match=beyond):
            run()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cosimulate("CompliantSDS", stop_time=1.0, parameters={"amplitude": 1e-3})  # within the tool: silent


def test_validation_marks_an_inaccurate_run_and_records_a_refused_step():
    case = dataclasses.replace(validation.CASES[0], stop_time=1.5)  # 2 plates, 200 rpm, one lobe: 0.3 s
    table = validation.run_case(case, steps=(0.02, 2.0), masters=("jacobi",), progress=lambda line: None)
    coarse, refused = (row for _, row in table.iterrows())
    assert coarse["amplitude_error"] > validation.ACCURATE  # 15 samples per period: Jacobi is far off
    assert validation.verdict(coarse).startswith("ran, amplitude off by")
    assert validation.verdict(refused) == "refused: step = 2 s is longer than the run, stop_time = 1.5 s"


def test_the_explicit_masters_options_are_refused_where_they_do_nothing():
    with pytest.raises(ValueError, match=r"extrapolation = 'derivative' is the explicit masters'"):
        cosimulate("CompliantSDS", stop_time=0.01, extrapolation="derivative")


def test_a_tiny_rock_amplitude_is_not_flagged_for_rounding_in_the_energy_balance():
    # at 1e-12 m the residual per revolution is rounding (below the master's 1e-9 J noise floor);
    # the row had been flagged untrusted by a share of it
    row = sweep.simulate_point("CompliantSDS", {"rpm": 200.0, "amplitude": 1e-12})
    assert row["converged"] and row["error"] == "" and row["energy_error"] == 0.0


@pytest.mark.parametrize("options, message", [
    (dict(stop_time=10**400), r"stop_time = 1000.*0 must be a finite time > 0 s"),  # no OverflowError
    (dict(stop_time=0.01, as_frame="no"), r"as_frame = 'no' must be True or False"),
])
def test_a_run_argument_of_the_wrong_kind_is_refused_by_name(options, message):
    with pytest.raises(ValueError, match=message):
        cosimulate("CompliantSDS", **options)
