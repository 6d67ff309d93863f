"""Tests of pvard_cosim.master.ssp: SSP files other tools wrote, run in our masters, and their refusals."""

# SSP files we did not write run in our masters: the layouts other tools write (SSP 2.0 as
# OMSimulator v3 writes it, with ssc:Real; every connector declared with units, a parameter set
# in an .ssv with its own unit definitions, implementation="any", no step annotation), FMUs from
# another toolchain (PythonFMU), and the refusals of what the masters cannot run as written.

import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from pvard_cosim import cosimulate, sweep
from pvard_cosim.cli import main
from pvard_cosim.master import SSPError
from pvard_cosim.master.instances import FMUError
from pvard_cosim.master.plan import plan
from fmu_helpers import Instance

pythonfmu = pytest.importorskip("pythonfmu.builder")

DATA = Path(__file__).parent / "data" / "pythonfmu"
HEAD = ('<?xml version="1.0" encoding="UTF-8"?>\n'
        '<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
        'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" name="{name}" version="2.0" '
        'generationTool="a tool of someone else\'s">\n  <ssd:System name="{name}">\n    <ssd:Elements>\n')


@pytest.fixture(scope="module")
def python_fmus(tmp_path_factory):
    """Gain, Add, TwoLobeRock and FailingRock built by PythonFMU."""
    out = tmp_path_factory.mktemp("pythonfmu")
    return {name: pythonfmu.FmuBuilder.build_FMU(DATA / f"{name}.py", dest=out) for name in ("Gain", "Add", "TwoLobeRock",
                                                                                         "FailingRock")}


def archive(folder, ssd, resources, extra=()):
    """An .ssp in ``folder``: SystemStructure.ssd and the FMUs under resources/ (and ``extra`` files)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "system.ssp"
    with zipfile.ZipFile(path, "w") as ssp:
        ssp.writestr("SystemStructure.ssd", ssd)
        for name, fmu in resources.items():
            ssp.write(fmu, f"resources/{name}")
        for name, text in extra:
            ssp.writestr(name, text)
    return path


def component(name, source, connectors, binding=""):
    lines = [f'      <ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" source="resources/{source}" '
             'implementation="any">', "        <ssd:Connectors>"]
    for connector, kind, unit in connectors:
        typed = f'<ssc:Real unit="{unit}"/>' if unit else "<ssc:Real/>"
        lines.append(f'          <ssd:Connector name="{connector}" kind="{kind}">{typed}</ssd:Connector>')
    lines.append("        </ssd:Connectors>")
    if binding:
        lines.append(binding)
    lines.append("      </ssd:Component>")
    return "\n".join(lines) + "\n"


def connection(start, start_connector, end, end_connector, factor=None, offset=None):
    ends = (f'startElement="{start}" startConnector="{start_connector}" endElement="{end}" '
            f'endConnector="{end_connector}"')
    if factor is None:
        return f"      <ssd:Connection {ends}/>\n"
    return (f"      <ssd:Connection {ends}>\n        <ssc:LinearTransformation factor=\"{factor}\" "
            f"offset=\"{offset or 0.0}\"/>\n      </ssd:Connection>\n")


def system(name, components, connections, tail=""):
    return (HEAD.format(name=name) + "".join(components) + "    </ssd:Elements>\n    <ssd:Connections>\n"
            + "".join(connections) + "    </ssd:Connections>\n  </ssd:System>\n" + tail
            + '  <ssd:DefaultExperiment startTime="0.0" stopTime="0.2"/>\n</ssd:SystemStructureDescription>\n')


GAIN = [("u", "input", ""), ("y", "output", ""), ("k", "parameter", "1")]
ADD = [("u1", "input", ""), ("u2", "input", ""), ("y", "output", ""), ("k1", "parameter", ""), ("k2", "parameter", "")]


def test_a_linear_transformation_with_an_offset_between_fmus_of_another_toolchain(python_fmus, tmp_path):
    # OMSimulator v3's LinearTransformation test, in its layout: Gain.y -> Add.u1 through 2 y + 3
    ssd = system("default", [component("Add1", "Add.fmu", ADD), component("Gain1", "Gain.fmu", GAIN)],
                 [connection("Gain1", "y", "Add1", "u1", 2.0, 3.0)])
    path = archive(tmp_path, ssd, {"Add.fmu": python_fmus["Add"], "Gain.fmu": python_fmus["Gain"]})
    result = cosimulate(path, master="jacobi", parameters={"Gain1.u": 1.5, "Gain1.k": 2.0, "Add1.k1": 10.0},
                        output=["Add1.y", "Gain1.y"])
    assert result["time"].iloc[-1] == pytest.approx(0.2)  # the file's stopTime
    np.testing.assert_allclose(result["Gain1.y"], 2.0 * 1.5)
    np.testing.assert_allclose(result["Add1.y"].iloc[1:], 10.0 * (2.0 * 3.0 + 3.0))  # k2 u2 = 0: u2 unconnected
    assert "no connection pairs a velocity with a force: the energy check is skipped" in result.attrs["notes"]


def test_the_drill_string_as_another_tool_writes_it_runs_as_our_system_does(tmp_path):
    # every connector declared with its unit, the force links' sign as a LinearTransformation,
    # the parameters in an .ssv with their own units (the rock's amplitude in mm, its speed in Hz)
    reference = plan("CompliantSDS", {"amplitude": 1.2e-3, "rpm": 300.0})
    interfaces = {child: [(name, v.causality, v.unit) for name, v in reference.variables[child].items()
                          if v.causality in ("input", "output")] for child in reference.components}
    ssv_lines = ['<?xml version="1.0" encoding="UTF-8"?>',
                 '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
                 'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="2.0" name="rock">',
                 "  <ssv:Parameters>",
                 '    <ssv:Parameter name="amplitude"><ssv:Float64 value="1.2" unit="mm"/></ssv:Parameter>',
                 '    <ssv:Parameter name="rpm"><ssv:Float64 value="5" unit="Hz"/></ssv:Parameter>',
                 "  </ssv:Parameters>", "  <ssv:Units>",
                 '    <ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit>',
                 '    <ssc:Unit name="Hz"><ssc:BaseUnit s="-1"/></ssc:Unit>', "  </ssv:Units>", "</ssv:ParameterSet>"]
    components = []
    for child, fmu in reference.components.items():
        values = {n: v for n, v in reference.parameters[child].items() if not (child == "rock" and n in ("amplitude", "rpm"))}
        inline = "".join(f'<ssv:Parameter name="{n}"><ssv:Real value="{v!r}"/></ssv:Parameter>' for n, v in values.items())
        binding = ('        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues><ssv:ParameterSet '
                   f'version="2.0" name="{child}"><ssv:Parameters>{inline}</ssv:Parameters></ssv:ParameterSet>'
                   "</ssd:ParameterValues></ssd:ParameterBinding>"
                   + ('<ssd:ParameterBinding source="rock.ssv"/>' if child == "rock" else "") + "</ssd:ParameterBindings>")
        components.append(component(child, fmu.name, interfaces[child], binding))
    connections = [connection(l.source, l.output, l.target, l.input, *((-1.0, 0.0) if l.sign < 0 else ()))
                   for l in reference.links]
    ssd = system("drill string", components, connections).replace('stopTime="0.2"', 'stopTime="1.0"')
    path = archive(tmp_path, ssd, {fmu.name: fmu for fmu in reference.components.values()},
                   [("rock.ssv", "\n".join(ssv_lines))])
    theirs = cosimulate(path, output=["top.s", "pvard.delta", "drill.F_bit"])
    ours = cosimulate("CompliantSDS", stop_time=1.0, parameters={"amplitude": 1.2e-3, "rpm": 300.0})
    np.testing.assert_array_equal(theirs["top.s"], ours["x_top"])
    np.testing.assert_array_equal(theirs["pvard.delta"], ours["delta_stack"])
    np.testing.assert_array_equal(theirs["energy_residual"], ours["energy_residual"])  # the bonds were recognised
    assert theirs.attrs["notes"] == []


def test_a_users_two_lobe_rock_from_another_toolchain_in_place_of_ours(python_fmus):
    rock = (python_fmus["TwoLobeRock"], {"flange.v": "surface.v", "flange.f": "surface.f"})
    setting = {"lobes": 2, "ramp": 0.0, "rpm": 150.0, "amplitude": 0.5e-3}
    with pytest.raises(RuntimeError, match="cannot get and set its state.*master='jacobi'"):
        cosimulate("CompliantSDS", stop_time=0.1, parameters=setting, replace={"rock": rock})
    ours = cosimulate("CompliantSDS", stop_time=1.0, parameters=setting, master="jacobi", step=1e-4)
    with pytest.warns(UserWarning, match="TwoLobeRock.fmu has no parameter ramp, lobes"):
        theirs = cosimulate("CompliantSDS", stop_time=1.0, parameters=setting, master="jacobi", step=1e-4,
                            replace={"rock": rock})
    # the same motion, sampled at the same instants: the responses agree to rounding
    assert np.max(np.abs(theirs["x_top"] - ours["x_top"])) < 1e-9 * np.max(np.abs(ours["x_top"]))
    # and the same energy books: their rock is the source as ours is (its FMU declares no
    # dependencies, which read alone would make it depend on its force input)
    for column in ("energy_source", "energy_exchanged", "energy_residual"):
        np.testing.assert_allclose(theirs[column], ours[column], rtol=1e-9, atol=1e-12, err_msg=column)
    assert ours["energy_source"].iloc[-1] > 0


def test_a_replacing_fmu_that_fails_is_named_with_what_its_log_said_before_its_last_word(python_fmus):
    with pytest.raises(FMUError) as failed:
        cosimulate("CompliantSDS", stop_time=0.2, master="jacobi", replace={"rock": python_fmus["FailingRock"]})
    assert str(failed.value) == ("rock (FailingRock): fmi2DoStep failed at t = 0.051 s: Value reference 0 is not valid"
                                 " | the step is abandoned")


def test_a_replacement_that_lacks_the_interface_is_refused_naming_what_is_missing(python_fmus):
    with pytest.raises(ValueError, match=r"TwoLobeRock.fmu has no variable 'flange.v', which the connection "
                                         r"rock.flange.v -> drill.flange_b.v needs"):
        cosimulate("CompliantSDS", stop_time=0.1, replace={"rock": python_fmus["TwoLobeRock"]})
    with pytest.raises(ValueError, match=r"TwoLobeRock.fmu's surface.f has causality input; the connection "
                                         r"rock.flange.v -> drill.flange_b.v needs output"):
        cosimulate("CompliantSDS", stop_time=0.1,
                   replace={"rock": (python_fmus["TwoLobeRock"], {"flange.v": "surface.f", "flange.f": "surface.v"})})
    with pytest.raises(ValueError, match="CompliantSDS has no component 'bit'"):
        cosimulate("CompliantSDS", stop_time=0.1, replace={"bit": python_fmus["TwoLobeRock"]})


@pytest.mark.parametrize("edit, message", [
    (lambda s: s.replace('endConnector="u1"', 'endConnector="u9"'), r"the Add1 FMU has no variable 'u9'"),
    (lambda s: s.replace('source="resources/Gain.fmu"', 'source="resources/Missing.fmu"'),
     r"component Gain1: its FMU 'resources/Missing.fmu' is missing"),
    (lambda s: s.replace('startConnector="y" endElement="Add1" endConnector="u1"',
                         'startConnector="u" endElement="Add1" endConnector="u1"'),
     r"Gain1.u -> Add1.u1 goes from causality input to input; a connection runs from an output to an input"),
    (lambda s: s.replace('<ssd:Connector name="k" kind="parameter">', '<ssd:Connector name="k" kind="output">'),
     r"connector Gain1.k is declared output, but its FMU's variable has causality parameter"),
    (lambda s: s.replace('implementation="any"', 'implementation="ModelExchange"', 1),
     r"asks for implementation='ModelExchange'"),
    (lambda s: s.replace("    </ssd:Connections>", connection("Add1", "y", "Gain1", "u") + "    </ssd:Connections>"),
     r"algebraic loop .*Gain1.y -> Add1.u1 -> Add1.y -> Gain1.u -> Gain1.y|algebraic loop .*no feedthrough information"),
    (lambda s: s.replace("    <ssd:Elements>\n", '    <ssd:Elements>\n      <ssd:System name="SuT"/>\n'),
     r"the subsystem 'SuT' is nested"),
])
def test_what_the_masters_cannot_run_as_written_is_refused_before_any_fmu_runs(python_fmus, tmp_path, edit, message):
    ssd = system("default", [component("Add1", "Add.fmu", ADD), component("Gain1", "Gain.fmu", GAIN)],
                 [connection("Gain1", "y", "Add1", "u1", 2.0, 3.0)])
    path = archive(tmp_path, edit(ssd), {"Add.fmu": python_fmus["Add"], "Gain.fmu": python_fmus["Gain"]})
    with pytest.raises(SSPError, match=message):
        cosimulate(path, master="jacobi")


def test_the_command_line_runs_an_ssd_beside_its_fmus(python_fmus, tmp_path, capsys):
    for name in ("Add", "Gain"):
        (tmp_path / "resources").mkdir(exist_ok=True)
        shutil.copy(python_fmus[name], tmp_path / "resources" / f"{name}.fmu")
    ssd = system("default", [component("Add1", "Add.fmu", ADD), component("Gain1", "Gain.fmu", GAIN)],
                 [connection("Gain1", "y", "Add1", "u1", 2.0, 3.0)])
    (tmp_path / "SystemStructure.ssd").write_text(ssd)
    out = tmp_path / "run.csv"
    assert main(["simulate", str(tmp_path / "SystemStructure.ssd"), "--master", "jacobi", "--set", "Gain1.u=1",
                 "--output", "Add1.y", "--out", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "time,Add1.y" and float(lines[-1].split(",")[1]) == pytest.approx(2.0 * 1.0 + 3.0)
    assert main(["simulate", str(tmp_path / "SystemStructure.ssd"), "--set", "Gain1.y=1"]) == 2
    assert "Gain1.y has causality output" in capsys.readouterr().err


def test_a_sweep_with_a_users_rock_finds_the_amplitude_ours_does(python_fmus, tmp_path, capsys):
    rock = (str(python_fmus["TwoLobeRock"]), {"flange.v": "surface.v", "flange.f": "surface.f"})
    grid, base = {"rpm": [150.0]}, {"lobes": 2, "amplitude": 0.5e-3}
    options = dict(base=base, master="jacobi", step=5e-5, progress=False, bistable=False)  # within the energy tolerance
    theirs = sweep.run("CompliantSDS", grid, replace={"rock": rock}, **options)  # in worker processes
    ours = sweep.run("CompliantSDS", grid, **options)
    assert theirs["converged"].all() and not theirs["error"].iloc[0]
    assert theirs["x_top_amplitude"].iloc[0] == pytest.approx(ours["x_top_amplitude"].iloc[0], rel=1e-9)
    with pytest.raises(ValueError, match="bistable=False"):
        sweep.run("CompliantSDS", grid, replace={"rock": rock}, base=base)
    with pytest.raises(ValueError, match="has no variable 'flange.v'"):
        sweep.run("CompliantSDS", grid, replace={"rock": rock[0]}, **options)


def test_the_command_line_replaces_a_component(python_fmus, tmp_path):
    out = tmp_path / "run.csv"
    rock = f"rock={python_fmus['TwoLobeRock']}:flange.v=surface.v,flange.f=surface.f"
    with pytest.warns(UserWarning, match="no parameter ramp, lobes"):
        assert main(["simulate", "CompliantSDS", "--stop-time", "0.2", "--master", "jacobi", "--step", "1e-4",
                     "--replace", rock, "--set", "lobes=2", "--set", "ramp=0", "--out", str(out)]) == 0
    ours = cosimulate("CompliantSDS", stop_time=0.2, master="jacobi", step=1e-4, parameters={"lobes": 2, "ramp": 0.0})
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    assert np.max(np.abs(rows[:, 1] - ours["x_top"].to_numpy())) < 1e-9 * np.max(np.abs(ours["x_top"]))


EXPORTED = {"I": 20, "J": 2, "plates": 4}  # not the FMUs' library defaults (plates = 0, J = 1)


def test_fmpys_own_ssp_simulator_runs_the_export_at_its_parameters_with_its_own_defaults(tmp_path):
    # fmpy's simulate_ssp applies no parameter set unless its caller passes one, and ignores
    # LinearTransformation: the default export's forces come out with the wrong sign and the stack
    # blows up; the variant's reaction outputs need no transformation, and its FMUs' defaults are
    # the export's parameters, so fmpy's own defaults run it at them
    from fmpy.ssp.simulation import simulate_ssp

    from pvard_cosim.master import export_ssp

    stop = 3.0
    for signs in ("transformations", "outputs"):
        path = export_ssp("CompliantSDS", tmp_path / f"{signs}.ssp", EXPORTED, stop_time=stop, signs=signs)
        if signs == "transformations":
            with pytest.raises(Exception, match="fmi2GetReal failed"):  # "flange_a.f is not finite"
                simulate_ssp(str(path), stop_time=stop, step_size=1e-4)
            continue
        step = oms_step(path)  # the step the variant gives strict importers
        theirs = simulate_ssp(str(path), stop_time=stop, step_size=step)
        ours = cosimulate(path, master="jacobi", step=step)
        assert ours.attrs["notes"] == [] and "energy_residual" in ours  # the reaction outputs still form bonds
        last = 60.0 / 300.0  # the last revolution at the default 300 rpm
        swing = lambda values, times: np.ptp(values[times >= stop - last - 1e-9])
        ratio = swing(theirs["drill.flange_b.reaction"], theirs["time"]) / swing(
            ours["drill.flange_b.reaction"].to_numpy(), ours["time"].to_numpy())
        # fmpy starts every input at 0 (not at the static loads): that transient decays as
        # exp(-zeta / 3 * w_n * t) = exp(-0.05 * 31 rad/s * 3 s), about 1 % of it by the last revolution
        assert ratio == pytest.approx(1.0, abs=1e-2)
        # and our answer (the default master at its own step): a held-input master at that step within 1 %
        answer = cosimulate(path)
        assert swing(theirs["drill.flange_b.reaction"], theirs["time"]) / swing(
            answer["drill.flange_b.reaction"].to_numpy(), answer["time"].to_numpy()) == pytest.approx(1.0, abs=1e-2)
        # the weight it carries is the export's: the top drive and 4 plates (4.2.1), not the bare one
        weight = -theirs["pvard.flange_a.reaction"][theirs["time"] >= stop - last - 1e-9].mean()
        assert weight == pytest.approx(plan("CompliantSDS", EXPORTED).parameters["pvard"]["static_load"], rel=1e-2)
        assert weight > 1.5 * plan("CompliantSDS").parameters["pvard"]["static_load"]


def oms_step(path):
    """The step of the OMSimulator fixed-step master the strict variant declares, its annotation
    checked against OMSimulator's published schema (schema/oms.xsd) and the SSD against SSP 1.0's."""
    from fmpy.ssp.ssd import read_ssd  # validates the SSD against the SSP 1.0 schema
    from lxml import etree

    read_ssd(str(path))
    with zipfile.ZipFile(path) as archive:
        ssd = etree.fromstring(archive.read("SystemStructure.ssd"))
    oms = "{https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd}"
    system = ssd.find("{http://ssp-standard.org/SSP1/SystemStructureDescription}System")
    information = system.find(f".//{oms}SimulationInformation")
    etree.XMLSchema(etree.parse(str(Path(__file__).parent / "data" / "omsimulator" / "oms.xsd"))).assertValid(
        etree.ElementTree(information))
    master = information.find(f"{oms}FixedStepMaster")
    assert master.get("description") == "oms-ma"  # OMSimulator's weakly coupled, fixed-step master
    return float(master.get("stepSize"))


def test_the_strict_variant_carries_omsimulators_master_and_the_default_variant_does_not(tmp_path):
    from pvard_cosim.master import export_ssp

    strict = export_ssp("CompliantSDS", tmp_path / "strict.ssp", stop_time=2.0, step=2e-4, signs="outputs")
    assert oms_step(strict) == 2e-4
    with zipfile.ZipFile(strict) as archive:
        text = archive.read("SystemStructure.ssd").decode()
    assert 'stepSize="0.0002"' in text and '<ssd:DefaultExperiment startTime="0.0" stopTime="2.0"/>' in text
    assert cosimulate(strict, stop_time=0.05).attrs["notes"] == []  # our reader takes it too
    with zipfile.ZipFile(export_ssp("CompliantSDS", tmp_path / "default.ssp")) as archive:
        assert b"org.openmodelica" not in archive.read("SystemStructure.ssd")


def test_an_exported_component_defaults_to_the_export_in_any_importer_and_refuses_a_bad_start_file(tmp_path):
    from pvard_cosim.master import export_ssp

    path = export_ssp("CompliantSDS", tmp_path / "x.ssp", EXPORTED)
    with zipfile.ZipFile(path) as archive:
        archive.extract("resources/pvard/PVARDTool.fmu", tmp_path)
    fmu = tmp_path / "resources" / "pvard" / "PVARDTool.fmu"
    start = {v.name: v.start for v in read_model_description(str(fmu)).modelVariables}
    wanted = plan("CompliantSDS", EXPORTED).parameters["pvard"]
    assert int(start["J"]) == 2 and float(start["static_load"]) == pytest.approx(wanted["static_load"])
    # the binary, nothing set: what it reads is the export's
    pvard = Instance("PVARDTool", "CoSimulation", tmp_path / "unpacked", path=fmu)
    pvard.initialize()
    assert pvard.get("static_load", "J") == [wanted["static_load"], 2]
    pvard.fmu.freeInstance()
    start_values = Path(pvard.unzipped) / "resources" / "start_values"
    for line, said in [("J 2.5", "J is an Integer; 2.5 is not one"), ("nonsense 1", "nonsense is not a parameter"),
                       ("J", 'not "<parameter> <number>"'), ("J 2 3", 'not "<parameter> <number>"'),
                       ("J " + "9" * 600, "longer than 510 characters")]:
        start_values.write_text(line + "\n")
        with pytest.raises(RuntimeError, match=f"Failed to instantiate PVARDTool: fmi2Instantiate: .*start_values, "
                                                f"line 1: {re.escape(said)}"):
            Instance("PVARDTool", "CoSimulation", None, path=fmu, unzipped=pvard.unzipped)


def test_a_system_output_connector_is_recorded_under_its_name_and_a_system_input_is_refused(python_fmus, tmp_path):
    ssd = system("default", [component("Add1", "Add.fmu", ADD), component("Gain1", "Gain.fmu", GAIN)],
                 [connection("Gain1", "y", "Add1", "u1", 2.0, 3.0),
                  '      <ssd:Connection startElement="Add1" startConnector="y" endConnector="total">\n'
                  '        <ssc:LinearTransformation factor="0.5" offset="1.0"/>\n      </ssd:Connection>\n'])
    path = archive(tmp_path, ssd, {"Add.fmu": python_fmus["Add"], "Gain.fmu": python_fmus["Gain"]})
    result = cosimulate(path, master="jacobi", parameters={"Gain1.u": 1.0})
    np.testing.assert_allclose(result["total"].iloc[1:], 0.5 * (2.0 * 1.0 + 3.0) + 1.0)
    fed = ssd.replace('startElement="Gain1" startConnector="y"', 'startConnector="drive"')
    with pytest.raises(SSPError, match="starts at the system's input 'drive', which nothing outside feeds"):
        cosimulate(archive(tmp_path / "b", fed, {"Add.fmu": python_fmus["Add"], "Gain.fmu": python_fmus["Gain"]}))


# --- an SSP runs only what it holds, and unpacks within bounds --------------------------------

def test_an_ssp_that_unpacks_to_more_than_allowed_is_refused_before_unpacking(python_fmus, tmp_path, monkeypatch):
    ssd = system("default", [component("Gain1", "Gain.fmu", GAIN)], [])
    padding = [(f"padding{k}.bin", b"\0" * 2 * 2**20) for k in (1, 2)]  # 2 x 2 MiB of zeros: 4 kB zipped
    path = archive(tmp_path, ssd, {"Gain.fmu": python_fmus["Gain"]}, extra=padding)
    monkeypatch.setenv("PVARD_MAX_UNPACKED", str(2**20))  # 1 MiB, for the test: the default is 512 MiB
    with pytest.raises(SSPError, match=r"entry 'padding1.bin' unpacks to 2 MiB, more than the 1 MiB PVARD_MAX_UNPACKED allows"):
        cosimulate(path, master="jacobi")
    monkeypatch.setenv("PVARD_MAX_UNPACKED", str(3 * 2**20))  # each entry passes; together they do not
    with pytest.raises(SSPError, match=r"unpacks to [45] MiB, more than the 3 MiB allowed \(PVARD_MAX_UNPACKED"):
        cosimulate(path, master="jacobi")


@pytest.mark.parametrize("source", ["../elsewhere/Gain.fmu", "file:///{root}/elsewhere/Gain.fmu", "{root}/elsewhere/Gain.fmu"])
def test_a_component_whose_fmu_lies_outside_the_ssps_folder_is_refused(python_fmus, tmp_path, source):
    # an SSP's FMUs are loaded and run: one it points at elsewhere on the disk is not
    (tmp_path / "elsewhere").mkdir()
    shutil.copy(python_fmus["Gain"], tmp_path / "elsewhere" / "Gain.fmu")
    (tmp_path / "ssp").mkdir()
    named = source.format(root=str(tmp_path).lstrip("/") if source.startswith("file") else tmp_path)
    ssd = tmp_path / "ssp" / "SystemStructure.ssd"
    ssd.write_text(system("default", [component("Gain1", "Gain.fmu", GAIN).replace('"resources/Gain.fmu"',
                                                                                     f'"{named}"')], []))
    with pytest.raises(SSPError, match=r"component Gain1: source .* lies outside the SSP's folder"):
        cosimulate(ssd, master="jacobi")


@pytest.mark.parametrize("edit, message", [
    (lambda ssd: ssd.replace('factor="2.0"', 'factor="abc"'),
     r"Gain1.y -> Add1.u1's LinearTransformation factor = 'abc' is not a number"),
    (lambda ssd: ssd.replace('startTime="0.0"', 'startTime="abc"'), r"DefaultExperiment startTime = 'abc' is not a number"),
    (lambda ssd: ssd.replace('stopTime="0.2"', 'stopTime="nan"'), r"DefaultExperiment stopTime = 'nan' is not a finite number"),
    (lambda ssd: ssd.replace('stopTime="0.2"', 'stopTime="soon"'), r"DefaultExperiment stopTime = 'soon' is not a number"),
])
def test_a_number_that_is_not_one_names_its_file_and_element(python_fmus, tmp_path, edit, message):
    # it was "could not convert string to float", with no file or element
    ssd = system("default", [component("Add1", "Add.fmu", ADD), component("Gain1", "Gain.fmu", GAIN)],
                 [connection("Gain1", "y", "Add1", "u1", 2.0, 3.0)])
    path = archive(tmp_path, edit(ssd), {"Add.fmu": python_fmus["Add"], "Gain.fmu": python_fmus["Gain"]})
    with pytest.raises(SSPError, match=rf"system.ssp: .*{message}"):
        cosimulate(path, master="jacobi")


@pytest.mark.parametrize("namespace, found", [("", "none"), ('xmlns:ssd="http://example.com/other"', "http://example.com/other")])
def test_an_ssd_of_another_namespace_is_not_read_as_ssp(tmp_path, namespace, found):
    ssd = tmp_path / "SystemStructure.ssd"
    ssd.write_text(f'<?xml version="1.0"?>\n<{"ssd:" if namespace else ""}SystemStructureDescription {namespace} '
                   f'name="x" version="2.0"/>\n')
    with pytest.raises(SSPError, match=rf"the root element's namespace is {re.escape(found)}, not SSP's"):
        cosimulate(ssd, master="jacobi")


# --- an SSP's run is held to the same physics as the built-in systems ---------------------------

def test_an_ssps_rock_of_ours_sets_the_step_as_the_systems_rock_does(tmp_path):
    # 20000 rpm x 12 lobes at a 1 ms step aliased into tool velocities of 12.6 m/s
    from pvard_cosim.master import export_ssp

    path = export_ssp("CompliantSDS", tmp_path / "x.ssp")
    fast = {"rock.rpm": 20000.0, "rock.lobes": 12}
    with pytest.raises(ValueError, match=r"step = 0.001 s gives 0.25 samples per period of the rock's excitation"):
        cosimulate(path, parameters=fast, step=1e-3, stop_time=0.01)
    run = cosimulate(path, parameters=fast, stop_time=0.002)  # the master's step, made fine enough
    assert run.attrs["master"]["step"] <= 60 / 20000 / 12 / 100 * (1 + 1e-9)
    ours = cosimulate("CompliantSDS", parameters={"rpm": 20000.0, "lobes": 12}, stop_time=0.002)
    assert run.attrs["master"]["step"] == ours.attrs["master"]["step"]


def test_an_ssps_top_drive_must_weigh_what_its_tool_and_string_carry(tmp_path):
    # top.plates = 1000 over the export's static loads dropped the top drive through the stack
    from pvard_cosim.master import export_ssp

    path = export_ssp("CompliantSDS", tmp_path / "x.ssp")
    with pytest.raises(SSPError, match=r"top.plates = 1000 puts 149531 N on the string, but pvard.static_load = 831.3 N"
                                       r".*set pvard.static_load = 149531"):
        cosimulate(path, parameters={"top.plates": 1000}, stop_time=0.1)
    weight = 831.3 + 1000 * 148.7
    heavy = {"top.plates": 1000, "pvard.static_load": weight, "drill.static_load": weight}
    with pytest.raises(FMUError, match=r"static_load = 149531 N is more than the stack carries before it is flat"):
        cosimulate(path, parameters=heavy, stop_time=0.1)  # the tool itself refuses what it cannot carry
    two = plan("CompliantSDS", {"plates": 2}).parameters  # the weight, and the top mass the rubbers damp
    light = {f"{child}.{name}": v for child in ("top", "pvard", "drill") for name, v in two[child].items()}
    exported = export_ssp("CompliantSDS", tmp_path / "two.ssp", {"plates": 2})  # the same, set by the export
    np.testing.assert_allclose(cosimulate(path, parameters=light, stop_time=0.2)["top.flange_b.v"],
                               cosimulate(exported, stop_time=0.2)["top.flange_b.v"], rtol=1e-9, atol=1e-15)


def test_an_ssp_whose_energy_cannot_be_checked_says_so(python_fmus, tmp_path):
    gain = component("Gain1", "Gain.fmu", GAIN)
    add = component("Add1", "Add.fmu", ADD)
    apart = archive(tmp_path / "apart", system("apart", [gain, add], []), {"Gain.fmu": python_fmus["Gain"],
                                                                           "Add.fmu": python_fmus["Add"]})
    assert "no connections: the energy check is skipped" in cosimulate(apart, master="jacobi").attrs["notes"]
    zero = archive(tmp_path / "zero", system("zero", [gain, add], [connection("Gain1", "y", "Add1", "u1", 0.0)]),
                   {"Gain.fmu": python_fmus["Gain"], "Add.fmu": python_fmus["Add"]})
    notes = cosimulate(zero, master="jacobi").attrs["notes"]
    assert "Gain1.y -> Add1.u1 has factor 0: it carries nothing, and the energy check does not see it" in notes


def test_a_connector_whose_unit_contradicts_its_fmus_is_refused(tmp_path):
    from pvard_cosim.master import export_ssp

    path = export_ssp("CompliantSDS", tmp_path / "x.ssp")
    with zipfile.ZipFile(path) as original:
        entries = {name: original.read(name) for name in original.namelist()}
    ssd = entries["SystemStructure.ssd"].decode()
    said = '<ssd:Connector name="flange_b.v" kind="output"><ssc:Real unit="m/s"/>'
    assert said in ssd  # the top drive's velocity, in the FMU's own unit
    entries["SystemStructure.ssd"] = ssd.replace(said, said.replace('"m/s"', '"N"'), 1).encode()
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(bad, "w") as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
    with pytest.raises(SSPError, match=r"connector top.flange_b.v declares unit 'N', but its FMU's variable is in 'm/s'"):
        cosimulate(bad, stop_time=0.01)
