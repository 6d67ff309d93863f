"""The coupled system a master runs, read from what the build wrote beside the FMUs (the
system's coupling description, ``fmus/<system>.json``: see :mod:`pvard_cosim.fmu.coupling`)
and the FMUs' own modelDescription.xml: which FMU each child is, the links between them, each
child's parameter values from the system's, and where the system's outputs come from. No
model is built and no sympy imported to run."""

import json
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path

from fmpy import read_model_description

FMUS = Path(str(resources.files("pvard_cosim.fmus")))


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


@lru_cache(maxsize=None)
def systems(folder=FMUS):
    """The names of the systems built in ``folder`` (each has its coupling description there)."""
    return tuple(sorted(p.stem for p in Path(folder).glob("*.json")))


@lru_cache(maxsize=None)
def description(system, folder=FMUS):
    """The coupling description of ``system`` in ``folder`` (read once per process)."""
    path = Path(folder) / f"{system}.json"
    if not path.exists():
        raise ValueError(f"system {system!r} is not one of {', '.join(systems(folder))}")
    return json.loads(path.read_text())


@lru_cache(maxsize=None)
def model_description(path):
    """fmpy's ModelDescription of the FMU at ``path`` (read once per process)."""
    return read_model_description(str(path))


@lru_cache(maxsize=None)
def model_variables(path):
    """{name: ScalarVariable} of the FMU at ``path``."""
    return {v.name: v for v in model_description(path).modelVariables}


def system_defaults(system, folder=FMUS):
    """{name: start value} of ``system``'s parameters, as its system FMU declares them."""
    variables = model_variables(Path(folder) / f"{system}.fmu")
    return {name: _number(variables[name]) for name in description(system, folder)["parameters"]}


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
    return Plan(system, components, links, component_parameters, outputs, variables)


def _number(variable):
    return int(variable.start) if variable.type == "Integer" else float(variable.start)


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
    return Plan(system, {"system": path}, [], {"system": {n: float(v) for n, v in (parameters or {}).items()}}, outputs,
                {"system": variables})
