"""Tests of pvard_cosim.sweep: grids and points refused before work, the study's trends, rows that fail."""

# Sweeps: grids and points refused before any work, the physics trends of the study, co-simulated
# against reference sweeps, rows that fail or are flagged, bistable rows. (Stores: test_sweep_store.py;
# the pool and Dask: test_execution.py.)

import math
import os
import time
from math import inf as INF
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
from pvard_cosim.analysis.steady_state import SETTLE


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


def test_a_bad_grid_value_is_refused_before_any_point_runs_or_the_store_is_made(tmp_path):
    store = tmp_path / "results.csv"
    started = time.perf_counter()
    with pytest.raises(ValueError, match=r"point 2 of 2 \(amplitude = inf, rpm = 0.0\): amplitude = inf is outside"):
        sweep.run("CompliantSDS", {"amplitude": [5e-4, INF], "rpm": [0.0]}, store=store, progress=False)
    assert not store.exists() and time.perf_counter() - started < 30  # refused, not run: seconds, not minutes


def test_a_large_grid_is_checked_quickly_and_a_huge_one_refused():
    grid = {"rpm": np.linspace(1, 600, 1000).tolist(), "zeta": np.linspace(0.01, 1, 100).tolist()}
    assert len(sweep.points_of("CompliantSDS", grid)) == 100_000  # the physics once per setting of I, J, plates
    with pytest.raises(ValueError, match=r"the grid has 2,000,000 points; at most 1,000,000"):
        sweep.points_of("CompliantSDS", {"rpm": list(range(2000)), "zeta": list(range(1000))})
    assert "100000 points, 100000 to run, about" in sweep.estimate(100_000, 100_000, "cosimulation", None)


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


def test_a_component_parameter_or_a_start_state_the_sweep_would_override_is_refused_up_front():
    with pytest.raises(ValueError, match=r"drill.formation.c: a sweep starts each point from the linearised reference"):
        sweep.run("CompliantSDS", {"rpm": [200.0], "drill.formation.c": [1.21e9]}, progress=False)
    with pytest.raises(ValueError, match=r"top.s_start: the periodic start sets each point's start state"):
        sweep.run("CompliantSDS", {"rpm": [200.0], "top.s_start": [1e-3]}, progress=False)


def test_a_sweep_step_no_point_could_record_is_refused_up_front():
    with pytest.raises(ValueError, match=r"step = 1e-300 s: a point runs up to 40 s, 4e\+301 rows; at most 1e\+07"):
        sweep.run("CompliantSDS", {"rpm": [100.0]}, step=1e-300, progress=False)


def lowest_mode(**parameters):
    return modes("CompliantSDS", parameters)["rpm"].iloc[0]


@pytest.mark.slow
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
    # Jacobi at 1 ms at 2 plates, 200 rpm: no blow-up, but 13 % off the reference
    point = {"plates": 2, "rpm": 200.0}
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


def test_a_point_that_fails_while_running_becomes_an_error_row(monkeypatch):
    def singular(system, point):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(sweep.point, "modes", singular)
    row = sweep.simulate_point("CompliantSDS", {"rpm": 200.0})
    assert row["error"] == "LinAlgError: Singular matrix" and math.isnan(row["x_top_amplitude"])
    assert not row["converged"]


@pytest.mark.slow
def test_a_fast_excitation_point_settles_within_the_row_budget():
    # 20000 rpm x 8 lobes at 100 samples a lobe: 40 s would be 1.07e7 rows, over the budget; the
    # run is capped at the budget (37 s), and the settle rule is checked every 0.1 s, not every
    # 0.375 ms revolution (each check reads the whole run: 270 s for this point before)
    row = sweep.simulate_point("CompliantSDS", {"rpm": 20000.0, "lobes": 8})
    assert row["error"] == "" and row["converged"] and 0 < row["x_top_amplitude"] < 1e-6


def test_a_point_that_fails_is_kept_with_its_error_and_the_sweep_goes_on(tmp_path):
    # Jacobi at 0.2 ms (100 samples a revolution at 3000 rpm) diverges on the rigid system
    # (validation.md); the default master does not
    table = sweep.run("RigidSDS", {"rpm": [3000.0]}, master="jacobi", step=2e-4, store=tmp_path / "rigid.csv",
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


FIGURE_33_LIGHTEST = {"I": 20, "J": 1, "plates": 0, "zeta": 0.05, "amplitude": 0.5e-3}


@pytest.mark.slow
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


@pytest.mark.parametrize("options, message", [
    (dict(store=5), r"store = 5 must be the path of a .csv file or a .parquet folder"),
    (dict(base={"rpm": 300.0}), r"'rpm': given both in base and in the grid; give each in one"),
    (dict(bistable="no"), r"bistable = 'no' must be True or False"),
])
def test_an_api_argument_of_the_wrong_kind_is_refused_by_name(options, message):
    with pytest.raises(ValueError, match=message):
        sweep.run("CompliantSDS", {"rpm": [0.0]}, progress=False, **options)


def test_a_step_no_point_would_run_at_is_refused():
    # a TOML step = 10.0 ran every point at its sampling step while the store's record said 10 s
    with pytest.raises(ValueError, match=r"step = 10 s is coarser than any point samples \(at most 0.002 s"):
        sweep.run("CompliantSDS", {"rpm": [300.0]}, step=10.0, progress=False)


def test_enough_must_be_a_group_and_a_test():
    with pytest.raises(ValueError, match=r"enough = 5 must be a pair \(group, test\) of functions"):
        sweep.run_points("CompliantSDS", [{"rpm": 0.0}], enough=5, progress=False)


def test_a_bit_contact_called_near_zero_is_called_again_at_a_fifth_of_the_step():
    # CompliantLDS at 604 rpm: the bit leaves the rock, down to -45 N by the reference sampled every
    # 20 us (tools/extremes_error.py); the co-simulation's 1 ms step smears the rubbers' jump at each
    # landing and called it in contact, +10 N: within 1 % of the 10.8 kN swing of zero, so re-run
    point = {"spring": 3, "I": 20, "J": 2, "wob": 5e3, "zeta": 0.15, "amplitude": 0.5e-3, "rpm": 604.0}
    coarse = sweep.simulate_point("CompliantLDS", point, refine=False)
    assert 0 < coarse["F_bit_min"] and sweep.point.near_a_threshold(coarse, math.inf)
    row = sweep.simulate_point("CompliantLDS", point)
    assert row["F_bit_min"] < 0 and row["converged"] and row["error"] == ""
    assert row["macro_steps"] / row["simulated_time"] == pytest.approx(5 / 1e-3, rel=0.05)  # a 0.2 ms step


def test_a_row_far_from_every_threshold_is_not_run_again():
    from pvard_cosim.sweep.point import near_a_threshold

    far = {"F_bit_min": 500.0, "F_bit_max": 1300.0, "delta_stack_min": 3e-3, "delta_stack_max": 12e-3}
    assert not near_a_threshold(far, 24.4e-3)
    assert near_a_threshold({**far, "delta_stack_min": 0.05e-3}, 24.4e-3)  # lift-off within 1 % of the 12 mm swing
    assert near_a_threshold({**far, "delta_stack_max": 24.35e-3}, 24.4e-3)  # flat
    assert not near_a_threshold({**far, "delta_stack_min": math.nan, "delta_stack_max": math.nan}, math.inf)  # rigid
