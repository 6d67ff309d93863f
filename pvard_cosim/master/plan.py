"""The coupled system a master runs, read from what the build wrote beside the FMUs (the
system's coupling description, ``fmus/<system>.json``: see :mod:`pvard_cosim.fmu.coupling_description`)
and the FMUs' own modelDescription.xml: which FMU each child is, the links between them, each
child's parameter values from the system's, and where the system's outputs come from. No
model is built and no sympy imported to run."""

from dataclasses import dataclass, field
from pathlib import Path

from ..catalog import FMUS, description, model_description, model_variables, system_defaults
from .instances import is_source



@dataclass
class Link:
    """One coupled input: ``target.input = sign * source.output + offset``."""

    source: str
    output: str
    target: str
    input: str
    sign: float
    bond: str = None      # the power bond it is half of (velocity one way, force the other), if any
    offset: float = 0.0
    quantity: str = ""    # what it carries ("velocity", "force", a unit): tolerances scale per quantity

    @property
    def name(self):
        return f"{self.source}.{self.output} -> {self.target}.{self.input}"


@dataclass
class Plan:
    system: str
    components: dict          # child name -> FMU path
    links: list               # [Link]
    parameters: dict          # child name -> {FMU parameter name: value}
    outputs: dict             # system output -> (constant, {(child, FMU variable): coefficient})
    variables: dict = field(default_factory=dict)  # child -> {name: ScalarVariable}
    # the children whose bonds carry the energy put into the system: a role in the system, kept
    # when another FMU plays it (replace); None: read from the FMUs (an SSP's)
    sources: frozenset = None


def plan(system, parameters=None, folder=FMUS):
    """Everything a master needs to co-simulate ``system`` with ``parameters``: top-level names,
    or the path of any settable parameter inside (``top.s_start``), as in the system FMU."""
    coupling = description(system, str(folder))
    values = system_defaults(system, str(folder))
    unknown = sorted(set(parameters or {}) - set(values))
    if unknown:
        top = [n for n in values if "." not in n]
        raise ValueError(f"{system} has no parameter {', '.join(unknown)}; it has {', '.join(top)} "
                         "(and the paths of its components' parameters, e.g. top.s_start)")
    values.update(parameters or {})
    components = {child: Path(folder) / fmu for child, fmu in coupling["components"].items()}
    variables = {child: model_variables(path) for child, path in components.items()}
    component_parameters = {child: {name: _combination(terms, values) for name, terms in bound.items()}
                            for child, bound in coupling["bindings"].items()}
    outputs = {name: _sources(terms) for name, terms in coupling["outputs"].items()}
    links = [Link(**link, quantity="force" if link["input"].endswith(".f") else "velocity") for link in coupling["links"]]
    sources = frozenset(c for c, path in components.items() if is_source(model_description(str(path))))
    return Plan(system, components, links, component_parameters, with_extremes(outputs, variables), variables, sources)


def _combination(terms, values):
    return terms.get("", 0.0) + sum(coefficient * values[name] for name, coefficient in terms.items() if name)


def _sources(terms):
    """(constant, {(child, FMU variable): coefficient}) of a system output."""
    return terms.get("", 0.0), {tuple(name.split(".", 1)): c for name, c in terms.items() if name}


def system_plan(system, parameters=None, folder=FMUS):
    """The system FMU alone as a plan (no links): the same loop runs it, the physical floor of
    co-simulating its components. ``parameters`` are the system FMU's names."""
    path = Path(folder) / f"{system}.fmu"
    description(system, str(folder))  # an unknown system is refused by name
    variables = model_variables(path)
    unknown = sorted(n for n in parameters or {} if getattr(variables.get(n), "causality", None) != "parameter")
    if unknown:
        raise ValueError(f"{system} has no parameter {', '.join(unknown)}")
    outputs = {v.name: (0.0, {("system", v.name): 1.0}) for v in variables.values() if v.causality == "output"}
    return Plan(system, {"system": path}, [], {"system": {n: float(v) for n, v in (parameters or {}).items()}},
                with_extremes(outputs, {"system": variables}), {"system": variables})


# The system outputs whose extremes a run reports (the steady state's stack range and bit force),
# each with the least and greatest value since the previous row: ``<name>_low``, ``<name>_high``,
# from the FMU's own extremes over each step (fmu.variables.EXTREMES), where it keeps them.
EXTREME_OUTPUTS = ("delta_stack", "F_bit")
EXTREME_COLUMNS = tuple(f"{name}_{end}" for name in EXTREME_OUTPUTS for end in ("low", "high"))


def with_extremes(outputs, variables):
    """``outputs`` with ``<name>_low``/``_high`` for each of EXTREME_OUTPUTS that one variable of
    one FMU gives (times a coefficient: a negative one swaps them) and whose extremes it keeps."""
    found = {name: o for name, o in outputs.items() if name not in EXTREME_COLUMNS}
    for name in EXTREME_OUTPUTS:
        constant, terms = found.get(name, (0.0, {}))
        if len(terms) != 1:
            continue
        ((child, variable), coefficient), = terms.items()
        ends = ("low", "high") if coefficient > 0 else ("high", "low")
        if all(f"{variable}.{end}" in variables[child] for end in ends):
            for column, end in zip(("low", "high"), ends):
                found[f"{name}_{column}"] = (constant, {(child, f"{variable}.{end}"): coefficient})
    return found
