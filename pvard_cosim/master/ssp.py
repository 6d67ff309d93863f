"""SSP 1.0 export of a co-simulated system: SystemStructure.ssd (components with their
connectors and parameter values, connections with units, the force links' sign as a linear
transformation) and the component FMUs under resources/."""

import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from ..fmu.build import ZIP_DATE
from ..fmu.description import BASE_UNITS
from .coupling import plan

NAMESPACES = ('xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
              'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
              'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"')


def export_ssp(system, path, parameters=None):
    """Write ``system`` (with ``parameters``) as an SSP archive at ``path``; return the path."""
    the_plan = plan(system, parameters)
    units = set()
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<ssd:SystemStructureDescription {NAMESPACES} version="1.0" name="{system}">',
             f'  <ssd:System name="{system}">', "    <ssd:Elements>"]
    for child, fmu in the_plan.components.items():
        variables = the_plan.variables[child]
        coupled = {l.input for l in the_plan.links if l.target == child} | {l.output for l in the_plan.links if l.source == child}
        lines += [f'      <ssd:Component name="{child}" type="application/x-fmu-sharedlibrary" '
                  f'source="resources/{fmu.name}">', "        <ssd:Connectors>"]
        for name in sorted(coupled):
            variable = variables[name]
            units.add(variable.unit)
            lines.append(f'          <ssd:Connector name="{name}" kind="{variable.causality}"><ssc:Real unit="{variable.unit}"/>'
                         "</ssd:Connector>")
        lines += ["        </ssd:Connectors>", "        <ssd:ParameterBindings>", "          <ssd:ParameterBinding>",
                  "            <ssd:ParameterValues>", f'              <ssv:ParameterSet version="1.0" name="{child}">',
                  "                <ssv:Parameters>"]
        for name, value in the_plan.parameters[child].items():
            kind = variables[name].type
            text = str(int(round(value))) if kind == "Integer" else repr(float(value))
            lines.append(f"                  <ssv:Parameter name={quoteattr(name)}><ssv:{kind} value=\"{text}\"/></ssv:Parameter>")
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
    lines += ["    </ssd:Connections>", "  </ssd:System>", "  <ssd:Units>"]
    for unit in sorted(u for u in units if u):
        base = " ".join(f'{k}="{v:.17g}"' if k == "factor" else f'{k}="{v}"' for k, v in BASE_UNITS.get(unit, {}).items())
        lines.append(f'    <ssc:Unit name="{unit}"><ssc:BaseUnit {base}/></ssc:Unit>')
    lines += ["  </ssd:Units>", '  <ssd:DefaultExperiment startTime="0.0"/>', "</ssd:SystemStructureDescription>", ""]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(zipfile.ZipInfo("SystemStructure.ssd", ZIP_DATE), "\n".join(lines))
        for fmu in sorted(set(the_plan.components.values())):
            archive.writestr(zipfile.ZipInfo(f"resources/{fmu.name}", ZIP_DATE), fmu.read_bytes())
    return path
