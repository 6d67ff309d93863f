"""Flattening: one list of equations from a component tree, with Modelica connection semantics.

Each flange is a connector element seen from inside its owner's parent ("inside") and, when
its owner connects it to its own children, from inside the owner ("outside"). Elements joined by
``connect`` form a set: potentials are equal and inside flows minus outside flows sum to zero.
An inside element nobody connects has zero flow, except the root's own flanges named in the
``interface``: those become the FMU's inputs and outputs.
"""

from dataclasses import dataclass, field

import sympy as sp

from .core import Quantity
from .errors import StructuralError

VELOCITY_OUT = "velocity"  # the outside world gives the force, the model answers a velocity
FORCE_OUT = "force"        # the outside world gives the velocity, the model answers a force


@dataclass
class FlatModel:
    name: str
    quantities: dict                                # symbol -> Quantity
    kinds: dict                                     # symbol -> kind in this model (see below)
    equations: list                                 # residuals
    origins: list                                   # where each residual comes from
    inputs: list = field(default_factory=list)      # symbols, in order
    outputs: list = field(default_factory=list)
    requirements: list = field(default_factory=list)
    description: str = ""

    def name_of(self, symbol):
        return "time" if symbol.name == "time" else self.quantities[symbol].path

    def render(self, expression):
        """``expression`` as text with qualified names, for messages."""
        names = {s: sp.Symbol(self.name_of(s)) for s in expression.free_symbols if s in self.quantities}
        return str(expression.xreplace(names))


def flatten(root, interface=None):
    """Flatten ``root``; ``interface`` maps root flange names to VELOCITY_OUT or FORCE_OUT."""
    interface = dict(interface or {})
    unknown = set(interface) - set(root.flanges)
    if unknown:
        raise StructuralError(f"{type(root).__name__} has no flange {sorted(unknown)}; it has {sorted(root.flanges)}")
    components = list(root.walk())
    quantities, equations, origins, requirements = {}, [], [], []
    for component in components:
        quantities.update(component.quantities)
        where = component.path or type(component).__name__
        equations += component.equations
        origins += [where] * len(component.equations)
        requirements += component.requirements

    # Only the root's outputs are the model's outputs; inside it, a child's output is a local.
    kinds = {s: ("variable" if q.kind == "output" and q.owner is not root else q.kind) for s, q in quantities.items()}
    flat = FlatModel(type(root).__name__, quantities, kinds, equations, origins, requirements=requirements,
                     description=(type(root).__doc__ or "").strip().splitlines()[0] if type(root).__doc__ else "")
    for residual, origin in _connection_equations(components, interface):
        flat.equations.append(residual)
        flat.origins.append(origin)
    for name, mode in interface.items():
        flange = root.flanges[name]
        given, answered = (flange.f, flange.v) if mode == VELOCITY_OUT else (flange.v, flange.f)
        kinds[given], kinds[answered] = "input", "output"
        flat.inputs.append(given)
        if mode == FORCE_OUT:  # the force the connected flange takes: for importers that ignore a connection's sign
            reaction = Quantity(root, f"{name}.reaction", "output", unit="N",
                                description=f"force on the flange connected to {name} (minus {name}.f)")
            reaction.symbol = sp.Dummy(f"{name}_reaction", real=True)
            quantities[reaction.symbol], kinds[reaction.symbol] = reaction, "output"
            flat.equations.append(reaction.symbol + flange.f)
            flat.origins.append(f"{name}.reaction")
    flat.inputs += [s for s, kind in kinds.items() if kind == "input" and s not in flat.inputs]
    flat.outputs = [s for s, kind in kinds.items() if kind == "output"]
    return flat


def _connection_equations(components, interface):
    parent_of_set = {}

    def find(element):
        while parent_of_set.setdefault(element, element) != element:
            element = parent_of_set[element]
        return element

    for component in components:
        for flange in component.flanges.values():
            find((flange, "inside"))
        for a, b in component.connections:
            ends = [(f, "outside" if f.owner is component else "inside") for f in (a, b)]
            for flange, _ in ends:
                if flange.owner is not component and flange.owner.parent is not component:
                    raise StructuralError(f"{component.path or type(component).__name__} connects {flange.path}, "
                                          "which is neither its own flange nor one of its children's")
            parent_of_set[find(ends[0])] = find(ends[1])

    sets = {}
    for element in list(parent_of_set):
        sets.setdefault(find(element), []).append(element)
    root = components[0]
    for elements in sets.values():
        flanges = list(dict.fromkeys(flange for flange, _ in elements))
        label = "connect(" + ", ".join(f.path for f in flanges) + ")"
        if len(elements) == 1:
            flange, _ = elements[0]
            if not (flange.owner is root and flange.name in interface):
                yield flange.f, f"unconnected {flange.path}: no force"
            continue
        for other in flanges[1:]:
            yield other.v - flanges[0].v, label
        yield sum(f.f if role == "inside" else -f.f for f, role in elements), label

