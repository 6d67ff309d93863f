"""pvard-cosim: p-VARD drill-string models as acausal Python blocks, exported as FMI 2.0 FMUs."""

import importlib.util
import sys
from pathlib import Path

__version__ = "0.1.0"


def _models_from_a_source_checkout():
    """Installed, ``models/`` is ``pvard_cosim/models`` (setuptools package-dir). Imported from a
    source checkout instead (a Dask worker started in the repository, say), map ``models/`` beside
    the package the same way."""
    here = Path(__file__).resolve().parent
    beside = here.parent / "models" / "__init__.py"
    if (here / "models").is_dir() or not beside.exists() or "pvard_cosim.models" in sys.modules:
        return
    spec = importlib.util.spec_from_file_location("pvard_cosim.models", beside,
                                                  submodule_search_locations=[str(beside.parent)])
    module = importlib.util.module_from_spec(spec)
    sys.modules["pvard_cosim.models"] = module
    spec.loader.exec_module(module)


_models_from_a_source_checkout()


def cosimulate(system, **options):
    """See :func:`pvard_cosim.master.cosimulate` (imported lazily: it loads fmpy)."""
    from .master import cosimulate as run

    return run(system, **options)
