"""A user's FMU in place of one of a system's components: ``replace={"rock": "my_rock.fmu"}``, or
with the names its interface uses, ``{"rock": ("my_rock.fmu", {"flange.v": "v_out"})}``. The
plan's connections, recorded outputs and parameter values move to the user's FMU under those
names; a variable the connections or outputs need that it lacks, or has with the wrong
causality, is refused before any FMU is instantiated, every one named at once."""

from dataclasses import replace as copy
from pathlib import Path

from ..catalog import model_description, model_variables
from .plan import EXTREME_COLUMNS, Plan, with_extremes

READABLE = ("output", "local", "parameter", "calculatedParameter", "input")


def replaced(the_plan, replace):
    """(plan, notes): ``the_plan`` with the components of ``replace`` swapped; ``notes`` say
    which of the system's parameter values the user's FMUs have no parameter for (not set)."""
    if not replace:
        return the_plan, []
    if not isinstance(replace, dict):
        raise ValueError(f"replace = {replace!r} must be a dict {{component: FMU path or (path, {{our name: yours}})}}")
    components, variables = dict(the_plan.components), dict(the_plan.variables)
    parameters = {child: dict(values) for child, values in the_plan.parameters.items()}
    links, notes, problems = list(the_plan.links), [], []
    outputs = {o: terms for o, terms in the_plan.outputs.items() if o not in EXTREME_COLUMNS}  # kept if theirs keeps them
    for child, given in replace.items():
        if child not in components:
            raise ValueError(f"replace: {the_plan.system} has no component {child!r}; it has {', '.join(components)}")
        path, mapping = _given(child, given)
        theirs = _interface(child, path)
        name = lambda ours: mapping.get(ours, ours)
        used = {l.output for l in links if l.source == child} | {l.input for l in links if l.target == child} \
            | {v for _, terms in outputs.values() for c, v in terms if c == child}
        stray = sorted(set(mapping) - used - set(parameters[child]))
        if stray:
            problems.append(f"{child}: the mapping names {', '.join(stray)}, which the system does not use")
        for link in links:
            for end, variable, causality in ((link.source, link.output, "output"), (link.target, link.input, "input")):
                if end == child:
                    problems += _missing(child, path, theirs, name(variable), causality, f"the connection {link.name}")
        for output, (_, terms) in outputs.items():
            for c, variable in terms:
                if c == child:
                    problems += _missing(child, path, theirs, name(variable), READABLE, f"the output {output}")
        kept, dropped = {}, []
        for ours, value in parameters[child].items():
            variable = theirs.get(name(ours))
            if variable is not None and variable.causality == "parameter":
                kept[name(ours)] = value
            else:
                dropped.append(ours)
        if dropped:
            notes.append(f"{child}: {path.name} has no parameter {', '.join(dropped)}: the system's values for them "
                         "are not set")
        parameters[child], components[child], variables[child] = kept, path, theirs
        links = [copy(l, output=name(l.output) if l.source == child else l.output,
                      input=name(l.input) if l.target == child else l.input) for l in links]
        outputs = {o: (constant, {(c, name(v) if c == child else v): k for (c, v), k in terms.items()})
                   for o, (constant, terms) in outputs.items()}
    if problems:
        raise ValueError("replace: " + "; ".join(problems))
    # the rock stays the source however its FMU declares its dependencies (a PythonFMU's: none)
    return Plan(the_plan.system, components, links, parameters, with_extremes(outputs, variables), variables,
                the_plan.sources), notes


def _given(child, given):
    if isinstance(given, (str, Path)):
        return Path(given), {}
    if isinstance(given, tuple) and len(given) == 2 and isinstance(given[0], (str, Path)) and isinstance(given[1], dict) \
            and all(isinstance(n, str) for pair in given[1].items() for n in pair):
        return Path(given[0]), dict(given[1])
    raise ValueError(f"replace[{child!r}] = {given!r} must be an FMU path or (path, {{our variable: yours}}), "
                     "names as strings")


def _interface(child, path):
    if not path.is_file():
        raise ValueError(f"replace: {child}: no FMU at {path}")
    try:
        description = model_description(path)
    except Exception as error:  # fmpy raises bare Exceptions for a bad archive or modelDescription
        raise ValueError(f"replace: {child}: {path} is not a readable FMU: {error}") from None
    if description.fmiVersion != "2.0" or description.coSimulation is None:
        raise ValueError(f"replace: {child}: {path.name} is not an FMI 2.0 Co-Simulation FMU")
    return model_variables(path)


def _missing(child, path, theirs, variable, causality, needed_by):
    found = theirs.get(variable)
    wanted = (causality,) if isinstance(causality, str) else causality
    if found is None:
        return [f"{child}: {path.name} has no variable {variable!r}, which {needed_by} needs"]
    if found.causality not in wanted:
        return [f"{child}: {path.name}'s {variable} has causality {found.causality}; {needed_by} needs {wanted[0]}"]
    return []
