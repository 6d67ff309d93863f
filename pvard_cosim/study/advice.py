"""The advice stage: each rig's tool settings at its own speeds over its own parts, judged at the
rig's tolerances (:func:`pvard_cosim.advisor.advise`)."""

from ..support.files import write_frame
from ..support.labels import setting_text

# --quick: one setting pair per rig, to try the machinery
QUICK_SEARCH = {"CompliantSDS": {"I": [20], "J": [1, 2], "plates": [0], "zeta": [0.15]},
                "CompliantLDS": {"spring": [2], "I": [20], "J": [1], "wob": [5e3], "zeta": [0.15]}}
TOP = 5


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
        write_frame(context.out / f"advice_{system}.csv", table)
        names, counts = table.attrs["names"], table.attrs
        png = plots.advice_figure(table, context.out / f"advice_{system}.png", names,
                                  f"{rig.title} ({rig.name}, {rig.spoken}): the best settings' p-VARD index")
        said += [f"**{rig.name}** ({rig.title}, {rig.spoken}). {v['text']}" for v in counts["verdicts"]]
        details.append((system, rig, table, names, counts, png, search))
    for text in said:
        report.answer(text)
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
            rows.append([rig.name, row["verdict"], setting_text({n: row[n] for n in names}), f"{row['rpm']:.0f}",
                         f"{row['rubber_damping']:.0f}", f"{row['stack_height']:.1f}", f"{row['index']:.3f}",
                         _worst(row), life, str(row["why"] or "")])
    report.table(["rig", "verdict", "setting", "rpm", "rubber b [N s/m]", "stack [mm]", "index", "worst index",
                  "disc life over the box", "why"], rows)


def _values(values):
    return "/".join(f"{v:g}" for v in values)


def _worst(row):
    worst = row["worst_index"]
    return "not judged" if worst != worst else f"{worst:.3f}"
