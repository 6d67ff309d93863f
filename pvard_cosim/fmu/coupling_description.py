"""A system's coupling description, derived once from its model when the FMUs are built, so
that running them needs neither the model nor sympy: which FMU each child is, the links (which
output feeds which input, with the sign of the flows), each child FMU parameter as a linear
combination of the system's parameters, each system output as a linear combination of the
children's variables, and which parameters are refused at their lower bound (the one fact of a
declaration modelDescription.xml cannot hold). Written beside the FMUs as ``<system>.json``."""

import json

import sympy as sp

from ..blocks import flatten

SOLVER_NAMES = ("rtol", "atol")  # the FMUs' integrator tolerances: set by the masters, not by users


def describe(root, partition, variables):
    """The description of system ``root``: ``partition`` = {child: FMU identifier},
    ``variables`` = {child: {name: ScalarVariable}} of those FMUs."""
    flat = flatten(root)
    path = {s: q.path for s, q in flat.quantities.items()}
    free = [s for s, kind in flat.kinds.items() if kind == "parameter"]
    free.sort(key=lambda s: flat.quantities[s].owner is not root)
    named = {s: flat.quantities[s].name if flat.quantities[s].owner is root else path[s] for s in free}
    bound = _resolved(flat)
    by_path = {path[s]: s for s in flat.quantities}
    bindings = {}
    for child in partition:
        bindings[child] = {}
        for name, variable in variables[child].items():
            if variable.causality != "parameter" or name in SOLVER_NAMES:
                continue
            symbol = by_path.get(f"{child}.{name}")
            if symbol is None:
                raise ValueError(f"{root.name}: the {partition[child]} FMU's parameter {name} is no quantity of {child}")
            expression = bound.get(symbol, symbol)
            bindings[child][name] = _linear(expression, {s: named[s] for s in free}, f"{child}.{name}")
    mine = [s for s, q in flat.quantities.items() if q.owner is root and flat.kinds[s] == "output"]
    defined = {}
    for symbol in mine:
        (residual,) = [eq for eq in root.equations if sp.diff(eq, symbol) == 1]
        defined[symbol] = symbol - residual
    outputs = {}
    for symbol in mine:
        expression = defined[symbol]
        while expression.free_symbols & set(defined):  # an output of other outputs
            expression = expression.xreplace(defined)
        expression = expression.xreplace(bound)
        sources = {s: path[s] for s in expression.free_symbols}
        for s, where in sources.items():
            child, _, local = where.partition(".")
            if local not in variables.get(child, {}):
                raise ValueError(f"{path[symbol]} needs {where}, which the {child} FMU does not expose")
        outputs[flat.quantities[symbol].name] = _linear(expression, sources, path[symbol])
    return {"system": root.name,
            "components": {child: f"{fmu}.fmu" for child, fmu in partition.items()},
            "links": _links(root, variables),
            "parameters": [named[s] for s in free],
            "strict": [named[s] for s in free if flat.quantities[s].min_open],
            "bindings": bindings,
            "outputs": outputs}


def text(description):
    """The file's text: stable, so that a rebuild of the same model gives the same bytes."""
    return json.dumps(description, indent=1, sort_keys=False) + "\n"


def _resolved(flat):
    """symbol -> its binding with every bound symbol and named constant in it substituted, down
    to free parameters and variables (implicit calculated parameters are no binding)."""
    bindings = {s: sp.sympify(q.start) for s, q in flat.quantities.items()
                if flat.kinds[s] == "calculated" and q.residual is None}
    bindings.update({s: sp.Float(q.start) for s, q in flat.quantities.items() if flat.kinds[s] == "constant"})
    resolved = {}

    def resolve(symbol):
        if symbol not in resolved:
            expression = bindings[symbol]
            resolved[symbol] = expression.xreplace({s: resolve(s) for s in expression.free_symbols if s in bindings})
        return resolved[symbol]

    for symbol in bindings:
        resolve(symbol)
    return resolved


def _linear(expression, names, what):
    """{name: coefficient, "": constant} of ``expression``, linear in the symbols ``names`` maps."""
    expression = sp.expand(sp.sympify(expression))
    unknown = expression.free_symbols - set(names)
    if unknown:
        raise ValueError(f"{what} = {expression} depends on {', '.join(sorted(map(str, unknown)))}, which is no "
                         "parameter or FMU variable of the system")
    terms = {}
    for symbol in sorted(expression.free_symbols, key=lambda s: names[s]):
        coefficient = expression.coeff(symbol)
        if coefficient.free_symbols or sp.diff(expression, symbol, 2) != 0:
            raise ValueError(f"{what} = {expression} is not linear in {names[symbol]}: a coupling description holds "
                             "linear bindings only")
        terms[names[symbol]] = float(coefficient)
    constant = expression.xreplace({s: 0 for s in expression.free_symbols})
    if constant != 0:
        terms[""] = float(constant)
    return terms


def _links(root, variables):
    """[{source, output, target, input, sign, bond}] of every connection: the side whose FMU
    outputs the velocity gives it, the other side the force (flows sum to zero: sign -1)."""
    links = []
    for a, b in root.connections:
        ends = []
        for flange in (a, b):
            child = flange.owner.name
            answers = {kind for kind in ("v", "f")
                       if getattr(variables[child].get(f"{flange.name}.{kind}"), "causality", None) == "output"}
            ends.append((child, flange.name, answers))
        bond = f"{ends[0][0]}.{ends[0][1]} <-> {ends[1][0]}.{ends[1][1]}"
        (ca, fa, sa), (cb, fb, sb) = ends
        if sa == sb:
            what = "a velocity" if sa == {"v"} else "a force" if sa == {"f"} else "nothing"
            raise ValueError(f"{bond}: both sides answer {what}; one FMU must give the velocity and the other the "
                             "force (two bodies joined across FMUs need a compliance between them)")
        if sa != {"v"}:
            (ca, fa), (cb, fb) = (cb, fb), (ca, fa)
        links.append({"source": ca, "output": f"{fa}.v", "target": cb, "input": f"{fb}.v", "sign": 1.0, "bond": bond})
        links.append({"source": cb, "output": f"{fb}.f", "target": ca, "input": f"{fa}.f", "sign": -1.0, "bond": bond})
    return links
