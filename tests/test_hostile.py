"""Round two of bad input (issue "Round two of bad input and rough edges"), by the campaign's
categories: extreme physics, the Python API, stores, the CLI. Each case is one clear line
naming the value and what is allowed, or the right result; a new verb or parameter joins the
category it belongs to."""

import dataclasses
import http.server
import math
import os
import re
import signal
import socket
import socketserver
import subprocess
import sys
import threading
import time
import warnings

import numpy as np
import pandas as pd
import pytest

from pvard_cosim import reference, sweep, validation
from pvard_cosim.advisor import advise
from pvard_cosim.cli import main
from pvard_cosim.master import cosimulate, export_ssp, simulate_system_fmu
from pvard_cosim.orbits import period_map
from pvard_cosim.parameters import check
from pvard_cosim.physics import DiscSpring, spring
from pvard_cosim.physics.fatigue import preload_ok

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


def test_a_step_longer_than_the_run_is_refused():
    with pytest.raises(ValueError, match=r"step = 10 s is longer than the run, stop_time = 3 s"):
        cosimulate("CompliantSDS", stop_time=3.0, step=10.0)


def test_validation_marks_an_inaccurate_run_and_records_a_refused_step():
    case = dataclasses.replace(validation.CASES[0], stop_time=1.5)  # defaults: 200 rpm, one lobe, 0.3 s
    table = validation.run_case(case, steps=(0.02, 2.0), masters=("jacobi",), progress=lambda line: None)
    coarse, refused = (row for _, row in table.iterrows())
    assert coarse["amplitude_error"] > validation.ACCURATE  # 15 samples per period: Jacobi is far off
    assert validation.verdict(coarse).startswith("ran, amplitude off by")
    assert validation.verdict(refused) == "refused: step = 2 s is longer than the run, stop_time = 1.5 s"


# --- the Python API: system names, argument types, integers ---------------------------------

SYSTEM = r"system {} is not one of CompliantLDS, CompliantSDS, RigidSDS"


@pytest.mark.parametrize("system, message", [
    (5, SYSTEM.format("5")), (None, SYSTEM.format("None")), (["CompliantSDS"], SYSTEM.format(r"\['CompliantSDS'\]")),
    ("compliantsds", SYSTEM.format("'compliantsds'") + r" \(did you mean CompliantSDS\?\)"),
    ("Foo", SYSTEM.format("'Foo'")),
], ids=repr)
def test_every_entry_point_names_the_systems_there_are(system, message):
    for run in (lambda: cosimulate(system, stop_time=0.01), lambda: simulate_system_fmu(system, stop_time=0.01),
                lambda: reference.solve(system, stop_time=0.01), lambda: export_ssp(system, "unused.ssp"),
                lambda: sweep.run(system, {"rpm": [100.0]}, progress=False), lambda: period_map(system)):
        with pytest.raises(ValueError, match=message):
            run()


@pytest.mark.parametrize("options, message", [
    (dict(parameters=[("I", 20)]), r"parameters = \[\('I', 20\)\] must be a table of name -> value"),
    (dict(parameters="I=20"), r"parameters = 'I=20' must be a table of name -> value"),
    (dict(tolerance="1e-5"), r"tolerance = '1e-5' must be a number in \(0, 1\)"),
    (dict(step="1e-3"), r"step = '1e-3' must be a finite time > 0 s"),
], ids=lambda v: str(v)[:30])
def test_arguments_of_the_wrong_type_are_named(options, message):
    with pytest.raises(ValueError, match=message):
        cosimulate("CompliantSDS", stop_time=0.01, **options)


@pytest.mark.parametrize("rtol", [math.nan, 0, -1, "1e-9", 1.0, 1e-20])
def test_the_reference_tolerance_must_keep_it_a_reference(rtol):
    with pytest.raises(ValueError, match=r"rtol = .* must be a number in \[1e-13, 1e-06\]"):
        reference.solve("CompliantSDS", stop_time=0.01, rtol=rtol)


@pytest.mark.parametrize("name, value", [("I", 2**32 + 20), ("J", 2**32 + 1), ("I", 2**31), ("I", 10**400)],
                         ids=["2**32+20", "2**32+1", "2**31", "10**400"])
def test_an_integer_an_fmi2integer_cannot_hold_is_refused_not_wrapped(name, value):
    # fmpy would pass 2**32 + 20 through a C int as 20: refused before it gets there
    with pytest.raises(ValueError, match=rf"{name} = .* is outside the allowed range \[1, 2147483647\]"):
        check("CompliantSDS", {name: value})


# --- the advisor goes through the same checks as every entry point, before any work ----------

@pytest.mark.parametrize("options, message", [
    (dict(amplitude=math.nan), r"amplitude = nan is outside the allowed range \[0, inf\)"),
    (dict(amplitude=-1e-3), r"amplitude = -0.001 is outside the allowed range"),
    (dict(rpm="25"), r"rpm = '25' must be a range \(low, high\)"),
    (dict(rpm=(250,)), r"rpm = \(250,\) must be a range \(low, high\)"),
    (dict(rpm=(250, 300, 350)), r"rpm = \(250, 300, 350\) must be a range"),
    (dict(hours=True), r"hours = True must be a finite number of hours > 0"),
    (dict(settings={"I": []}), r"settings\['I'\] = \[\] must be a non-empty list of values"),
    (dict(settings={"I": 20}), r"settings\['I'\] = 20 must be a non-empty list of values"),
    (dict(settings={"I": "20"}), r"settings\['I'\] = '20' must be a non-empty list of values"),
    (dict(settings={"I": [20, 20.0]}), r"settings\['I'\] lists 20 more than once"),
    (dict(settings={"foo": [1, 2]}), r"CompliantSDS has no parameter 'foo'"),
    (dict(settings={"zeta": [math.nan]}), r"zeta = nan is outside the allowed range"),
    (dict(settings={"rpm": [300]}), r"settings: rpm is advise's own argument rpm \(or speeds\)"),
    (dict(settings={"amplitude": [1e-3]}), r"settings: amplitude is advise's own argument amplitude"),
    (dict(settings={"I": range(1, 10**7)}), r"settings\['I'\] has more than 1e\+04 values"),
    (dict(settings={"I": range(1, 201)}), r"the search has 1.26e\+04 settings; at most 1e\+04"),  # x 3 J x 7 x 3
    (dict(settings={"plates": [1000]}), r"none of the 189 settings is feasible; the first: .*exceeds what the stack "
                                        r"carries before it is flat"),
], ids=lambda v: str(v)[:40])
def test_the_advisor_refuses_bad_input_before_any_work(options, message):
    with pytest.raises(ValueError, match=message):
        advise("CompliantSDS", **options)


def test_the_lds_advisor_checks_its_settings_too():
    with pytest.raises(ValueError, match=r"spring = 5 is outside the allowed range \[1, 4\]"):
        advise("CompliantLDS", settings={"spring": [5]})


# --- the command line: a bad argument is one line and exit code 2, nothing made -------------

@pytest.mark.parametrize("argv, message", [
    (["advise", "CompliantSDS", "--setting", "I=30:10"], r"--setting I=30:10: LOW is above HIGH"),
    (["advise", "CompliantSDS", "--setting", "foo=1,2"], r"CompliantSDS has no parameter 'foo'"),
    (["advise", "CompliantSDS", "--amplitude", "nan"], r"amplitude = nan is outside the allowed range"),
    (["advise", "CompliantSDS", "--setting", "I=1:10000000"], r"settings\['I'\] has more than 1e\+04 values"),
    (["simulate", "Foo"], r"'Foo' is not one of CompliantLDS, CompliantSDS, RigidSDS"),
    (["simulate", "CompliantSDS", "--set", "rpm=20000", "--set", "lobes=12", "--step", "1e-3"],
     r"step = 0.001 s gives 0.25 samples per period"),
    (["simulate", "CompliantSDS", "--reference", "--step", "0.05"], r"--step and --tolerance are the co-simulation's"),
    (["simulate", "CompliantSDS", "--master", "jacobi", "--tolerance", "1e-4"],
     r"tolerance = 0.0001: the jacobi master has no error control"),
    (["map", "CompliantSDS", "--x", "zeta", "--y", "zeta"], r"--x and --y are both zeta"),
    (["map", "CompliantSDS", "--y", "amplitude", "--y-range", "-0.001", "0.001"],
     r"--y-range -0.001 0.001: amplitude = -0.001 is outside the allowed range \[0, inf\)"),
    (["study", "--rpm-step", "0"], r"argument --rpm-step: '0' must be a whole number >= 1"),
    (["study", "--rpm-step", "-10"], r"argument --rpm-step: '-10' must be a whole number >= 1"),
    (["study", "--only", "figure33,figure99"], r"only = figure99: the stages are spring-curves, figure33, .*, advice"),
    (["study", "--only", ""], r"only = nothing: the stages are spring-curves"),
], ids=lambda v: " ".join(v)[:40] if isinstance(v, list) else None)
def test_a_bad_argument_is_one_line_and_exit_code_2(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    assert main(argv + ["--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and error.startswith(f"pvard-cosim {argv[0]}: error: "), error
    assert re.search(message, error), error
    assert not out.exists()


# --- stores: a resume takes only rows this sweep would have computed, and only sound ones ----

GRID = {"rpm": [100.0, 150.0]}


@pytest.fixture
def rigid_store(tmp_path):
    path = tmp_path / "rigid.csv"
    return path, sweep.run("RigidSDS", GRID, store=path, progress=False, bistable=False)


@pytest.mark.parametrize("options, message", [
    (dict(engine="fmu"), r"engine = 'cosimulation' there, 'fmu' here"),
    (dict(master="jacobi", step=5e-4), r"master = 'ijcsa' there, 'jacobi' here; step = 0.001 there, 0.0005 here"),
    (dict(start="rest"), r"start = 'periodic' there, 'rest' here"),
    (dict(engine="reference"), r"engine = 'cosimulation' there, 'reference' here"),
], ids=lambda v: str(v)[:30])
def test_a_store_another_sweep_made_is_refused_naming_the_difference(rigid_store, options, message):
    path, _ = rigid_store
    with pytest.raises(ValueError, match=rf"store {re.escape(str(path))} holds another sweep's rows \(.*{message}"):
        sweep.run("RigidSDS", GRID, store=path, progress=False, bistable=False, **options)


def test_a_store_of_another_system_is_refused(rigid_store):
    path, _ = rigid_store
    with pytest.raises(ValueError, match=r"system = 'RigidSDS' there, 'CompliantSDS' here"):
        sweep.run("CompliantSDS", GRID, store=path, progress=False, bistable=False)


def test_the_same_sweep_resumes_with_the_default_step_spelled_out(rigid_store):
    path, first = rigid_store
    again = sweep.run("RigidSDS", GRID, store=path, progress=False, bistable=False, step=1e-3)
    np.testing.assert_array_equal(again["x_top_amplitude"], first["x_top_amplitude"])  # read back, not rerun


def test_a_store_that_does_not_say_what_made_it_is_refused(rigid_store):
    path, _ = rigid_store
    path.with_name(path.name + ".made_by.json").unlink()
    with pytest.raises(ValueError, match=r"does not say what made its rows"):
        sweep.run("RigidSDS", GRID, store=path, progress=False, bistable=False)


def edited(path, change):
    table = pd.read_csv(path, dtype=str, keep_default_na=False)
    change(table)
    table.to_csv(path, index=False)


def resumed(path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        table = sweep.run("RigidSDS", GRID, store=path, progress=False, bistable=False)
    return table, " ".join(str(w.message) for w in caught if "store" in str(w.message))


@pytest.mark.parametrize("column, value, reason", [
    ("x_top_amplitude", "inf", "x_top_amplitude = 'inf' is not finite"),
    ("x_top_amplitude", "-1e-3", "x_top_amplitude = '-1e-3' is negative"),
    ("F_bit_max", "nan", "marked converged without F_bit_max"),
    ("settled_time", "", "marked converged without settled_time"),
])
def test_a_stored_value_outside_its_metrics_bounds_is_recomputed(rigid_store, column, value, reason):
    path, first = rigid_store

    def spoil(table):
        table.loc[0, column] = value
    edited(path, spoil)
    again, said = resumed(path)
    assert reason in said
    np.testing.assert_allclose(again["x_top_amplitude"], first["x_top_amplitude"], rtol=1e-9)


def test_a_point_stored_twice_counts_once(rigid_store):
    path, _ = rigid_store
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines + [lines[1]]) + "\n")
    again, said = resumed(path)
    assert len(again) == 2 and "1 point(s) stored more than once" in said


def test_a_folder_inside_a_parquet_store_is_left_alone(tmp_path):
    path = tmp_path / "rigid.parquet"
    sweep.run("RigidSDS", GRID, store=path, progress=False, bistable=False)
    (path / "notes.parquet").mkdir()
    again, _ = resumed(path)
    assert len(again) == 2 and (path / "notes.parquet").is_dir()


# --- grids: each point once, a huge grid refused from its length ---------------------------

@pytest.mark.parametrize("grid, message", [
    ({"rpm": [200.0, 200.0]}, r"grid\['rpm'\] lists 200 more than once"),
    ({"I": [20, 20.0]}, r"grid\['I'\] lists 20 more than once"),
    ({"rpm": range(10**12)}, r"grid\['rpm'\] has more than 1e\+06 values"),
    ({"rpm": (float(r) for r in range(10**12))}, r"grid\['rpm'\] has more than 1e\+06 values"),
    ({"rpm": [[[[[[[[1.0]]]]]]]]}, r"rpm = \[\[\[\[\[\[\[\.\.\.\]\]\]\]\]\]\] must be a number"),
], ids=["rpm twice", "I twice", "range 1e12", "generator 1e12", "nested"])
def test_a_grid_runs_each_point_once_and_is_refused_from_its_length(grid, message):
    with pytest.raises(ValueError, match=message):
        sweep.run("CompliantSDS", grid, progress=False)


def test_a_grid_of_a_generator_runs_its_points():
    table = sweep.run("RigidSDS", {"rpm": (r for r in (100.0, 150.0))}, progress=False, bistable=False)
    assert list(table["rpm"]) == [100.0, 150.0]


def test_two_identical_points_are_refused():
    with pytest.raises(ValueError, match=r"point 2 of 2 \(rpm = 100\): it repeats point 1"):
        sweep.run_points("RigidSDS", [{"rpm": 100.0}, {"rpm": 100}], progress=False)


def test_a_deeply_nested_value_is_named_not_a_recursion_error():
    nested = 1.0
    for _ in range(3000):
        nested = [nested]
    with pytest.raises(ValueError, match=r"rpm = \[\[\[\[\[\[\[\.\.\.\]\]\]\]\]\]\] must be a number"):
        sweep.run("CompliantSDS", {"rpm": [nested]}, progress=False)


def test_the_plot_never_overwrites_the_rows(tmp_path, capsys):
    out = tmp_path / "result.png"
    assert main(["simulate", "CompliantSDS", "--stop-time", "0.1", "--plot", "--out", str(out)]) == 2
    assert "the rows are written there as CSV and the plot beside them" in capsys.readouterr().err
    assert not out.exists()


def test_a_read_only_or_unnameable_out_file_is_refused_before_the_run(tmp_path, capsys):
    locked = tmp_path / "locked.csv"
    locked.write_text("keep\n")
    locked.chmod(0o444)
    for out, message in ((locked, "cannot write it"), (tmp_path / ("x" * 300 + ".csv"), "cannot write it")):
        started = time.perf_counter()
        if os.geteuid() == 0 and out == locked:  # root writes read-only files: nothing to refuse
            continue
        assert main(["simulate", "CompliantSDS", "--stop-time", "30", "--out", str(out)]) == 2
        assert message in capsys.readouterr().err and time.perf_counter() - started < 5  # refused, not run
    assert locked.read_text() == "keep\n"


def test_the_explicit_masters_options_are_refused_where_they_do_nothing():
    with pytest.raises(ValueError, match=r"extrapolation = 'derivative' is the explicit masters'"):
        cosimulate("CompliantSDS", stop_time=0.01, extrapolation="derivative")


def test_a_component_parameter_or_a_start_state_the_sweep_would_override_is_refused_up_front():
    with pytest.raises(ValueError, match=r"drill.formation.c: a sweep starts each point from the linearised reference"):
        sweep.run("CompliantSDS", {"rpm": [200.0], "drill.formation.c": [1.21e9]}, progress=False)
    with pytest.raises(ValueError, match=r"top.s_start: the periodic start sets each point's start state"):
        sweep.run("CompliantSDS", {"rpm": [200.0], "top.s_start": [1e-3]}, progress=False)


def test_a_sweep_of_zeta_alone_draws_its_figure_against_zeta(tmp_path, capsys):
    config = tmp_path / "zeta.toml"
    config.write_text('system = "CompliantSDS"\n[grid]\nzeta = [0.1, 0.2]\n')
    assert main(["sweep", str(config), "--out", str(tmp_path / "out"), "--engine", "fmu"]) == 0
    assert (tmp_path / "out" / "zeta.png").stat().st_size > 0


def test_an_all_static_sweep_draws_an_empty_figure_rather_than_crash(tmp_path):
    config = tmp_path / "static.toml"
    config.write_text('system = "RigidSDS"\n[grid]\nrpm = [0.0]\n')
    assert main(["sweep", str(config), "--out", str(tmp_path / "out")]) == 0
    assert (tmp_path / "out" / "static.png").stat().st_size > 0


# --- a Dask address where no scheduler answers: refused within seconds, nothing made ----------

class Quiet(http.server.BaseHTTPRequestHandler):
    def log_message(self, *args):
        pass


def http_listener():
    server = socketserver.TCPServer(("127.0.0.1", 0), Quiet)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server.server_address[1]  # answers nothing to Dask's handshake: it waits for a request


def replies_and_closes():
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()

    def serve():
        while True:
            peer, _ = listener.accept()
            peer.sendall(b"HTTP/1.0 400 Bad Request\r\n\r\n" * 8)  # read by Dask as a frame of exabytes
            peer.close()
    threading.Thread(target=serve, daemon=True).start()
    return listener.getsockname()[1]


def refused():
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    return port


@pytest.mark.parametrize("listener", [http_listener, replies_and_closes, refused])
def test_an_address_where_no_dask_scheduler_answers_is_refused_within_seconds(tmp_path, listener):
    address = f"tcp://127.0.0.1:{listener()}"
    started = time.perf_counter()
    with pytest.raises(ValueError, match=rf"--scheduler {address}: no Dask scheduler answered there within 5 s"):
        sweep.run("RigidSDS", GRID, scheduler=address, store=tmp_path / "s.csv", progress=False)
    assert time.perf_counter() - started < sweep.CONNECT_TIMEOUT + 1  # a documented margin for the thread's end
    assert not (tmp_path / "s.csv").exists()


def test_a_scheduler_address_that_is_no_address_is_named():
    with pytest.raises(ValueError, match=r"--scheduler '127.0.0.1': a Dask scheduler's address is tcp://HOST:PORT"):
        sweep.run("RigidSDS", GRID, scheduler="127.0.0.1", progress=False)


# --- the physics API at its edges ------------------------------------------------------------

DISC = spring("9712K86")


@pytest.mark.parametrize("call, message", [
    (lambda: DISC.load(3 * DISC.free_height), r"deflection = 0.00365\d* m is beyond flat \(h = 0.00121\d* m\)"),
    (lambda: DISC.load(math.nan), r"deflection = nan must be a finite number"),
    (lambda: DISC.stiffness(math.nan), r"deflection = nan must be a finite number"),
    (lambda: DISC.load(np.array([0.0, 2 * DISC.free_height])), r"is beyond flat"),
    (lambda: preload_ok(DISC, math.nan), r"static_deflection = nan must be a deflection in \[0, 0.00121\d*\] m"),
    (lambda: preload_ok(DISC, -1.0), r"static_deflection = -1.0 must be a deflection"),
], ids=["3 h0", "load nan", "stiffness nan", "array beyond flat", "preload nan", "preload negative"])
def test_a_disc_is_asked_only_where_its_law_holds(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_a_disc_up_to_flat_is_eq_i_and_unpressed_carries_nothing():
    assert DISC.load(DISC.free_height) == pytest.approx(DISC.flat_load, rel=1e-12)
    assert DISC.load(-1e-4) == 0.0


# --- signals: every verb stops at once with exit 130, keeps what it computed, leaves nothing -----

def started(tmp, *argv):
    """The installed command in its own session (a signal to its group reaches its workers, as
    Ctrl-C's does), with its own temporary folder (what it unpacks, and what it leaves, is seen)."""
    return subprocess.Popen([sys.executable, "-m", "pvard_cosim", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=tmp, env={**os.environ, "TMPDIR": str(tmp)}, start_new_session=True)


def long_sweep(tmp_path):
    config = tmp_path / "long.toml"
    speeds = ", ".join(f"{150.0 + 2 * k:g}" for k in range(150))
    config.write_text(f'system = "CompliantSDS"\n[grid]\nrpm = [{speeds}]\nzeta = [0.1, 0.2]\n')
    return str(config)


def unpacked(tmp):
    return [p for p in tmp.iterdir() if p.name.startswith("pvard-")]


@pytest.mark.parametrize("how", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "Ctrl-C"])
def test_a_signalled_pool_sweep_stops_at_once_keeps_its_rows_and_leaves_no_folders(tmp_path, how):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    sweep_run = started(tmp, "sweep", long_sweep(tmp_path), "--out", str(tmp_path / "out"))
    time.sleep(6)  # start-up, then points on both workers
    signalled = time.perf_counter()
    os.killpg(sweep_run.pid, how)
    _, err = sweep_run.communicate(timeout=60)
    assert sweep_run.returncode == 130 and time.perf_counter() - signalled < 3, err
    assert err.strip().splitlines()[-1].startswith("pvard-cosim sweep: interrupted after")
    assert len(pd.read_csv(tmp_path / "out" / "long.csv")) > 0 and unpacked(tmp) == []


def test_ctrl_c_stops_a_map_whose_workers_are_deep_in_a_step(tmp_path):
    # 8 s in, both workers run the map's resonant points at large amplitude, where an FMU's step
    # returns to Python only every few seconds: the interpreter's exit waited for them (5.7 s)
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    run = started(tmp, "map", "CompliantSDS", "--set", "plates=0", "--points", "10", "--out", str(tmp_path / "out"))
    time.sleep(8)
    signalled = time.perf_counter()
    os.killpg(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130 and time.perf_counter() - signalled < 3, err
    assert err.strip().splitlines()[-1].startswith("pvard-cosim map: interrupted after") and unpacked(tmp) == []


def test_what_a_killed_sweep_left_is_removed_by_the_next_run(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    sweep_run = started(tmp, "sweep", long_sweep(tmp_path), "--out", str(tmp_path / "out"))
    time.sleep(6)
    os.killpg(sweep_run.pid, signal.SIGKILL)  # no handler runs: the folders stay behind
    sweep_run.communicate(timeout=60)
    time.sleep(1)
    assert unpacked(tmp)
    after = started(tmp, "simulate", "RigidSDS", "--stop-time", "0.1", "--out", str(tmp_path / "r.csv"))
    after.communicate(timeout=60)
    assert after.returncode == 0 and unpacked(tmp) == []  # named by their dead owner's pid


def test_ctrl_c_while_the_command_starts_is_one_line_and_exit_130(tmp_path):
    run = started(tmp_path, "simulate", "CompliantSDS", "--stop-time", "30", "--out", str(tmp_path / "r.csv"))
    time.sleep(0.3)  # the verbs' modules load
    os.killpg(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130 and "Traceback" not in err and err.count("\n") == 1, err


def test_ctrl_c_during_the_reference_keeps_the_rows_it_computed(tmp_path):
    out = tmp_path / "ref.csv"
    run = started(tmp_path, "simulate", "CompliantSDS", "--reference", "--stop-time", "60", "--out", str(out))
    time.sleep(6)
    os.killpg(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130, err
    assert len(pd.read_csv(out)) > 100  # the slices integrated before the signal


def test_a_sweep_step_no_point_could_record_is_refused_up_front():
    with pytest.raises(ValueError, match=r"step = 1e-300 s: a point runs up to 40 s, 4e\+301 rows; at most 1e\+07"):
        sweep.run("CompliantSDS", {"rpm": [100.0]}, step=1e-300, progress=False)


def test_a_disc_whose_load_is_beyond_floating_point_is_refused_by_name():
    with pytest.raises(ValueError, match=r"disc 1e\+297 x 1 x 0.1 m \(H = 0.2 m\): its load \(eq. i\) is beyond floating"):
        DiscSpring(outer_diameter=1e297, inner_diameter=1.0, thickness=0.1, height=0.2)


def test_build_check_of_a_missing_folder_makes_nothing(tmp_path, capsys):
    assert main(["build", "--check", "--out", str(tmp_path / "none")]) == 2
    assert "no such folder; nothing to check" in capsys.readouterr().err and not (tmp_path / "none").exists()


def test_a_ramp_too_short_to_be_one_is_refused():
    with pytest.raises(ValueError, match=r"ramp = 1e-300 revolutions: a ramp is 0 \(none\) or at least 1e-06"):
        cosimulate("CompliantSDS", stop_time=0.01, parameters={"ramp": 1e-300})


def test_a_second_ctrl_c_while_the_rows_are_written_leaves_them_whole(tmp_path):
    out = tmp_path / "r.csv"
    run = started(tmp_path, "simulate", "CompliantSDS", "--stop-time", "3000", "--out", str(out))  # ~20 s
    time.sleep(4)
    os.killpg(run.pid, signal.SIGINT)
    time.sleep(0.05)  # while it gathers and writes what it computed
    os.killpg(run.pid, signal.SIGINT)
    run.communicate(timeout=60)
    rows = pd.read_csv(out)
    assert run.returncode == 130 and len(rows) > 100 and np.isfinite(rows["x_top"]).all()


def test_a_tiny_rock_amplitude_is_not_flagged_for_rounding_in_the_energy_balance():
    # at 1e-12 m the residual per revolution is rounding (below the master's 1e-9 J noise floor);
    # the row had been flagged untrusted by a share of it
    row = sweep.simulate_point("CompliantSDS", {"rpm": 200.0, "amplitude": 1e-12})
    assert row["converged"] and row["error"] == "" and row["energy_error"] == 0.0


def test_ctrl_c_stops_a_dask_sweep_in_one_line(tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    run = started(tmp, "sweep", long_sweep(tmp_path), "--out", str(tmp_path / "out"), "--scheduler", "local")
    time.sleep(12)  # the LocalCluster's two workers started, and points running on them
    signalled = time.perf_counter()
    os.killpg(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130 and time.perf_counter() - signalled < 5, err
    assert "Traceback" not in err and err.strip().splitlines()[-1].startswith("pvard-cosim sweep: interrupted after")
    assert unpacked(tmp) == []


def test_a_fast_excitation_point_settles_within_the_row_budget():
    # 20000 rpm x 8 lobes at 100 samples a lobe: 40 s would be 1.07e7 rows, over the budget; the
    # run is capped at the budget (37 s), and the settle rule is checked every 0.1 s, not every
    # 0.375 ms revolution (each check reads the whole run: 270 s for this point before)
    row = sweep.simulate_point("CompliantSDS", {"rpm": 20000.0, "lobes": 8})
    assert row["error"] == "" and row["converged"] and 0 < row["x_top_amplitude"] < 1e-6
