"""The study's figures as stages: the spring curves, Figures 33-36 (co-simulated sweeps with
their resonances and every orbit where a curve folds), rigid against compliant, the folded
responses, and a sample validated against the reference ODE."""

import json
import math
from functools import lru_cache
from pathlib import Path

from .. import spring_curves
from ..physics.rig import SDS_SPEEDS
from ..support.labels import column_label, setting_text, shown
from ..sweep.bistable import FollowedCurves
from .operating_point import BASE, PLATES

GRIDS = Path(__file__).parent / "grids"  # figure<N>.toml: the sweep configurations examples/ links to
# Each figure's caption and, in a quick study, the curves kept (None: all); its grid, fixed values, curves and
# panels are those of its configuration (Figures 33-35 at the inferred operating point; Figure 36
# sweeps the plates itself), the speeds those of the study's --rpm-step.
FIGURES = {
    33: {"caption": "top-mass amplitude against rotary speed for six damping ratios (I = 20, J = 1, a = 0.5 mm)",
         "quick": None},  # every curve
    34: {"caption": "the rock's amplitude from 0.1 to 1.8 mm (I = 20, J = 1, zeta = 0.15)",
         "quick": {"amplitude": [0.1e-3, 0.5e-3]}},
    35: {"caption": "discs in series (I) and in parallel (J) (zeta = 0.15, a = 0.5 mm)", "quick": {"I": [15, 25], "J": [1]}},
    36: {"caption": "the weight on bit, by suspended plates (I = 25, J = 2, zeta = 0.15, a = 0.5 mm)",
         "quick": {"plates": [0, 6]}},
}


@lru_cache(maxsize=None)
def configuration(number):
    """Figure ``number``'s sweep configuration (checked as ``pvard-cosim sweep`` checks it), its
    grid without the speeds."""
    from ..sweep.config import load

    config = load(GRIDS / f"figure{number}.toml")
    if config["system"] != SYSTEM:
        raise ValueError(f"{GRIDS / f'figure{number}.toml'}: system = {config['system']!r}; the study's figures are {SYSTEM}'s")
    return {**config, "grid": {n: v for n, v in config["grid"].items() if n != "rpm"}}


RIGID_SPEEDS = [100, 150, 200, 215, 230, 250, 300, 400, 600, 1000, 2000, 3000, 4000, 5000, 6000, 7000, 8000, 8500,
                9000, 9250, 9500, 9750, 10000, 10250, 10500, 10750, 11000, 11500, 12000]
RIGID_QUICK = [200, 1000, 10000]
SYSTEM = "CompliantSDS"


def spring_curves_stage(context, report):
    report.text("The study's Figures 20 and 40-43: load against deflection, loading solid and unloading dashed; "
                "the area between them is what the stack's friction dissipates per cycle (the energy-consistent "
                "law, the study's eq. xxv beside it where they differ).")
    for number in spring_curves.FIGURES:
        csv, png = spring_curves.write_figure(number, context.out / "spring_curves")
        report.figure(context.relative(png), spring_curves.TITLES[number], context.relative(csv))


def figure_table(context, number):
    """Figure ``number``'s sweep (resumed from its store, every orbit judged where it folds)."""
    from .. import sweep

    config = configuration(number)
    step = context.rpm_step if number == 33 else 2 * context.rpm_step
    grid = {**((context.quick and FIGURES[number]["quick"]) or config["grid"]), "rpm": list(range(0, 601, step))}
    points = sweep.with_resonances(SYSTEM, sweep.points_of(SYSTEM, grid, config["base"]))
    return sweep.run_points(SYSTEM, points, store=context.out / f"figure{number}.csv", scheduler=context.scheduler,
                            progress=context.progress)


def figure(number):
    """The stage that draws Figure ``number`` and tabulates each curve's resonance."""
    def stage(context, report):
        from .. import plots
        from ..master.algorithms import DEFAULT as MASTER, master_class
        from ..master.excitation import SAMPLES

        spec, config = FIGURES[number], configuration(number)
        table = figure_table(context, number)
        png = plots.sweep_figure(table, context.out / f"figure{number}.png", f"Figure {number}: {spec['caption']}",
                                 config["curves"], config["panels"], system=SYSTEM, speeds=SDS_SPEEDS)
        report.figure(context.relative(png), f"Figure {number}: {spec['caption']}; x a flat stack, o a lift-off, "
                      "D the other stable orbit where the curve folds, dotted the natural frequency, green the SDS's "
                      "speeds",
                      f"figure{number}.csv")
        report.text(f"{len(table)} points co-simulated from the four component FMUs ({MASTER} master, at most "
                    f"{master_class(MASTER).default_step * 1e3:g} ms, {SAMPLES} samples per revolution or "
                    "more; around each natural frequency a quarter of its half-power bandwidth apart), each to its "
                    "periodic steady state from the linearised start; where a curve can fold, followed in speed by "
                    "continuation for every stable orbit. A curve's resonance and peak are its largest stable orbit: "
                    "a branch the continuation followed, or else its largest settled run refined between the grid "
                    "speeds either side by continuation on the system FMU (a run that did not settle is no value).")
        names = [n for n in (config["panels"], config["curves"]) if n]
        if number == 33:
            limits(context, report, table)
        report.table([*map(column_label, names), "natural frequency [rpm]", "resonance [rpm]", "peak amplitude [mm]",
                      "stack flat at [rpm]", "lifts off at [rpm]", "two stable orbits between [rpm]", "periodic",
                      "failed"], [cells for _, cells in curve_rows(table, names, context.out / f"figure{number}.csv")])
    return stage


figure33, figure34, figure35, figure36 = (figure(n) for n in FIGURES)


def limits(context, report, table, zeta=0.15):
    """Figure 33's curve at the study's configuration as a driller reads it: the stack against its
    flat and lift-off limits, the downhole WOB's swing, against speed."""
    from .. import plots
    from ..travel import strokes_of

    curve = table[table["zeta"] == zeta]
    if curve.empty:
        return
    flat_at = strokes_of(SYSTEM, {**BASE, "zeta": zeta})[0]
    png = plots.stack_and_bit(curve, context.out / "figure33_limits.png", f"Figure 33's zeta = {zeta:g} curve "
                              f"(I = 20, J = 1, {PLATES} plates, a = 0.5 mm): the stack and the bit against speed",
                              flat_at, speeds=SDS_SPEEDS)
    report.figure(context.relative(png), f"The stack's compression against its lift-off and flat ({flat_at * 1e3:.1f} "
                  "mm) limits, and the downhole WOB's swing, at the study's configuration", "figure33.csv")


def curve_rows(table, names, store):
    """(peak amplitude, cells) per curve of a sweep table (kept in ``store``), in the order of
    ``names``' values; its peak the largest stable orbit (:mod:`.peaks`)."""
    from .. import sweep
    from ..modes import modes
    from .peaks import curve_peaks

    peaks = curve_peaks(store, table, names)
    followed = {tuple(float(f["setting"][n]) for n in names): f for f in table.attrs.get("bistable", {}).values()}
    rows = []
    for values, group in table.groupby(names):
        values = values if isinstance(values, tuple) else (values,)
        first = group.iloc[0]
        setting = {n: first[n] for n in group.columns if n in ("I", "J", "plates", "zeta", "amplitude")}
        natural = float(modes(SYSTEM, setting)["rpm"].iloc[0])
        found = followed.get(tuple(float(v) for v in values), {})
        top = peaks[tuple(float(v) for v in values)]  # a stable orbit: an unsettled run is none
        folds = sorted(x["rpm"] for x in found.get("folds", []) if x["kind"] == "fold")
        band = " and ".join(f"{r:.1f}" for r in folds) or "none"
        rows.append((top[0] if top else math.nan,
                     [*(shown(n, v) for n, v in zip(names, values)), f"{natural:.0f}", f"{top[1]:.1f}" if top else "none settled",
                      f"{top[0] * 1e3:.2f}" if top else "-", _speeds(group, "flat"), _speeds(group, "lift_off"), band,
                      f"{int(group['converged'].sum())}/{len(group)}", str(int(sweep.failed(group).sum()))]))
    return rows


def _speeds(group, flag):
    speeds = group.loc[group[flag].astype(bool), "rpm"]
    return f"{speeds.min():.1f} to {speeds.max():.1f}" if len(speeds) else "never"


def rigid_vs_compliant(context, report):
    """Both strings at the operating point's plates: where each resonates, and how far apart."""
    import pandas as pd

    from .. import plots, sweep
    from ..modes import modes
    from .peaks import curve_peaks

    speeds = RIGID_QUICK if context.quick else RIGID_SPEEDS
    tables, rows = [], []
    for system in ("RigidSDS", "CompliantSDS"):
        base = {"plates": PLATES, "amplitude": 0.5e-3, **({"I": 20, "J": 1} if system == SYSTEM else {})}
        points = sweep.with_resonances(system, sweep.points_of(system, {"rpm": speeds}, base))
        table = sweep.run_points(system, points, store=context.out / f"rigid_vs_compliant_{system}.csv",
                                 scheduler=context.scheduler, progress=context.progress)
        tables.append(table.assign(system=system))
        mode = modes(system, base).iloc[0]
        settled = table[table["converged"].astype(bool)]  # an unsettled run is no peak
        sample = settled.loc[settled["x_top_amplitude"].idxmax()] if len(settled) else None
        (top,) = curve_peaks(context.out / f"rigid_vs_compliant_{system}.csv", table, ["plates"], system).values()
        rows.append([system, f"{mode['omega']:.0f} rad/s = {mode['rpm']:.0f} rpm",
                     f"{top[1]:.0f}" if top else "none settled", f"{top[0] * 1e3:.2f}" if top else "-",
                     f"{sample['F_bit_min'] / 1e3:.3g} to {sample['F_bit_max'] / 1e3:.3g} (at {sample['rpm']:.0f} rpm)"
                     if sample is not None else "-", f"{_at(table, max(speeds)) * 1e3:.3g}"])
    png = plots.sweep_figure(pd.concat(tables, ignore_index=True), context.out / "rigid_vs_compliant.png",
                             f"Rigid vs compliant string ({PLATES} plates, a = 0.5 mm)", "system", system=True,
                             speeds=SDS_SPEEDS)
    report.figure(context.relative(png), f"Top-mass amplitude against rotary speed, the rigid string and the same "
                  f"string with the p-VARD tool (I = 20, J = 1), both at {PLATES} plates",
                  "rigid_vs_compliant_RigidSDS.csv")
    report.table(["system", "lowest natural frequency", "resonance [rpm]", "peak amplitude [mm]",
                  "bit force at the largest settled run [kN]", f"amplitude at {max(speeds)} rpm [mm]"], rows)
    report.text("The tool moves the string's resonance from far above the SDS's speeds into them, and isolates the "
                "top above about 1.4 times its natural frequency: the study's conclusion. The rigid string's peak is "
                "bounded only by the string's 1 % damping (a real bit would bounce first: `contact = 1`).")


def _at(table, rpm):
    rows = table[table["rpm"] == rpm]
    return float(rows["x_top_amplitude"].iloc[0]) if len(rows) else math.nan


def responses(context, report):
    """Every curve of Figures 33-36 that folds, drawn from the continuations the sweeps made."""
    import pandas as pd

    from .. import plots

    rows = []
    (context.out / "responses").mkdir(exist_ok=True)
    for number in FIGURES:
        store = context.out / f"figure{number}.csv"
        curves = FollowedCurves(store).results if store.exists() else {}
        for token, found in sorted(curves.items()):
            folds = sorted(f["rpm"] for f in found.get("folds", []) if f["kind"] == "fold")
            if not folds:
                continue
            setting = json.loads(token) if token.startswith("{") else {}
            label = setting_text({n: v for n, v in setting.items() if n != "rpm"})
            name = "response_figure{}_{}".format(number, "_".join(f"{n}={v:g}" for n, v in setting.items()))
            table = pd.DataFrame({"rpm": [], "x_top_amplitude": [], "lift_off": [], "flat": []})
            table.attrs.update(segments=found["segments"], folds=pd.DataFrame(found["folds"]))
            png = plots.response_figure(table, context.out / "responses" / f"{name}.png",
                                        f"Figure {number}, {label}: every periodic orbit", speeds=SDS_SPEEDS)
            upper = max(max(s["x_top_amplitude"]) for s in found["segments"] if s["stable"])
            jumps = {1: f"at {folds[0]:.1f} rpm one way (one fold found: a branch ended, see the figure)",
                     2: f"up: at {folds[-1]:.1f} rpm; down: at {folds[0]:.1f} rpm"}.get(len(folds),
                                                                                      "several folds: see the figure")
            rows.append([f"Figure {number}", label, " / ".join(f"{r:.1f}" for r in folds), jumps, f"{upper * 1e3:.2f}"])
            report.figure(context.relative(png), f"Figure {number} at {label}: stable orbits solid, unstable dashed, "
                          "the folds (triangles) where a rig ramping its speed jumps")
    if not rows:
        report.text("No curve of the figures run in this folder folds (or they are not run yet: the figure stages "
                    "follow their curves).")
        return
    report.text("Where a curve folds, two stable orbits coexist between its folds and the rig's history picks "
                "which one it shows: a rig ramping its speed up stays on its branch until the fold at the higher "
                "speed and jumps there, one ramping down until the lower fold. The study draws one branch.")
    report.table(["figure", "curve", "folds [rpm]", "where a ramping rig jumps", "largest stable orbit [mm]"], rows)


def validation(context, report):
    """A sample of Figure 33 (its zeta = 0.15 peak, and one speed each well below and above) again
    on the independently written reference ODE, with the same steady-state rule."""
    from .. import sweep

    table = figure_table(context, 33)
    curve = table[(table["zeta"] == 0.15) & (table["rpm"] > 0)]
    speeds = curve["rpm"].to_numpy()
    sample = {float(curve.loc[curve["x_top_amplitude"].idxmax(), "rpm"])}
    sample |= {float(speeds[abs(speeds - target).argmin()]) for target in (100.0, 450.0)}
    checked = sweep.run(SYSTEM, {"zeta": [0.15], "rpm": sorted(sample)}, base=BASE, engine="reference",
                        scheduler=context.scheduler, progress=context.progress, store=context.out / "validation.csv")
    rows = []
    for _, ref in checked.iterrows():
        cos = curve[curve["rpm"] == ref["rpm"]].iloc[0]
        error = abs(cos["x_top_amplitude"] - ref["x_top_amplitude"]) / ref["x_top_amplitude"]
        rows.append(["0.15", f"{ref['rpm']:.1f}", f"{cos['x_top_amplitude'] * 1e3:.3f}",
                     f"{ref['x_top_amplitude'] * 1e3:.3f}", f"{error:.2%}"])
    report.text("A sample of Figure 33's points (the zeta = 0.15 peak, and one speed each well below and above it) "
                "run again on the independently written reference ODE (scipy Radau, restarted at every kink), "
                "with the same steady-state rule.")
    report.table(["zeta", "rpm", "co-simulated [mm]", "reference [mm]", "error"], rows)
