"""SSP 1.0 export of a co-simulated system: SystemStructure.ssd (components with their
connectors and parameter values, connections with units, the force links' sign as a linear
transformation, the default experiment) and the component FMUs under resources/.

Every component's parameter values are in a set of the same name (``PARAMETER_SET``): an
importer that applies one named set to the whole system applies all of them. Importers that
apply none by default (fmpy's ``simulate_ssp``, Ecos without ``parameter_set``) run each FMU at
its defaults: so each component has its own copy of its FMU whose defaults are the set's values
(its modelDescription.xml's start values, and resources/start_values, which our FMUs' runtime
reads at fmi2Instantiate), and every engine runs the export at its parameters."""

import io
import os
import re
import zipfile
from dataclasses import replace
from decimal import Decimal
from pathlib import Path
from xml.sax.saxutils import quoteattr

from ...support.archives import ZIP_DATE
from ...support.files import write_whole
from ...fmu.description import BASE_UNITS
from ...parameters import check, check_run
from ..plan import plan

NAMESPACES = ('xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
              'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
              'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"')


PARAMETER_SET = "parameters"
# OMSimulator's own annotation (its schema/oms.xsd, whose steps are xs:decimal: no exponent): a
# weakly coupled system under its fixed-step master, "oms-ma", which holds the inputs over a step
OMS_NAMESPACE = ' xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"'
OMS_MASTER = """    <ssd:Annotations>
      <ssc:Annotation type="org.openmodelica">
        <oms:Annotations>
          <oms:SimulationInformation>
            <oms:FixedStepMaster description="oms-ma" stepSize="{step}" relativeTolerance="0.0001"/>
          </oms:SimulationInformation>
        </oms:Annotations>
      </ssc:Annotation>
    </ssd:Annotations>"""


SIGNS = ("transformations", "outputs")


def export_ssp(system, path, parameters=None, stop_time=5.0, step=1e-4, signs="transformations"):
    """Write ``system`` (with ``parameters``) as an SSP archive at ``path``, with a default
    experiment from 0 to ``stop_time`` (and, as an annotation, the fixed ``step`` the Jacobi
    master needs there); return the path. ``signs``: how the force links' sign (flows sum to
    zero) is carried: "transformations", a ``ssc:LinearTransformation`` factor -1 on each; or
    "outputs", each force link starting at the FMU's ``<flange>.reaction`` output (minus its
    force) with no transformation and no annotation, for importers that ignore both."""
    if signs not in SIGNS:
        raise ValueError(f"signs = {signs!r} is not one of {', '.join(SIGNS)}")
    if not isinstance(path, (str, os.PathLike)):
        raise ValueError(f"path = {path!r} must be the path of the .ssp to write")
    stop_time, _, step = check_run(stop_time, None, step)
    the_plan = plan(system, check(system, parameters))
    if signs == "outputs":
        the_plan.links = [_reaction(link, the_plan.variables) for link in the_plan.links]
    units = set()
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssd:SystemStructureDescription {NAMESPACES}{OMS_NAMESPACE if signs == "outputs" else ""} '
             f'version="1.0" name="{system}">',
             f'  <ssd:System name="{system}">', "    <ssd:Elements>"]
    for child, fmu in the_plan.components.items():
        variables = the_plan.variables[child]
        coupled = {l.input for l in the_plan.links if l.target == child} | {l.output for l in the_plan.links if l.source == child}
        lines += [f'      <ssd:Component name="{child}" type="application/x-fmu-sharedlibrary" '
                  f'source="resources/{child}/{fmu.name}">', "        <ssd:Connectors>"]
        for name in sorted(coupled):
            variable = variables[name]
            units.add(variable.unit)
            lines.append(f'          <ssd:Connector name="{name}" kind="{variable.causality}"><ssc:Real unit="{variable.unit}"/>'
                         "</ssd:Connector>")
        lines += ["        </ssd:Connectors>", "        <ssd:ParameterBindings>", "          <ssd:ParameterBinding>",
                  "            <ssd:ParameterValues>", f'              <ssv:ParameterSet version="1.0" name="{PARAMETER_SET}">',
                  "                <ssv:Parameters>"]
        for name, value in the_plan.parameters[child].items():
            kind = variables[name].type
            lines.append(f"                  <ssv:Parameter name={quoteattr(name)}><ssv:{kind} "
                         f"value=\"{_text(value, kind)}\"/></ssv:Parameter>")
        lines += ["                </ssv:Parameters>", "              </ssv:ParameterSet>", "            </ssd:ParameterValues>",
                  "          </ssd:ParameterBinding>", "        </ssd:ParameterBindings>", "      </ssd:Component>"]
    lines += ["    </ssd:Elements>", "    <ssd:Connections>"]
    for link in the_plan.links:
        ends = (f'startElement="{link.source}" startConnector="{link.output}" '
                f'endElement="{link.target}" endConnector="{link.input}"')
        if link.sign == 1.0:
            lines.append(f"      <ssd:Connection {ends}/>")
        else:  # flows sum to zero across the connection
            lines += [f"      <ssd:Connection {ends}>",
                      f'        <ssc:LinearTransformation factor="{link.sign!r}" offset="0.0"/>', "      </ssd:Connection>"]
    lines += ["    </ssd:Connections>"]
    if signs == "outputs":  # for strict importers: OMSimulator decides a system's type only from its annotation
        lines += OMS_MASTER.format(step=format(Decimal(repr(step)), "f")).splitlines()
    lines += ["  </ssd:System>", "  <ssd:Units>"]
    for unit in sorted(u for u in units if u):
        base = " ".join(f'{k}="{v:.17g}"' if k == "factor" else f'{k}="{v}"' for k, v in BASE_UNITS.get(unit, {}).items())
        lines.append(f'    <ssc:Unit name="{unit}"><ssc:BaseUnit {base}/></ssc:Unit>')
    lines += ["  </ssd:Units>"]
    if signs == "outputs":
        lines += [f'  <ssd:DefaultExperiment startTime="0.0" stopTime="{stop_time!r}"/>']
    else:
        lines += [f'  <ssd:DefaultExperiment startTime="0.0" stopTime="{stop_time!r}">', "    <ssd:Annotations>",
                  f'      <ssc:Annotation type="org.pvard-cosim.step"><step size="{step!r}" unit="s"/></ssc:Annotation>',
                  "    </ssd:Annotations>", "  </ssd:DefaultExperiment>"]
    lines += ["</ssd:SystemStructureDescription>", ""]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    def write(temporary):
        with zipfile.ZipFile(temporary, "w") as archive:
            archive.writestr(_entry("SystemStructure.ssd"), "\n".join(lines))
            for child, fmu in the_plan.components.items():
                archive.writestr(_entry(f"resources/{child}/{fmu.name}"),
                                 with_defaults(fmu, the_plan.parameters[child], the_plan.variables[child]))

    write_whole(path, write)
    return path


def with_defaults(fmu, values, variables):
    """The bytes of a copy of ``fmu`` whose parameters default to ``values``: the start values
    of its modelDescription.xml, and resources/start_values for the runtime to read."""
    text = "".join(f"{name} {_text(value, variables[name].type)}\n" for name, value in values.items())
    with zipfile.ZipFile(fmu) as original:
        description = original.read("modelDescription.xml").decode("utf-8")
        for name, value in values.items():
            description = _start(description, name, _text(value, variables[name].type))
        copy = io.BytesIO()
        with zipfile.ZipFile(copy, "w") as archive:
            for info in original.infolist():
                data = description.encode("utf-8") if info.filename == "modelDescription.xml" else original.read(info)
                if info.filename != "resources/start_values":
                    archive.writestr(info, data)
            archive.writestr(_entry("resources/start_values"), text)
    return copy.getvalue()


def _start(description, name, text):
    """``description`` with the start value of the variable ``name`` replaced by ``text``."""
    variable = re.compile(r'(<ScalarVariable\s[^>]*name="' + re.escape(name) + r'"[^>]*>\s*<\w+\s[^>]*?start=")[^"]*(")')
    changed, count = variable.subn(lambda m: m.group(1) + text + m.group(2), description, count=1)
    if count != 1:
        raise ValueError(f"modelDescription.xml has no start value of {name} to set")
    return changed


def _text(value, kind):
    return str(int(round(value))) if kind == "Integer" else repr(float(value))


def _reaction(link, variables):
    """A force link (sign -1) as one from the source FMU's reaction output (sign +1)."""
    if link.sign == 1.0:
        return link
    reaction = link.output.removesuffix(".f") + ".reaction"
    if reaction not in variables[link.source]:
        raise ValueError(f"{link.source}'s FMU has no output {reaction}: rebuild the FMUs (pvard-cosim build)")
    return replace(link, output=reaction, sign=1.0)


def _entry(name):
    """A deflated entry that unpacks readable by all (a bare ZipInfo is stored, mode 0600)."""
    info = zipfile.ZipInfo(name, ZIP_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    return info
