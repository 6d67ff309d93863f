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


def cosimulate(system, **options):
    """See :func:`pvard_cosim.master.cosimulate` (imported lazily: it loads fmpy)."""
    from .master import cosimulate as run

    return run(system, **options)


def frequency_response(system, **options):
    """See :func:`pvard_cosim.orbits.frequency_response` (imported lazily: it loads fmpy)."""
    from .orbits import frequency_response as response

    return response(system, **options)
