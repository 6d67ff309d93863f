"""The coupled system a master runs, derived, not typed again: which component FMU each child
of a system model is (``models.fmus.PARTITIONS``), how they connect (the system's ``connect``
statements), which side gives the velocity and which the force (each FMU's causality), the
parameter values of every component (the system's bindings evaluated), and where the system's
outputs come from (its output equations)."""

from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path

import sympy as sp
from fmpy import read_model_description

from ..blocks import causalize, flatten
from ..fmu.variables import default_values

FMUS = Path(str(resources.files("pvard_cosim.fmus")))


@dataclass
class Link:
    """One coupled input: ``target.input = sign * source.output``."""

    source: str
    output: str
    target: str
    input: str
    sign: float
    bond: str  # the connection it belongs to, for messages


@dataclass
class Plan:
    system: str
    components: dict          # child name -> FMU path
    links: list               # [Link]
    parameters: dict          # child name -> {FMU parameter name: value}
    outputs: dict             # system output -> (child, FMU output name)
    variables: dict = field(default_factory=dict)  # child -> {name: ScalarVariable}


def system_model(system):
    from ..models import fmus, systems

    if system not in fmus.PARTITIONS:
        raise ValueError(f"system {system!r} is not one of {sorted(fmus.PARTITIONS)}")
    return getattr(systems, system)(), fmus.PARTITIONS[system]


@lru_cache(maxsize=None)
def _structure(system, folder):
    """The causalised system model and its component FMUs' variables (built once per process)."""
    root, partition = system_model(system)
    model = causalize(flatten(root))
    components = {child: Path(folder) / f"{fmu}.fmu" for child, fmu in partition.items()}
    variables = {child: {v.name: v for v in read_model_description(str(p)).modelVariables}
                 for child, p in components.items()}
    return root, model, components, variables


def plan(system, parameters=None, folder=FMUS):
    """Everything a master needs to co-simulate ``system`` with ``parameters``: top-level names,
    or the path of any settable parameter inside (``top.s_start``), as in the system FMU."""
    root, model, components, variables = _structure(system, str(folder))
    flat = model.flat
    settable = {q.path: s for s, q in flat.quantities.items() if flat.kinds[s] == "parameter"}
    top = {q.name: s for s, q in flat.quantities.items() if q.owner is root and flat.kinds[s] == "parameter"}
    named = {**settable, **top}
    unknown = sorted(set(parameters or {}) - set(named))
    if unknown:
        raise ValueError(f"{system} has no parameter {', '.join(unknown)}; it has {', '.join(top)} "
                         "(and the paths of its components' parameters, e.g. top.s_start)")
    values = default_values(model, {named[n]: v for n, v in (parameters or {}).items()})
    component_parameters = {child: {} for child in components}
    for symbol, value in values.items():
        child, _, local = flat.quantities[symbol].path.partition(".")
        variable = variables.get(child, {}).get(local)
        if variable is not None and variable.causality == "parameter":
            component_parameters[child][local] = float(value)
    return Plan(system, dict(components), _links(root, variables), component_parameters,
                _outputs(root, flat, variables), variables)


def _links(root, variables):
    links = []
    for a, b in root.connections:
        ends = []
        for flange in (a, b):
            child = flange.owner.name
            answers = {kind for kind in ("v", "f")
                       if getattr(variables[child].get(f"{flange.name}.{kind}"), "causality", None) == "output"}
            ends.append((child, flange.name, answers))
        bond = f"{ends[0][0]}.{ends[0][1]} <-> {ends[1][0]}.{ends[1][1]}"
        (ca, fa, sa), (cb, fb, sb) = ends
        if sa == sb:
            what = "a velocity" if sa == {"v"} else "a force" if sa == {"f"} else "nothing"
            raise ValueError(f"{bond}: both sides answer {what}; one FMU must give the velocity and the other the "
                             "force (two bodies joined across FMUs need a compliance between them)")
        if sa != {"v"}:
            (ca, fa), (cb, fb) = (cb, fb), (ca, fa)
        links.append(Link(ca, f"{fa}.v", cb, f"{fb}.v", 1.0, bond))   # velocity: equal potentials
        links.append(Link(cb, f"{fb}.f", ca, f"{fa}.f", -1.0, bond))  # force: flows sum to zero
    return links


def _outputs(root, flat, variables):
    """System output -> (expression, {symbol: (child, FMU variable)}) from its output equation
    (``out - expression = 0``), other system outputs in it substituted."""
    mine = [s for s, q in flat.quantities.items() if q.owner is root and flat.kinds[s] == "output"]
    defined = {}
    for symbol in mine:
        (residual,) = [eq for eq in root.equations if sp.diff(eq, symbol) == 1]
        defined[symbol] = symbol - residual
    outputs = {}
    for symbol in mine:
        expression = defined[symbol]
        while expression.free_symbols & set(defined):
            expression = expression.xreplace(defined)
        sources = {}
        for s in expression.free_symbols:
            child, _, local = flat.quantities[s].path.partition(".")
            if local not in variables.get(child, {}):
                raise ValueError(f"{flat.quantities[symbol].path} needs {child}.{local}, which the {child} FMU does not expose")
            sources[s] = (child, local)
        outputs[flat.quantities[symbol].name] = (expression, sources)
    return outputs


def system_plan(system, parameters=None, folder=FMUS):
    """The system FMU alone as a plan (no links): the same loop runs it, the physical floor of
    co-simulating its components. ``parameters`` are the system FMU's names."""
    path = Path(folder) / f"{system}.fmu"
    root, model, _, _ = _structure(system, str(folder))
    variables = {v.name: v for v in read_model_description(str(path)).modelVariables}
    unknown = sorted(n for n in parameters or {} if getattr(variables.get(n), "causality", None) != "parameter")
    if unknown:
        raise ValueError(f"{system} has no parameter {', '.join(unknown)}")
    names = [q.name for s, q in model.flat.quantities.items() if q.owner is root and model.flat.kinds[s] == "output"]
    outputs = {}
    for name in names:
        symbol = sp.Symbol(name)
        outputs[name] = (symbol, {symbol: ("system", name)})
    return Plan(system, {"system": path}, [], {"system": {n: float(v) for n, v in (parameters or {}).items()}}, outputs,
                {"system": variables})
