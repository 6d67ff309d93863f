"""Sweeps: refusal before work, a real Dask LocalCluster, interrupt and resume, the physics
trends of the study, and co-simulated against reference sweeps."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from pvard_cosim import cosimulate, sweep
from pvard_cosim.master.excitation import sampling_step
from pvard_cosim.modes import modes
from pvard_cosim.physics import spring
from pvard_cosim.sweep.config import load
from pvard_cosim.travel import strokes_of
from pvard_cosim.analysis.steady_state import SETTLE, STALL_FROM, persistence, settled_time, stalled

BASE = {"I": 20, "J": 1}
METRICS = ["x_top_amplitude", "delta_stack_min", "delta_stack_max", "F_bit_min", "F_bit_mean", "F_bit_max",
           "stroke_used", "energy_dissipated_per_cycle", "energy_error", "settled_time"]


@pytest.mark.parametrize("grid, message", [
    ({"speed": [100]}, "CompliantSDS has no parameter 'speed'"),
    ({"I": [0]}, r"I = 0 is outside the allowed range \[1, 2147483647\]"),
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


def lowest_mode(**parameters):
    return modes("CompliantSDS", parameters)["rpm"].iloc[0]


def test_no_plates_is_the_operating_point_that_matches_both_results_of_the_study():
    # the study: I = 20, J = 1 "can resonate successfully at 300 rpm" and, at zeta = 0.15, its
    # springs go flat "at amplitudes greater than 1.4 mm". With no plates: 296 rpm, and flat at
    # resonance at 2 mm but not at 1.4 mm; with two plates it resonates at 214 rpm and is flat at 1.4 mm
    for plates, resonance, flat_at_1_4 in ((0, 296.0, False), (2, 214.0, True)):
        mode = lowest_mode(plates=plates)
        assert mode == pytest.approx(resonance, abs=1.0)
        table = sweep.run("CompliantSDS", {"amplitude": [1.4e-3, 2.0e-3]}, base={"plates": plates, "rpm": mode},
                          progress=False)
        assert list(table["flat"]) == [flat_at_1_4, True]


def test_resonance_rises_with_J_and_falls_with_I_and_with_plates():
    assert lowest_mode(J=2) > lowest_mode(J=1)
    assert lowest_mode(I=25) < lowest_mode(I=20) < lowest_mode(I=15)
    assert lowest_mode(plates=4) < lowest_mode(plates=2) < lowest_mode(plates=0)


def test_the_swept_peak_sits_at_the_lowest_mode_and_damping_lowers_it():
    mode = lowest_mode()
    speeds = [0.8 * mode, mode, 1.2 * mode]
    table = sweep.run("CompliantSDS", {"zeta": [0.15, 0.45], "rpm": speeds}, progress=False)
    light, heavy = (table[table["zeta"] == z].set_index("rpm")["x_top_amplitude"] for z in (0.15, 0.45))
    assert light.idxmax() == pytest.approx(mode)
    assert heavy.max() < light.max()


def test_below_flattening_the_amplitude_scales_with_the_excitation():
    # away from resonance the response is linear: twice the rock amplitude, twice the top's
    table = sweep.run("CompliantSDS", {"amplitude": [0.25e-3, 0.5e-3]}, base={"rpm": 150.0}, progress=False)
    small, large = table.sort_values("amplitude")["x_top_amplitude"]
    assert large / small == pytest.approx(2.0, rel=0.02)


def test_co_simulated_and_reference_sweeps_agree():
    grid = {"rpm": [150.0, 300.0]}
    cosimulated = sweep.run("CompliantSDS", grid, progress=False)
    reference = sweep.run("CompliantSDS", grid, engine="reference", progress=False)
    np.testing.assert_allclose(cosimulated["x_top_amplitude"], reference["x_top_amplitude"], rtol=0.01)
    np.testing.assert_allclose(cosimulated["F_bit_mean"], reference["F_bit_mean"], rtol=1e-3)


MODE = pd.DataFrame({"omega": [20.0], "zeta": [0.02]})  # a lightly damped mode, decay rate 0.4 / s


def test_a_decaying_transient_is_waited_out_until_its_remainder_is_below_the_settle_threshold():
    # a steady response plus a free transient of the mode: settled once what the transient still
    # has to change (its size at the start of a revolution) is below SETTLE of the amplitude, two
    # revolutions running: between the moment it is and three revolutions later
    period, amplitude, transient = 0.3, 1e-3, 3e-4
    decay, omega = 0.02 * 20.0, 20.0 * np.sqrt(1 - 0.02**2)
    t = np.arange(0.0, 40.0 + 1e-9, period / 100)
    x = amplitude * np.sin(2 * np.pi * t / period) + transient * np.exp(-decay * t) * np.sin(omega * t)
    settled = settled_time(pd.DataFrame({"time": t, "x_top": x}), period, persistence(MODE, period))
    gone = np.log(transient / (SETTLE * amplitude)) / decay  # when the transient is down to SETTLE
    assert gone <= settled <= gone + 3 * period
    steady = pd.DataFrame({"time": t, "x_top": amplitude * np.sin(2 * np.pi * t / period)})
    assert settled_time(steady, period, persistence(MODE, period)) == pytest.approx(3 * period)


def test_a_run_that_cannot_settle_in_time_is_stopped_as_unsettled_and_one_that_can_runs_on():
    period, amplitude, longest = 0.3, 1e-3, 40.0
    t = np.arange(0.0, longest + 1e-9, period / 100)
    steady = amplitude * np.sin(2 * np.pi * t / period)
    persist = persistence(MODE, period)

    def verdicts(x, until):  # stalled() at each check (every revolution) up to ``until``
        return [stalled({"time": t[:n], "x_top": x[:n]}, period, persist, longest)
                for n in range(100, len(t), 100) if t[n - 1] <= until]

    # the mode's transient (0.4 / s) settles well within the run: never stopped
    decaying = steady + 3e-4 * np.exp(-0.4 * t) * np.sin(20.0 * t)
    settled = settled_time({"time": t, "x_top": decaying}, period, persist)
    assert settled < longest and not any(verdicts(decaying, settled))
    # a response that beats at 5 % for ever (a locked or chaotic one), or whose transient decays
    # at 0.05 / s (it would need 2.5 times the run): stopped when judged, and not before
    for never in (steady + 5e-5 * np.sin(21.0 * t), steady + 3e-4 * np.exp(-0.05 * t) * np.sin(20.0 * t)):
        judged = verdicts(never, longest)
        first = judged.index(True)
        assert (first + 1) * period == pytest.approx(STALL_FROM * longest, abs=period)


def test_a_group_answered_by_a_row_runs_no_more_of_its_points(tmp_path, monkeypatch):
    # one worker, so the order is the stream's: each group's first row answers it, the rest of
    # the group is not run; stored rows answer their groups in a rerun, which then runs nothing
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    points = [{"zeta": zeta, "amplitude": a, "rpm": 0.0} for zeta in (0.15, 0.3) for a in (1e-4, 2e-4, 3e-4)]
    store = tmp_path / "groups.csv"
    enough = (lambda p: p["zeta"], lambda row: True)
    table = sweep.run_points("CompliantSDS", points, store=store, progress=False, bistable=False, enough=enough)
    assert sorted(zip(table["zeta"], table["amplitude"])) == [(0.15, 1e-4), (0.3, 1e-4)]
    again = sweep.run_points("CompliantSDS", points, store=store, progress=False, bistable=False, enough=enough)
    assert len(again) == 2 and len(pd.read_csv(store)) == 2
    never = sweep.run_points("CompliantSDS", points, progress=False, bistable=False,
                             enough=(lambda p: p["zeta"], lambda row: False))
    assert len(never) == len(points)


def _dies_at_two(x):
    if x == 2:
        os._exit(3)  # the worker process itself dies
    time.sleep(0.1)
    return x


def test_a_worker_that_dies_in_a_stream_leaves_every_call_answered():
    # the pool takes no call after a death: each later one is answered with it, none is lost,
    # and the stream does not raise (the sweep then says which points were not run)
    calls = iter([(x,) for x in range(6)])
    with sweep.Workers(None) as workers:
        answered = dict(workers.stream(_dies_at_two, lambda: next(calls, None)))
    assert sorted(answered) == [(x,) for x in range(6)]
    assert isinstance(answered[(2,)], BaseException) and isinstance(answered[(5,)], BaseException)


def test_a_periodic_start_reaches_the_steady_state_of_a_long_run_from_rest_sooner():
    point = {"zeta": 0.15, "rpm": 200.0}
    rows = {start: sweep.simulate_point("CompliantSDS", point, start=start) for start in sweep.STARTS}
    assert rows["periodic"]["simulated_time"] < rows["rest"]["simulated_time"]
    long = cosimulate("CompliantSDS", stop_time=30.0, parameters=point, step=sampling_step(0.3, 1e-3))
    last = long[long["time"] >= 30.0 - 0.3 - 1e-9]
    assert rows["periodic"]["x_top_amplitude"] == pytest.approx(np.ptp(last["x_top"]) / 2, rel=SETTLE)


def test_the_explicit_masters_rows_are_flagged_where_their_energy_residual_shows_them_wrong():
    # the grid: Gauss-Seidel at 1 ms gave metres at 100 rpm, flagged converged; now each
    # point is within 2 % of the reference or flagged (its error names what failed)
    grid = {"rpm": [100.0, 150.0, 250.0, 325.0, 350.0]}
    base = {"I": 20, "J": 2, "plates": 4, "zeta": 0.1, "amplitude": 0.2e-3}
    explicit = sweep.run("CompliantSDS", grid, base=base, master="gauss-seidel", step=1e-3, progress=False)
    flagged = sweep.failed(explicit)
    assert not explicit.loc[flagged, "converged"].any()
    if not flagged.all():
        right = sweep.run("CompliantSDS", {"rpm": list(explicit.loc[~flagged, "rpm"])}, base=base, engine="reference",
                          progress=False)
        np.testing.assert_allclose(explicit.loc[~flagged, "x_top_amplitude"], right["x_top_amplitude"], rtol=0.02)
    default = sweep.run("CompliantSDS", grid, base=base, progress=False)
    assert not sweep.failed(default).any() and default["converged"].all()


def test_an_inaccurate_coupling_is_flagged_by_its_energy_residual():
    # Jacobi at 1 ms at the compliant default: no blow-up, but 13 % off the reference
    point = {"rpm": 200.0}
    explicit = sweep.simulate_point("CompliantSDS", point, master="jacobi", step=1e-3)
    reference = sweep.simulate_point("CompliantSDS", point, engine="reference")
    assert abs(explicit["x_top_amplitude"] / reference["x_top_amplitude"] - 1) > 0.02
    assert "energy residual" in explicit["error"] and not explicit["converged"]


def test_an_fmi_error_becomes_a_failed_row(monkeypatch):
    from fmpy.fmi1 import FMICallException

    import pvard_cosim

    def refuse(*args, **kwargs):
        raise FMICallException(function="fmi2DoStep", status=3)

    monkeypatch.setattr(pvard_cosim, "cosimulate", refuse)
    row = sweep.simulate_point("CompliantSDS", {"rpm": 200.0})
    assert "fmi2DoStep" in row["error"] and not row["converged"] and np.isnan(row["x_top_amplitude"])


def test_a_point_that_fails_is_kept_with_its_error_and_the_sweep_goes_on(tmp_path):
    # Jacobi at 1 ms diverges on the rigid system (validation.md); the default master does not
    table = sweep.run("RigidSDS", {"rpm": [3000.0]}, master="jacobi", step=1e-3, store=tmp_path / "rigid.csv",
                      progress=False)
    row = table.iloc[0]
    assert "diverged" in row["error"] and not row["converged"] and np.isnan(row["x_top_amplitude"])
    assert len(pd.read_csv(tmp_path / "rigid.csv")) == 1  # recorded: a resumed sweep does not redo it


@pytest.mark.parametrize("config", sorted((Path(__file__).parent.parent / "examples").glob("*.toml")),
                         ids=lambda p: p.stem)
def test_every_example_configuration_is_a_valid_sweep(config):
    loaded = load(config)
    systems = loaded["system"] if isinstance(loaded["system"], list) else [loaded["system"]]
    for system in systems:
        assert sweep.points_of(system, loaded["grid"], loaded["base"])  # refuses a bad name or value


@pytest.mark.parametrize("number, series", [(1, 20), (2, 20), (3, 20), (4, 15)])
def test_the_lds_stack_goes_flat_at_its_own_stroke_and_is_limited_by_the_tools_32_mm(number, series):
    # Table 6 discs, I in series (spring #4 fits the 5 in of stack space 15 high): #1's stack
    # (33 mm) is longer than the tool's travel (32 mm, chapter 6), so the tool runs out of
    # stroke first; #2-#4 go flat inside it
    flat_at, travel = strokes_of("CompliantLDS", {"spring": number, "I": series, "wob": 5e3})
    assert flat_at == pytest.approx(series * spring(f"LDS-{number}").free_height)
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


FIGURE_33_LIGHTEST = {"I": 20, "J": 1, "plates": 0, "zeta": 0.05, "amplitude": 0.5e-3}


def test_a_sweep_row_inside_a_folded_band_says_another_stable_orbit_coexists(tmp_path, monkeypatch):
    # Figure 33's lightest curve folds between ~256 and ~283 rpm (tests/test_orbits.py finds the
    # same kind of band on Figure 34): a run from the linearised start lands on the lower orbit.
    # The setting is followed beside the points, as its last point completes: nothing is left for
    # the judgement after them (it would follow through Workers.run)
    monkeypatch.setattr(sweep.Workers, "run", lambda self, function, calls: iter(()) if not calls else 1 / 0)
    store = tmp_path / "figure33.csv"
    table = sweep.run("CompliantSDS", {"rpm": [240.0, 266.0, 290.0]}, base=FIGURE_33_LIGHTEST, store=store,
                      progress=False)
    rows = table.set_index("rpm")
    assert not rows.loc[240.0, "bistable"] and not rows.loc[290.0, "bistable"]
    assert rows.loc[266.0, "bistable"]
    lower, upper = rows.loc[266.0, "x_top_amplitude"], rows.loc[266.0, "other_amplitude"]
    assert upper > 3 * lower  # the upper orbit lifts the stack off; the run's does not
    assert not rows.loc[266.0, "lift_off"]
    (followed,) = table.attrs["bistable"].values()
    assert sorted(f["kind"] for f in followed["folds"]) == ["fold", "fold"]
    # resumed, the setting is not followed again: its orbits are kept beside the store
    assert store.with_name(store.name + ".orbits.json").exists()
    monkeypatch.setattr(sweep.Workers, "stream", lambda self, function, supply: iter(()) if supply() is None else 1 / 0)
    again = sweep.run("CompliantSDS", {"rpm": [240.0, 266.0, 290.0]}, base=FIGURE_33_LIGHTEST, store=store,
                      progress=False)
    pd.testing.assert_series_equal(again["other_amplitude"], table["other_amplitude"])


def test_a_setting_whose_response_cannot_reach_a_kink_is_not_followed():
    table = sweep.run("CompliantSDS", {"rpm": [250.0, 296.0]}, base={**FIGURE_33_LIGHTEST, "zeta": 1.0},
                      progress=False)
    assert not table["bistable"].any() and table.attrs["bistable"] == {}


def test_a_row_at_a_speed_no_branch_reached_is_not_known_rather_than_unique():
    # the judgement covers 240-260 rpm with one stable orbit; 300 rpm lies in its window but no
    # branch got there (a continuation that failed near a flat stack, say): NA, not False
    from pvard_cosim.sweep.bistable import mark

    table = pd.DataFrame({"rpm": [250.0, 300.0], "x_top_amplitude": [2e-3, 3e-3]})
    found = {"setting": {"segments": [{"stable": True, "rpm": [240.0, 260.0], "x_top_amplitude": [2e-3, 2e-3]}],
                         "covered": [[240.0, 260.0]], "window": [200.0, 400.0], "folds": [], "error": ""}}
    marked = mark(table, found, {"setting": ({}, [0, 1])})
    assert marked.loc[0, "bistable"] == False  # noqa: E712 (a nullable boolean)
    assert pd.isna(marked.loc[1, "bistable"])


def test_a_screened_setting_that_may_fold_is_not_known_only_where_its_folds_could_be():
    # bistable="screen" (the study's maps): the setting is not followed; its rows inside the
    # continuation's window (0.6-1.6 of the natural frequency, where a fold could lie) are NA,
    # those far from resonance keep their one orbit
    from pvard_cosim.sweep.bistable import NOT_FOLLOWED, mark

    table = pd.DataFrame({"rpm": [100.0, 296.0, 600.0], "x_top_amplitude": [1e-3, 5e-3, 1e-4]})
    found = {"setting": {"segments": [], "folds": [], "error": NOT_FOLLOWED, "followed": False,
                         "window": [178.0, 474.0]}}
    marked = mark(table, found, {"setting": ({}, [0, 1, 2])})
    assert pd.isna(marked.loc[1, "bistable"])
    assert marked.loc[0, "bistable"] == False and marked.loc[2, "bistable"] == False  # noqa: E712
    assert marked.attrs["bistable"] == {}  # nothing followed
