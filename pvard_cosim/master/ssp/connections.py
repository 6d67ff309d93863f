"""An SSD's connections as the masters' links: each input fed once, from an output, through its
linear transformation and unit conversion (the file's units, or the FMUs' own); which pairs form a
power bond (for the energy check); and an algebraic loop through FMUs that give no feedthrough
information refused."""

from ...catalog import model_description
from ..plan import Link
from .elements import SSPError, _child, _children, _local, number

BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def links_of(path, system, components, variables, units):
    """([Link] of every connection between components, each input fed once; {system output:
    (offset, {(component, variable): factor})} of those that end on the system's connectors)."""
    block = _child(system, "Connections")
    links, fed, system_outputs = [], {}, {}
    for connection in _children(block, "Connection") if block is not None else []:
        start, end = connection.get("startElement"), connection.get("endElement")
        ends = tuple(f"{element}.{connector}" if element else connector for element, connector in
                     ((start, connection.get("startConnector")), (end, connection.get("endConnector"))))
        label = f"the connection {ends[0]} -> {ends[1]}"
        if not start:
            raise SSPError(f"{path}: {label} starts at the system's input {connection.get('startConnector')!r}, "
                           "which nothing outside feeds; connect a component's output there")
        if not end:  # a system output: recorded under its own name
            variable = variables.get(start, {}).get(connection.get("startConnector"))
            if variable is None:
                raise SSPError(f"{path}: {label}: there is no variable {ends[0]}")
            factor, offset = _transformation(path, label, connection)
            system_outputs[connection.get("endConnector")] = (offset, {(start, variable.name): factor})
            continue
        for element, connector in ((start, connection.get("startConnector")), (end, connection.get("endConnector"))):
            if element not in variables:
                raise SSPError(f"{path}: {label}: there is no component {element!r}")
            if connector not in variables[element]:
                raise SSPError(f"{path}: {label}: the {element} FMU has no variable {connector!r}")
        output = variables[start][connection.get("startConnector")]
        target = variables[end][connection.get("endConnector")]
        if output.causality != "output" or target.causality != "input":
            raise SSPError(f"{path}: {label} goes from causality {output.causality} to {target.causality}; a connection "
                           "runs from an output to an input")
        if output.type not in ("Real", "Integer") or target.type not in ("Real", "Integer"):
            raise SSPError(f"{path}: {label} carries a {output.type}; Real and Integer signals are supported")
        if ends[1] in fed:
            raise SSPError(f"{path}: {ends[1]} is fed twice, by {fed[ends[1]]} and by {ends[0]}")
        fed[ends[1]] = ends[0]
        factor, offset = _transformation(path, label, connection)
        if output.unit != target.unit and output.unit and target.unit \
                and connection.get("suppressUnitConversion") != "true":
            scale, shift = conversion(path, label, output.unit, target.unit, units)
            factor, offset = factor * scale, offset * scale + shift
        links.append(Link(start, output.name, end, target.name, factor, None, offset,
                          _quantity(output, target)))
    return links, system_outputs


def _transformation(path, label, connection):
    """(factor, offset) of a connection's LinearTransformation (1, 0 without one)."""
    factor, offset = 1.0, 0.0
    for transformation in (c for c in connection if _local(c.tag).endswith("Transformation")):
        if _local(transformation.tag) != "LinearTransformation":
            raise SSPError(f"{path}: {label} has a {_local(transformation.tag)}; only LinearTransformation is supported")
        factor = number(path, f"{label}'s LinearTransformation", "factor", transformation.get("factor", 1.0))
        offset = number(path, f"{label}'s LinearTransformation", "offset", transformation.get("offset", 0.0))
    return factor, offset


def conversion(path, label, given, wanted, units):
    """(factor, offset) from unit ``given`` to ``wanted``, by their base units."""
    try:
        (ea, fa, oa), (eb, fb, ob) = units[given], units[wanted]
    except KeyError as missing:
        raise SSPError(f"{path}: {label}: the unit {missing.args[0]!r} is not defined, so {given!r} cannot be "
                       f"converted to {wanted!r}") from None
    if ea != eb:
        raise SSPError(f"{path}: {label}: {given!r} and {wanted!r} measure different quantities")
    return fa / fb, (oa - ob) / fb


def fmu_units(components):
    """Units the FMUs' own modelDescriptions define (their BaseUnit), for conversions."""
    found = {}
    for fmu in components.values():
        for unit in model_description(fmu).unitDefinitions:
            base = unit.baseUnit
            if base is not None:
                found[unit.name] = (tuple(int(getattr(base, b, 0) or 0) for b in BASE), float(base.factor or 1.0),
                                    float(base.offset or 0.0))
    return found


def units_of(element, path="the SSP"):
    """{name: (exponents, factor, offset)} of the ssc:Unit definitions under ``element``'s Units."""
    block = _child(element, "Units")
    found = {}
    for unit in _children(block, "Unit") if block is not None else []:
        base = _child(unit, "BaseUnit")
        attributes = base.attrib if base is not None else {}
        where = f"unit {unit.get('name')!r}'s BaseUnit"
        exponents = tuple(int(number(path, where, b, attributes.get(b, 0))) for b in BASE)
        found[unit.get("name")] = (exponents, number(path, where, "factor", attributes.get("factor", 1.0)),
                                   number(path, where, "offset", attributes.get("offset", 0.0)))
    return found


def _quantity(output, target):
    for name in (target.name, output.name):
        if name.endswith(".v"):
            return "velocity"
        if name.endswith((".f", ".reaction")):
            return "force"
    unit = target.unit or output.unit
    return {"m/s": "velocity", "N": "force"}.get(unit, unit or target.name)


def bonds(links, variables):
    """Marks the pairs of links that form a power bond: between the same two components, a
    velocity at +1 one way and a force the other that the flows sum to zero, with no offsets."""
    for velocity in (l for l in links if l.quantity == "velocity" and l.sign == 1.0 and l.offset == 0.0):
        partner = [l for l in links if l.quantity == "force" and _flips(l) and l.offset == 0.0 and l.bond is None
                   and (l.source, l.target) == (velocity.target, velocity.source)
                   and _port(l.output) == _port(velocity.input) and _port(l.input) == _port(velocity.output)]
        if len(partner) == 1 and velocity.bond is None:
            name = f"{velocity.source}.{_port(velocity.output)} <-> {velocity.target}.{_port(velocity.input)}"
            velocity.bond = partner[0].bond = name
    return links


def _flips(link):
    """Whether the input takes minus the force its source acts with: a force at -1, or an FMU's
    reaction output (our FMUs' ``<flange>.reaction``, minus its force) at +1."""
    return link.sign == (1.0 if link.output.endswith(".reaction") else -1.0)


def _port(name):
    return name.rpartition(".")[0] or name


def refuse_algebraic_loops(path, links, components, variables):
    """A cycle of connections through FMUs whose outputs may depend directly on their inputs is
    refused where an FMU on it declares no dependencies (FMI 2.0: then every output depends on
    every input); with dependencies declared, the masters' coupling iteration resolves it."""
    feedthrough, unknown = {}, set()
    for name, fmu in components.items():
        description = model_description(fmu)
        inputs = [v.name for v in description.modelVariables if v.causality == "input"]
        for output in description.outputs:
            depends = output.dependencies
            if depends is None:
                unknown.add(name)
                feedthrough[(name, output.variable.name)] = [(name, i) for i in inputs]
            else:
                feedthrough[(name, output.variable.name)] = [(name, d.name) for d in depends if d.causality == "input"]
    graph = {}
    for link in links:  # an output feeds an input; an input feeds the outputs that depend on it directly
        graph.setdefault((link.source, link.output), []).append((link.target, link.input))
    for (name, output), inputs in feedthrough.items():
        for node in inputs:
            graph.setdefault(node, []).append((name, output))
    cycle = _cycle(graph)
    if cycle and {name for name, _ in cycle} & unknown:
        shown = " -> ".join(f"{c}.{v}" for c, v in cycle + cycle[:1])
        blind = ", ".join(sorted({name for name, _ in cycle} & unknown))
        raise SSPError(f"{path}: the connections make an algebraic loop {shown}, and {blind} declare(s) no "
                       "dependencies of their outputs (no feedthrough information): it cannot be ordered or solved")


def _cycle(graph):
    """One cycle of the directed ``graph`` ({node: [successors]}) as a list of nodes, or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for successor in graph.get(node, ()):
            if state.get(successor) == 1:
                return stack[stack.index(successor):]
            if successor not in state and (found := visit(successor)):
                return found
        state[node] = 2
        stack.pop()
        return None

    for node in list(graph):
        if node not in state and (found := visit(node)):
            return found
    return None
