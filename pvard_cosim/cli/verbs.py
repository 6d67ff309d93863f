"""One thin function per verb of the command line, as fmpy's ``command_line.py``: the parsed
arguments to one call of the Python API, its results written and printed. Each imports only what
its verb runs (matplotlib only where it draws)."""

import importlib
import re
import sys
from pathlib import Path

from .. import spring_curves
from ..catalog import systems, top_level_defaults
from ..errors import Interrupted
from ..parameters import check_time
from ..physics import DiscSpring, spring
from ..physics.units import length
from ..support.files import GrowingCSV, write_frame
from ..support.labels import setting_text
from .output import (box_text, departures, replacement_tag, response_summary, rig_speeds, steady_summary,
                     writable_file, writable_folder, write_text)
from .parser import FRICTION_LAW_NAMES

DEFAULT_STOP_TIME = 5.0  # s, of a system's run


def _disc_from_args(args):
    dimensions = (args.outer_diameter, args.inner_diameter, args.thickness, args.height)
    if args.spring and any(d is not None for d in dimensions):
        raise ValueError("give either --spring or the four dimensions, not both")
    if args.spring:
        return spring(args.spring)
    if any(d is None for d in dimensions):
        raise ValueError("give --spring NAME or all of --outer-diameter, --inner-diameter, --thickness, --height")
    return DiscSpring(*(length(d, args.units) for d in dimensions))


def cmd_spring_curve(args):
    from .. import plots  # matplotlib, loaded only by a verb that draws
    out = writable_folder(args.out)
    if args.figure is not None:
        paths = spring_curves.write_figure(args.figure, out)
    else:
        disc = _disc_from_args(args)
        pairs = args.mu or [(0.0, 0.0)]
        stacks = spring_curves.friction_variants(disc, args.series, args.parallel, pairs, FRICTION_LAW_NAMES[args.friction_law])
        panel = spring_curves.Panel(f"I = {args.series}, J = {args.parallel}, h/t = {disc.h_over_t:.2f}", stacks)
        table = spring_curves.panels_table([panel])
        out.mkdir(parents=True, exist_ok=True)
        csv = out / "spring_curve.csv"
        write_frame(csv, table)
        paths = (csv, plots.spring_panels(table, out / "spring_curve.png", f"{disc.spring_class} disc spring"))
    for path in paths:
        print(path)


def cmd_build(args):
    """Regenerate every FMU of fmus/ and the systems' coupling descriptions (or, with --check,
    fail when a committed one is stale)."""
    from ..fmu.check import stale_fmus
    from ..models.fmus import ALL, PARTITIONS, coupling_text

    if args.check and not Path(args.out).is_dir():
        raise ValueError(f"--out {args.out}: no such folder; nothing to check (build writes it)")
    out = writable_folder(args.out)
    if args.check:
        stale = [(f"{name}.fmu", reason) for name, reason in stale_fmus(ALL.values(), out)]
        for system in PARTITIONS:
            path = out / f"{system}.json"
            if not path.exists() or path.read_text() != coupling_text(system, out):
                stale.append((path.name, "differs from the system's model" if path.exists() else "missing"))
        for name, reason in stale:
            print(f"{out / name}: {reason}", file=sys.stderr)
        if stale:
            raise SystemExit(f"pvard-cosim build --check: {len(stale)} stale file(s); run `pvard-cosim build`")
        print(f"{len(ALL)} FMUs and {len(PARTITIONS)} coupling descriptions in {out} are up to date")
        return
    from ..fmu.build import build

    for spec in ALL.values():
        print(build(spec, out, cross=args.cross))
    for system in PARTITIONS:
        path = out / f"{system}.json"
        write_text(path, coupling_text(system, out))
        print(path)


def cmd_simulate(args):
    """Co-simulate a system's component FMUs (or, with --reference, solve the reference ODE)."""
    from .. import cosimulate, reference

    parameters = dict(args.set or [])
    ssp = args.system not in systems()
    if ssp and args.reference:
        raise ValueError(f"--reference solves one of {', '.join(systems())}; an SSP has no reference ODE")
    if not ssp and args.output:
        raise ValueError(f"--output names the variables to record of an SSP; {args.system}'s outputs are fixed")
    if args.reference and (args.step is not None or args.tolerance is not None):
        raise ValueError("--step and --tolerance are the co-simulation's; the reference integrates adaptively to its "
                         "own tight tolerance")
    stop_time = args.stop_time if args.stop_time is not None or ssp else DEFAULT_STOP_TIME
    out = writable_file(args.out)
    if args.plot and out.with_suffix(".png") == out:
        raise ValueError(f"--out {args.out}: the rows are written there as CSV and the plot beside them as .png; "
                         "name the CSV (e.g. result.csv), or give --no-plot")
    if not ssp:
        print(departures(args.system, parameters))
    as_frame = args.plot or not ssp  # a DataFrame only to summarise or draw: pandas' import is most of a short run's start
    if as_frame:
        importlib.import_module("pandas")  # before the run: after a Ctrl-C, nothing is left to load
    rows = GrowingCSV(out)  # written as the run goes: a Ctrl-C has only its last stretch to write
    try:
        if args.reference:
            result = reference.solve(args.system, stop_time=stop_time, parameters=parameters)
        else:
            result = cosimulate(args.system, master=args.master, step=args.step, stop_time=stop_time,
                                parameters=parameters, tolerance=args.tolerance, as_frame=as_frame,
                                output=args.output, replace=dict(args.replace or []), on_rows=rows.append)
    except Interrupted as stopped:  # keep what was done
        rows.append(0, stopped.result)
        rows.keep()
        raise Interrupted(f"{stopped}; the rows up to then are in {out}", stopped.result) from None
    except BaseException:
        rows.drop()
        raise
    rows.append(0, result)
    rows.keep()
    print(out)
    if not ssp:
        print(steady_summary(result, args.system, parameters))
    if args.plot:
        from .. import plots  # matplotlib, loaded only by a verb that draws
        from ..travel import strokes_of

        title = f"{args.system}, {setting_text(parameters)}" if parameters else f"{args.system} at its defaults"
        flat_at = None if ssp else strokes_of(args.system, {**top_level_defaults(args.system), **parameters})[0]
        print(plots.time_series(result, out.with_suffix(".png"), title, flat_at=flat_at))


def cmd_validate(args):
    """Every system x master x step against the reference: validation.md, CSV and plots."""
    from .. import validation

    unknown = sorted(set(args.case or ()) - {c.name for c in validation.CASES})
    if unknown:
        raise ValueError(f"--case {', '.join(unknown)}: the cases are {', '.join(c.name for c in validation.CASES)}")
    cases = [c for c in validation.CASES if not args.case or c.name in args.case]
    steps = [check_time("--steps", step) for step in args.steps] if args.steps else validation.STEPS
    shortest = min(cases, key=lambda c: c.stop_time)
    longer = [step for step in steps if step >= shortest.stop_time]
    if longer:
        raise ValueError(f"--steps {longer[0]:g} s is not shorter than the {shortest.name!r} case's run "
                         f"({shortest.stop_time:g} s)")
    out = writable_folder(args.out)
    tables = [validation.run_case(case, steps) for case in cases]
    report = validation.report(tables, out)
    for line in report.read_text().splitlines():
        if line.startswith("Target"):
            print(line)
    print(report)


def cmd_sweep(args):
    """A sweep from a TOML configuration: results CSV (resumable) and the study-style figure. With
    a list of systems, each is swept over the same grid into its own CSV, and drawn together."""
    from .. import plots  # matplotlib, loaded only by a verb that draws
    import pandas as pd

    from .. import sweep
    from ..sweep.config import load

    config = load(args.config)  # the whole file, every system's points, before any work
    out = writable_folder(args.out)
    name = Path(args.config).stem
    systems = list(config["points"])
    tables = []
    replace = dict(args.replace or [])
    if replace:
        print("sweep: with --replace the rows are co-simulated and not judged for bistability (the judgement "
              "follows the system FMU's orbits)", file=sys.stderr)
        name = f"{name}_{replacement_tag(replace)}"  # a store holds one replacement's rows
    for system in systems:
        store = out / (f"{name}.csv" if len(systems) == 1 else f"{name}_{system}.csv")
        points = config["points"][system]
        if config["resonances"]:
            points = sweep.with_resonances(system, points)
        table = sweep.run_points(system, points, master=config["master"], step=config["step"], engine=args.engine,
                                 start=config["start"], scheduler=args.scheduler, store=store,
                                 bistable=not replace, replace=replace or None)
        tables.append(table.assign(system=system))
        print(store)
    # against rpm where the grid sweeps it, else against the first swept parameter that is neither curves nor panels
    x = next((n for n in ["rpm", *config["grid"]] if n in config["grid"] and n not in (config["curves"], config["panels"])),
             next(iter(config["grid"])))
    print(plots.sweep_figure(pd.concat(tables, ignore_index=True), out / f"{name}.png", f"{' vs '.join(systems)} ({name})",
                             config["curves"], config["panels"], x=x, system=True, speeds=rig_speeds(systems[0])))


def cmd_modes(args):
    """Natural frequencies of a system at static equilibrium."""
    from ..modes import modes

    table = modes(args.system, dict(args.set or []))
    print(table.to_string(index=False, float_format=lambda v: f"{v:.6g}"))


def cmd_map(args):
    """Operating map over a grid of two parameters (:func:`pvard_cosim.sweep.operating_map.operating_map`)."""
    from .. import plots  # matplotlib, loaded only by a verb that draws
    from ..sweep.operating_map import operating_map

    if args.x == args.y:
        raise ValueError(f"--x and --y are both {args.x}: a map needs two parameters")
    out = writable_folder(args.out)
    name = "_".join(["map", args.system, args.x, args.y] + [f"{n}={v:g}" for n, v in args.set or []])
    print(departures(args.system, dict(args.set or [])))
    try:
        table = operating_map(args.system, args.x, args.y, tuple(args.x_range), tuple(args.y_range), args.points,
                              dict(args.set or []), args.master, args.step, args.scheduler, out / f"{name}.csv")
    except ValueError as error:  # an axis or its range, named by its option
        raise ValueError(re.sub(r"^(x|y)(_range)? = ", lambda m: f"--{m[1]}{'-range' if m[2] else ''} ", str(error))
                         .replace("x and y are both", "--x and --y are both", 1)) from None
    print(out / f"{name}.csv")
    title = f"{args.system} operating map{', ' + setting_text(dict(args.set)) if args.set else ' at its defaults'}"
    print(plots.operating_map(table, out / f"{name}.png", title, args.x, args.y, table.attrs["ridge"],
                              speeds=rig_speeds(args.system)))


def cmd_response(args):
    """Every periodic orbit over a speed range, its stability, the folds and the jumps."""
    from .. import plots  # matplotlib, loaded only by a verb that draws
    from ..orbits import frequency_response

    parameters = dict(args.set or [])
    out = writable_folder(args.out)
    print(departures(args.system, parameters))
    table = frequency_response(args.system, rpm=tuple(args.rpm), parameters=parameters, engine=args.engine)
    name = "_".join(["response", args.system] + [f"{n}={v:g}" for n, v in args.set or []])
    write_frame(out / f"{name}.csv", table)
    write_frame(out / f"{name}_folds.csv", table.attrs["folds"])
    for direction in ("up", "down"):
        write_frame(out / f"{name}_{direction}.csv", table.attrs[direction])
    print(response_summary(table))
    cost = table.attrs["cost"]
    print(f"{len(table)} orbits ({int((~table['stable']).sum())} unstable), {cost['revolutions']} revolutions "
          f"({cost['simulated_time']:.0f} s simulated) in {cost['wall_time']:.1f} s")
    print(out / f"{name}.csv")
    setting = setting_text(parameters)
    print(plots.response_figure(table, out / f"{name}.png", f"{args.system}{', ' + setting if setting else ''}: "
                                f"periodic orbits, {args.rpm[0]:g}-{args.rpm[1]:g} rpm", speeds=rig_speeds(args.system)))


def cmd_advise(args):
    """The tool settings to use on a rig, at its speeds (or those asked for), judged over the
    rig's tolerances and the stack's friction; the folder keeps the runs, so a rerun resumes."""
    from .. import plots  # matplotlib, loaded only by a verb that draws
    from ..advisor import DEFINITION, advise

    out = writable_folder(args.out)
    settings = dict(args.setting or [])
    table = advise(args.system, rpm=None if args.rpm is None else tuple(args.rpm), speeds=args.speeds,
                   hours=args.hours, amplitude=args.amplitude, settings=settings, mu_range=tuple(args.mu_range),
                   rpm_tolerance=args.rpm_tolerance, zeta_tolerance=args.zeta_tolerance,
                   amplitude_tolerance=args.amplitude_tolerance, scheduler=args.scheduler, progress=True, store=out)
    counts, names = table.attrs, table.attrs["names"]
    rig = counts["rig"]
    where = (f"the {rig['name']}'s speeds {' and '.join(f'{v:g}' for v in rig['speeds'])} rpm" if "speeds" in rig
             else f"{rig['name']}, {rig['rpm'][0]:g}-{rig['rpm'][1]:g} rpm")
    said = [verdict["text"] for verdict in counts["verdicts"]] + [
        f"{counts['settings']} settings: {counts['infeasible']} infeasible (the stack cannot carry the weight or "
        f"does not fit), {counts['pruned']} pruned by the linearisation (no resonance within reach of {where}), "
        f"{counts['evaluated']} points co-simulated, {counts['screened']} boxes screened and {counts['followed']} "
        f"followed ({box_text(counts)}), {counts['neighbours']} neighbours tried.", DEFINITION + "."]
    print("\n".join(said))
    best = table.drop_duplicates(names + ["rpm"]).head(args.top).copy()
    best["amplitude"] = best["amplitude"] * 1e3
    columns = ["verdict", "disc", *names, "rpm", "rubber_damping", "stack_height", "index", "worst_index", "why"]
    print(best[columns].rename(columns={"rubber_damping": "b [N s/m]", "stack_height": "stack [mm]"})
          .to_string(index=False, float_format=lambda v: f"{v:.4g}", max_colwidth=100))
    csv, verdicts = out / f"advice_{args.system}.csv", out / f"advice_{args.system}.md"
    write_frame(csv, table)
    write_text(verdicts, "".join(f"{line}\n\n" for line in said))
    print(csv)
    print(verdicts)
    print(plots.advice_figure(table, out / f"advice_{args.system}.png", names,
                              f"{args.system}: p-VARD index of the best settings, {where}, "
                              f"a = {args.amplitude * 1e3:g} mm, {args.hours:g} h required"))


def cmd_study(args):
    """The main job (:mod:`pvard_cosim.study`): every stage into one folder, one report."""
    from .. import study

    rpm_step = args.rpm_step or (study.QUICK_RPM_STEP if args.quick else study.RPM_STEP)
    only = [name for name in args.only.split(",") if name] if args.only is not None else None
    study.stages_of(only)  # a stage misnamed is refused before any work
    command = " ".join(["pvard-cosim study --out", args.out, "--rpm-step", str(rpm_step)]
                       + (["--only", args.only] if only else []) + (["--quick"] if args.quick else [])
                       + (["--scheduler", args.scheduler] if args.scheduler else []))
    for path in study.run(writable_folder(args.out), rpm_step, args.scheduler, only, args.quick, command):
        print(path)


VERBS = {"spring-curve": cmd_spring_curve, "build": cmd_build, "simulate": cmd_simulate, "validate": cmd_validate,
         "sweep": cmd_sweep, "modes": cmd_modes, "map": cmd_map, "response": cmd_response, "advise": cmd_advise,
         "study": cmd_study}
