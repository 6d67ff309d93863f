"""Tests of pvard_cosim.advisor, the tool-setting advisor: the index, the search, the worst case over the box."""

# The p-VARD index and its constraints, the rigs' speeds and parts, the search, and the worst case
# over the box (the rig's tolerances and the stack's friction) that decides the recommendation,
# re-checked by continuation on the system FMU and on the reference ODE; bad input refused first.

import math
import warnings

import numpy as np
import pandas as pd
import pytest

from pvard_cosim import sweep
from pvard_cosim.advisor import CONSTRAINTS, MU_RANGE, RIGS, TOLERANCES, Box, RigWarning, advise, index_of, recheck
from pvard_cosim.advisor.search import REACH, Search
from pvard_cosim.cli import main
from pvard_cosim.errors import Interrupted
from pvard_cosim.modes import modes
from pvard_cosim.physics import weight_on_bit
from pvard_cosim.lumped import make

SMALL = {"I": [10, 20, 30], "J": [1, 2], "plates": [0, 4], "zeta": [0.15]}
NAMES = list(SMALL)


def values(row, names):
    """The setting of a table's row as plain numbers (a row of mixed columns holds Python ones)."""
    return {n: row[n].item() if hasattr(row[n], "item") else row[n] for n in names}


@pytest.fixture(scope="module")
def advice():
    return advise("CompliantSDS", hours=100, settings=SMALL)


@pytest.fixture(scope="module")
def sds():
    """The SDS's advice with every default (its rig's speeds, its box) but on the part of its parts
    that holds both recommendations of the default search (docs/advisor.md: 22 x 1, no plates,
    zeta 0.15 at 300 rpm; 17 x 3, 3 plates, zeta 0.05 at 600 rpm) and one other value of each
    part beside them. The default search itself (1323 settings, about 3 min) is what
    bench/bench_advise.py and docs/advice run."""
    return advise("CompliantSDS", settings={"I": [17, 22], "J": [1, 3], "plates": [0, 3], "zeta": [0.05, 0.15]})


@pytest.fixture(scope="module")
def lds():
    """The LDS's advice over its whole speed range, on the part of its parts where it resonates
    best (the default search's recommendation is among them: docs/advisor.md)."""
    return advise("CompliantLDS", settings={"spring": [3], "I": [10], "J": [2, 3], "wob": [5e3], "zeta": [0.05, 0.15]})


@pytest.mark.slow
def test_every_row_is_at_a_speed_of_the_rig_and_says_what_was_searched(advice):
    assert set(advice["rpm"]) <= {300.0, 600.0} and not advice.empty
    assert advice.attrs["rig"] == {"name": "SDS", "speeds": [300.0, 600.0]}
    assert advice.attrs["mu"] == MU_RANGE and set(advice["mu_e"]) == {sum(MU_RANGE) / 2}  # nominal: the middle


@pytest.mark.slow
def test_every_setting_is_counted_once_infeasible_pruned_or_run(advice):
    counts = advice.attrs
    assert counts["settings"] == 12
    run = advice[~advice["neighbour"]].drop_duplicates(NAMES).shape[0]
    assert counts["infeasible"] + counts["pruned"] + run == counts["settings"]


@pytest.mark.slow
def test_a_setting_runs_at_a_rig_speed_only_where_its_resonance_reaches_it(advice):
    run = {(*key, rpm) for *key, rpm in advice[~advice["neighbour"]][NAMES + ["rpm"]].to_numpy().tolist()}
    for values in np.array(np.meshgrid(*SMALL.values())).T.reshape(-1, len(SMALL)).tolist():
        setting = dict(zip(NAMES, values))
        try:
            mode = modes("CompliantSDS", setting).iloc[0]
        except ValueError:  # the stack cannot carry the weight: infeasible
            continue
        band = 2 * mode["zeta"] * mode["rpm"]
        for speed in (300.0, 600.0):
            near = mode["rpm"] * (1 - REACH) - band <= speed <= mode["rpm"] * (1 + REACH) + band
            if near:  # (a speed that no setting reaches gets the nearest few: not the case here)
                assert (*values, speed) in run, (setting, speed, mode["rpm"])
            else:
                assert (*values, speed) not in run, (setting, speed, mode["rpm"])


@pytest.mark.slow
def test_the_index_is_the_dynamic_over_the_static_weight_on_bit_or_zero_where_a_constraint_fails(advice):
    dynamic = (advice["F_bit_max"] - advice["F_bit_min"]) / 2 / advice["F_bit_mean"]
    failed = advice[list(CONSTRAINTS)].any(axis=1) | ~advice["converged"].astype(bool)
    np.testing.assert_allclose(advice.loc[~failed, "index"], dynamic[~failed], rtol=1e-12)
    assert (advice.loc[failed, "index"] == 0).all()
    # the margins say the same as the flags, in shares and in mm of stack travel
    assert ((advice["flat_margin"] <= 0) <= advice["flat"].astype(bool)).all()
    assert (advice["bit_contact_lost"] == (advice["bit_contact_margin"] <= 0)).all()
    flat_at = advice["I"] * 0.048 * 25.4e-3  # I h, h = H - t of the 9712K86: 0.093 - 0.045 in
    np.testing.assert_allclose(advice["flat_margin_mm"], (flat_at - advice["delta_stack_max"]) * 1e3, rtol=1e-9)
    np.testing.assert_allclose(advice["lift_off_margin_mm"], advice["delta_stack_min"] * 1e3, rtol=1e-12)
    # the judged never above their nominal index
    judged = advice["worst_index"].notna()
    assert (advice.loc[judged, "worst_index"] <= advice.loc[judged, "index"] + 1e-12).all()


@pytest.mark.slow
def test_the_rows_come_survivors_first_then_the_rest_each_with_why(advice):
    ranks = advice["verdict"].map({"recommended": 0, "survives": 1, "bounded": 2, "not judged": 3, "rejected": 4})
    assert ranks.is_monotonic_increasing and ranks.notna().all()
    recommended = advice[advice["verdict"] == "recommended"]
    assert set(recommended["rpm"]) <= {300.0, 600.0} and len(recommended) == recommended["rpm"].nunique()
    for _, row in recommended.iterrows():  # the best worst case at its speed
        same = advice[advice["rpm"] == row["rpm"]]
        assert row["worst_index"] == same["worst_index"].max() > 0
    assert (advice.loc[advice["verdict"] != "recommended", "why"].str.len() > 0).all()


@pytest.mark.slow
def test_each_row_names_the_parts_its_setting_means_on_the_rig(advice):
    row = advice.iloc[0]
    assert row["disc"] == "9712K86" and row["rubbers"] == 3
    # eq. xii: b = 2 zeta sqrt(k m) per rubber, k the stack's tangent stiffness at rest, m the top mass
    model = make("CompliantSDS", values(row, NAMES))
    k = float(model.stack.tangent_stiffness(model.delta0, 0.0))
    assert row["rubber_damping"] == pytest.approx(2 * row["zeta"] * math.sqrt(k * weight_on_bit(row["plates"]) / 9.80665))
    # the stack's free height: I groups of J nested discs, I (h + J t); 9712K86: h = 1.22 mm, t = 1.14 mm
    assert row["stack_height"] == pytest.approx(row["I"] * (0.048 + row["J"] * 0.045) * 25.4, rel=1e-9)


@pytest.mark.slow
def test_the_static_wob_is_the_weight_of_everything_above_the_bit(advice):
    # over a periodic orbit every body's mean acceleration is zero: the bit's mean force is the
    # top weight plus the weight below the stack (lower body and bit), the same for every setting
    ran = advice[advice["converged"].astype(bool) & (advice["error"].fillna("") == "")]
    below = ran["F_bit_mean"] - ran["plates"].map(weight_on_bit)
    assert below.min() > 0 and np.ptp(below) < 1e-3 * ran["F_bit_mean"].min()


def test_a_fatigue_life_below_the_hours_required_zeroes_the_index():
    row = pd.DataFrame([{"plates": 0, "I": 20, "J": 1, "zeta": 0.15, "amplitude": 5e-4, "rpm": 300.0,
                         "F_bit_max": 1500.0, "F_bit_min": 300.0, "F_bit_mean": 900.0, "delta_stack_max": 0.01,
                         "delta_stack_min": 0.005,
                         "stroke_used": 0.4, "flat": False, "lift_off": False, "long_life": False,
                         "hours_to_failure": 50.0, "converged": True, "error": ""}])
    short, enough = index_of("CompliantSDS", row, hours=100.0), index_of("CompliantSDS", row, hours=40.0)
    assert short["fatigue_limited"].iloc[0] and short["index"].iloc[0] == 0
    assert short["fatigue_margin"].iloc[0] == pytest.approx(-0.5)
    assert enough["index"].iloc[0] == pytest.approx(600.0 / 900.0)


@pytest.mark.slow
def test_requiring_more_hours_never_raises_the_best_index(advice):
    best = [index_of("CompliantSDS", advice, hours)["index"].max() for hours in (1, 10, 100, 1e3, 1e4, 1e6)]
    assert all(later <= earlier for earlier, later in zip(best, best[1:]))


@pytest.mark.slow
def test_the_recommended_setting_re_simulated_has_the_reported_index_and_margins(advice):
    # cosimulate on its own (periodic start, unramped, at the default master's step on a whole
    # number of samples per revolution, long enough to settle), the index and the bit-contact
    # margin of the last revolution: the advisor's within 0.5 % (the compliant case is within
    # 0.02 % of the reference in amplitude; a sampled extreme is off by up to 0.05 %, docs/validation/validation.md)
    from pvard_cosim import cosimulate
    from pvard_cosim.modes import periodic_start
    from pvard_cosim.master.excitation import sampling_step

    best = advice.iloc[0]
    point = values(best, (*SMALL, "amplitude", "mu_e", "mu_s")) | {"rpm": float(best["rpm"])}
    period = 60.0 / point["rpm"]
    run = cosimulate("CompliantSDS", step=sampling_step(period, 1e-3), stop_time=40 * period,
                     parameters={**point, "ramp": 0.0, **periodic_start("CompliantSDS", point)})
    last = run[run["time"] >= run["time"].iloc[-1] - period * (1 + 1e-9)]
    wob = last["F_bit"].iloc[:-1].mean()  # one revolution's samples, its end (the next one's start) aside
    index = (last["F_bit"].max() - last["F_bit"].min()) / 2 / wob
    assert index == pytest.approx(best["index"], rel=5e-3)
    assert last["F_bit"].min() / wob == pytest.approx(best["bit_contact_margin"], rel=5e-3)


@pytest.mark.slow
def test_the_recommendation_keeps_its_index_and_no_flag_at_every_corner_and_inside_its_box(advice):
    # re-simulated by the sweep (co-simulation from the linearised periodic start, settled):
    # another engine than the continuation on the system FMU that judged it; the box's 18 samples
    # of (zeta, amplitude, mu) at both ends of the speed interval and, inside the box, the
    # nominal speed at the largest and the smallest response's corner: the worst case is no
    # higher than any of them
    best = advice.iloc[0]
    point = values(best, (*SMALL, "amplitude"))
    box = Box()
    points = [{**corner.parameters, "rpm": best["rpm"] * (1 + r * TOLERANCES["rpm"])}
              for corner in box.samples(point) for r in (-1, 1)]
    inside = [{**corner.parameters, "rpm": float(best["rpm"])} for corner in (box.largest(point), box.smallest(point))]
    rows = index_of("CompliantSDS", sweep.run_points("CompliantSDS", points + inside, progress=False,
                                                     bistable=False), hours=100)
    assert (rows["index"] > 0).all(), rows[["rpm", "zeta", "amplitude", "mu_e", "index"]]
    assert not rows[list(CONSTRAINTS)].astype(bool).any().any()
    # the worst case is what the continuation found, within its sampling of the speed interval
    assert rows["index"].min() >= best["worst_index"] * (1 - 0.01)


def test_a_stack_that_goes_flat_at_the_target_speed_is_never_recommended():
    # a 2 mm rock flattens the soft stacks at resonance (no plates: flat from 1.45 mm, docs/results.md)
    table = advise("CompliantSDS", speeds=[300], hours=100, amplitude=2e-3, neighbours=False,
                   settings={"I": [20], "J": [1], "plates": [0, 1], "zeta": [0.15]})
    assert table["flat"].astype(bool).any()
    assert not (table["flat"].astype(bool) & (table["index"] > 0)).any()
    assert not (table["verdict"] == "recommended").any() or not bool(table.iloc[0]["flat"])


def test_the_old_knife_edge_pick_fails_at_the_rigs_tolerances():
    # nominally the best of the frictionless search (index 0.80 at 350 rpm over the static downhole
    # WOB); 3 % slower, or with a little more rock or a little less damping, its stack lifts off
    with pytest.warns(RigWarning, match="the SDS runs 300 and 600 rpm: 350 rpm is advised as asked"):
        table = advise("CompliantSDS", speeds=[350], hours=100, mu_range=(0.0, 0.0), neighbours=False,
                       settings={"I": [27], "J": [3], "plates": [6], "zeta": [0.05]})
    at_350 = table[table["rpm"] == 350.0].iloc[0]
    assert at_350["index"] > 0.75
    assert at_350["worst_index"] == 0 and "zeta -20 %, rock +20 %, mu 0" in at_350["worst_case"]


@pytest.mark.slow
def test_where_nothing_survives_the_nearest_one_step_change_that_does_is_said():
    # I = 20, J = 1, no plates, zeta = 0.15 at 300 rpm: nominally 0.40, its discs' life runs short at a
    # corner of its box (the main job's advice); one disc more in series moves its resonance down
    table = advise("CompliantSDS", speeds=[300], settings={"I": [20], "J": [1], "plates": [0], "zeta": [0.15]})
    said = table.attrs["verdicts"][0]["text"]
    assert said.startswith("At 300 rpm no setting searched survives its box: the best nominal one, 20 x 1 9712K86")
    assert "The nearest change that survives: " in said
    chosen = table[table["verdict"] == "recommended"].iloc[0]
    assert chosen["neighbour"] and chosen["worst_index"] > 0 and chosen["change"] in said
    moved = [n for n in NAMES if chosen[n] != {"I": 20, "J": 1, "plates": 0, "zeta": 0.15}[n]]
    assert len(moved) == 1  # one step in one part


@pytest.mark.parametrize("options, message", [
    (dict(rpm_tolerance=1.5), r"rpm_tolerance = 1.5 must be a share in \[0, 1\) of the nominal value"),
    (dict(zeta_tolerance=-0.1), r"zeta_tolerance = -0.1 must be a share in \[0, 1\)"),
    (dict(speeds=[]), r"speeds = \[\] must be one or more rotary speeds > 0"),
    (dict(speeds=[300, -5]), r"speeds = \[300, -5\] must be one or more rotary speeds > 0"),
    (dict(speeds=[0]), r"speeds = \[0\] must be one or more rotary speeds > 0"),
    (dict(mu_range=(0.15, 0.05)), r"mu_range = \(0.15, 0.05\) is reversed: give \(low, high\) with low <= high"),
    (dict(mu_range=(0.5, 1.5)), r"mu_range = \(0.5, 1.5\) is outside the allowed range \[0, 1\]"),
    (dict(mu_range=(-0.1, 0.1)), r"mu_range = \(-0.1, 0.1\) is outside the allowed range \[0, 1\]"),
    (dict(mu_range=0.1), r"mu_range = 0.1 must be \(low, high\)"),
    (dict(rpm=(250,)), r"rpm = \(250,\) must be a range \(low, high\)"),
    (dict(rpm=(350, 250)), r"rpm = \(350, 250\) must be a range 0 < low < high"),
    (dict(hours=-1), r"hours = -1 must be a finite number of hours > 0"),
], ids=lambda v: str(v)[:40])
def test_bad_advisor_options_are_refused_before_any_work(options, message):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RigWarning)
        with pytest.raises(ValueError, match=message):
            advise("CompliantSDS", **options)


def test_a_speed_the_rig_cannot_run_is_said_in_one_line_naming_its_speeds():
    with pytest.warns(RigWarning) as said, pytest.raises(ValueError, match="hours"):
        advise("CompliantSDS", speeds=[300, 350], hours=-1)  # warned before the bad hours stop it
    assert [str(w.message) for w in said] == ["the SDS runs 300 and 600 rpm: 350 rpm is advised as asked, not a "
                                              "speed it can run"]
    with pytest.warns(RigWarning, match="the LDS runs any speed from 1 to 1000 rpm: 1200 rpm is advised as asked"), \
            pytest.raises(ValueError, match="hours"):
        advise("CompliantLDS", speeds=[1200], hours=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RigWarning)  # the rig's own speeds: nothing to say
        with pytest.raises(ValueError, match="hours"):
            advise("CompliantSDS", speeds=[600, 300], hours=0)


@pytest.mark.slow
def test_the_command_prints_the_verdicts_and_writes_the_table_and_figure(tmp_path, capsys):
    argv = ["advise", "CompliantSDS", "--setting", "I=20:22", "--setting", "J=1", "--setting", "plates=0",
            "--setting", "zeta=0.15", "--speeds", "300", "--out", str(tmp_path), "--top", "2"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("At 300 rpm: ") and "3 settings: 0 infeasible" in out
    assert "p-VARD index = dynamic downhole WOB / static WOB" in out
    table = pd.read_csv(tmp_path / "advice_CompliantSDS.csv")
    assert (tmp_path / "advice_CompliantSDS.png").stat().st_size > 0 and table["verdict"].iloc[0] == "recommended"
    assert {"disc", "rubber_damping", "stack_height", "tightest", "tightest_margin", "tightest_where"} <= set(table)


@pytest.mark.slow
def test_an_interrupted_advice_keeps_what_it_computed_and_a_rerun_resumes_it(tmp_path, monkeypatch):
    settings = {"I": [21, 22], "J": [1], "plates": [0], "zeta": [0.15]}
    whole = advise("CompliantSDS", speeds=[300], settings=settings)

    def stopped(self, labels=None):
        raise KeyboardInterrupt

    with monkeypatch.context() as patched:
        patched.setattr(Search, "judge", stopped)  # Ctrl-C once the nominal points are in
        with pytest.raises(Interrupted, match=f"after 2 points and 0 boxes judged; what was computed is in {tmp_path}"):
            advise("CompliantSDS", speeds=[300], settings=settings, store=tmp_path)
    points = tmp_path / "advice_CompliantSDS_points.csv"
    kept = points.read_bytes()
    assert len(pd.read_csv(points)) == 2
    resumed = advise("CompliantSDS", speeds=[300], settings=settings, store=tmp_path)
    assert points.read_bytes() == kept  # no point run again (a rerun would append its row)
    columns = ["I", "rpm", "index", "worst_index", "verdict"]
    pd.testing.assert_frame_equal(resumed[columns], whole[columns])
    judged = (tmp_path / "advice_CompliantSDS_judged.jsonl").read_bytes()
    again = advise("CompliantSDS", speeds=[300], settings=settings, store=tmp_path)
    assert (tmp_path / "advice_CompliantSDS_judged.jsonl").read_bytes() == judged  # every judgement kept, none redone
    pd.testing.assert_frame_equal(again[columns], whole[columns])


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


# --- the default advice of each rig, re-checked over its box -----------------------------------

def recommended(table):
    return table[table["verdict"] == "recommended"]


@pytest.mark.slow
def test_the_sds_is_advised_at_its_two_speeds_and_each_recommendation_holds_over_its_box(sds):
    assert set(sds["rpm"]) <= {300.0, 600.0} and sds.attrs["rig"] == {"name": "SDS", "speeds": [300.0, 600.0]}
    assert sorted(recommended(sds)["rpm"]) == [300.0, 600.0]
    for _, row in recommended(sds).iterrows():
        orbits = recheck("CompliantSDS", values(row, (*RIGS["CompliantSDS"].search, "amplitude")), row["rpm"])
        assert orbits["corner"].nunique() == 18
        assert not orbits[["lift_off", "flat", "bit_contact_lost"]].any().any()
        assert orbits["index"].min() == pytest.approx(row["worst_index"], rel=1e-9)  # what it reported


@pytest.mark.slow
def test_the_lds_is_advised_over_its_whole_range_and_its_recommendation_holds_over_its_box(lds):
    assert lds.attrs["rig"] == {"name": "LDS", "rpm": [1.0, 1000.0]}
    assert lds["rpm"].between(1.0, 1000.0).all() and lds["rpm"].max() > 500  # beyond the old 250-350
    row = recommended(lds).iloc[0]
    assert row["fits"] and row["disc"] == f"LDS-{int(row['spring'])}" and row["rubbers"] == 8
    orbits = recheck("CompliantLDS", values(row, (*RIGS["CompliantLDS"].search, "amplitude")), row["rpm"])
    assert orbits["corner"].nunique() == 18
    assert not orbits[["lift_off", "flat", "bit_contact_lost", "over_stroke"]].any().any()


@pytest.mark.slow
def test_the_reference_ode_holds_each_sds_recommendations_tightest_orbit_at_every_corner(sds):
    # the same orbit on the independent model, within the two models' agreement (amplitudes
    # within 0.2 %, docs/validation/validation.md), breaking no constraint there either
    for _, row in recommended(sds).iterrows():
        orbits = recheck("CompliantSDS", values(row, (*RIGS["CompliantSDS"].search, "amplitude")), row["rpm"],
                         engine="reference")
        assert orbits["corner"].nunique() == 18
        np.testing.assert_allclose(orbits["x_top_amplitude"], orbits["fmu_x_top_amplitude"], rtol=2e-3)
        assert not orbits[["lift_off", "flat", "bit_contact_lost"]].any().any()
        assert (orbits["index"] > 0).all()
