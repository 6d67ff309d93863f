"""An SSP file (1.0 or 2.0: an .ssp archive, or a SystemStructure.ssd beside its FMUs) as a plan
for the masters: its FMI 2.0 Co-Simulation components, connections (with their linear
transformations and unit conversions), parameter bindings (inline or .ssv, with their units),
default experiment and step annotation. Whatever the masters cannot run as the file says is
refused before any FMU is instantiated, named: an unknown connector, a missing FMU, a connection
from an input or into an output, an unsupported element, an algebraic loop between FMUs that
give no feedthrough information.

Power bonds (for the energy check) are recognised where the connections between two components
pair a velocity one way (+1) with a force the other (-1: the flows sum to zero; or +1 from an
FMU's ``<flange>.reaction``, which is minus its force), by our FMUs' naming (``flange.v``,
``flange.f``) or by the connectors' units (m/s against N)."""


import math
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from ...catalog import model_description, model_variables
from ...parameters import check_declared, declaration
from ...support.archives import check_members
from ..instances import unpack_folder
from ..plan import Plan
from . import connections
from .elements import SSPError, _child, _children, _local, number

SSD_ROOT = "{http://ssp-standard.org/SSP1/SystemStructureDescription}SystemStructureDescription"
COMPONENT_TYPES = {None, "application/x-fmu-sharedlibrary"}
IMPLEMENTATIONS = {None, "any", "CoSimulation"}
REAL_TYPES = {"Real", "Float64", "Float32"}
INTEGER_TYPES = {"Integer", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64"}
STEP_ANNOTATIONS = {"org.pvard-cosim.step"}


@dataclass
class System:
    """What an SSP file says, read once: the plan's parts before parameters are applied."""

    path: Path
    name: str
    components: dict                # name -> FMU path
    variables: dict                 # name -> {variable: ScalarVariable}
    links: list                     # [Link]
    bindings: dict                  # name -> {variable: value}, the file's parameter values
    connectors: list                # ["component.connector"], the file's declared connectors
    system_outputs: dict            # the system's own output connectors: name -> (offset, {source: factor})
    stop_time: float = None
    step: float = None
    notes: list = field(default_factory=list)


def is_ssp(system):
    """Whether ``system`` names an SSP file rather than one of our systems."""
    return isinstance(system, Path) or (isinstance(system, str) and system.lower().endswith((".ssp", ".ssd")))


def read(path):
    """The :class:`System` of the SSP archive or SSD file at ``path`` (read once per process
    while the file is unchanged: its FMUs are unpacked and instantiated once)."""
    path = Path(path)
    if not path.is_file():
        raise SSPError(f"{path}: no such SSP file")
    status = path.stat()
    return _read(path.resolve(), status.st_mtime_ns, status.st_size)


@lru_cache(maxsize=32)
def _read(path, mtime, size):
    if path.suffix.lower() == ".ssp":
        folder = Path(unpack_folder("ssp"))
        try:
            with zipfile.ZipFile(check_members(path)) as archive:
                archive.extractall(folder)
        except zipfile.BadZipFile:
            raise SSPError(f"{path}: not an SSP archive (not a zip file)") from None
        except ValueError as refused:  # an entry outside its folder, or more than an archive may unpack to
            raise SSPError(str(refused)) from None
        ssd = folder / "SystemStructure.ssd"
        if not ssd.is_file():
            raise SSPError(f"{path}: the archive has no SystemStructure.ssd at its root")
    else:
        ssd, folder = path, path.parent
    try:
        root = ET.parse(ssd).getroot()
    except ET.ParseError as error:
        raise SSPError(f"{path}: SystemStructure.ssd is not XML: {error}") from None
    if _local(root.tag) != "SystemStructureDescription":
        raise SSPError(f"{path}: the root element is {_local(root.tag)}, not SystemStructureDescription")
    if root.tag != SSD_ROOT:  # SSP 1.0 and 2.0 both; another namespace is another format, read by chance
        found = root.tag[1:].split("}", 1)[0] if root.tag.startswith("{") else "none"
        raise SSPError(f"{path}: the root element's namespace is {found}, not SSP's "
                       f"{SSD_ROOT[1:].split('}')[0]}: not an SSP SystemStructureDescription")
    system = _child(root, "System")
    if system is None:
        raise SSPError(f"{path}: SystemStructureDescription has no System")
    components, variables, bindings, connectors = {}, {}, {}, []
    elements = _child(system, "Elements")
    elements = list(elements) if elements is not None else []
    for element in elements:
        kind = _local(element.tag)
        if kind == "System":
            raise SSPError(f"{path}: the subsystem {element.get('name')!r} is nested; only one flat system of FMUs is "
                           "supported")
        if kind != "Component":
            raise SSPError(f"{path}: the element {element.get('name')!r} is a {kind}; only FMU components are supported")
        _component(path, folder, element, element.get("name"), components, variables)
    if not components:
        raise SSPError(f"{path}: the system has no components")
    units = {**connections.fmu_units(components), **connections.units_of(root, path)}  # the file's own definitions override the FMUs'
    for element in elements:
        name = element.get("name")
        connectors += [f"{name}.{c.get('name')}" for c in _connectors(path, element, name, variables[name], units)]
        bindings[name] = _bindings(path, folder, element, name, variables[name], units)
    links, system_outputs = connections.links_of(path, system, components, variables, units)
    connections.refuse_algebraic_loops(path, links, components, variables)
    stop_time, step, notes = _experiment(root, path)
    notes += [f"{link.name} has factor 0: it carries nothing, and the energy check does not see it"
              for link in links if link.sign == 0.0]
    return System(path, system.get("name") or root.get("name") or path.stem, components, variables,
                  connections.bonds(links, variables), bindings, connectors, system_outputs, stop_time, step, notes)


def plan_of(system, parameters=None, output=None):
    """The :class:`Plan` of a read SSP with ``parameters`` ({"component.variable": value}: a
    parameter or an unconnected input's start, checked against the FMU's declaration) over the
    file's own, recording ``output`` (["component.variable"], or a system output connector's
    name; default: the system's outputs and every declared connector, else every connected one)."""
    values = {name: dict(bound) for name, bound in system.bindings.items()}
    for full, value in (parameters or {}).items():
        component, variable = _split(system, full, "parameter")
        declared = system.variables[component][variable]
        if declared.causality not in ("parameter", "input"):
            raise SSPError(f"{full} has causality {declared.causality}: only a parameter, or an input's start value, "
                           "can be set")
        if declared.causality == "input" and any((l.target, l.input) == (component, variable) for l in system.links):
            raise SSPError(f"{full} is an input fed by a connection: its value comes from there")
        values[component][variable] = check_declared(declaration(full, declared), value)
    names = list(output) if output is not None else system.connectors or sorted(
        {f"{l.source}.{l.output}" for l in system.links} | {f"{l.target}.{l.input}" for l in system.links})
    outputs = {} if output is not None else dict(system.system_outputs)
    for full in names:
        if full in system.system_outputs:
            outputs[full] = system.system_outputs[full]
            continue
        component, variable = _split(system, full, "output")
        if system.variables[component][variable].type not in ("Real", "Integer"):
            raise SSPError(f"{full} is a {system.variables[component][variable].type}: only Real and Integer "
                           "variables are recorded")
        outputs[full] = (0.0, {(component, variable): 1.0})
    return Plan(str(system.path), dict(system.components), system.links, values, outputs, system.variables)


def _split(system, full, what):
    component, _, variable = str(full).partition(".")
    if component not in system.components:
        raise SSPError(f"{what} {full!r}: {system.path.name} has no component {component!r}; it has "
                       f"{', '.join(system.components)} (names are component.variable)")
    if variable not in system.variables[component]:
        raise SSPError(f"{what} {full!r}: the {component} FMU has no variable {variable!r}")
    return component, variable


def _component(path, folder, element, name, components, variables):
    if not name:
        raise SSPError(f"{path}: a Component has no name")
    if name in components:
        raise SSPError(f"{path}: two components are named {name!r}")
    if element.get("type") not in COMPONENT_TYPES:
        raise SSPError(f"{path}: component {name} is of type {element.get('type')!r}; only FMUs "
                       "(application/x-fmu-sharedlibrary) are supported")
    if element.get("implementation") not in IMPLEMENTATIONS:
        raise SSPError(f"{path}: component {name} asks for implementation={element.get('implementation')!r}; "
                       "the masters run Co-Simulation FMUs ('any' or 'CoSimulation')")
    source = element.get("source")
    fmu = _inside(path, folder, source, f"component {name}") if source else None
    if fmu is None or not fmu.is_file():
        raise SSPError(f"{path}: component {name}: its FMU {source!r} is missing")
    try:
        description, found = model_description(fmu), model_variables(fmu)
    except Exception as error:  # fmpy raises bare Exceptions for a bad modelDescription
        raise SSPError(f"{path}: component {name}: {source} is not a readable FMU: {error}") from None
    if description.fmiVersion != "2.0" or description.coSimulation is None:
        raise SSPError(f"{path}: component {name}: {source} is not an FMI 2.0 Co-Simulation FMU "
                       f"(FMI {description.fmiVersion}{', Model Exchange only' if description.coSimulation is None else ''})")
    components[name], variables[name] = fmu, found


def _inside(path, folder, source, what):
    """The file ``source`` names, relative to the SSP's folder (its archive's, or the .ssd's):
    one outside it (an absolute path, '..', a file:// URI to elsewhere) is refused, since an SSP's
    FMUs are loaded and run."""
    relative = source.removeprefix("file:")
    if relative.startswith("//"):  # file://host/path or file:///path: an absolute location
        relative = "/" + relative.lstrip("/")
    resolved = (folder / relative).resolve()
    if not resolved.is_relative_to(folder.resolve()):
        raise SSPError(f"{path}: {what}: source {source!r} lies outside the SSP's folder ({folder}); an SSP runs "
                       "only the files it holds (put them beside its .ssd)")
    return resolved


def _connectors(path, element, name, variables, units):
    block = _child(element, "Connectors")
    connectors = _children(block, "Connector") if block is not None else []
    for connector in connectors:
        variable = variables.get(connector.get("name"))
        if variable is None:
            raise SSPError(f"{path}: connector {name}.{connector.get('name')} is no variable of its FMU")
        kind = connector.get("kind")
        if kind in ("input", "output", "parameter", "calculatedParameter") and variable.causality != kind:
            raise SSPError(f"{path}: connector {name}.{connector.get('name')} is declared {kind}, but its FMU's "
                           f"variable has causality {variable.causality}")
        typed = next((c for c in connector if _local(c.tag) in REAL_TYPES | INTEGER_TYPES), None)
        unit = typed.get("unit") if typed is not None else None
        if unit and variable.unit and unit != variable.unit and units.get(unit) != units.get(variable.unit):
            # the masters convert between the FMUs' own units; a connector's is the variable's, named
            raise SSPError(f"{path}: connector {name}.{connector.get('name')} declares unit {unit!r}, but its FMU's "
                           f"variable is in {variable.unit!r}: declare {variable.unit!r} (or one defined the same), "
                           "or no unit")
    return connectors


def _parameter_sets(path, folder, binding):
    source = binding.get("source")
    if source:
        file = _inside(path, folder, source, "the parameter values")
        if not file.is_file():
            raise SSPError(f"{path}: the parameter values {source!r} are missing")
        try:
            root = ET.parse(file).getroot()
        except ET.ParseError as error:
            raise SSPError(f"{path}: {source} is not XML: {error}") from None
        return [root] if _local(root.tag) == "ParameterSet" else _children(root, "ParameterSet")
    values = _child(binding, "ParameterValues")
    return _children(values, "ParameterSet") if values is not None else []


def _bindings(path, folder, element, name, variables, units):
    found = {}
    block = _child(element, "ParameterBindings")
    for binding in _children(block, "ParameterBinding") if block is not None else []:
        if _child(binding, "ParameterMapping") is not None:
            raise SSPError(f"{path}: component {name}: a ParameterMapping is not supported; give the values under "
                           "the FMU's own names")
        prefix = binding.get("prefix") or ""
        for parameter_set in _parameter_sets(path, folder, binding):
            local_units = {**units, **connections.units_of(parameter_set, path)}
            parameters = _child(parameter_set, "Parameters")
            for parameter in _children(parameters, "Parameter") if parameters is not None else []:
                label = parameter.get("name", "")
                variable_name = label.removeprefix(prefix) if prefix else label
                variable = variables.get(variable_name)
                if variable is None:
                    raise SSPError(f"{path}: parameter {label!r} of component {name} is no variable of its FMU")
                if variable.causality not in ("parameter", "input"):
                    raise SSPError(f"{path}: parameter {name}.{variable_name} has causality {variable.causality}; only "
                                   "parameters (and inputs' start values) can be bound")
                found[variable_name] = _value(path, f"{name}.{variable_name}", parameter, variable, local_units)
    return found


def _value(path, label, parameter, variable, units):
    typed = next(iter(parameter), None)
    kind = _local(typed.tag) if typed is not None else None
    if kind in REAL_TYPES | INTEGER_TYPES:
        try:
            value = float(typed.get("value"))
        except (TypeError, ValueError):
            raise SSPError(f"{path}: parameter {label} has the value {typed.get('value')!r}, not a number") from None
        if kind in REAL_TYPES and typed.get("unit") and variable.unit and typed.get("unit") != variable.unit:
            factor, offset = connections.conversion(path, label, typed.get("unit"), variable.unit, units)
            value = factor * value + offset
        return check_declared(declaration(label, variable), value)
    raise SSPError(f"{path}: parameter {label} is of type {kind}; Real and Integer values are supported")


def _experiment(root, path):
    """(stop time, step, notes) of the DefaultExperiment: the step from an annotation we know."""
    experiment = _child(root, "DefaultExperiment")
    if experiment is None:
        return None, None, ["the file has no DefaultExperiment"]
    if number(path, "DefaultExperiment", "startTime", experiment.get("startTime", 0.0)) != 0.0:
        raise SSPError(f"DefaultExperiment startTime = {experiment.get('startTime')}: runs start at t = 0")
    stop = experiment.get("stopTime")
    step, notes = None, []
    annotations = _child(experiment, "Annotations")
    for annotation in _children(annotations, "Annotation") if annotations is not None else []:
        if annotation.get("type") in STEP_ANNOTATIONS:
            size = next(iter(annotation), None)
            step = number(path, "the step annotation", "size", size.get("size")) if size is not None and size.get(
                "size") else None
        else:
            notes.append(f"annotation {annotation.get('type')!r} ignored")
    if step is not None and not (math.isfinite(step) and step > 0):
        raise SSPError(f"{path}: the step annotation's size = {step:g} must be a step > 0 s")
    stop_time = number(path, "DefaultExperiment", "stopTime", stop) if stop is not None else None
    if stop_time is not None and not (math.isfinite(stop_time) and stop_time > 0):
        raise SSPError(f"DefaultExperiment stopTime = {stop}: must be a time > 0 s")
    return stop_time, step, notes
