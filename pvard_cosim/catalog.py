"""What ``fmus/`` holds, read from the files the build wrote there: the systems (one coupling
description ``<system>.json`` each), and each FMU's own modelDescription.xml (its variables, their
declared start values and ranges). The one list of systems and the one set of declared values
that parameters, the CLI, the lumped model's users and the masters read. Imports nothing of the
package: the catalog is below every one of them."""

import json
from collections.abc import Mapping
from functools import lru_cache
from importlib import resources
from pathlib import Path
from types import MappingProxyType

from fmpy import read_model_description

FMUS = Path(str(resources.files("pvard_cosim.fmus")))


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


def top_level_defaults(system, folder=FMUS):
    """{name: start value} of ``system``'s own parameters (no component path), in declaration order."""
    return {n: v for n, v in system_defaults(system, folder).items() if "." not in n}


def bodies(system, folder=FMUS):
    """The paths of ``system``'s bodies (each with ``<body>.s_start``/``v_start``), in the order
    the system FMU declares them: the order of its state vector."""
    return tuple(n[: -len(".s_start")] for n in system_defaults(system, folder) if n.endswith(".s_start"))


class BySystem(Mapping):
    """{system: ``read(system)``} over the systems ``fmus/`` holds, each read on first use and
    kept (read-only: every caller shares it)."""

    def __init__(self, read):
        self._read = lru_cache(maxsize=None)(read)

    def __getitem__(self, system):
        if system not in systems():
            raise KeyError(system)
        value = self._read(system)
        return MappingProxyType(value) if isinstance(value, dict) else value

    def __iter__(self):
        return iter(systems())

    def __len__(self):
        return len(systems())


def _number(variable):
    return int(variable.start) if variable.type == "Integer" else float(variable.start)
