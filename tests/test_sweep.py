"""Sweeps: refusal before work, a real Dask LocalCluster, interrupt and resume, the physics
trends of the study, and co-simulated against reference sweeps."""

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pvard_cosim import sweep
from pvard_cosim.modes import modes
from pvard_cosim.physics import spring
from pvard_cosim.sweep.config import load
from pvard_cosim.sweep.metrics import settled_time

BASE = {"I": 20, "J": 1}
METRICS = ["x_top_amplitude", "delta_stack_min", "delta_stack_max", "F_bit_min", "F_bit_mean", "F_bit_max",
           "stroke_used", "energy_dissipated_per_cycle", "settled_time"]


@pytest.mark.parametrize("grid, message", [
    ({"speed": [100]}, "CompliantSDS has no parameter speed"),
    ({"I": [0]}, r"series \(I\) = 0 must be a whole number >= 1"),
    ({"rpm": []}, r"grid\['rpm'\] = \[\] must be a non-empty list of values"),
    ({"plates": [30]}, r"load = 5292\.3 N exceeds what the stack carries before it is flat"),
])
def test_a_bad_grid_is_refused_before_any_work(grid, message, tmp_path):
    store = tmp_path / "results.csv"
    with pytest.raises(ValueError, match=message):
        sweep.run("CompliantSDS", grid, store=store, progress=False)
    assert not store.exists()


def test_a_sweep_on_a_dask_local_cluster(tmp_path):
    table = sweep.run("CompliantSDS", {"rpm": [150.0, 300.0]}, base=BASE, scheduler="local", progress=False)
    assert list(table["rpm"]) == [150.0, 300.0]
    assert table["converged"].all()
    assert set(METRICS) <= set(table.columns)
    # in steady state the rock's work per revolution is what the damping takes: positive
    assert (table["energy_dissipated_per_cycle"] > 0).all()


def test_an_interrupted_sweep_resumes_to_the_uninterrupted_result(tmp_path):
    grid = {"rpm": [120.0, 180.0, 240.0, 300.0]}
    store = tmp_path / "sweep.csv"
    script = (f"from pvard_cosim import sweep; sweep.run('CompliantSDS', {grid!r}, store={str(store)!r}, "
              "progress=False, master='gauss-seidel')")
    process = subprocess.Popen([sys.executable, "-c", script])
    deadline = time.time() + 300
    while time.time() < deadline and (not store.exists() or store.read_text().count("\n") < 2):
        time.sleep(0.2)
    process.send_signal(signal.SIGKILL)
    process.wait()
    done = pd.read_csv(store)
    assert 1 <= len(done) < 4  # killed part-way
    resumed = sweep.run("CompliantSDS", grid, store=store, progress=False, master="gauss-seidel")
    fresh = sweep.run("CompliantSDS", grid, progress=False, master="gauss-seidel")
    assert len(pd.read_csv(store)) == 4  # only the missing points were added
    pd.testing.assert_frame_equal(resumed[["rpm"] + METRICS], fresh[["rpm"] + METRICS], rtol=1e-12)


def lowest_mode(**parameters):
    return modes("CompliantSDS", parameters)["rpm"].iloc[0]


def test_resonance_rises_with_J_and_falls_with_I_and_with_plates():
    assert lowest_mode(J=2) > lowest_mode(J=1)
    assert lowest_mode(I=25) < lowest_mode(I=20) < lowest_mode(I=15)
    assert lowest_mode(plates=4) < lowest_mode(plates=2) < lowest_mode(plates=0)


def test_the_swept_peak_sits_at_the_lowest_mode_and_damping_lowers_it():
    mode = lowest_mode()
    speeds = [0.8 * mode, mode, 1.2 * mode]
    table = sweep.run("CompliantSDS", {"zeta": [0.15, 0.45], "rpm": speeds}, master="iterative", step=2e-3,
                      progress=False)
    light, heavy = (table[table["zeta"] == z].set_index("rpm")["x_top_amplitude"] for z in (0.15, 0.45))
    assert light.idxmax() == pytest.approx(mode)
    assert heavy.max() < light.max()


def test_below_flattening_the_amplitude_scales_with_the_excitation():
    # away from resonance the response is linear: twice the rock amplitude, twice the top's
    table = sweep.run("CompliantSDS", {"amplitude": [0.25e-3, 0.5e-3]}, base={"rpm": 150.0}, master="iterative",
                      step=2e-3, progress=False)
    small, large = table.sort_values("amplitude")["x_top_amplitude"]
    assert large / small == pytest.approx(2.0, rel=0.02)


def test_co_simulated_and_reference_sweeps_agree():
    grid = {"rpm": [150.0, 300.0]}
    cosimulated = sweep.run("CompliantSDS", grid, master="iterative", step=1e-3, progress=False)
    reference = sweep.run("CompliantSDS", grid, reference=True, progress=False)
    np.testing.assert_allclose(cosimulated["x_top_amplitude"], reference["x_top_amplitude"], rtol=0.01)
    np.testing.assert_allclose(cosimulated["F_bit_mean"], reference["F_bit_mean"], rtol=1e-3)


def test_a_steady_sine_sampled_out_of_step_with_its_period_counts_as_settled():
    # 2 ms samples and a 1/6 s revolution: boundaries fall between samples and drift; the exact
    # revolution means keep the cycle-to-cycle change far below SETTLE anyway
    period = 60.0 / 360.0
    t = np.arange(0.0, 3.0 + 1e-9, 2e-3)
    steady = pd.DataFrame({"time": t, "x_top": 1e-3 + 2.7e-4 * np.sin(2 * np.pi * t / period + 0.3)})
    assert settled_time(steady, period) == pytest.approx(period)
    growing = steady.assign(x_top=steady["x_top"] * (1 + 0.01 * t))  # 1 % per second: not periodic
    assert np.isnan(settled_time(growing, period))


def test_a_point_that_fails_is_kept_with_its_error_and_the_sweep_goes_on(tmp_path):
    # Jacobi at 1 ms diverges on the rigid system (validation.md); the other master does not
    table = sweep.run("RigidSDS", {"rpm": [3000.0]}, master="jacobi", step=1e-3, store=tmp_path / "rigid.csv",
                      progress=False)
    row = table.iloc[0]
    assert "diverged at t =" in row["error"] and not row["converged"] and np.isnan(row["x_top_amplitude"])
    assert len(pd.read_csv(tmp_path / "rigid.csv")) == 1  # recorded: a resumed sweep does not redo it


@pytest.mark.parametrize("config", sorted((Path(__file__).parent.parent / "examples").glob("*.toml")),
                         ids=lambda p: p.stem)
def test_every_example_configuration_is_a_valid_sweep(config):
    loaded = load(config)
    systems = loaded["system"] if isinstance(loaded["system"], list) else [loaded["system"]]
    for system in systems:
        assert sweep.points_of(system, loaded["grid"], loaded["base"])  # refuses a bad name or value


@pytest.mark.parametrize("number", [1, 2, 3, 4])
def test_the_lds_stack_goes_flat_at_its_own_stroke_and_is_limited_by_the_tools_32_mm(number):
    # Table 6 discs, 20 in series: #1's stack (33 mm) is longer than the tool's travel (32 mm,
    # chapter 6), so the tool runs out of stroke first; #2-#4 go flat inside it
    flat_at, travel = sweep.strokes_of("CompliantLDS", {"spring": number, "wob": 5e3})
    assert flat_at == pytest.approx(20 * spring(f"LDS-{number}").free_height)
    assert travel == 32e-3
    assert (flat_at > travel) == (number == 1)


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
