"""What the study leaves open, tried side by side: each reading of eq. xii's "equivalent stiffness
and mass" (:mod:`pvard_cosim.readings`) x plates 0-4, against the study's claims that depend on
them (:mod:`.claims`); the operating point (:mod:`.operating_point`) is the one that reproduces
the most."""

import math

import numpy as np
import pandas as pd

from ..readings import READINGS, equivalent_zeta
from ..support.files import write_frame
from .claims import (AMPLITUDES, CLOSE, FIGURE_36, NEAR, RIGID_STUDY, STUDY_FLAT, STUDY_RPM, flat_above, flat_text,
                     near)
from .operating_point import PLATES, READING, SYSTEM, natural

PLATES_TRIED = (0, 1, 2, 3, 4)
FIGURE_35 = [(i, j) for i in (15, 20, 25) for j in (1, 2)]
AMPLITUDE_STEP = 0.05e-3  # the flat amplitude's resolution (the study quotes 1.4 mm)
# of the natural frequency: the speeds where the stack goes flat first. Near the threshold it lifts
# off too, which leans the peak down, and goes flat, which leans it up: at 0-4 plates the first flat
# speed lay between 0.977 and 1.019 of it (measured over 0.90-1.02, which cut the 1.019 off)
WINDOW = (0.96, 1.04)
SPEED_STEP = 2.0       # rpm
# a setting's speeds run nearest the natural frequency first: its first flat run answers "flat",
# and those (impacting orbits that never settle) are the slowest of all; above the threshold the
# nearest speed is flat (Figure 34's grid, measured)
QUICK_SPEED_STEP, QUICK_AMPLITUDE_STEP = 30.0, 0.5e-3


def readings(context, report):
    """Each reading x plates against the claims that depend on them, with the numbers."""
    plates_tried = (0, 4) if context.quick else PLATES_TRIED
    speed_step, amplitude_step = (QUICK_SPEED_STEP, QUICK_AMPLITUDE_STEP) if context.quick else (SPEED_STEP, AMPLITUDE_STEP)
    flat = flat_amplitudes(context, plates_tried)
    rows, table = [], []
    for reading in READINGS:
        for plates in plates_tried:
            figure35 = {(i, j): float(natural(SYSTEM, {"I": i, "J": j, "plates": plates})["rpm"]) for i, j in FIGURE_35}
            best35 = min(figure35, key=lambda c: abs(figure35[c] - STUDY_RPM))
            figure36 = {p: float(natural(SYSTEM, {"I": 25, "J": 2, "plates": p})["rpm"]) for p in FIGURE_36}
            best36 = min(figure36, key=lambda p: abs(figure36[p] - STUDY_RPM))
            rigid = float(natural("RigidSDS", {"plates": plates})["omega"])
            by_i = [figure35[(i, 1)] for i in (15, 20, 25)]
            trends = by_i[0] > by_i[1] > by_i[2] and figure35[(20, 2)] > figure35[(20, 1)]
            found = flat[(reading, plates)]
            flat_from = math.nan if found["high"] is None else found["high"]
            checks = {"figure35": near(figure35[best35], STUDY_RPM, NEAR),
                      "figure36": near(figure36[best36], STUDY_RPM, NEAR), "flat": flat_above(found),
                      "rigid": near(rigid, RIGID_STUDY, CLOSE), "trends": trends}
            # how far the numbers lie from the study's, for a tie: the mean relative miss
            misses = [figure35[best35] / STUDY_RPM, figure36[best36] / STUDY_RPM, flat_from / STUDY_FLAT,
                      rigid / RIGID_STUDY]
            table.append({"reading": reading, "plates": plates, **checks, "reproduced": sum(checks.values()),
                          "miss": float(np.mean([abs(m - 1) if math.isfinite(m) else 1.0 for m in misses])),
                          "figure35_rpm": figure35[best35], "figure36_rpm": figure36[best36], "rigid_omega": rigid,
                          "flat_from": flat_from, "not_flat_at": math.nan if found["low"] is None else found["low"],
                          "zeta_equivalent": found["zeta"]})
            mark = {True: "yes", False: "no"}
            rows.append([reading, str(plates), f"{found['zeta']:.4f}",
                         f"{mark[checks['figure35']]}: I = {best35[0]}, J = {best35[1]} at {figure35[best35]:.0f} rpm",
                         f"{mark[checks['figure36']]}: {best36} plates at {figure36[best36]:.0f} rpm",
                         f"{mark[checks['flat']]}: {flat_text(found)}", f"{mark[checks['rigid']]}: {rigid:.0f} rad/s",
                         mark[trends], f"{sum(checks.values())} of {len(checks)}", f"{table[-1]['miss']:.1%}"])
    frame = pd.DataFrame(table).sort_values(["reproduced", "miss"], ascending=[False, True], kind="stable")
    write_frame(context.out / "readings.csv", frame)
    best = frame.iloc[0]
    report.text("eq. xii, b = 2 zeta sqrt(k m), \"where k and m are equivalent stiffness and mass of the drill string "
                "model\" (the study, 4.2.3): read as the stack's tangent stiffness and the top mass (`stack`, the "
                "FMUs' law), or as the whole model reduced to one degree of freedom, its springs in series and all its "
                "moving masses (`string`; run as the first at the ratio that gives the same rubber coefficient, "
                "column zeta'). Each against the claims that depend on the reading or the plates: a resonance within "
                f"5 % of 300 rpm among Figure 35's stacks and Figure 36's plates, the stack not flat at 1.4 mm and "
                f"flat from within 10 % above it (I = 20, J = 1, zeta = 0.15, co-simulated from the linearised start at speeds "
                f"{WINDOW[0]:g}-{WINDOW[1]:g} of the natural frequency {speed_step:g} rpm apart, amplitudes "
                f"{amplitude_step * 1e3:g} mm apart), the rigid string within 10 % of 900 rad/s, and the trends with "
                "I and J.")
    report.table(["reading", "plates", "zeta'", "300 rpm in Figure 35", "300 rpm in Figure 36", "flat above 1.4 mm",
                  "rigid near 900 rad/s", "trends", "reproduced", "mean miss"], rows)
    tied = frame[frame["reproduced"] == best["reproduced"]]
    others = [f"{r} at {p} plates" for r, p in zip(tied["reading"], tied["plates"])][1:]
    chosen = (best["reading"], int(best["plates"])) == (READING, PLATES)
    report.text(f"Ranked by the claims reproduced, then by the mean relative miss of the four numbers (the nearest "
                f"resonances to 300 rpm in Figures 35 and 36, the flat amplitude against 1.4 mm, the rigid string "
                f"against 900 rad/s): first {best['reading']} at {int(best['plates'])} plates, "
                f"{int(best['reproduced'])} claims" + (f" (tied on claims with {', '.join(others)}; "
                                                       f"{best['miss']:.1%} mean miss)" if others else "")
                + (f". The operating point used throughout ({READING}, {PLATES} plates) is that one." if chosen else
                   f". The operating point used throughout is {READING} at {PLATES} plates: NOT the first; the "
                   "figures above are at it.")
                + " The two readings differ by 3-6 % in the rubbers' coefficient on the SDS (its stack is ~1800 "
                "times softer than its string, its top mass ~90 % of what moves), so the plates decide more than the "
                "reading does.")


def flat_amplitudes(context, plates_tried):
    """{(reading, plates): {"low", "high", "zeta"}}: the largest amplitude searched at which the
    stack stays off flat and the smallest at which it goes flat (None beyond the range), on a grid
    ``AMPLITUDE_STEP`` apart, all settings' points of a round in one sweep. The stack reading by
    bisection; the string reading, whose rubbers damp more at the same zeta, walks up from where
    the stack reading went flat (more damping lowers the response: it cannot flatten sooner)."""
    from .. import sweep

    step = QUICK_AMPLITUDE_STEP if context.quick else AMPLITUDE_STEP
    grid = np.round(np.arange(AMPLITUDES[0], AMPLITUDES[1] + step / 2, step), 7)
    last = len(grid) - 1
    spacing = QUICK_SPEED_STEP if context.quick else SPEED_STEP
    settings = {}
    for reading in READINGS:
        for plates in plates_tried:
            values = {"I": 20, "J": 1, "plates": plates, "zeta": 0.15}
            rpm = float(natural(SYSTEM, values)["rpm"])
            speeds = sorted({*np.arange(math.ceil(WINDOW[0] * rpm), WINDOW[1] * rpm, spacing).tolist(), rpm})
            settings[(reading, plates)] = {"zeta": equivalent_zeta(SYSTEM, values, reading), "plates": plates,
                                           "speeds": sorted(speeds, key=lambda r: abs(r - rpm))}
    store = context.out / "readings_flat.csv"

    def flat_at(pairs):
        """Whether the stack goes flat at any of its speeds, per (setting, amplitude index): all
        pairs' speeds in one stream, nearest the natural frequency first and the pairs in turn;
        a pair ends at its first flat run."""
        points = [{"I": 20, "J": 1, "plates": s["plates"], "zeta": s["zeta"], "amplitude": float(grid[k]), "rpm": r}
                  for rank in range(max((len(s["speeds"]) for s, _ in pairs), default=0))
                  for s, k in pairs if rank < len(s["speeds"]) for r in [s["speeds"][rank]]]
        table = sweep.run_points(SYSTEM, points, store=store, scheduler=context.scheduler, progress=context.progress,
                                 bistable=False, enough=(_pair, lambda row: bool(row["flat"])))
        flat, failed = [], []
        for s, k in pairs:
            rows = table[np.isclose(table["zeta"], s["zeta"]) & (table["plates"] == s["plates"])
                         & np.isclose(table["amplitude"], grid[k])]
            flat.append(bool(rows["flat"].astype(bool).any()))
            failed.append(bool(sweep.failed(rows).any()))
        for (s, k), is_flat, has_failed in zip(pairs, flat, failed):
            if not is_flat and has_failed:  # counted not flat, and said so
                s.setdefault("failed", []).append(float(grid[k]))
        return flat

    # the lowest amplitude is checked with the first midpoint, the highest (whose impacting orbits
    # are the slowest to run) only if the bisection ends there
    stack = [settings["stack", p] for p in plates_tried]
    first = flat_at([(s, 0) for s in stack] + [(s, last // 2) for s in stack])
    for s, low_flat, middle_flat in zip(stack, first[:len(stack)], first[len(stack):]):
        s["lo"], s["hi"] = (None, 0) if low_flat else (last // 2, last) if not middle_flat else (0, last // 2)
    while open_ := [s for s in stack if s["lo"] is not None and s["hi"] - s["lo"] > 1]:
        middles = [(s, (s["lo"] + s["hi"]) // 2) for s in open_]
        for (s, k), is_flat in zip(middles, flat_at(middles)):
            s["hi" if is_flat else "lo"] = k
    top = [s for s in stack if s["lo"] is not None and s["hi"] == last]
    for s, is_flat in zip(top, flat_at([(s, last) for s in top])):
        s["hi"] = last if is_flat else None
    walking = []
    for plates in plates_tried:
        below, s = settings["stack", plates], settings["string", plates]
        s["lo"], s["hi"] = below["lo"], below["hi"]  # flat no sooner; not flat at the top: never
        if below["hi"] is not None:
            s["hi"] = None
            walking.append(s)
            s["next"] = below["hi"]
    while walking:
        for s, is_flat in zip(walking, flat_at([(s, s["next"]) for s in walking])):
            if is_flat:
                s["hi"] = s["next"]
            else:
                s["lo"], s["next"] = s["next"], s["next"] + 1
        walking = [s for s in walking if s["hi"] is None and s["next"] <= last]
    return {key: {"low": None if s["lo"] is None else float(grid[s["lo"]]),
                  "high": None if s["hi"] is None else float(grid[s["hi"]]), "zeta": s["zeta"],
                  "failed": s.get("failed", [])}
            for key, s in settings.items()}


def _pair(point):
    """The flat search's (setting, amplitude) a point belongs to."""
    return point["plates"], point["zeta"], point["amplitude"]
