"""The ``pvard-cosim`` command: one verb per job, mirroring the Python API."""

import argparse
import csv
import os
import signal
import sys
import warnings
from pathlib import Path

from . import spring_curves
from .interrupted import Interrupted
from .parameters import check_time
from .physics import DiscSpring, spring
from .physics.friction import ENERGY, STUDY
from .physics.units import LENGTH_UNITS, length

FRICTION_LAW_NAMES = {"energy": ENERGY, "study": STUDY}


def _friction_pair(text):
    try:
        edge, surface = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--mu takes MU_E,MU_S (two numbers), not {text!r}") from None
    return edge, surface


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
    from . import plots  # matplotlib, loaded only by a verb that draws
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
        table.to_csv(csv, index=False)
        paths = (csv, plots.spring_panels(table, out / "spring_curve.png", f"{disc.spring_class} disc spring"))
    for path in paths:
        print(path)


def cmd_study(args):
    """The main job (:mod:`pvard_cosim.study`): every stage into one folder, one report."""
    from . import study

    rpm_step = args.rpm_step or (study.QUICK_RPM_STEP if args.quick else study.RPM_STEP)
    only = [name for name in args.only.split(",") if name] if args.only is not None else None
    study.stages_of(only)  # a stage misnamed is refused before any work
    command = " ".join(["pvard-cosim study --out", args.out, "--rpm-step", str(rpm_step)]
                       + (["--only", args.only] if only else []) + (["--quick"] if args.quick else [])
                       + (["--scheduler", args.scheduler] if args.scheduler else []))
    for path in study.run(writable_folder(args.out), rpm_step, args.scheduler, only, args.quick, command):
        print(path)


def cmd_build(args):
    """Regenerate every FMU of fmus/ and the systems' coupling descriptions (or, with --check,
    fail when a committed one is stale)."""
    from .fmu.check import stale_fmus
    from .models.fmus import ALL, PARTITIONS, coupling_text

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
    from .fmu.build import build

    for spec in ALL.values():
        print(build(spec, out, cross=args.cross))
    for system in PARTITIONS:
        path = out / f"{system}.json"
        path.write_text(coupling_text(system, out))
        print(path)


def _assignment(text):
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"--set takes name=value, not {text!r}")
    try:
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--set {name}: {value!r} is not a number") from None


def _count(text):
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be a whole number >= 1")
    return value


def cmd_simulate(args):
    """Co-simulate a system's component FMUs (or, with --reference, solve the reference ODE)."""
    from . import cosimulate, reference

    parameters = dict(args.set or [])
    ssp = args.system not in SYSTEMS
    if ssp and args.reference:
        raise ValueError(f"--reference solves one of {', '.join(SYSTEMS)}; an SSP has no reference ODE")
    if not ssp and args.output:
        raise ValueError(f"--output names the variables to record of an SSP; {args.system}'s outputs are fixed")
    if args.reference and (args.step is not None or args.tolerance is not None):
        raise ValueError("--step and --tolerance are the co-simulation's; the reference integrates adaptively to its "
                         "own tight tolerance")
    stop_time = args.stop_time if args.stop_time is not None or ssp else DEFAULT_STOP_TIME
    out = writable_file(args.out)
    if args.plot and out.with_suffix(".png") == out:
        raise ValueError(f"--out {args.out}: the rows are written there as CSV and the plot beside them as .png; "
                         "name the CSV (e.g. result.csv)")
    try:
        if args.reference:
            result = reference.solve(args.system, stop_time=stop_time, parameters=parameters)
        else:  # a DataFrame only to draw: pandas' import is most of a short run's start
            result = cosimulate(args.system, master=args.master, step=args.step, stop_time=stop_time,
                                parameters=parameters, tolerance=args.tolerance, as_frame=args.plot,
                                output=args.output, replace=dict(args.replace or []))
    except Interrupted as stopped:  # keep what was done
        write_csv(stopped.result, out)
        raise Interrupted(f"{stopped}; the rows up to then are in {out}", stopped.result) from None
    write_csv(result, out)
    print(out)
    if args.plot:
        from . import plots  # matplotlib, loaded only by a verb that draws

        print(plots.time_series(result, out.with_suffix(".png"), f"{args.system} {parameters or ''}"))


SYSTEMS = ("RigidSDS", "CompliantSDS", "CompliantLDS")
DEFAULT_STOP_TIME = 5.0  # s, of a system's run


def _replacement(text):
    """COMPONENT=FMU[:OURS=THEIRS,...] -> (component, path or (path, {ours: theirs}))."""
    child, sep, rest = text.partition("=")
    path, _, mapping = rest.partition(":")
    if not sep or not child or not path:
        raise argparse.ArgumentTypeError(f"--replace takes COMPONENT=FMU[:OURS=THEIRS,...], not {text!r}")
    if not mapping:
        return child, path
    pairs = [item.partition("=") for item in mapping.split(",")]
    if any(not a or not b for a, _, b in pairs):
        raise argparse.ArgumentTypeError(f"--replace {child}: the mapping {mapping!r} must be OURS=THEIRS,...")
    return child, (path, {a: b for a, _, b in pairs})


def replacement_tag(replace):
    """A store name's part that tells one replacement from another: component, FMU, a digest."""
    import hashlib

    digest = hashlib.sha256(repr(sorted((c, str(g)) for c, g in replace.items())).encode())
    for given in replace.values():
        digest.update(Path(given if isinstance(given, str) else given[0]).read_bytes())
    names = "_".join(f"{c}={Path(g if isinstance(g, str) else g[0]).stem}" for c, g in sorted(replace.items()))
    return f"{names}-{digest.hexdigest()[:8]}"


def _system_or_ssp(text):
    if text in SYSTEMS or text.lower().endswith((".ssp", ".ssd")):
        return text
    raise argparse.ArgumentTypeError(f"{text!r} is not one of {', '.join(SYSTEMS)} nor an .ssp or .ssd file")


def write_csv(result, path):
    """A DataFrame or a structured array (``as_frame=False``) as CSV, one header row of names:
    written whole or not at all."""
    def write(temporary):
        if hasattr(result, "to_csv"):
            result.to_csv(temporary, index=False)
            return
        with open(temporary, "w", newline="") as file:
            rows = csv.writer(file)
            rows.writerow(result.dtype.names)
            rows.writerows(result.tolist())

    _whole(path, write)


def write_text(text, path):
    _whole(path, lambda temporary: temporary.write_text(text))


def _whole(path, write):
    """``write(temporary)``, then the temporary file renamed to ``path``: a kill leaves the old file or the new."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.tmp")
    try:
        write(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def cmd_validate(args):
    """Every system x master x step against the reference: validation.md, CSV and plots."""
    from . import validation

    unknown = sorted(set(args.case or ()) - {c.name for c in validation.CASES})
    if unknown:
        raise ValueError(f"--case {', '.join(unknown)}: the cases are {', '.join(c.name for c in validation.CASES)}")
    cases = [c for c in validation.CASES if not args.case or c.name in args.case]
    steps = [check_time("--steps", step) for step in args.steps] if args.steps else validation.STEPS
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
    from . import plots  # matplotlib, loaded only by a verb that draws
    import pandas as pd

    from . import sweep
    from .sweep.config import load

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
                             config["curves"], config["panels"], x=x, system=True))


def cmd_modes(args):
    """Natural frequencies of a system at static equilibrium."""
    from .modes import modes

    table = modes(args.system, dict(args.set or []))
    print(table.to_string(index=False, float_format=lambda v: f"{v:.6g}"))


def cmd_map(args):
    """Operating map over a grid of two parameters (:func:`pvard_cosim.sweep.maps.operating_map`)."""
    from . import plots  # matplotlib, loaded only by a verb that draws
    from .sweep.maps import operating_map

    if args.x == args.y:
        raise ValueError(f"--x and --y are both {args.x}: a map needs two parameters")
    out = writable_folder(args.out)
    name = "_".join(["map", args.system, args.x, args.y] + [f"{n}={v:g}" for n, v in args.set or []])
    try:
        table = operating_map(args.system, args.x, args.y, tuple(args.x_range), tuple(args.y_range), args.points,
                              dict(args.set or []), args.master, args.step, args.scheduler, out / f"{name}.csv")
    except ValueError as error:  # a range's end, named by its option
        raise ValueError(str(error).replace("x range", "--x-range", 1).replace("y range", "--y-range", 1)) from None
    print(out / f"{name}.csv")
    print(plots.operating_map(table, out / f"{name}.png", args.system, args.x, args.y, table.attrs["ridge"]))


def cmd_response(args):
    """Every periodic orbit over a speed range, its stability, the folds and the jumps."""
    from . import plots  # matplotlib, loaded only by a verb that draws
    from .orbits import frequency_response

    parameters = dict(args.set or [])
    out = writable_folder(args.out)
    table = frequency_response(args.system, rpm=tuple(args.rpm), parameters=parameters, engine=args.engine)
    name = "_".join(["response", args.system] + [f"{n}={v:g}" for n, v in args.set or []])
    table.to_csv(out / f"{name}.csv", index=False)
    folds = table.attrs["folds"]
    folds.to_csv(out / f"{name}_folds.csv", index=False)
    for direction in ("up", "down"):
        table.attrs[direction].to_csv(out / f"{name}_{direction}.csv", index=False)
    print(response_summary(table))
    cost = table.attrs["cost"]
    print(f"{len(table)} orbits ({int((~table['stable']).sum())} unstable), {cost['revolutions']} revolutions "
          f"({cost['simulated_time']:.0f} s simulated) in {cost['wall_time']:.1f} s")
    print(out / f"{name}.csv")
    setting = ", ".join(plots.value_label(n, v) for n, v in parameters.items())
    print(plots.response_figure(table, out / f"{name}.png", f"{args.system}{', ' + setting if setting else ''}: "
                                f"periodic orbits, {args.rpm[0]:g}-{args.rpm[1]:g} rpm"))


def response_summary(table):
    """The folds and the bands of speed with two stable orbits, as a terminal reads them."""
    folds = table.attrs["folds"]
    lines = ["folds (where the rig jumps):" if len(folds) else "no fold: one stable orbit at every speed"]
    for _, fold in folds.iterrows():
        lines.append(f"  {fold['kind']} at {fold['rpm']:.2f} rpm, amplitude {fold['x_top_amplitude'] * 1e3:.3f} mm")
    for direction in ("up", "down"):
        path = table.attrs[direction]
        for k in path.index[path["jump"].astype(bool)]:
            before, after = path.loc[k - 1], path.loc[k]
            lines.append(f"  ramping {direction}: jumps between {before['rpm']:.2f} and {after['rpm']:.2f} rpm from "
                         f"{before['x_top_amplitude'] * 1e3:.3f} to {after['x_top_amplitude'] * 1e3:.3f} mm")
    for ended in table.attrs["ended"]:
        lines.append(f"  continuation {ended}")
    return "\n".join(lines)


def _setting(text):
    """NAME=LOW:HIGH (whole numbers, both ends included) or NAME=V1,V2,...: the values to search."""
    name, sep, values = text.partition("=")
    if not sep or not name or not values:
        raise argparse.ArgumentTypeError(f"--setting takes NAME=LOW:HIGH or NAME=V1,V2,..., not {text!r}")
    try:
        if ":" in values:
            low, high = (int(v) for v in values.split(":"))
            if low > high:
                raise argparse.ArgumentTypeError(f"--setting {name}={values}: LOW is above HIGH")
            return name, range(low, high + 1)  # a range: a huge one is refused by its length, not listed
        return name, [float(v) for v in values.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--setting {name}: {values!r} is not LOW:HIGH whole numbers or "
                                         "comma-separated numbers") from None


def cmd_advise(args):
    """The tool settings to use on a rig, at its speeds (or those asked for), judged over the
    rig's tolerances and the stack's friction; the folder keeps the runs, so a rerun resumes."""
    from . import plots  # matplotlib, loaded only by a verb that draws
    from .advisor import DEFINITION, advise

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
        f"followed ({_box_text(counts)}), {counts['neighbours']} neighbours tried.", DEFINITION + "."]
    print("\n".join(said))
    best = table.drop_duplicates(names + ["rpm"]).head(args.top).copy()
    best["amplitude"] = best["amplitude"] * 1e3
    columns = ["verdict", "disc", *names, "rpm", "rubber_damping", "stack_height", "index", "worst_index", "why"]
    print(best[columns].rename(columns={"rubber_damping": "b [N s/m]", "stack_height": "stack [mm]"})
          .to_string(index=False, float_format=lambda v: f"{v:.4g}", max_colwidth=100))
    csv, verdicts = out / f"advice_{args.system}.csv", out / f"advice_{args.system}.md"
    write_csv(table, csv)
    write_text("".join(f"{line}\n\n" for line in said), verdicts)
    print(csv)
    print(verdicts)
    print(plots.advice_figure(table, out / f"advice_{args.system}.png", names,
                              f"{args.system}: p-VARD index of the best settings, {where}, "
                              f"a = {args.amplitude * 1e3:g} mm, {args.hours:g} h required"))


def _box_text(counts):
    tolerances, mu = counts["tolerances"], counts["mu"]
    return (f"rpm +-{tolerances['rpm']:.0%}, zeta +-{tolerances['zeta']:.0%}, amplitude +-{tolerances['amplitude']:.0%}, "
            f"friction mu {mu[0]:g}-{mu[1]:g}")


class Parser(argparse.ArgumentParser):
    """A bad argument is one line, as every other user error (the usage is one --help away)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser():
    parser = Parser(prog="pvard-cosim", description=__doc__)
    verbs = parser.add_subparsers(dest="verb", required=True)

    curve = verbs.add_parser("spring-curve", help="load-deflection curves of a disc-spring stack (CSV + PNG)")
    curve.add_argument("--figure", type=int, choices=sorted(spring_curves.FIGURES), help="reproduce a figure of the study")
    curve.add_argument("--spring", help="catalogue name: 9712K86 (SDS), LDS-1 ... LDS-4")
    curve.add_argument("--outer-diameter", type=float)
    curve.add_argument("--inner-diameter", type=float)
    curve.add_argument("--thickness", type=float)
    curve.add_argument("--height", type=float, help="total height H")
    curve.add_argument("--units", choices=sorted(LENGTH_UNITS), default="mm", help="of the dimensions (default mm)")
    curve.add_argument("-I", "--series", type=int, default=1, help="discs in series (default 1)")
    curve.add_argument("-J", "--parallel", type=int, default=1, help="discs in parallel (default 1)")
    curve.add_argument("--mu", type=_friction_pair, action="append", metavar="MU_E,MU_S",
                       help="edge and surface friction coefficients; repeat for several curves")
    curve.add_argument("--friction-law", choices=sorted(FRICTION_LAW_NAMES), default="energy",
                       help="energy-consistent (default) or the study's eq. xxv as written (docs/friction.md)")
    curve.add_argument("--out", default=".", help="output folder (default .)")
    curve.set_defaults(run=cmd_spring_curve)

    build = verbs.add_parser("build", help="generate, compile and zip every FMU into fmus/")
    build.add_argument("--out", default="fmus", help="output folder (default fmus)")
    build.add_argument("--check", action="store_true", help="fail when the FMUs there are stale; build nothing")
    build.add_argument("--cross", action=argparse.BooleanOptionalAction, default=None,
                       help="also win64 and darwin64 via zig (default: when the cross extra is installed)")
    build.set_defaults(run=cmd_build)

    from .master import DEFAULT, MASTERS
    from .engines import SWEEP as ENGINES

    simulate = verbs.add_parser("simulate", help="co-simulate a system's component FMUs, or an SSP file, into a CSV")
    simulate.add_argument("system", type=_system_or_ssp, metavar="SYSTEM",
                          help=f"{', '.join(SYSTEMS)}, or the path of an SSP file (.ssp, or a SystemStructure.ssd)")
    simulate.add_argument("--master", choices=list(MASTERS), default=DEFAULT, help=f"(default {DEFAULT})")
    simulate.add_argument("--step", type=float, help="communication step [s] (default: the SSP's annotation, else the "
                          "master's, 1e-3)")
    simulate.add_argument("--stop-time", type=float, help="[s] (default: an SSP's DefaultExperiment, else 5)")
    simulate.add_argument("--tolerance", type=float, help="of the ijcsa master's coupling (default 1e-5)")
    simulate.add_argument("--set", type=_assignment, action="append", metavar="NAME=VALUE",
                          help="a parameter (of an SSP: component.variable)")
    simulate.add_argument("--output", action="append", metavar="COMPONENT.VARIABLE",
                          help="of an SSP: a variable to record (repeat; default: every connector it declares)")
    simulate.add_argument("--replace", type=_replacement, action="append", metavar="COMPONENT=FMU[:OURS=THEIRS,...]",
                          help="your FMU in place of a component (e.g. rock=my_rock.fmu:flange.v=v_out,flange.f=f_in)")
    simulate.add_argument("--reference", action="store_true", help="solve the reference ODE instead")
    simulate.add_argument("--out", default="simulation.csv")
    simulate.add_argument("--plot", action="store_true", help="also a PNG beside the CSV")
    simulate.set_defaults(run=cmd_simulate)

    validate = verbs.add_parser("validate", help="every system x master x step against the reference ODE")
    validate.add_argument("--out", default="validation", help="output folder (default validation)")
    validate.add_argument("--case", action="append", help="only these cases (compliant, 'flat stack', rigid, LDS)")
    validate.add_argument("--steps", type=float, nargs="+", help="communication steps [s]")
    validate.set_defaults(run=cmd_validate)

    sweep = verbs.add_parser("sweep", help="a parameter sweep from a TOML configuration (see examples/)")
    sweep.add_argument("config")
    sweep.add_argument("--scheduler", help="'local' for a Dask LocalCluster, or a Dask scheduler address "
                                           "(default: a local process pool)")
    sweep.add_argument("--out", default="sweeps", help="output folder (default sweeps)")
    sweep.add_argument("--replace", type=_replacement, action="append", metavar="COMPONENT=FMU[:OURS=THEIRS,...]",
                       help="your FMU in place of a component, co-simulated (the store is named for it)")
    sweep.add_argument("--engine", choices=ENGINES, default="cosimulation",
                       help="the component FMUs co-simulated (default), the system FMU, or the reference ODE")
    sweep.set_defaults(run=cmd_sweep)

    modes = verbs.add_parser("modes", help="natural frequencies at static equilibrium (linearisation)")
    modes.add_argument("system", choices=["RigidSDS", "CompliantSDS", "CompliantLDS"])
    modes.add_argument("--set", type=_assignment, action="append", metavar="NAME=VALUE", help="a parameter")
    modes.set_defaults(run=cmd_modes)

    operating = verbs.add_parser("map", help="operating map: flat stack, lift-off, over-stroke, bit bounce")
    operating.add_argument("system", choices=["RigidSDS", "CompliantSDS", "CompliantLDS"])
    operating.add_argument("--x", default="rpm")
    operating.add_argument("--y", default="amplitude")
    operating.add_argument("--x-range", type=float, nargs=2, default=(50.0, 600.0), metavar=("FROM", "TO"))
    operating.add_argument("--y-range", type=float, nargs=2, default=(0.2e-3, 2e-3), metavar=("FROM", "TO"))
    operating.add_argument("--points", type=_count, default=12, help="per axis (default 12)")
    operating.add_argument("--set", type=_assignment, action="append", metavar="NAME=VALUE", help="a parameter")
    operating.add_argument("--master", choices=list(MASTERS), default=DEFAULT)
    operating.add_argument("--step", type=float, help="largest communication step [s] (default: the master's)")
    operating.add_argument("--scheduler")
    operating.add_argument("--out", default="maps")
    operating.set_defaults(run=cmd_map)

    from .engines import ORBITS as ORBIT_ENGINES

    response = verbs.add_parser("response", help="every periodic orbit over a speed range: branches, stability, folds")
    response.add_argument("system", choices=["RigidSDS", "CompliantSDS", "CompliantLDS"])
    response.add_argument("--rpm", type=float, nargs=2, default=(200.0, 400.0), metavar=("LOW", "HIGH"))
    response.add_argument("--set", type=_assignment, action="append", metavar="NAME=VALUE", help="a parameter")
    response.add_argument("--engine", choices=ORBIT_ENGINES, default="fmu",
                          help="the system FMU (default) or the reference ODE (slow: an independent check)")
    response.add_argument("--out", default="response")
    response.set_defaults(run=cmd_response)

    advice = verbs.add_parser("advise", help="the tool settings to use on a rig (p-VARD index, over its tolerances)")
    advice.add_argument("system", choices=["CompliantSDS", "CompliantLDS"])
    advice.add_argument("--rpm", type=float, nargs=2, metavar=("LOW", "HIGH"),
                        help="a speed range instead of the rig's speeds (default: the SDS's 300 and 600 rpm, the "
                             "LDS's 1-1000 rpm)")
    advice.add_argument("--speeds", type=float, nargs="+", metavar="RPM", help="fixed speeds instead of the rig's")
    advice.add_argument("--rpm-tolerance", type=float, default=0.03, help="the drive's speed regulation (default 0.03)")
    advice.add_argument("--zeta-tolerance", type=float, default=0.2, help="spread of the rubbers' damping (default 0.2)")
    advice.add_argument("--amplitude-tolerance", type=float, default=0.2,
                        help="spread of the rock's amplitude (default 0.2)")
    advice.add_argument("--mu-range", type=float, nargs=2, default=(0.05, 0.15), metavar=("LOW", "HIGH"),
                        help="the stack's friction coefficient, not measured for these discs (default 0.05 0.15)")
    advice.add_argument("--hours", type=float, default=100.0, help="fatigue life required (default 100 h)")
    advice.add_argument("--amplitude", type=float, default=0.5e-3, help="rock amplitude [m] (default 0.5e-3)")
    advice.add_argument("--setting", type=_setting, action="append", metavar="NAME=LOW:HIGH|V1,V2",
                        help="what to search instead of the rig's parts (SDS: I=10:30 J=1:3 plates=0:6 "
                             "zeta=0.05,0.15,0.5)")
    advice.add_argument("--top", type=_count, default=10, help="rows printed (default 10)")
    advice.add_argument("--scheduler", help="as for sweep (default: a local process pool)")
    advice.add_argument("--out", default="advice", help="folder of the table, the figure and the runs kept for a "
                                                        "rerun to resume (default advice)")
    advice.set_defaults(run=cmd_advise)

    study = verbs.add_parser("study", help="the main job: every report, into one folder")
    study.add_argument("--out", default="results", help="output folder (default results)")
    study.add_argument("--rpm-step", type=_count, help="Figure 33's rotary-speed spacing (default 10 rpm; Figures "
                       "34-36 twice it)")
    study.add_argument("--only", metavar="STAGE,...", help="run these stages (the report shows every stage done in "
                       "the folder): " + ", ".join(stage_names()))
    study.add_argument("--quick", action="store_true", help="a few points per stage, to try the machinery (its "
                       "numbers are not the study's; default rpm step 300)")
    study.add_argument("--scheduler", help="as for sweep (default: a local process pool)")
    study.set_defaults(run=cmd_study)
    return parser


MADE = []  # folders this command made: removed again, if still empty, when it ends in a user error


def stage_names():
    from .study import NAMES

    return NAMES


def writable_folder(path):
    """``path`` as a folder a command can write into, made if missing: checked before any work."""
    folder = Path(path)
    missing = [p for p in (folder, *folder.parents) if not p.exists()]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        MADE.extend(missing)
        probe = folder / ".pvard-cosim-writable"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as error:
        raise ValueError(f"--out {path}: cannot write there ({error.strerror or error})") from None
    return folder


def writable_file(path):
    """``path`` as a file a command can write (its name, and the file itself where it exists),
    its folder made if missing: checked before any work."""
    file = Path(path)
    writable_folder(file.parent)
    try:
        if file.is_dir():
            raise ValueError(f"--out {path}: is a folder; give a file name")
        if file.exists():
            if not os.access(file, os.W_OK):
                raise PermissionError(13, "it is read-only")
        else:
            file.write_bytes(b"")
            file.unlink()
    except OSError as error:
        raise ValueError(f"--out {path}: cannot write it ({error.strerror or error})") from None
    return file


def _unmake():
    """The folders this command made and left empty, removed (deepest first)."""
    for folder in MADE:
        try:
            folder.rmdir()
        except OSError:  # not empty (something was written), or gone
            pass
    MADE.clear()


def _stopped(number, frame):
    """The first Ctrl-C or SIGTERM (a scheduler's or a user's kill) stops the verb: what it has
    computed is then written and its folders removed, and a second one, which would cut that
    short (a CSV of a header and no rows), is ignored until the command ends (kill -9 still works)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise KeyboardInterrupt("terminated" if number == signal.SIGTERM else "interrupted")


def main(argv=None):
    """Run one verb: 0 on success; a user error (bad value, file, configuration) or a run that
    failed is one line on stderr and exit code 2; Ctrl-C keeps what was done, says where, 130."""
    MADE.clear()
    # (a signal the caller ignores, as a job started in the background ignores Ctrl-C, stays ignored)
    before = {number: signal.signal(number, _stopped) for number in (signal.SIGINT, signal.SIGTERM)
              if signal.getsignal(number) is not signal.SIG_IGN}
    shown, warnings.formatwarning = warnings.formatwarning, _warning
    try:
        return _main(argv)
    finally:  # a caller in the same process (a test) gets its own handlers back
        warnings.formatwarning = shown
        for number, handler in before.items():
            signal.signal(number, handler)


def _warning(message, category, filename, lineno, line=None):
    """A warning as a user reads it: one line, without the source line that raised it (the
    format, not the display, is replaced: a caller recording warnings still gets them)."""
    return f"pvard-cosim: warning: {message}\n"


def _main(argv):
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as parsed:  # --help, or a bad argument (one line already printed)
        return parsed.code
    except KeyboardInterrupt:  # while the verbs' modules load
        print("pvard-cosim: interrupted while starting; nothing was run", file=sys.stderr)
        return 130
    try:
        args.run(args)
    except (ValueError, RuntimeError, OSError) as error:
        print(f"pvard-cosim {args.verb}: error: {error}", file=sys.stderr)
        _unmake()
        return 2
    except KeyboardInterrupt as stopped:
        print(f"pvard-cosim {args.verb}: {str(stopped) or 'interrupted'}", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
