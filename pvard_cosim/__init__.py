"""pvard-cosim: p-VARD drill-string models as acausal Python blocks, exported as FMI 2.0 FMUs."""

__version__ = "0.1.0"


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
