"""pvard-cosim: p-VARD drill-string models as acausal Python blocks, exported as FMI 2.0 FMUs."""

import importlib.util
import sys
from pathlib import Path

__version__ = "0.1.0"


def _map_from_a_source_checkout(name):
    """Installed, ``models/`` and ``fmus/`` are ``pvard_cosim.models`` and ``pvard_cosim.fmus``
    (setuptools package-dir). Imported from a source checkout instead (a Dask worker started in
    the repository, say), map the folder beside the package the same way."""
    here = Path(__file__).resolve().parent
    beside = here.parent / name / "__init__.py"
    full = f"pvard_cosim.{name}"
    if (here / name).is_dir() or not beside.exists() or full in sys.modules:
        return
    spec = importlib.util.spec_from_file_location(full, beside, submodule_search_locations=[str(beside.parent)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[full] = module
    spec.loader.exec_module(module)


for _folder in ("models", "fmus"):
    _map_from_a_source_checkout(_folder)


# The public API, each loaded on first use (PEP 562): ``import pvard_cosim`` loads neither fmpy
# nor scipy nor pandas, and a script pays only for what it runs.
_FUNCTIONS = {"cosimulate": "master", "simulate_system_fmu": "master", "export_ssp": "master",
              "frequency_response": "orbits", "advise": "advisor"}
_MODULES = {"sweep", "reference", "modes", "physics", "orbits", "master", "advisor", "parameters", "validation"}
__all__ = [*_FUNCTIONS, "sweep", "reference", "modes", "physics", "__version__"]


def __getattr__(name):
    """``pvard_cosim.cosimulate``, ``pvard_cosim.sweep.run``, ... without importing them first."""
    import importlib

    if name in _FUNCTIONS:
        return getattr(importlib.import_module(f".{_FUNCTIONS[name]}", __name__), name)
    if name in _MODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'pvard_cosim' has no attribute {name!r}")


def __dir__():
    return sorted({*globals(), *_FUNCTIONS, *_MODULES})
