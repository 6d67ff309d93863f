"""Constitutive laws of the study as plain numpy functions, SI units, written once.

The same functions build the sympy expressions of the equation blocks (see :mod:`.backend`).
"""

from .backend import NUMPY
from .catalogue import LDS_SPRINGS, SPRINGS, spring
from .disc import DiscSpring, almen_laszlo, almen_laszlo_slope
from .friction import FrictionGeometry, friction_factor
from .rig import DrillString, formation_stiffness, top_mass, weight_on_bit
from .rubber import lab_damping, zhong_rubber
from .stack import FRICTION_RATE, SpringStack, friction_direction, stack_load
from .units import G, INCH, MM

__all__ = [
    "NUMPY", "LDS_SPRINGS", "SPRINGS", "spring", "DiscSpring", "almen_laszlo", "almen_laszlo_slope",
    "FrictionGeometry", "friction_factor", "DrillString", "formation_stiffness", "top_mass",
    "weight_on_bit", "lab_damping", "zhong_rubber", "SpringStack", "stack_load", "FRICTION_RATE",
    "friction_direction", "G", "INCH", "MM",
]
