"""The operating maps stage: where the SDS's and the LDS's tool go flat, lift off, run out of
stroke or lose the bit, over speed and amplitude or weight on bit."""

from ..physics import spring
from ..physics.stack import SpringStack
from ..physics.rig import SDS_SPEEDS
from ..support.labels import setting_text
from .operating_point import PLATES

# The LDS maps: each Table 6 spring at the longest stack the 5 in space holds of I = 20 (spring
# #4: 15), J = 2 (the LDS default); WOB from 1 kN to 90 % of what the stack carries before flat.
LDS_MAPS = ((1, 20), (2, 20), (3, 20), (4, 15))
LDS_J = 2
MAP_POINTS, QUICK_POINTS = 8, 2


def maps(context, report):
    from .. import plots
    from ..sweep.operating_map import OUTCOMES, operating_map, outcomes

    points = QUICK_POINTS if context.quick else MAP_POINTS
    cases = [("CompliantSDS", "amplitude", (0.2e-3, 2e-3), {"plates": PLATES}, f"SDS, I = 20, J = 1, {PLATES} plates")]
    for number, series in LDS_MAPS:
        capacity = SpringStack(spring(f"LDS-{number}"), series, LDS_J).capacity
        cases.append(("CompliantLDS", "wob", (1e3, 0.9 * capacity), {"spring": number, "I": series, "J": LDS_J},
                      f"LDS spring #{number}, I = {series}, J = {LDS_J}"))
    rows, failures = [], []
    # the SDS map's rows are followed by continuation where they may fold (34 s on 2 cores): its two
    # stable orbits are told, not "not ruled out"; the LDS maps' 32 rows would take 8 min: screened
    for system, y, y_range, base, label in cases:
        x_range = (50.0, 600.0 if system == "CompliantSDS" else 1000.0)
        name = "_".join(["map", system, "rpm", y] + [f"{n}={v:g}" for n, v in base.items()])
        table = operating_map(system, "rpm", y, x_range, y_range, points, base, scheduler=context.scheduler,
                              store=context.out / "maps" / f"{name}.csv", progress=context.progress,
                              bistable=not context.quick, follow=system == "CompliantSDS")
        speeds = SDS_SPEEDS if system == "CompliantSDS" else ()
        png = plots.operating_map(table, context.out / "maps" / f"{name}.png", f"Operating map, {label}", "rpm", y,
                                  table.attrs["ridge"], speeds=speeds)
        report.figure(context.relative(png), f"Operating map, {label}: rotary speed x "
                      f"{'rock amplitude' if y == 'amplitude' else 'static WOB'}", f"maps/{name}.csv")
        found = outcomes(table)
        for _, row in table[found == "failed run"].iterrows():  # its reason here, not only in the CSV
            failures.append(f"{label}, {setting_text({n: row[n] for n in ('rpm', y)})}: {row['error']}")
        ridge = [rpm for rpm, _ in table.attrs["ridge"]]
        rows.append([label, f"{min(ridge):.0f}-{max(ridge):.0f}",
                     ", ".join(f"{name} {int((found == name).sum())}" for name in OUTCOMES if (found == name).any())])
    report.text("Each point coloured by the worst that happens there; against rpm every row of the other parameter "
                "also gets a point at its natural frequency (at zeta / 3 the resonance is a few rpm wide). Each row is "
                "screened for coexisting orbits (its linearised response reaches a kink, or one of its points does); the "
                "SDS map's rows that may fold are followed in speed by continuation, which tells where two stable "
                "orbits coexist. On the LDS maps, where two orbits are not ruled out the point says so rather than "
                "showing one; `pvard-cosim map` follows such rows and tells (8 min for the four LDS maps on 2 cores)."
                + (" Quick: two points per axis, not screened." if context.quick else ""))
    report.table(["map", "natural frequency over the map [rpm]", "points by outcome"], rows)
    for failure in failures:
        report.text(f"Failed run: {failure}")
