"""The study's claims of chapters 4 and 5 that this folder's results check, each with our number
and a verdict by a stated rule."""

import math

import pandas as pd

from ..physics import formation_stiffness

from .operating_point import BASE, PLATES, READING, SYSTEM, natural

STUDY_RPM = 300.0  # "can resonate successfully at 300 rpm" (Figures 35 and 36)
NEAR = 0.05        # a resonance within 5 % of the study's speed reproduces it
STUDY_FLAT = 1.4e-3  # m: "at amplitudes greater than 1.4 mm, the Belleville springs become flat"
RIGID_STUDY = 900.0  # rad/s: the rigid string resonates "at the range of 900 rad/sec or 9000 rpm"
CLOSE = 0.10       # a flat amplitude or a rigid resonance within 10 % of the study's reproduces it
FIGURE_36 = (0, 2, 4, 6)
AMPLITUDES = (0.5e-3, 2.5e-3)  # m: the flat amplitude is searched between (:mod:`.readings`)
INFERRED_FROM = "yes"  # the readings stage ranks the study's open choices by this claim
RANGE_CLAIM = "the amplitude \"does not alter the range of system resonance\" (Figure 34)"


def near(value, target, tolerance):
    return abs(value / target - 1) <= tolerance


def flat_above(found):
    """The study's "at amplitudes greater than 1.4 mm, the Belleville springs become flat" (and
    Figure 34 drawn to 1.4 mm): not flat at 1.4 mm, and flat from within 10 % above it."""
    return found["low"] is not None and found["high"] is not None and found["low"] >= STUDY_FLAT - 1e-9 \
        and found["high"] <= STUDY_FLAT * (1 + CLOSE)


def flat_text(found):
    if found["low"] is None:
        text = f"flat already at {AMPLITUDES[0] * 1e3:g} mm"
    elif found["high"] is None:
        text = f"not flat up to {AMPLITUDES[1] * 1e3:g} mm"
    else:
        text = f"flat from {found['high'] * 1e3:.2f} mm (not at {found['low'] * 1e3:.2f})"
    failed = found.get("failed")
    return text + (f"; runs failed at {', '.join(f'{a * 1e3:.2f}' for a in failed)} mm, counted not flat" if failed else "")


def claims(context, report, done):
    """The study's claims this folder's results can check, each with our number and a verdict by
    a stated rule, and whether the operating point was chosen by it (:mod:`.readings`); a claim
    whose stage is not done (``done``: the names of those that are) says so."""
    tool = natural(SYSTEM, BASE)["rpm"]
    rigid = natural("RigidSDS", {"plates": PLATES})["omega"]
    by_i = [natural(SYSTEM, {**BASE, "I": i})["rpm"] for i in (15, 20, 25)]
    by_j = [natural(SYSTEM, {**BASE, "J": j})["rpm"] for j in (1, 2)]
    by_wob = [natural(SYSTEM, {**BASE, "I": 25, "J": 2, "plates": p})["rpm"] for p in FIGURE_36]

    def falling(values):
        return all(b < a for a, b in zip(values, values[1:]))

    rows = [
        ["the tool \"can resonate successfully at 300 rpm\" (Figures 35, 36)", f"{tool:.0f} rpm",
         f"I = 20, J = 1, {PLATES} plates (the study gives no plates)", INFERRED_FROM,
         verdict(near(tool, STUDY_RPM, NEAR), "within 5 % of 300 rpm, linearised")],
        ["the rigid string resonates \"near 900 rad/sec or 9000 rpm\"", f"{rigid:.0f} rad/s",
         f"RigidSDS, {PLATES} plates; the study gives no formation stiffness (ours: a flat punch on concrete, "
         f"{formation_stiffness():.3g} N/m)", INFERRED_FROM, verdict(near(rigid, RIGID_STUDY, CLOSE), "within 10 % of 900 rad/s")],
        ["resonance falls with I (Figure 35)", " / ".join(f"{r:.0f}" for r in by_i) + " rpm", "I = 15 / 20 / 25, J = 1",
         INFERRED_FROM, verdict(falling(by_i), "linearised, falling")],
        ["resonance rises with J (Figure 35)", " / ".join(f"{r:.0f}" for r in by_j) + " rpm", "J = 1 / 2, I = 20",
         INFERRED_FROM, verdict(by_j[1] > by_j[0], "linearised, rising")],
        ["resonance falls with weight on bit (Figure 36)", " / ".join(f"{r:.0f}" for r in by_wob) + " rpm",
         "0 / 2 / 4 / 6 plates, I = 25, J = 2", "", verdict(falling(by_wob), "linearised, falling")],
    ]
    rows.append(_flat_claim(context) if "readings" in done else
                ["the springs go flat \"at amplitudes greater than 1.4 mm\"", "-", "the readings stage", INFERRED_FROM,
                 "not run"])
    rows.append(_damping_claim(context) if "figure33" in done else
                ["damping lowers the resonant peak (Figure 33)", "-", "Figure 33", "", "not run"])
    rows.append(_range_claim(context) if "figure34" in done else
                [RANGE_CLAIM, "-", "Figure 34", "", "not run"])
    rows.append(["stack friction after eq. xxi-xxv", "the energy-consistent law by default, the study's as "
                 "`friction_law = 1`", "chapter 5", "", "disputed: eq. xxv counts the surface friction once per disc in "
                 "series (I times); each nested interface is pressed by its group's load (docs/friction.md in the "
                 "repository derives it)"])
    report.text("Each claim with our number, where it was computed, and a verdict by the rule it states. A peak is "
                "the largest stable orbit at a setting: where its curve folds, on the branches the continuation "
                "followed; elsewhere its largest settled run refined by continuation between the grid speeds beside "
                "it (an unsettled run is no value).")
    report.table(["the study", "ours", "configuration", "the operating point was inferred from it", "verdict"], rows,
                 verdicts=4)


def verdict(holds, rule):
    return f"{'reproduced' if holds else 'disputed'}: {rule}"


def curve_peaks(context, number, curve):
    """{value of ``curve``: (peak amplitude [m], its speed [rpm])} of Figure ``number``: the
    figure's own peaks (:mod:`.peaks`), the same its table shows."""
    from .peaks import curve_peaks as peaks_of

    store = context.out / f"figure{number}.csv"
    found = peaks_of(store, pd.read_csv(store), [curve])
    return {value: found[(value,)] for (value,) in sorted(found) if found[(value,)] is not None}


def _flat_claim(context):
    claim = "the springs go flat \"at amplitudes greater than 1.4 mm\""
    frame = pd.read_csv(context.out / "readings.csv")
    row = frame[(frame["reading"] == READING) & (frame["plates"] == PLATES)]
    if row.empty:
        return [claim, "-", f"{PLATES} plates", INFERRED_FROM, "not run"]
    low, high = (float(row[c].iloc[0]) for c in ("not_flat_at", "flat_from"))
    found = {"low": low if math.isfinite(low) else None, "high": high if math.isfinite(high) else None}
    ours = flat_text(found)
    return [claim, ours, f"I = 20, J = 1, zeta = 0.15, {PLATES} plates", INFERRED_FROM,
            verdict(flat_above(found), "not flat at 1.4 mm, flat within 10 % above it")]


def _damping_claim(context):
    peaks = curve_peaks(context, 33, "zeta")
    amplitudes = [peak for peak, _ in peaks.values()]
    return ["damping lowers the resonant peak (Figure 33)", " / ".join(f"{a * 1e3:.2f}" for a in amplitudes) + " mm",
            "Figure 33, zeta " + " / ".join(f"{z:g}" for z in peaks), "",
            verdict(len(amplitudes) > 1 and all(b < a for a, b in zip(amplitudes, amplitudes[1:])),
                    "co-simulated peaks, falling")]


def _range_claim(context):
    peaks = curve_peaks(context, 34, "amplitude")
    speeds = {a: rpm for a, (_, rpm) in peaks.items()}
    first = speeds[min(speeds)]
    return [RANGE_CLAIM, ", ".join(f"{a * 1e3:g} mm: {rpm:.0f} rpm" for a, rpm in speeds.items()),
            "Figure 34, I = 20, J = 1, zeta = 0.15", "",
            verdict(all(near(rpm, first, NEAR) for rpm in speeds.values()),
                    f"every amplitude's peak within 5 % of the smallest amplitude's speed ({first:.0f} rpm)")]
