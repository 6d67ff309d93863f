"""The tool-setting advisor: the p-VARD index, its constraints, the search that ranks by it, and
the worst case over the rig's tolerances that decides the recommendation."""

import math

import numpy as np
import pandas as pd
import pytest

from pvard_cosim import sweep
from pvard_cosim.advisor import CONSTRAINTS, MU, TOLERANCES, WIDEN, advise, index_of
from pvard_cosim.cli import main
from pvard_cosim.modes import modes
from pvard_cosim.physics import weight_on_bit

SMALL = {"I": [10, 20, 30], "J": [1, 2], "plates": [0, 4], "zeta": [0.15]}


@pytest.fixture(scope="module")
def advice():
    return advise("CompliantSDS", rpm=(250, 350), hours=100, settings=SMALL)


def test_every_setting_is_counted_once_infeasible_pruned_or_run(advice):
    counts = advice.attrs
    assert counts["settings"] == 12
    run = advice.drop_duplicates(list(SMALL)).shape[0]
    assert counts["infeasible"] + counts["pruned"] + run == counts["settings"]


def test_pruned_settings_resonate_far_from_the_target_and_run_ones_near_it(advice):
    run = {tuple(r) for r in advice[list(SMALL)].drop_duplicates().to_numpy()}
    for I in SMALL["I"]:
        for J in SMALL["J"]:
            for plates in SMALL["plates"]:
                setting = {"I": I, "J": J, "plates": plates, "zeta": 0.15}
                try:
                    mode = modes("CompliantSDS", setting).iloc[0]
                except ValueError:  # the stack cannot carry the weight: infeasible
                    continue
                band = 2 * mode["zeta"] * mode["rpm"]
                near = 250 * (1 - WIDEN) - band <= mode["rpm"] <= 350 * (1 + WIDEN) + band
                assert ((I, J, plates, 0.15) in run) == near, (setting, mode["rpm"])


def test_the_index_is_the_dynamic_over_the_static_weight_on_bit_or_zero_where_a_constraint_fails(advice):
    dynamic = (advice["F_bit_max"] - advice["F_bit_min"]) / 2 / advice["F_bit_mean"]
    failed = advice[list(CONSTRAINTS)].any(axis=1) | ~advice["converged"].astype(bool)
    np.testing.assert_allclose(advice.loc[~failed, "index"], dynamic[~failed], rtol=1e-12)
    assert (advice.loc[failed, "index"] == 0).all()
    # the margins say the same as the flags
    assert ((advice["flat_margin"] <= 0) <= advice["flat"].astype(bool)).all()
    assert (advice["bit_contact_lost"] == (advice["bit_contact_margin"] <= 0)).all()
    # best first: by the worst case over the tolerances, then by the nominal index
    judged = advice["worst_index"].notna()
    assert advice.loc[judged, "worst_index"].is_monotonic_decreasing and judged.iloc[0]
    assert (advice.loc[judged, "worst_index"] <= advice.loc[judged, "index"] + 1e-12).all()  # never above nominal


def test_the_static_wob_is_the_weight_of_everything_above_the_bit(advice):
    # over a periodic orbit every body's mean acceleration is zero: the bit's mean force is the
    # top weight plus the weight below the stack (lower body and bit), the same for every setting
    ran = advice[advice["converged"].astype(bool) & (advice["error"].fillna("") == "")]
    below = ran["F_bit_mean"] - ran["plates"].map(weight_on_bit)
    assert below.min() > 0 and np.ptp(below) < 1e-3 * ran["F_bit_mean"].min()


def test_the_nominally_best_setting_resonates_inside_the_target_range(advice):
    best = advice.loc[advice["index"].idxmax()]
    mode = modes("CompliantSDS", {n: best[n] for n in SMALL}).iloc[0]
    assert best["index"] > 0 and 250 <= mode["rpm"] <= 350
    # and its index beats the same setting's at the ends of the range (it is a resonance)
    same = advice[(advice[list(SMALL)] == best[list(SMALL)]).all(axis=1)]
    assert best["index"] > same.loc[same["rpm"].isin([250.0, 350.0]), "index"].max()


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


def test_bad_requests_are_refused():
    with pytest.raises(ValueError, match=r"rpm = \(350, 250\) must be a range 0 < low < high"):
        advise("CompliantSDS", rpm=(350, 250))
    with pytest.raises(ValueError, match=r"advise: system 'RigidSDS' is not one of CompliantSDS, CompliantLDS"):
        advise("RigidSDS")
    with pytest.raises(ValueError, match=r"hours = -1 must be a finite number of hours > 0"):
        advise("CompliantSDS", hours=-1)


def test_the_command_prints_the_ranking_and_writes_the_table_and_figure(tmp_path, capsys):
    argv = ["advise", "CompliantSDS", "--setting", "I=20:20", "--setting", "J=1", "--setting", "plates=0:1",
            "--setting", "zeta=0.15", "--out", str(tmp_path), "--top", "2"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "2 settings: 0 infeasible" in out and "p-VARD index = dynamic downhole WOB / static WOB" in out
    table = pd.read_csv(tmp_path / "advice_CompliantSDS.csv")
    assert (tmp_path / "advice_CompliantSDS.png").stat().st_size > 0 and not table.empty
    assert math.isfinite(table["index"].iloc[0])


def test_the_recommended_setting_re_simulated_has_the_reported_index_and_margins(advice):
    # cosimulate on its own (periodic start, unramped, at the default master's step on a whole
    # number of samples per revolution, long enough to settle), the index and the bit-contact
    # margin of the last revolution: the advisor's within 0.5 % (the compliant case is within
    # 0.02 % of the reference in amplitude; a sampled extreme is off by up to 0.05 %, docs/validation/validation.md)
    from pvard_cosim import cosimulate
    from pvard_cosim.modes import periodic_start
    from pvard_cosim.sweep import sampling_step

    best = advice.iloc[0]
    point = {n: best[n] for n in (*SMALL, "amplitude", "mu_e", "mu_s")} | {"rpm": float(best["rpm"])}
    period = 60.0 / point["rpm"]
    run = cosimulate("CompliantSDS", step=sampling_step(period, 1e-3), stop_time=40 * period,
                     parameters={**point, "ramp": 0.0, **periodic_start("CompliantSDS", point)})
    last = run[run["time"] >= run["time"].iloc[-1] - period * (1 + 1e-9)]
    wob = last["F_bit"].iloc[:-1].mean()  # one revolution's samples, its end (the next one's start) aside
    index = (last["F_bit"].max() - last["F_bit"].min()) / 2 / wob
    assert index == pytest.approx(best["index"], rel=5e-3)
    assert last["F_bit"].min() / wob == pytest.approx(best["bit_contact_margin"], rel=5e-3)


def test_requiring_more_hours_never_raises_the_best_index(advice):
    best = [index_of("CompliantSDS", advice, hours)["index"].max() for hours in (1, 10, 100, 1e3, 1e4, 1e6)]
    assert all(later <= earlier for earlier, later in zip(best, best[1:]))


def test_a_stack_that_goes_flat_at_the_target_speed_is_never_recommended():
    # a 2 mm rock flattens the soft stacks at resonance (no plates: flat from 1.45 mm, docs/results.md)
    table = advise("CompliantSDS", rpm=(250, 350), hours=100, amplitude=2e-3,
                   settings={"I": [20], "J": [1], "plates": [0, 1], "zeta": [0.15]})
    assert table["flat"].astype(bool).any()
    assert not (table["flat"].astype(bool) & (table["index"] > 0)).any()
    assert not bool(table.iloc[0]["flat"]) or table.iloc[0]["index"] == 0


def test_stresses_scale_with_the_deflection_as_the_standard_says():
    # sigma_OM is linear in s; the edge stresses are s times a linear function of s (u = h0/t - s/2t)
    from pvard_cosim.physics import spring

    disc = spring("SDS")
    s = np.linspace(0.1, 1.0, 10) * disc.free_height
    sigma = disc.stresses(s)
    np.testing.assert_allclose(sigma["OM"] / s, sigma["OM"][0] / s[0], rtol=1e-12)
    for point in ("I", "II", "III", "IV"):
        per_s = sigma[point] / s
        np.testing.assert_allclose(np.diff(per_s, 2), 0.0, atol=1e-9 * np.abs(per_s).max())


def test_the_recommendation_keeps_its_index_and_no_flag_at_every_corner_of_its_tolerance_box(advice):
    # re-simulated by the sweep (co-simulation from the linearised periodic start, settled):
    # another engine than the continuation on the system FMU that judged it
    best = advice.iloc[0]
    assert best["worst_index"] > 0
    point = {n: best[n].item() for n in (*SMALL, "amplitude", "mu_e", "mu_s")}
    corners = [{**point, "rpm": best["rpm"] * (1 + r * TOLERANCES["rpm"]), "zeta": point["zeta"] * (1 + z * TOLERANCES["zeta"]),
                "amplitude": point["amplitude"] * (1 + a * TOLERANCES["amplitude"])}
               for r in (-1, 1) for z in (-1, 1) for a in (-1, 1)]
    rows = index_of("CompliantSDS", sweep.run_points("CompliantSDS", corners, progress=False, bistable=False), hours=100)
    assert (rows["index"] > 0).all(), rows[["rpm", "zeta", "amplitude", "index"]]
    assert not rows[list(CONSTRAINTS)].astype(bool).any().any()
    # the worst case is what the continuation found, within the corners' sampling of the box
    assert rows["index"].min() >= best["worst_index"] * (1 - 0.01)


def test_the_old_knife_edge_pick_fails_at_the_rigs_tolerances():
    # nominally the best of the frictionless search (index 0.84 at 350 rpm over the top weight, as
    # an earlier release divided; 0.80 over the static downhole WOB, 100 N more); 3 % slower, or
    # with a little more rock or a little less damping, its stack lifts off
    table = advise("CompliantSDS", rpm=(250, 350), hours=100, settings={"I": [27], "J": [3], "plates": [6], "zeta": [0.05]},
                   mu=(0.0, 0.0))
    at_350 = table[table["rpm"] == 350.0].iloc[0]
    assert at_350["index"] > 0.75
    assert at_350["worst_index"] == 0 and "zeta -20%, amplitude +20%" in at_350["worst_case"]


def test_a_rig_with_fixed_speeds_is_advised_at_those_speeds_only():
    table = advise("CompliantSDS", speeds=(300, 600), hours=100, settings={"I": [20], "J": [1, 2], "plates": [0], "zeta": [0.15]})
    assert set(table["rpm"]) <= {300.0, 600.0} and not table.empty
    assert table.attrs["mu"] == (MU, MU)  # with the stack's friction by default


@pytest.mark.parametrize("options, message", [
    (dict(rpm_tolerance=1.5), r"rpm_tolerance = 1.5 must be a share in \[0, 1\) of the nominal value"),
    (dict(zeta_tolerance=-0.1), r"zeta_tolerance = -0.1 must be a share in \[0, 1\)"),
    (dict(speeds=[]), r"speeds = \[\] must be one or more rotary speeds > 0"),
    (dict(speeds=[300, -5]), r"speeds = \[300, -5\] must be one or more rotary speeds > 0"),
    (dict(mu=(2.0, 0.1)), r"mu_e = 2 is outside the allowed range \[0, 1\]"),
    (dict(mu=0.1), r"mu = 0.1 must be \(mu_e, mu_s\)"),
    (dict(rpm=(250,)), r"rpm = \(250,\) must be a range \(low, high\)"),
])
def test_bad_advisor_options_are_refused_before_any_work(options, message):
    with pytest.raises(ValueError, match=message):
        advise("CompliantSDS", **options)
