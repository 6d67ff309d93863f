"""Tests of pvard_cosim.cli, the command line: its files, one-line errors with exit code 2, Ctrl-C and SIGTERM."""

import os
import re
import signal
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from command_helpers import command, started
from pvard_cosim.cli import main
from pvard_cosim.physics import spring

# --- what the verbs write ----------------------------------------------------------------------

@pytest.mark.parametrize("number", [20, 40, 41, 42, 43])
def test_figure_files(tmp_path, number):
    assert main(["spring-curve", "--figure", str(number), "--out", str(tmp_path)]) == 0
    table = pd.read_csv(tmp_path / f"figure_{number}.csv")
    assert (tmp_path / f"figure_{number}.png").stat().st_size > 10_000
    assert {"panel", "curve", "I", "J", "mu_edge", "mu_surface", "deflection_mm", "loading_N", "unloading_N"} <= set(table)
    assert (table["loading_N"] >= table["unloading_N"]).all()


def test_stack_by_dimensions_in_inches_equals_the_catalogue_spring(tmp_path):
    args = ["spring-curve", "--outer-diameter", "1.5", "--inner-diameter", "0.755", "--thickness", "0.045",
            "--height", "0.093", "--units", "in", "-I", "20", "-J", "1", "--mu", "0.2,0.1", "--mu", "0,0",
            "--out", str(tmp_path)]
    assert main(args) == 0
    table = pd.read_csv(tmp_path / "spring_curve.csv")
    assert set(table["curve"]) == {"mu_e=0.2, mu_s=0.1", "mu_e=0, mu_s=0"}
    frictionless = table[table["curve"] == "mu_e=0, mu_s=0"]
    stroke_mm = 20 * spring("9712K86").free_height * 1e3
    assert frictionless["deflection_mm"].max() == pytest.approx(stroke_mm)


def test_bad_dimensions_exit_with_the_message(tmp_path, capsys):
    args = ["spring-curve", "--outer-diameter", "20", "--inner-diameter", "30", "--thickness", "1", "--height", "2",
            "--out", str(tmp_path)]
    assert main(args) == 2
    assert "inner_diameter = 0.03 is outside the allowed range (0, 0.02)" in capsys.readouterr().err


@pytest.mark.slow
def test_an_operating_map_marks_the_flat_stack_at_resonance(tmp_path):
    # 2 x 2 grid plus one point per amplitude at the natural frequency (295.8 rpm at the defaults, no
    # plates: the study's "300 rpm"): at resonance 2 mm of rock motion flattens the stack (I h = 24.4 mm), 0.2 mm does not
    args = ["map", "CompliantSDS", "--points", "2", "--x-range", "100", "400", "--y-range", "0.2e-3", "2e-3",
            "--out", str(tmp_path)]
    assert main(args) == 0
    table = pd.read_csv(tmp_path / "map_CompliantSDS_rpm_amplitude.csv")
    assert (tmp_path / "map_CompliantSDS_rpm_amplitude.png").exists()
    resonance = table[~table["rpm"].isin([100.0, 400.0])].set_index("amplitude")
    assert len(table) == 6 and resonance["rpm"].iloc[0] == pytest.approx(295.8, abs=0.1)
    assert resonance.loc[2e-3, "flat"] and not resonance.loc[0.2e-3, "flat"]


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


# --- one line, exit code 2, for every user error; nothing made ------------------------------

def toml(tmp_path, text):
    path = tmp_path / "sweep.toml"
    path.write_text(text)
    return str(path)


CLI_CASES = [
    # a map runs from low to high (a reversed range lost its resonance points); each option named
    (["map", "CompliantSDS", "--x-range", "600", "50"], r"--x-range \(600, 50\) must run from low to high"),
    (["map", "CompliantSDS", "--x-range", "100", "100"], r"--x-range \(100, 100\) must run from low to high"),
    (["map", "CompliantSDS", "--y-range", "2e-3", "1e-3"], r"--y-range \(0.002, 0.001\) must run from low to high"),
    (["map", "CompliantSDS", "--x", "bogus"], r"--x 'bogus' is not a parameter of CompliantSDS: one of I, J, plates"),
    (["map", "CompliantSDS", "--x-range", "-5", "600"], r"--x-range \(-5, 600\): rpm = -5 is outside the allowed"),
    (["simulate", "CompliantSDS", "--set", "I=2.5", "--stop-time", "0.01"], r"I = 2.5 must be a whole number"),
    (["simulate", "CompliantSDS", "--set", "I=inf"], r"I = inf is outside the allowed range"),
    (["simulate", "CompliantSDS", "--set", "zeta=-1"], r"zeta = -1 is outside the allowed range \[0, 100\]"),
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
     r"--y-range \(-0.001, 0.001\): amplitude = -0.001 is outside the allowed range \[0, inf\)"),
    (["study", "--rpm-step", "0"], r"argument --rpm-step: '0' must be a whole number >= 1"),
    (["study", "--rpm-step", "-10"], r"argument --rpm-step: '-10' must be a whole number >= 1"),
    (["study", "--only", "figure33,figure99"], r"only = figure99: the stages are spring-curves, figure33, .*, advice"),
    (["study", "--only", ""], r"only = nothing: the stages are spring-curves"),
    (["validate", "--case", "rigid", "--steps", "1e308"], r"--steps 1e\+308 s is not shorter than the 'rigid' case's run"),
    (["map", "CompliantSDS", "--points", "99999999999999999999"], r"points = 99999999999999999999 makes a map of 1e\+40"),
    (["spring-curve", "--spring", "9712K86", "-I", "99999999999999999999"], r"I\) = 99999999999999999999 must be a whole"),
], ids=lambda v: " ".join(v)[:40] if isinstance(v, list) else None)
def test_a_bad_argument_is_one_line_and_exit_code_2(tmp_path, capsys, argv, message):
    out = tmp_path / "out"
    assert main(argv + ["--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and error.startswith(f"pvard-cosim {argv[0]}: error: "), error
    assert re.search(message, error), error
    assert not out.exists()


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


def test_build_check_of_a_missing_folder_makes_nothing(tmp_path, capsys):
    assert main(["build", "--check", "--out", str(tmp_path / "none")]) == 2
    assert "no such folder; nothing to check" in capsys.readouterr().err and not (tmp_path / "none").exists()


# --- signals: Ctrl-C stops a verb at once with exit 130 and keeps what it computed -----------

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


def test_sigterm_stops_a_long_run_keeps_its_rows_and_says_so_with_exit_143(tmp_path):
    out = tmp_path / "long.csv"
    run = command(tmp_path, "simulate", "CompliantSDS", "--stop-time", "5000", "--no-plot", "--out", str(out))
    time.sleep(3)
    run.send_signal(signal.SIGTERM)
    _, error = run.communicate(timeout=30)
    assert run.returncode == 143 and error.count("\n") == 1 and error.startswith("pvard-cosim simulate: SIGTERM: "), error
    kept = pd.read_csv(out)
    assert len(kept) > 100 and f"interrupted at t = {kept['time'].iloc[-1]:g} s" in error


def test_sigterm_while_the_command_starts_is_one_line_and_exit_143(tmp_path):
    run = started(tmp_path, "simulate", "CompliantSDS", "--stop-time", "30", "--out", str(tmp_path / "r.csv"))
    time.sleep(0.3)  # the package loads (the interpreter itself, before any of our code, is the first 20-50 ms)
    os.killpg(run.pid, signal.SIGTERM)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 143 and "Traceback" not in err and err.count("\n") == 1, err
    if "while starting" in err:  # (on a fast machine the run may have begun: then its rows are kept)
        assert not (tmp_path / "r.csv").exists()


def test_a_signal_after_the_command_finished_is_said_and_cuts_nothing_short(capfd):
    # the command's last moments (its handlers gone, the interpreter exiting) ended with rc -15 and no word
    before = signal.getsignal(signal.SIGTERM)
    try:
        assert main(["--version"], last=True) == 0
        os.kill(os.getpid(), signal.SIGTERM)  # handled at the next bytecode: this process goes on
        time.sleep(0.01)
        assert "SIGTERM after the command finished; what it wrote is complete" in capfd.readouterr().err
    finally:
        signal.signal(signal.SIGTERM, before)


def test_ctrl_c_while_the_command_starts_is_one_line_and_exit_130(tmp_path):
    run = started(tmp_path, "simulate", "CompliantSDS", "--stop-time", "30", "--out", str(tmp_path / "r.csv"))
    time.sleep(0.3)  # the verbs' modules load
    os.killpg(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130 and "Traceback" not in err and err.count("\n") == 1, err


@pytest.mark.slow
def test_ctrl_c_during_the_reference_keeps_the_rows_it_computed(tmp_path):
    out = tmp_path / "ref.csv"
    run = started(tmp_path, "simulate", "CompliantSDS", "--reference", "--stop-time", "60", "--out", str(out))
    time.sleep(6)
    os.killpg(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130, err
    assert len(pd.read_csv(out)) > 100  # the slices integrated before the signal


@pytest.mark.slow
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


def test_the_version_is_the_packages(capsys):
    from pvard_cosim import __version__

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"pvard-cosim {__version__}"


# --- one operating point: the FMUs' defaults are the report's ----------------------------------

FIGURE_33 = Path(__file__).parents[1] / "docs" / "study" / "figure33.csv"  # the main job's committed run
# fmpy records 626 rows over its 5 s (8 ms apart, 25 a revolution at 300 rpm): a sampled peak
# falls short of the true one by up to 1 - cos(pi / 25) = 0.8 %, hence 1 %
SAMPLED = 0.01


def report_point(rpm=300.0, zeta=0.15):
    table = pd.read_csv(FIGURE_33)
    (row,) = table[(table["rpm"] == rpm) & (table["zeta"] == zeta)].itertuples()
    assert row.converged and row.plates == 0 and row.I == 20 and row.J == 1 and row.amplitude == 0.5e-3
    return row


def test_the_command_line_fmpy_and_the_report_agree_at_the_default_operating_point(tmp_path, capsys):
    from fmpy import simulate_fmu

    from pvard_cosim.catalog import FMUS

    point = report_point()
    assert main(["simulate", "CompliantSDS", "--out", str(tmp_path / "run.csv")]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("CompliantSDS at its defaults, the study's operating point: I = 20, J = 1, plates = 0, "
                              "zeta = 0.15, a = 0.5 mm, rpm = 300")
    ours = float(re.search(r"steady state from [\d.]+ s: top-mass amplitude ([\d.]+) mm", printed)[1])
    assert ours == pytest.approx(point.x_top_amplitude * 1e3, rel=SAMPLED)
    assert (tmp_path / "run.png").stat().st_size > 0  # drawn beside the CSV by default
    result = simulate_fmu(str(FMUS / "CompliantSDS.fmu"))  # fmpy with its own defaults, as `fmpy simulate` runs it
    last = result["time"] >= result["time"][-1] - 60.0 / 300.0 - 1e-9
    assert np.ptp(result["x_top"][last]) / 2 == pytest.approx(point.x_top_amplitude, rel=SAMPLED)


def test_simulate_says_what_it_ran_at_and_what_the_stack_did(tmp_path, capsys):
    assert main(["simulate", "CompliantSDS", "--set", "amplitude=2e-3", "--set", "rpm=290", "--no-plot",
                 "--out", str(tmp_path / "run.csv")]) == 0
    printed = capsys.readouterr().out
    assert "but a = 2 mm (default 0.5 mm), rpm = 290 (default 300)" in printed
    # 2 mm at resonance: the stack lifts off (the study's flat/lift-off regime above 1.4 mm)
    assert re.search(r"stack compression -[\d.]+ mm to [\d.]+ mm \(lifts off: lift-off at 0, flat at 24.4 mm\)", printed)
    assert not (tmp_path / "run.png").exists()


# --- nothing of the user's written over ---------------------------------------------------------

@pytest.mark.parametrize("make, kind", [
    (lambda tmp: Path("/dev/full"), "is a device"),
    (lambda tmp: (tmp / "folder").mkdir() or tmp / "folder", "is a folder"),
    (lambda tmp: os.mkfifo(tmp / "pipe") or tmp / "pipe", "is a socket or a pipe"),
    (lambda tmp: (tmp / "out").mkdir() or (tmp / "out" / "x.csv").symlink_to(tmp / "theirs.csv") or
     tmp / "out" / "x.csv", "is a link to .*theirs.csv, outside its folder"),
])
def test_an_out_that_is_not_a_file_of_ours_is_refused_before_the_run(tmp_path, capsys, make, kind):
    (tmp_path / "theirs.csv").write_text("their data\n")
    out = make(tmp_path)
    started = time.perf_counter()
    assert main(["simulate", "CompliantSDS", "--stop-time", "30", "--out", str(out)]) == 2
    assert time.perf_counter() - started < 5  # refused before the 30 s run, not after it
    assert re.search(f"--out {re.escape(str(out))}: {kind}(, not a file to write)?; it is not written over",
                     capsys.readouterr().err)
    assert (tmp_path / "theirs.csv").read_text() == "their data\n"
    assert not list(tmp_path.glob(".*.tmp")) and not list(tmp_path.glob("*/.*.tmp"))


def test_a_grid_range_too_large_is_refused_before_its_values_are_made(tmp_path, capsys):
    # 10**9 speeds took 24 GB (killed) before the 10**6-point limit was checked
    config = tmp_path / "huge.toml"
    config.write_text('system = "CompliantSDS"\n[grid]\nrpm = { start = 0, stop = 600, num = 1000000000 }\n')
    assert main(["sweep", str(config), "--out", str(tmp_path / "out")]) == 2
    assert "grid.rpm.num = 1000000000 is more than a sweep runs (1e+06 points)" in capsys.readouterr().err


def test_a_replacement_that_cannot_be_instantiated_is_one_line(tmp_path, capsys):
    import zipfile

    from pvard_cosim.catalog import FMUS

    with zipfile.ZipFile(FMUS / "BitRock.fmu") as theirs, zipfile.ZipFile(tmp_path / "nobin.fmu", "w") as ours:
        for item in theirs.infolist():
            if not item.filename.startswith("binaries/linux64/"):  # built for other platforms only
                ours.writestr(item, theirs.read(item))
    assert main(["simulate", "CompliantSDS", "--replace", f"rock={tmp_path / 'nobin.fmu'}", "--no-plot",
                 "--out", str(tmp_path / "r.csv")]) == 2
    assert re.search(r"nobin.fmu: cannot be instantiated on this machine \(Cannot find shared library",
                     capsys.readouterr().err)


@pytest.mark.parametrize("text, message", [
    ("a = " + "[" * 2000 + "]" * 2000 + "\n", r"nested deeper than a configuration can be"),  # not RecursionError
    ('system = "CompliantSDS"\n[grid]\n' + "k" * 100_000 + " = [1]\n",
     r"point 1 of 1 \('kkkkkkkkkkkk\.\.\.kkkkkkkkkkkkk' = 1\): CompliantSDS has no parameter 'kkkkkkkkkkkk\.\.\.kkkkkkkkkkkkk'"),
])
def test_a_message_names_its_cause_and_stays_one_line(tmp_path, capsys, text, message):
    config = tmp_path / "bad.toml"
    config.write_text(text)
    assert main(["sweep", str(config), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err) and len(err) < 1000


def test_a_damping_ratio_beyond_any_rubber_is_refused_by_name(tmp_path, capsys):
    # it was refused only at the FMU's initialisation, as "rubber.d = inf"
    assert main(["simulate", "CompliantSDS", "--set", "zeta=1e308", "--out", str(tmp_path / "z.csv")]) == 2
    assert "zeta = 1e+308 is outside the allowed range [0, 100]" in capsys.readouterr().err
