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
# The SDS search of the study's advice: every fourth I, no / three / six plates; the full search
# (I 10-30, J 1-3, plates 0-6: 1323 settings, 6.4 min on 2 cores) is `pvard-cosim advise CompliantSDS`.
SDS_SEARCH = {"I": [10, 14, 18, 22, 26, 30], "J": [1, 2, 3], "plates": [0, 3, 6], "zeta": [0.05, 0.15, 0.5]}
QUICK_SEARCH = {"CompliantSDS": {"I": [20], "J": [1, 2], "plates": [0], "zeta": [0.15]},
                "CompliantLDS": {"spring": [2], "I": [20], "J": [1], "wob": [5e3], "zeta": [0.15]}}
TARGET = (250.0, 350.0)  # rpm: the speed range the advice is for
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
    from .. import plots
    from ..advisor import DEFINITION, SETTINGS, advise

    rows = []
    for system in ("CompliantSDS", "CompliantLDS"):
        search = QUICK_SEARCH[system] if context.quick else (SDS_SEARCH if system == "CompliantSDS" else SETTINGS[system])
        table = advise(system, rpm=TARGET, settings=search, scheduler=context.scheduler, progress=context.progress)
        table.to_csv(context.out / f"advice_{system}.csv", index=False)
        names = list(search)
        png = plots.advice_figure(table, context.out / f"advice_{system}.png", names,
                                  f"{system}: p-VARD index of the best settings, {TARGET[0]:g}-{TARGET[1]:g} rpm")
        report.figure(context.relative(png), f"{system}: the p-VARD index of the best settings over "
                      f"{TARGET[0]:g}-{TARGET[1]:g} rpm", f"advice_{system}.csv")
        counts = table.attrs
        report.text(f"{system}: {counts['settings']} settings searched ({', '.join(f'{n} {_values(v)}' for n, v in search.items())}), "
                    f"{counts['infeasible']} infeasible, {counts['pruned']} pruned by the linearisation, "
                    f"{counts['evaluated']} points co-simulated, {counts.get('judged', 0)} judged at the rig's tolerances "
                    "(rpm +-3 %, zeta +-20 %, amplitude +-20 %).")
        for _, row in table.drop_duplicates(names).head(TOP).iterrows():
            life = "long life" if bool(row["long_life"]) else f"{row['hours_to_failure']:.3g} h"
            rows.append([system, ", ".join(f"{n} = {row[n]:g}" for n in names), f"{row['rpm']:.0f}",
                         f"{row['index']:.3f}", _worst(row), life, str(row["worst_case"] or "")])
    report.text(DEFINITION)
    report.table(["system", "setting", "rpm", "index", "worst index", "disc life", "tightest at the tolerances"], rows)
    if not context.quick:
        report.text("The SDS search here takes every fourth I and 0 / 3 / 6 plates; `pvard-cosim advise CompliantSDS "
                    "--rpm 250 350` searches all 1323 settings (6.4 min on 2 cores).")


def _values(values):
    return "/".join(f"{v:g}" for v in values)


def _worst(row):
    worst = row["worst_index"]
    return "not judged" if worst != worst else f"{worst:.3f}"
