"""The main job: the study's spring curves, its Figure 33 co-simulated with every orbit where a
curve folds, a sample validated against the reference ODE, and the study's claims checked, into
one folder with one report (``index.html``, and ``summary.md`` for terminals)."""

import datetime
import os
import platform
from pathlib import Path

from . import __version__, spring_curves
from .report import Report

ZETAS = (0.05, 0.1, 0.15, 0.3, 0.5, 1.0)
# The study names no plates for Figures 33-35; no plates is the count that matches both what it
# reports of this stack: a resonance "at 300 rpm" (296) and a flat stack "at amplitudes greater
# than 1.4 mm" (first at 1.45 mm). Inferred.
BASE = {"I": 20, "J": 1, "plates": 0, "amplitude": 0.5e-3}
INFERRED = ("I = 20, J = 1, no plates, rock amplitude 0.5 mm: inferred. The study does not say how many plates load "
            "this stack; no plates is the count that gives both what it reports of it, a resonance \"at 300 rpm\" "
            "(ours: 296 rpm, linearised) and a stack flat \"at amplitudes greater than 1.4 mm\" at zeta = 0.15 "
            "(ours: from 1.45 mm). With one plate it resonates at 252 rpm and is flat from 1.3 mm.")
STUDY_RPM = 300.0  # "can resonate successfully at 300 rpm"
NEAR = 0.05  # a resonance within 5 % of the study's speed reproduces it
RIGID_STUDY = 900.0  # rad/s: the rigid string resonates "near 900 rad/sec or 9000 rpm"


def run(out, rpm_step=10, scheduler=None, command=None):
    """Every stage into the folder ``out``; returns the paths of summary.md and index.html.
    ``command``: how it was started, for the report (default: this call)."""
    from . import plots, sweep  # matplotlib, loaded only by a verb that draws
    from .master.algorithms import master_class
    from .modes import modes

    out = Path(out)
    report = Report("pvard-cosim study report")
    report.heading("What was run")
    report.table(["", "this run"], [
        ["package", f"pvard-cosim {__version__}"],
        ["date", datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")],
        ["machine", f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
                    f"Python {platform.python_version()}"],
        ["command", f"`{command or f'pvard_cosim.study.run({str(out)!r}, rpm_step={rpm_step}, scheduler={scheduler!r})'}`"],
        ["sweep", f"zeta {', '.join(f'{z:g}' for z in ZETAS)} x 0-600 rpm every {rpm_step} rpm, plus the "
                  "resonances; " + (f"Dask scheduler {scheduler}" if scheduler else "a local process pool")],
    ])
    report.text(f"Operating point: {INFERRED}")

    report.heading("Disc-spring curves")
    report.text("The study's Figures 20 and 40-43: load against deflection, loading solid and unloading dashed; "
                "the area between them is what the stack's friction dissipates per cycle (the energy-consistent "
                "law, the study's eq. xxv beside it where they differ).")
    csvs = []
    for number in spring_curves.FIGURES:
        csv, png = spring_curves.write_figure(number, out / "spring_curves")
        report.figure(png.relative_to(out), spring_curves.TITLES[number], csv.relative_to(out))
        csvs.append(csv.relative_to(out))

    grid = sweep.points_of("CompliantSDS", {"zeta": list(ZETAS), "rpm": list(range(0, 601, rpm_step))}, BASE)
    points = sweep.with_resonances("CompliantSDS", grid)
    table = sweep.run_points("CompliantSDS", points, scheduler=scheduler, store=out / "figure33.csv")
    png = plots.sweep_figure(table, out / "figure33.png", "Figure 33: damping ratio (I = 20, J = 1, no plates, a = 0.5 mm)",
                             "zeta", system="CompliantSDS")
    lowest = modes("CompliantSDS", BASE).iloc[0]
    step = master_class(sweep.MASTER).default_step
    report.heading("Figure 33: amplitude against rotary speed")
    report.figure(png.relative_to(out), "Figure 33: top-mass amplitude against rotary speed for six damping ratios; "
                  "x a flat stack, o a lift-off, D the other stable orbit where the curve folds, dotted the natural "
                  "frequency", "figure33.csv")
    csvs.append(Path("figure33.csv"))
    report.text(f"{len(table)} points co-simulated from the four component FMUs ({sweep.MASTER} master, at most "
                f"{step * 1e3:g} ms, {sweep.SAMPLES} samples per revolution or more; around each natural frequency a "
                f"quarter of its half-power bandwidth apart). Lowest natural frequency at static equilibrium: "
                f"{lowest['rpm']:.0f} rpm (its damping ratio is zeta / 3: three rubbers in series).")
    peaks = _figure33_rows(sweep, table)
    report.table(["zeta", "resonance [rpm]", "peak amplitude [mm]", "stack flat at [rpm]",
                  "folds: two stable orbits between [rpm]", "periodic", "failed"], [cells for _, cells in peaks])
    report.text("Where a curve folds, the run from the linearised start shows one of two stable orbits: the figure "
                "draws the other (D) at every such speed (`bistable`, `other_amplitude` in figure33.csv); "
                "`pvard-cosim response CompliantSDS --set plates=0 --set zeta=0.05` follows every orbit.")

    report.heading("Validation against the reference ODE")
    rows = _validation_rows(sweep, table, out / "validation.csv")
    report.text("A sample of the sweep's points (the zeta = 0.15 peak, and one speed each well below and above it) "
                "run again on the independently written reference ODE (scipy Radau, restarted at every kink), "
                "with the same steady-state rule.")
    report.table(["zeta", "rpm", "co-simulated [mm]", "reference [mm]", "error"], rows)

    csvs.append(Path("validation.csv"))

    report.heading("Against the study")
    report.table(["the study", "ours", "configuration", "verdict"], _claims(modes, peaks), verdicts=3)

    report.heading("Data")
    report.files(csvs)
    return report.write(out)


def _figure33_rows(sweep, table):
    """(peak amplitude, cells) per damping ratio, in order of zeta."""
    folds = {f["setting"]["zeta"]: sorted(fold["rpm"] for fold in f["folds"] if fold["kind"] == "fold")
             for f in table.attrs.get("bistable", {}).values()}
    rows = []
    for zeta, group in table.groupby("zeta"):
        peak = group.loc[group["x_top_amplitude"].idxmax()]
        flat = group.loc[group["flat"].astype(bool), "rpm"]
        flat = f"{flat.min():.1f} to {flat.max():.1f}" if len(flat) else "never"
        band = " and ".join(f"{r:.1f}" for r in folds.get(zeta, [])) or "none"
        rows.append((peak["x_top_amplitude"], [f"{zeta:g}", f"{peak['rpm']:.1f}", f"{peak['x_top_amplitude'] * 1e3:.2f}",
                                               flat, band, f"{int(group['converged'].sum())}/{len(group)}",
                                               str(int(sweep.failed(group).sum()))]))
    return rows


def _validation_rows(sweep, table, store):
    curve = table[(table["zeta"] == 0.15) & (table["rpm"] > 0)]
    speeds = curve["rpm"].to_numpy()
    sample = {float(curve.loc[curve["x_top_amplitude"].idxmax(), "rpm"])}
    sample |= {float(speeds[abs(speeds - target).argmin()]) for target in (100.0, 450.0)}
    checked = sweep.run("CompliantSDS", {"zeta": [0.15], "rpm": sorted(sample)}, base=BASE, engine="reference",
                        progress=False, store=store)
    rows = []
    for _, ref in checked.iterrows():
        cos = curve[curve["rpm"] == ref["rpm"]].iloc[0]
        error = abs(cos["x_top_amplitude"] - ref["x_top_amplitude"]) / ref["x_top_amplitude"]
        rows.append(["0.15", f"{ref['rpm']:.1f}", f"{cos['x_top_amplitude'] * 1e3:.3f}",
                     f"{ref['x_top_amplitude'] * 1e3:.3f}", f"{error:.2%}"])
    return rows


def _claims(modes, peaks):
    """The study's claims this run can check, each with our number and a verdict by a stated rule."""
    def lowest(system, **values):
        base = BASE if system == "CompliantSDS" else {}  # the rigid string has no stack
        return modes(system, {**base, **values}).iloc[0]

    tool = lowest("CompliantSDS")["rpm"]
    rigid = lowest("RigidSDS", plates=2)["omega"]
    by_i = [lowest("CompliantSDS", I=i)["rpm"] for i in (15, 20, 25)]
    by_j = [lowest("CompliantSDS", J=j)["rpm"] for j in (1, 2)]
    by_wob = [lowest("CompliantSDS", I=25, J=2, plates=p)["rpm"] for p in (0, 2, 4, 6)]
    amplitudes = [a for a, _ in peaks]

    def verdict(holds, rule):
        return f"{'reproduced' if holds else 'disputed'}: {rule}"

    def falling(values):
        return all(b < a for a, b in zip(values, values[1:]))

    return [
        ["the tool \"can resonate successfully at 300 rpm\"", f"{tool:.0f} rpm", "I = 20, J = 1, no plates",
         "inferred: the plates are not given; " + verdict(abs(tool / STUDY_RPM - 1) <= NEAR, "within 5 % of 300 rpm")],
        ["the rigid string resonates \"near 900 rad/sec or 9000 rpm\"", f"{rigid:.0f} rad/s", "RigidSDS, 2 plates",
         "inferred: the study gives no formation stiffness (ours: a flat punch on concrete, 1.21e9 N/m); "
         f"{rigid / RIGID_STUDY:.2f} times the study's"],
        ["resonance falls with I", " / ".join(f"{r:.0f}" for r in by_i) + " rpm", "I = 15 / 20 / 25, J = 1",
         verdict(falling(by_i), "linearised, falling")],
        ["resonance rises with J", " / ".join(f"{r:.0f}" for r in by_j) + " rpm", "J = 1 / 2, I = 20",
         verdict(by_j[1] > by_j[0], "linearised, rising")],
        ["resonance falls with weight on bit", " / ".join(f"{r:.0f}" for r in by_wob) + " rpm",
         "0 / 2 / 4 / 6 plates, I = 25, J = 2", verdict(falling(by_wob), "linearised, falling")],
        ["damping lowers the resonant peak", " / ".join(f"{a * 1e3:.2f}" for a in amplitudes) + " mm",
         "Figure 33, zeta " + " / ".join(cells[0] for _, cells in peaks), verdict(falling(amplitudes), "co-simulated peaks, falling")],
        ["stack friction after eq. xxi-xxv", "the energy-consistent law by default, the study's as `friction_law = 1`",
         "chapter 5", "disputed: eq. xxv counts the surface friction once per disc in series (I times); each nested "
         "interface is pressed by its group's load (docs/friction.md in the repository derives it)"],
    ]
