"""The stages a driller acts on: operating maps of the SDS and the LDS tool, and the advice on
the tool's settings, judged at the rig's tolerances."""

from ..physics import spring
from ..physics.stack import SpringStack
from .choices import PLATES

# The LDS maps: each Table 6 spring at the longest stack the 5 in space holds of I = 20 (spring
# #4: 15), J = 2 (the LDS default); WOB from 1 kN to 90 % of what the stack carries before flat.
LDS_MAPS = ((1, 20), (2, 20), (3, 20), (4, 15))
LDS_J = 2
MAP_POINTS, QUICK_POINTS = 8, 2
# --quick: one setting pair per rig, to try the machinery
QUICK_SEARCH = {"CompliantSDS": {"I": [20], "J": [1, 2], "plates": [0], "zeta": [0.15]},
                "CompliantLDS": {"spring": [2], "I": [20], "J": [1], "wob": [5e3], "zeta": [0.15]}}
TOP = 5


def maps(context, report):
    from .. import plots
    from ..sweep.maps import OUTCOMES, operating_map, outcomes

    points = QUICK_POINTS if context.quick else MAP_POINTS
    cases = [("CompliantSDS", "amplitude", (0.2e-3, 2e-3), {"plates": PLATES}, f"SDS, I = 20, J = 1, {PLATES} plates")]
    for number, series in LDS_MAPS:
        capacity = SpringStack(spring(f"LDS-{number}"), series, LDS_J).capacity
        cases.append(("CompliantLDS", "wob", (1e3, 0.9 * capacity), {"spring": number, "I": series, "J": LDS_J},
                      f"LDS spring #{number}, I = {series}, J = {LDS_J}"))
    rows = []
    for system, y, y_range, base, label in cases:
        x_range = (50.0, 600.0 if system == "CompliantSDS" else 1000.0)
        name = "_".join(["map", system, "rpm", y] + [f"{n}={v:g}" for n, v in base.items()])
        table = operating_map(system, "rpm", y, x_range, y_range, points, base, scheduler=context.scheduler,
                              store=context.out / "maps" / f"{name}.csv", progress=context.progress,
                              bistable=False if context.quick else "screen")
        png = plots.operating_map(table, context.out / "maps" / f"{name}.png", system, "rpm", y, table.attrs["ridge"])
        report.figure(context.relative(png), f"Operating map, {label}: rpm x {y}", f"maps/{name}.csv")
        found = outcomes(table)
        ridge = [rpm for rpm, _ in table.attrs["ridge"]]
        rows.append([label, f"{min(ridge):.0f}-{max(ridge):.0f}",
                     ", ".join(f"{name} {int((found == name).sum())}" for name in OUTCOMES if (found == name).any())])
    report.text("Each point coloured by the worst that happens there; against rpm every row of the other parameter "
                "also gets a point at its natural frequency (at zeta / 3 the resonance is a few rpm wide). Each row is "
                "screened for coexisting orbits (its linearised response reaches a kink, or one of its points does): "
                "where two orbits are not ruled out, the point says so rather than showing one; `pvard-cosim map` "
                "follows such rows in speed by continuation and tells (the figures above do for their curves)."
                + (" Quick: two points per axis, not screened." if context.quick else ""))
    report.table(["map", "natural frequency over the map [rpm]", "points by outcome"], rows)


def advice(context, report):
    """Each rig's advice at its own speeds, over the parts its lab has (the same search as
    ``pvard-cosim advise SYSTEM``): the plain recommendation per rig first, then the details."""
    from .. import plots
    from ..advisor import DEFINITION, RIGS, advise

    said, details = [], []
    for system, rig in RIGS.items():
        search = QUICK_SEARCH[system] if context.quick else None
        table = advise(system, settings=search, scheduler=context.scheduler, progress=context.progress,
                       store=context.out / "advice")
        table.to_csv(context.out / f"advice_{system}.csv", index=False)
        names, counts = table.attrs["names"], table.attrs
        png = plots.advice_figure(table, context.out / f"advice_{system}.png", names,
                                  f"{rig.title} ({rig.name}, {rig.spoken}): the best settings' p-VARD index")
        said += [f"**{rig.name}** ({rig.title}, {rig.spoken}). {v['text']}" for v in counts["verdicts"]]
        details.append((system, rig, table, names, counts, png, search))
    for text in said:
        report.text(text)
    report.text(DEFINITION + ". Each setting is judged over its box: the speed +-3 %, the rubbers' damping and the "
                "rock's amplitude +-20 %, and the stack's friction mu 0.05-0.15 (not measured for these discs); at "
                "each of 18 samples of it every stable orbit over the speed interval (docs/advisor.md).")
    rows = []
    for system, rig, table, names, counts, png, search in details:
        report.figure(context.relative(png), f"{rig.name}: the best settings at {rig.spoken}, nominal and worst over "
                      "the box", f"advice_{system}.csv")
        report.text(f"{rig.name}: {counts['settings']} settings searched "
                    f"({', '.join(f'{n} {_values(v)}' for n, v in (search or rig.search).items())}), "
                    f"{counts['infeasible']} infeasible, {counts['pruned']} out of reach of the rig's speeds, "
                    f"{counts['evaluated']} points co-simulated, {counts['screened']} boxes screened and "
                    f"{counts['followed']} followed by continuation, {counts['neighbours']} neighbours tried.")
        for _, row in table.drop_duplicates(names + ["rpm"]).head(TOP).iterrows():
            life = ("long life" if row["box_long_life"] is True else
                    f"{row['box_hours']:.3g} h" if row["box_hours"] == row["box_hours"] else "not judged")
            rows.append([rig.name, row["verdict"], ", ".join(f"{n} = {row[n]:g}" for n in names), f"{row['rpm']:.0f}",
                         f"{row['rubber_damping']:.0f}", f"{row['stack_height']:.1f}", f"{row['index']:.3f}",
                         _worst(row), life, str(row["why"] or "")])
    report.table(["rig", "verdict", "setting", "rpm", "rubber b [N s/m]", "stack [mm]", "index", "worst index",
                  "disc life over the box", "why"], rows)


def _values(values):
    return "/".join(f"{v:g}" for v in values)


def _worst(row):
    worst = row["worst_index"]
    return "not judged" if worst != worst else f"{worst:.3f}"
