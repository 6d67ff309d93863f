"""The namespaces the constitutive laws are written against.

Every law in :mod:`pvard_cosim.physics` is written once, against a small namespace ``xp``
(``where``, ``maximum``, ``cos``, ``sqrt``, ``tanh``, ``equal``). With :data:`NUMPY` the law evaluates
arrays; with :data:`SYMPY` the same code builds the sympy expression that the equation blocks
turn into C; with :data:`SCALAR` it evaluates one float at a time, as an integrator calls it
(numpy's per-call overhead is ten times the arithmetic there). One formula: the reference ODE
and the FMUs cannot disagree on it.
"""

import math
import operator
from types import SimpleNamespace

import numpy as np

NUMPY = SimpleNamespace(where=np.where, maximum=np.maximum, cos=np.cos, sqrt=np.sqrt, tanh=np.tanh, equal=np.equal)

SCALAR = SimpleNamespace(where=lambda condition, then, otherwise: then if condition else otherwise, maximum=max,
                         cos=math.cos, sqrt=math.sqrt, tanh=math.tanh, equal=operator.eq)


def __getattr__(name):
    """``SYMPY``, made on first use: only building the FMUs needs sympy, running them does not."""
    if name != "SYMPY":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import sympy as sp

    global SYMPY
    SYMPY = SimpleNamespace(
        where=lambda condition, then, otherwise: sp.Piecewise((then, condition), (otherwise, True)),
        # Max as a Piecewise: its derivative stays a Piecewise (sympy differentiates Max to Heaviside)
        maximum=lambda a, b: sp.Piecewise((b, a < b), (a, True)),
        cos=sp.cos,
        sqrt=sp.sqrt,
        tanh=sp.tanh,
        equal=sp.Eq,
    )
    return SYMPY
