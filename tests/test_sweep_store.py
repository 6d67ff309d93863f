"""Tests of pvard_cosim.sweep.store: a sweep resumed from its store, and stores torn, corrupted or another's."""

import os
import re
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pandas as pd
import pytest

from pvard_cosim import sweep
from sweep_helpers import GRID, METRICS


def test_an_unwritable_store_is_refused_before_the_first_point():
    with pytest.raises(ValueError, match=r"store = /proc/no-such-folder/a.csv is not writable"):
        sweep.run("CompliantSDS", {"rpm": [100, 200]}, store="/proc/no-such-folder/a.csv", progress=False)


@pytest.mark.slow
def test_an_interrupted_sweep_resumes_to_the_uninterrupted_result(tmp_path):
    # lightly damped points near the resonance take longest: killed after the first row is stored
    grid = {"zeta": [0.05], "rpm": [150.0, 180.0, 200.0, 205.0, 210.0, 215.0, 220.0, 230.0, 250.0, 300.0]}
    store = tmp_path / "sweep.csv"
    script = (f"from pvard_cosim import sweep; sweep.run('CompliantSDS', {grid!r}, store={str(store)!r}, "
              "progress=False)")
    # run where the installed package, not a source checkout's, is imported
    process = subprocess.Popen([sys.executable, "-c", script], cwd=tmp_path)
    deadline = time.time() + 300
    while time.time() < deadline and (not store.exists() or store.read_text().count("\n") < 2):
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()
    done = pd.read_csv(store)
    assert 1 <= len(done) < len(grid["rpm"])  # killed part-way
    resumed = sweep.run("CompliantSDS", grid, store=store, progress=False)
    fresh = sweep.run("CompliantSDS", grid, progress=False)
    assert len(pd.read_csv(store)) == len(grid["rpm"])  # only the missing points were added
    pd.testing.assert_frame_equal(resumed[["rpm"] + METRICS], fresh[["rpm"] + METRICS], rtol=1e-12)


def test_a_parquet_store_resumes_only_the_missing_points(tmp_path):
    grid = {"rpm": [150.0, 300.0]}
    store = tmp_path / "sweep.parquet"
    first = sweep.run("CompliantSDS", grid, store=store, progress=False)
    parts = sorted(store.glob("*.parquet"))
    assert len(parts) == 2
    parts[1].unlink()  # as if the run had been killed before the second point
    kept = parts[0].stat().st_mtime_ns
    resumed = sweep.run("CompliantSDS", grid, store=store, progress=False)
    assert parts[0].stat().st_mtime_ns == kept and len(list(store.glob("*.parquet"))) == 2
    pd.testing.assert_frame_equal(resumed[["rpm"] + METRICS], first[["rpm"] + METRICS], rtol=1e-12)


def warned_resume(path, **options):
    """The sweep of GRID on RigidSDS resumed from the store ``path``: its table, and what it warned of the store."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        table = sweep.run("RigidSDS", GRID, store=path, progress=False, **options)
    return table, [str(w.message) for w in caught if "store" in str(w.message)]


# --- stores that were torn, corrupted or renamed: those rows are recomputed, with a warning

@pytest.fixture
def stored(tmp_path):
    path = tmp_path / "rigid.csv"
    table = sweep.run("RigidSDS", GRID, store=path, progress=False)
    return path, table


def resumed(path):
    """The stores of ``stored`` resumed: the table, and the store's warnings one by one."""
    return warned_resume(path)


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


@pytest.mark.parametrize("changes, said", [
    ({"x_top_amplitude": "1e300"}, "x_top_amplitude = 1e+300 m with no error: the travel check marks"),
    ({"F_bit_min": "1e9"}, "F_bit_min = 1e+09 is above F_bit_mean"),
    ({"energy_dissipated_per_cycle": "-1.0", "converged": "True"},
     "energy_dissipated_per_cycle = -1 J in a steady state: the string only dissipates"),
    ({"converged": "True", "error": "the co-simulation is not accurate here"}, "marked converged with an error"),
])
def test_a_row_whose_numbers_break_the_physics_is_recomputed(stored, changes, said):
    # every stored row meets the bounds any run's does; one that does not is no run's (a hand edit,
    # another tool's file): recomputed with a warning, as a torn row
    path, first = stored
    table = pd.read_csv(path, dtype=str, keep_default_na=False)
    last = len(table) - 1  # the excited point (the first is at rest)
    for column, value in changes.items():
        table.loc[last, column] = value
    table.to_csv(path, index=False)
    again, warned = resumed(path)
    assert warned and said in warned[0]
    np.testing.assert_allclose(again["x_top_amplitude"], first["x_top_amplitude"], rtol=1e-9)


def test_a_rounding_level_energy_is_no_physics_broken(stored):
    # -3e-15 J a cycle where the string barely moves is rounding (the main job's Figure 33 had one)
    path, first = stored
    table = pd.read_csv(path, dtype=str, keep_default_na=False)
    table.loc[len(table) - 1, "energy_dissipated_per_cycle"] = "-2.88658e-15"
    table.to_csv(path, index=False)
    again, warned = resumed(path)
    assert not warned and (again["energy_dissipated_per_cycle"] == -2.88658e-15).any()  # kept, not recomputed


def test_a_row_longer_than_the_csv_modules_field_limit_still_resumes(stored):
    path, first = stored
    table = pd.read_csv(path, dtype=str, keep_default_na=False)
    table.loc[0, "error"] = "x" * 200_000  # an FMU's log can be long; csv reads 131 072 characters a field
    table.to_csv(path, index=False)
    again, _ = resumed(path)
    assert len(again) == len(first)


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


# --- a resume takes only rows this sweep would have computed, and only sound ones ----------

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


def resumed_without_bistable(path):
    """As ``resumed``, for the stores of ``rigid_store`` (no bistability judged), the warnings in one string."""
    table, said = warned_resume(path, bistable=False)
    return table, " ".join(said)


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
    again, said = resumed_without_bistable(path)
    assert reason in said
    np.testing.assert_allclose(again["x_top_amplitude"], first["x_top_amplitude"], rtol=1e-9)


def test_a_point_stored_twice_counts_once(rigid_store):
    path, _ = rigid_store
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines + [lines[1]]) + "\n")
    again, said = resumed_without_bistable(path)
    assert len(again) == 2 and "1 point(s) stored more than once" in said


def test_a_folder_inside_a_parquet_store_is_left_alone(tmp_path):
    path = tmp_path / "rigid.parquet"
    sweep.run("RigidSDS", GRID, store=path, progress=False, bistable=False)
    (path / "notes.parquet").mkdir()
    again, _ = resumed_without_bistable(path)
    assert len(again) == 2 and (path / "notes.parquet").is_dir()


def test_a_store_that_is_not_a_file_of_ours_is_refused_before_any_point(tmp_path):
    from pvard_cosim import sweep

    (tmp_path / "theirs.csv").write_text("their data\n")
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "store.csv").symlink_to(tmp_path / "theirs.csv")
    with pytest.raises(ValueError, match=r"store = .*store.csv: is a link to .*theirs.csv, outside its folder"):
        sweep.run("CompliantSDS", {"rpm": [300.0]}, store=tmp_path / "runs" / "store.csv", progress=False)
    (tmp_path / "runs" / "full.csv").symlink_to("/dev/full")
    with pytest.raises(ValueError, match=r"store = .*full.csv: is a link to /dev/full, outside its folder"):
        sweep.run("CompliantSDS", {"rpm": [300.0]}, store=tmp_path / "runs" / "full.csv", progress=False)
    assert (tmp_path / "theirs.csv").read_text() == "their data\n"


def test_a_whole_write_never_renames_over_what_is_not_a_file(tmp_path):
    from pvard_cosim.support.files import write_text

    os.mkfifo(tmp_path / "pipe")
    with pytest.raises(ValueError, match="is a socket or a pipe, not a file to write"):
        write_text(tmp_path / "pipe", "rows")
    assert (tmp_path / "pipe").is_fifo() and not list(tmp_path.glob(".*.tmp"))


@pytest.mark.parametrize("record, message", [
    (b"[1, 2]", r"is not a record of what made the store's rows \(a JSON object\), but \[1, 2\]"),
    (b"garbage", r"cannot be read as the record of what made the store's rows \(Expecting value"),
    (b"\xff\xfe\x00", r"cannot be read as the record .*'utf-8' codec can't decode"),
    (None, r"store = .*x.csv.made_by.json: is a folder, not a file to write"),
])
def test_a_made_by_record_that_is_not_one_is_refused_naming_the_file(tmp_path, record, message):
    from pvard_cosim import sweep

    store, made = tmp_path / "x.csv", tmp_path / "x.csv.made_by.json"
    store.write_text("rpm\n0\n")
    made.mkdir() if record is None else made.write_bytes(record)
    with pytest.raises(ValueError, match=message):
        sweep.run("CompliantSDS", {"rpm": [0.0]}, store=store, progress=False)


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_a_store_made_with_another_base_is_refused_before_any_point(tmp_path, suffix):
    # a store made without plates, resumed with base={"plates": 3}: refused at once, naming plates
    # (it was refused only at the first append, after computing it, and a Parquet store mixed both)
    store = tmp_path / f"runs{suffix}"
    sweep.run("RigidSDS", {"rpm": [0.0]}, store=store, progress=False)
    started = time.perf_counter()
    with pytest.raises(ValueError, match=r"holds another sweep's rows \(its rows do not set plates\)"):
        sweep.run("RigidSDS", {"rpm": [0.0, 300.0]}, base={"plates": 3}, store=store, progress=False)
    assert time.perf_counter() - started < 2  # before the 300 rpm point ran
