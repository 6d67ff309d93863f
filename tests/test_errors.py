"""Bad input: one clear error, early, naming the value and the allowed range; nothing computed is
lost. The cases are the adversarial review's (issue "Bad input never crashes, hangs or loses work")."""

import math
import os
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pandas as pd
import pytest

from pvard_cosim import cosimulate, reference, sweep
from pvard_cosim.cli import main
from pvard_cosim.physics import DiscSpring, DrillString, SpringStack, spring

INF, NAN = math.inf, math.nan


@pytest.mark.parametrize("parameters, message", [
    ({"I": 2.5}, r"I = 2.5 must be a whole number in \[1, 2147483647\]"),
    ({"I": "20"}, r"I = '20' must be a whole number in \[1, 2147483647\]"),
    ({"I": True}, r"I = True must be a whole number"),
    ({"zeta": INF}, r"zeta = inf is outside the allowed range \[0, inf\)"),
    ({"zeta": NAN}, r"zeta = nan is outside the allowed range"),
    ({"rpm": 1e9}, r"rpm = 1e\+09 is outside the allowed range \[0, 20000\]"),
    ({"mu_e": 5}, r"mu_e = 5 is outside the allowed range \[0, 1\]"),
    ({"plates": 1000}, r"plates = 1000.*exceeds what the stack carries before it is flat"),
    ({"drill.formation.c": INF}, r"drill.formation.c = inf is outside the allowed range \(0, inf\)"),
    ({"zeeta": 0.1}, r"CompliantSDS has no parameter 'zeeta'; it has I, J, plates"),
], ids=lambda v: str(v)[:30])
def test_every_entry_point_refuses_the_same_bad_parameter_with_the_same_message(parameters, message):
    with pytest.raises(ValueError, match=message):
        cosimulate("CompliantSDS", stop_time=0.01, parameters=parameters)
    with pytest.raises(ValueError, match=message):
        sweep.run("CompliantSDS", {n: [v] for n, v in parameters.items()}, progress=False)
    if "." not in next(iter(parameters)):  # the reference models the top-level names only
        with pytest.raises(ValueError, match=message):
            reference.solve("CompliantSDS", stop_time=0.01, parameters=parameters)


@pytest.mark.parametrize("options, message", [
    (dict(stop_time=0), r"stop_time = 0 must be a finite time > 0 s"),
    (dict(stop_time=-1), r"stop_time = -1 must be a finite time > 0 s"),
    (dict(stop_time=INF), r"stop_time = inf must be a finite time > 0 s"),
    (dict(stop_time=0.1, output_interval=0), r"output_interval = 0 must be a finite time > 0 s"),
    (dict(stop_time=0.1, output_interval=-1), r"output_interval = -1 must be a finite time > 0 s"),
    # 1e9 rows of about ten columns would be 80 GB: refused before a byte is allocated
    (dict(stop_time=1e6), r"stop_time = 1e\+06 s at 0.001 s per row is 1e\+09 rows \(about 80 GB\)"),
])
def test_run_times_that_cannot_be_simulated_are_refused_up_front(options, message):
    for run in (reference.solve, cosimulate):
        with pytest.raises(ValueError, match=message):
            run("CompliantSDS", **options)


def test_a_bad_grid_value_is_refused_before_any_point_runs_or_the_store_is_made(tmp_path):
    store = tmp_path / "results.csv"
    started = time.perf_counter()
    with pytest.raises(ValueError, match=r"point 2 of 2 \(amplitude = inf, rpm = 0.0\): amplitude = inf is outside"):
        sweep.run("CompliantSDS", {"amplitude": [5e-4, INF], "rpm": [0.0]}, store=store, progress=False)
    assert not store.exists() and time.perf_counter() - started < 30  # refused, not run: seconds, not minutes


def test_an_unwritable_store_is_refused_before_the_first_point():
    with pytest.raises(ValueError, match=r"store = /proc/no-such-folder/a.csv is not writable"):
        sweep.run("CompliantSDS", {"rpm": [100, 200]}, store="/proc/no-such-folder/a.csv", progress=False)


def test_a_point_that_fails_while_running_becomes_an_error_row(monkeypatch):
    def singular(system, point):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(sweep.point, "modes", singular)
    row = sweep.simulate_point("CompliantSDS", {"rpm": 200.0})
    assert row["error"] == "LinAlgError: Singular matrix" and math.isnan(row["x_top_amplitude"])
    assert not row["converged"]


def test_a_large_grid_is_checked_quickly_and_a_huge_one_refused():
    grid = {"rpm": np.linspace(1, 600, 1000).tolist(), "zeta": np.linspace(0.01, 1, 100).tolist()}
    assert len(sweep.points_of("CompliantSDS", grid)) == 100_000  # the physics once per setting of I, J, plates
    with pytest.raises(ValueError, match=r"the grid has 2e\+06 points; at most 1e\+06"):
        sweep.points_of("CompliantSDS", {"rpm": list(range(2000)), "zeta": list(range(1000))})
    assert "100000 points, 100000 to run, about" in sweep.estimate(100_000, 100_000, "cosimulation", None)


@pytest.mark.parametrize("make, message", [
    (lambda: DiscSpring(INF, 0.02, 0.001, 0.002), r"outer_diameter = inf is outside the allowed range \(0, inf\)"),
    (lambda: DiscSpring(0.04, 0.02, 0.001, 0.002, E=INF), r"E = inf is outside"),
    (lambda: DiscSpring(0.04, 0.02, 0.001, INF), r"height = inf is outside"),
    (lambda: SpringStack(spring("SDS"), NAN, 1), r"series \(I\) = nan must be a whole number >= 1"),
    (lambda: SpringStack(spring("SDS"), 20, 1, solid_stiffness=INF), r"solid_stiffness = inf is outside"),
    (lambda: SpringStack("9712K86", 20, 1), r"disc = '9712K86' must be a DiscSpring \(the catalogue's: spring"),
    (lambda: SpringStack(spring("SDS"), 20, 1).load(NAN), r"deflection = nan must be finite"),
    (lambda: DrillString(**{**DrillString.sds().__dict__, "length": INF}), r"length = inf is outside"),
], ids=["diameter", "E", "height", "I-nan", "solid", "name", "load-nan", "string"])
def test_physics_constructors_refuse_non_finite_values_by_name(make, message):
    with pytest.raises(ValueError, match=message):
        make()


# --- stores that were torn, corrupted or renamed: those rows are recomputed, with a warning

GRID = {"rpm": [100.0, 150.0]}


@pytest.fixture
def stored(tmp_path):
    path = tmp_path / "rigid.csv"
    table = sweep.run("RigidSDS", GRID, store=path, progress=False)
    return path, table


def resumed(path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        table = sweep.run("RigidSDS", GRID, store=path, progress=False)
    return table, [str(w.message) for w in caught if "store" in str(w.message)]


def test_a_torn_row_that_ends_in_a_newline_is_recomputed(stored):
    path, first = stored
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:-1] + [lines[-1][: len(lines[-1]) // 2]]) + "\n")  # torn mid-row
    table, said = resumed(path)
    assert len(table) == 2 and len(pd.read_csv(path)) == 2 and said and "line 3: torn" in said[0]
    np.testing.assert_allclose(table["x_top_amplitude"], first["x_top_amplitude"], rtol=1e-9)


def test_a_garbage_metric_value_is_recomputed(stored):
    path, first = stored
    table = pd.read_csv(path, dtype=str, keep_default_na=False)
    table.loc[0, "x_top_amplitude"] = "0.1x"
    table.to_csv(path, index=False)
    again, said = resumed(path)
    assert said and "x_top_amplitude = '0.1x' is not a number" in said[0]
    np.testing.assert_allclose(again["x_top_amplitude"], first["x_top_amplitude"], rtol=1e-9)


def test_a_renamed_header_sets_the_store_aside_and_recomputes_everything(stored):
    path, first = stored
    path.write_text(path.read_text().replace("x_top_amplitude", "amplitude_of_x", 1))
    again, said = resumed(path)
    assert said and "the header lacks x_top_amplitude" in said[0]
    assert path.with_suffix(".csv.unreadable").exists() and len(again) == 2


def test_a_corrupt_parquet_part_is_recomputed(tmp_path):
    path = tmp_path / "rigid.parquet"
    sweep.run("RigidSDS", GRID, store=path, progress=False)
    part = sorted(path.glob("*.parquet"))[0]
    part.write_bytes(part.read_bytes()[:100])
    again, said = resumed(path)
    assert said and "unreadable" in said[0] and len(again) == 2 and len(list(path.glob("*.parquet"))) == 2


# --- the command line: one line, exit code 2, for every user error; Ctrl-C keeps what was done

def toml(tmp_path, text):
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    return str(path)


CLI_CASES = [
    (["simulate", "CompliantSDS", "--set", "I=2.5", "--stop-time", "0.01"], r"I = 2.5 must be a whole number"),
    (["simulate", "CompliantSDS", "--set", "I=inf"], r"I = inf is outside the allowed range"),
    (["simulate", "CompliantSDS", "--set", "zeta=-1"], r"zeta = -1 is outside the allowed range \[0, inf\)"),
    (["simulate", "CompliantLDS", "--set", "spring=7"], r"spring = 7 is outside the allowed range \[1, 4\]"),
    (["simulate", "CompliantSDS", "--stop-time", "inf"], r"stop_time = inf must be a finite time"),
    (["simulate", "CompliantSDS", "--reference", "--stop-time", "-1"], r"stop_time = -1.0 must be a finite time"),
    (["simulate", "CompliantSDS", "--out", "/proc/no-such/x.csv"], r"--out /proc/no-such: cannot write there"),
    (["sweep", "/no/such.toml"], r"/no/such.toml: no such file"),
    (["sweep", "/tmp"], r"/tmp: is a folder, not a TOML file"),
    (["modes", "CompliantSDS", "--set", "zeta=inf"], r"zeta = inf is outside"),
]
TOML_CASES = [
    ('system = "CompliantSDS"\nmastr = "jacobi"\n[grid]\nrpm = [100]\n', r"unknown key 'mastr'"),
    ('system = "CompliantSDS"\nstep = [1]\n[grid]\nrpm = [100]\n', r"step = \[1\] must be a finite time > 0 s"),
    ('system = "CompliantSDS"\ngrid = 5\n', r"grid = 5 must be a table"),
    ('system = "CompliantSDS"\nstart = "a"\n[grid]\nrpm = [100]\n', r"start = 'a' is not one of periodic, rest"),
    ('system = "CompliantSDS"\ncurves = "zeta"\n[grid]\nrpm = [100]\n', r"curves = 'zeta' is not swept"),
    ('system = "CompliantSDS"\n[grid]\n', r"\[grid\] is empty"),
    ('system = ["CompliantSDS", "RigidSDS"]\n[grid]\nzeta = [0.1]\nrpm = [100]\n',
     r"system RigidSDS: point 1 of 1 \(zeta = 0.1, rpm = 100\): RigidSDS has no parameter 'zeta'"),
    ('system = "CompliantSDS"\n[grid]\nrpm = { start = 0, stop = 600 }\n', r"range takes start, stop and num \(missing num\)"),
    ('system = "CompliantSDS"\n[grid\n', r"not valid TOML"),
]


@pytest.mark.parametrize("argv, message", CLI_CASES + [(["sweep", text], message) for text, message in TOML_CASES],
                         ids=lambda v: " ".join(v)[:40] if isinstance(v, list) else None)
def test_a_user_error_is_one_line_and_exit_code_2(tmp_path, capsys, argv, message):
    argv = [toml(tmp_path, a) if "\n" in a else a for a in argv]
    if argv[0] in ("simulate", "sweep") and "--out" not in argv:
        argv += ["--out", str(tmp_path / ("o.csv" if argv[0] == "simulate" else "out"))]
    assert main(argv) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and error.startswith(f"pvard-cosim {argv[0]}: error: ")
    assert __import__("re").search(message, error), error
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())  # nothing run


def command(folder, *argv):
    """The installed command, run from ``folder`` (not the checkout, whose package has no compiled
    loop), with Ctrl-C's default action: a job started in the background (nohup, a CI runner)
    inherits SIGINT ignored, and Python then installs no KeyboardInterrupt for it."""
    return subprocess.Popen([sys.executable, "-m", "pvard_cosim", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=folder,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def test_ctrl_c_stops_a_long_run_and_keeps_the_rows_done(tmp_path):
    out = tmp_path / "long.csv"
    run = command(tmp_path, "simulate", "CompliantSDS", "--stop-time", "5000", "--out", str(out))
    time.sleep(3)  # started and stepping (the import and the first FMU load take under a second)
    run.send_signal(signal.SIGINT)
    _, error = run.communicate(timeout=30)
    assert run.returncode == 130 and error.count("\n") == 1, error
    assert "CompliantSDS: interrupted at t = " in error and f"the rows up to then are in {out}" in error
    kept = pd.read_csv(out)
    assert len(kept) > 100 and kept["time"].is_monotonic_increasing and np.isfinite(kept["x_top"]).all()


def _children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as handle:
            return [int(c) for c in handle.read().split()]
    except FileNotFoundError:
        return []


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as handle:
            return handle.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="worker death with the parent is Linux's prctl")
def test_pool_workers_clean_up_their_fmus_and_die_with_the_sweep(tmp_path):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    env = {**os.environ, "TMPDIR": str(scratch)}
    store = tmp_path / "a.csv"
    code = ("from pvard_cosim import sweep; "
            f"sweep.run('CompliantSDS', {{'rpm': [100.0, 200.0, 300.0, 400.0]}}, store={str(store)!r}, progress=False)")
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=300, cwd=tmp_path)  # the installed package
    assert len(pd.read_csv(store)) == 4
    assert not list(scratch.glob("pvard-fmu-*"))  # every worker removed what it unpacked
    # kill -9 of a sweep: its workers go with it
    many = {"rpm": np.linspace(50, 600, 40).tolist()}
    run = subprocess.Popen([sys.executable, "-c", f"from pvard_cosim import sweep; sweep.run('CompliantSDS', {many!r})"],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
    deadline = time.time() + 60
    while time.time() < deadline and len(_children(run.pid)) < 2:
        time.sleep(0.2)
    workers = _children(run.pid)
    assert workers, "the sweep started no workers"
    run.kill()
    run.wait()
    deadline = time.time() + 20
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.2)
    assert not any(_alive(w) for w in workers)
