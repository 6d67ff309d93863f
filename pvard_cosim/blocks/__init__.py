"""The acausal equation-block language (Modelica semantics, Python syntax, sympy underneath)."""

from .causalize import CausalModel, causalize
from .core import Component, Flange, der, time
from .errors import StructuralError
from .flatten import FORCE_OUT, VELOCITY_OUT, FlatModel, flatten

__all__ = ["CausalModel", "causalize", "Component", "Flange", "der", "time", "StructuralError",
           "FORCE_OUT", "VELOCITY_OUT", "FlatModel", "flatten"]
