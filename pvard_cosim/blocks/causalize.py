"""Causalisation: from flat acausal equations to an explicit ODE x' = f(t, x, u), y = g(t, x, u).

1. every ``der(x)`` marks x as a state; states, parameters, inputs and time are known;
2. a maximum bipartite matching assigns each equation the unknown it computes; a system that
   has no perfect matching is refused with the equations and variables involved;
3. Tarjan's strongly connected components of the equation graph give the block order (BLT);
   a block of several equations is an algebraic loop, solved symbolically when linear;
4. calculated parameters are ordered by their dependencies; implicit ones (``residual = 0``)
   are left to a numeric solve at initialisation.
"""

from dataclasses import dataclass

import networkx as nx
import sympy as sp

from .core import der, time
from .errors import StructuralError

HINT = ("A state fixed by an algebraic equation means two inertias joined without a compliance between "
        "them (bond-graph differential causality, index > 1): add a compliance (spring) between them. "
        "An unknown without an equation usually means a node between compliances or dampers with nothing "
        "to set its motion: add a mass there, or connect it.")


@dataclass
class CausalModel:
    flat: object
    states: list          # state symbols, in order
    derivatives: list     # der(x) symbols, same order
    inputs: list
    outputs: list
    parameters: list      # settable parameters
    calculated: list      # (symbol, expression) or (symbol, ("implicit", residual, guess)), in order
    assignments: list     # (unknown, expression) in BLT order: the model evaluation
    explicit: dict        # derivative/output symbol -> expression of t, states, inputs, parameters
    event_indicators: list
    start: dict           # state -> initial value expression

    def name_of(self, symbol):
        if symbol in self.derived_names:
            return self.derived_names[symbol]
        return self.flat.name_of(symbol)

    @property
    def derived_names(self):
        return {d: f"der({self.flat.name_of(x)})" for x, d in zip(self.states, self.derivatives)}


def causalize(flat):
    states, derivatives, equations = _introduce_derivatives(flat)
    unknowns = [s for s, kind in flat.kinds.items() if kind in ("variable", "output") and s not in states]
    unknowns += derivatives
    unknown_set = set(unknowns)
    # sorted, not sets: the matching (and so the generated code) must not depend on hashing
    involved = [sorted(eq.free_symbols & unknown_set, key=sp.default_sort_key) for eq in equations]

    matching = _match(flat, equations, involved, unknowns, derivatives, states)
    assignments = []
    for block in _blocks(equations, involved, matching):
        assignments += _solve_block(flat, [equations[i] for i in block], [matching[i] for i in block])

    explicit_of = {}
    for unknown, expression in assignments:
        explicit_of[unknown] = expression.xreplace(explicit_of)
    targets = list(derivatives) + list(flat.outputs)
    explicit = {t: explicit_of[t] for t in targets}
    return CausalModel(
        flat=flat, states=states, derivatives=derivatives, inputs=list(flat.inputs), outputs=list(flat.outputs),
        parameters=[s for s, kind in flat.kinds.items() if kind == "parameter"],
        calculated=_order_calculated(flat), assignments=assignments, explicit=explicit,
        event_indicators=_event_indicators(explicit.values(), set(states) | set(flat.inputs) | {time}),
        start={x: sp.sympify(flat.quantities[x].start) for x in states},
    )


def _introduce_derivatives(flat):
    calls = set().union(*(eq.atoms(der) for eq in flat.equations)) if flat.equations else set()
    states, derivatives, replace = [], [], {}
    for call in sorted(calls, key=lambda c: flat.name_of(c.args[0]) if c.args[0] in flat.quantities else str(c)):
        (x,) = call.args
        if flat.kinds.get(x) != "variable":
            raise StructuralError(f"der() of {call.args[0]}: only variables can be differentiated")
        d = sp.Dummy(f"der_{x.name}", real=True)
        states.append(x)
        derivatives.append(d)
        replace[call] = d
    return states, derivatives, [eq.xreplace(replace) for eq in flat.equations]


def _match(flat, equations, involved, unknowns, derivatives, states):
    graph = nx.Graph()
    eq_nodes = [("eq", i) for i in range(len(equations))]
    graph.add_nodes_from(eq_nodes)
    graph.add_nodes_from(("var", u) for u in unknowns)
    for i, symbols in enumerate(involved):
        graph.add_edges_from((("eq", i), ("var", u)) for u in symbols)
    pairs = nx.bipartite.maximum_matching(graph, top_nodes=eq_nodes)
    matching = {i: pairs[("eq", i)][1] for i in range(len(equations)) if ("eq", i) in pairs}
    if len(matching) == len(equations) == len(unknowns):
        return matching

    names = {**{d: f"der({flat.name_of(x)})" for x, d in zip(states, derivatives)}}
    name = lambda s: names.get(s) or flat.name_of(s)
    text = lambda i: f"{_render(flat, equations[i], names)} = 0   [{flat.origins[i]}]"
    matched_vars = set(matching.values())
    over = _alternating_closure(graph, [("eq", i) for i in range(len(equations)) if i not in matching], pairs)
    lines = [f"{flat.name}: the equations are structurally singular "
             f"({len(equations)} equations, {len(unknowns)} unknowns)."]
    if over:
        eqs = sorted(i for kind, i in over if kind == "eq")
        constrained = sorted({name(s) for i in eqs for s in equations[i].free_symbols if s in set(states)})
        lines.append("Too many equations for the unknowns they contain:")
        lines += [f"  {text(i)}" for i in eqs]
        lines.append(f"  unknowns: {', '.join(sorted(name(u) for kind, u in over if kind == 'var')) or 'none'}")
        if constrained:
            lines.append(f"  these constrain the states {', '.join(constrained)} algebraically.")
    free = [u for u in unknowns if u not in matched_vars]
    if free:
        lines.append(f"Unknowns no equation determines: {', '.join(sorted(name(u) for u in free))}.")
    lines.append(HINT)
    raise StructuralError("\n".join(lines))


def _alternating_closure(graph, start, pairs):
    """Equations reachable from unmatched ones along alternating paths: the over-determined part."""
    seen, frontier = set(start), list(start)
    while frontier:
        node = frontier.pop()
        for var in graph[node]:
            if var not in seen:
                seen.add(var)
                partner = pairs.get(var)
                if partner is not None and partner not in seen:
                    seen.add(partner)
                    frontier.append(partner)
    return seen


def _blocks(equations, involved, matching):
    solver_of = {u: i for i, u in matching.items()}
    graph = nx.DiGraph()
    graph.add_nodes_from(range(len(equations)))
    for i, symbols in enumerate(involved):
        graph.add_edges_from((solver_of[u], i) for u in symbols if solver_of[u] != i)
    condensed = nx.condensation(graph)
    order = nx.lexicographical_topological_sort(condensed, key=lambda n: min(condensed.nodes[n]["members"]))
    return [sorted(condensed.nodes[n]["members"]) for n in order]


def _solve_block(flat, equations, unknowns):
    if len(equations) == 1:
        (eq,), (u,) = equations, unknowns
        slope = sp.diff(eq, u)
        if slope == 0 or u in slope.free_symbols:
            raise StructuralError(f"{flat.name}: cannot solve {_render(flat, eq)} = 0 for {flat.name_of(u)}: "
                                  "it is not linear in it (nonlinear algebraic equations are not supported)")
        return [(u, -eq.xreplace({u: 0}) / slope)]
    matrix, rhs = sp.linear_eq_to_matrix(equations, unknowns)
    if matrix.free_symbols & set(unknowns):
        raise StructuralError(f"{flat.name}: the algebraic loop in {', '.join(flat.name_of(u) for u in unknowns)} is "
                              "nonlinear (not supported)")
    solution = matrix.LUsolve(rhs)
    return list(zip(unknowns, solution))


def _order_calculated(flat):
    calculated = {s: flat.quantities[s] for s, kind in flat.kinds.items() if kind == "calculated"}
    graph = nx.DiGraph()
    graph.add_nodes_from(calculated)
    for s, q in calculated.items():
        expression = q.residual if q.residual is not None else sp.sympify(q.start)
        graph.add_edges_from((d, s) for d in expression.free_symbols if d in calculated and d != s)
    try:
        order = list(nx.lexicographical_topological_sort(graph, key=lambda s: flat.name_of(s)))
    except nx.NetworkXUnfeasible:
        raise StructuralError(f"{flat.name}: calculated parameters depend on each other in a cycle") from None
    result = []
    for s in order:
        q = calculated[s]
        if q.residual is not None:
            result.append((s, ("implicit", q.residual, sp.sympify(q.start))))
        else:
            result.append((s, sp.sympify(q.start)))
    return result


def _event_indicators(expressions, varying):
    """Zero-crossing functions: each relation inside a Piecewise that changes along a trajectory."""
    indicators = []
    for expression in expressions:
        for piecewise in sorted(expression.atoms(sp.Piecewise), key=sp.default_sort_key):
            for _, condition in piecewise.args:
                for relation in _relations(condition):
                    if relation.free_symbols & varying:
                        z = relation.lhs - relation.rhs
                        if z not in indicators and -z not in indicators:
                            indicators.append(z)
    return indicators


def _relations(condition):
    if isinstance(condition, sp.core.relational.Relational):
        return [condition]
    if isinstance(condition, (sp.And, sp.Or, sp.Not)):
        return [r for arg in condition.args for r in _relations(arg)]
    return []


def _render(flat, expression, extra=None):
    names = {s: sp.Symbol(flat.name_of(s)) for s in expression.free_symbols if s in flat.quantities}
    names.update({s: sp.Symbol(n) for s, n in (extra or {}).items() if s in expression.free_symbols})
    return str(expression.xreplace(names))
