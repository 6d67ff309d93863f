"""The lumped model: each system as Newton's law on its bodies (:mod:`.model`), built from checked
values. The product's checks, start states, linearisation and bounds use it; the reference ODE
integrates it. Its systems, their parameters' defaults and their bodies are what the FMUs declare
(:mod:`pvard_cosim.catalog`); nothing here imports a checker, the masters or the reference."""

from .model import BODIES, DEFAULTS, make, start_names

__all__ = ["BODIES", "DEFAULTS", "make", "start_names"]
