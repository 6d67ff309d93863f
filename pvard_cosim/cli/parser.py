"""The command line's grammar: one sub-parser per verb, the argument types that refuse a bad
value in one line, and nothing that runs a verb (:mod:`.verbs` does; the verbs' modules are loaded
only by the verb that needs them)."""

import argparse

from .. import __version__, spring_curves
from ..catalog import FMUS, systems
from ..physics.friction import ENERGY, STUDY
from ..physics.units import LENGTH_UNITS

SYSTEMS = systems()  # what fmus/ holds: the one list
FRICTION_LAW_NAMES = {"energy": ENERGY, "study": STUDY}


def _friction_pair(text):
    try:
        edge, surface = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--mu takes MU_E,MU_S (two numbers), not {text!r}") from None
    return edge, surface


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


def _system_or_ssp(text):
    if text in SYSTEMS or text.lower().endswith((".ssp", ".ssd")):
        return text
    raise argparse.ArgumentTypeError(f"{text!r} is not one of {', '.join(SYSTEMS)} nor an .ssp or .ssd file")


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


class Parser(argparse.ArgumentParser):
    """A bad argument is one line, as every other user error (the usage is one --help away)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser():
    parser = Parser(prog="pvard-cosim", description="The pvard-cosim command: one verb per job, mirroring the Python API.")
    parser.add_argument("--version", action="version", version=f"pvard-cosim {__version__}")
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

    build = verbs.add_parser("build", help="generate, compile and zip every FMU into the package's fmus/")
    build.add_argument("--out", default=str(FMUS), help=f"output folder (default {FMUS})")
    build.add_argument("--check", action="store_true", help="fail when the FMUs there are stale; build nothing")
    build.add_argument("--cross", action=argparse.BooleanOptionalAction, default=None,
                       help="also win64 and darwin64 via zig (default: when the cross extra is installed)")

    from ..master import DEFAULT, MASTERS
    from ..engines import SWEEP as ENGINES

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
    simulate.add_argument("--out", default="simulation.csv", help="the CSV file to write (default simulation.csv; "
                          "the plot is drawn beside it, as .png)")
    simulate.add_argument("--plot", action=argparse.BooleanOptionalAction, default=True,
                          help="a PNG of every output beside the CSV (default: drawn)")

    validate = verbs.add_parser("validate", help="every system x master x step against the reference ODE")
    validate.add_argument("--out", default="validation", help="output folder (default validation)")
    validate.add_argument("--case", action="append", help="only these cases (compliant, 'flat stack', rigid, LDS)")
    validate.add_argument("--steps", type=float, nargs="+", help="communication steps [s]")

    sweep = verbs.add_parser("sweep", help="a parameter sweep from a TOML configuration (see examples/)")
    sweep.add_argument("config")
    sweep.add_argument("--scheduler", help="'local' for a Dask LocalCluster, or a Dask scheduler address "
                                           "(default: a local process pool)")
    sweep.add_argument("--out", default="sweeps", help="output folder (default sweeps)")
    sweep.add_argument("--replace", type=_replacement, action="append", metavar="COMPONENT=FMU[:OURS=THEIRS,...]",
                       help="your FMU in place of a component, co-simulated (the store is named for it)")
    sweep.add_argument("--engine", choices=ENGINES, default="cosimulation",
                       help="the component FMUs co-simulated (default), the system FMU, or the reference ODE")

    modes = verbs.add_parser("modes", help="natural frequencies at static equilibrium (linearisation)")
    modes.add_argument("system", choices=SYSTEMS)
    modes.add_argument("--set", type=_assignment, action="append", metavar="NAME=VALUE", help="a parameter")

    operating = verbs.add_parser("map", help="operating map: flat stack, lift-off, over-stroke, bit bounce")
    operating.add_argument("system", choices=SYSTEMS)
    operating.add_argument("--x", default="rpm")
    operating.add_argument("--y", default="amplitude")
    operating.add_argument("--x-range", type=float, nargs=2, default=(50.0, 600.0), metavar=("FROM", "TO"))
    operating.add_argument("--y-range", type=float, nargs=2, default=(0.2e-3, 2e-3), metavar=("FROM", "TO"))
    operating.add_argument("--points", type=_count, default=12, help="per axis (default 12)")
    operating.add_argument("--set", type=_assignment, action="append", metavar="NAME=VALUE", help="a parameter")
    operating.add_argument("--master", choices=list(MASTERS), default=DEFAULT)
    operating.add_argument("--step", type=float, help="largest communication step [s] (default: the master's)")
    operating.add_argument("--scheduler")
    operating.add_argument("--out", default="maps", help="output folder of the CSV and the figure (default maps)")

    from ..engines import ORBITS as ORBIT_ENGINES

    response = verbs.add_parser("response", help="every periodic orbit over a speed range: branches, stability, folds")
    response.add_argument("system", choices=SYSTEMS)
    response.add_argument("--rpm", type=float, nargs=2, default=(200.0, 400.0), metavar=("LOW", "HIGH"))
    response.add_argument("--set", type=_assignment, action="append", metavar="NAME=VALUE", help="a parameter")
    response.add_argument("--engine", choices=ORBIT_ENGINES, default="fmu",
                          help="the system FMU (default) or the reference ODE (slow: an independent check)")
    response.add_argument("--out", default="response", help="output folder of the CSVs and the figure (default "
                          "response)")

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

    study = verbs.add_parser("study", help="the main job: every report, into one folder")
    study.add_argument("--out", default="results", help="output folder (default results)")
    study.add_argument("--rpm-step", type=_count, help="Figure 33's rotary-speed spacing (default 10 rpm; Figures "
                       "34-36 twice it)")
    study.add_argument("--only", metavar="STAGE,...", help="run these stages (the report shows every stage done in "
                       "the folder): " + ", ".join(stage_names()))
    study.add_argument("--quick", action="store_true", help="a few points per stage, to try the machinery (its "
                       "numbers are not the study's; default rpm step 300)")
    study.add_argument("--scheduler", help="as for sweep (default: a local process pool)")
    return parser


def stage_names():
    from ..study import NAMES

    return NAMES
