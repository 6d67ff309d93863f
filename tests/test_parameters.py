"""Tests of pvard_cosim.parameters, the one check of every entry point's system, parameters, points and run times."""

from math import inf as INF, nan as NAN

import numpy as np
import pytest

from pvard_cosim import reference, sweep
from pvard_cosim.catalog import FMUS
from pvard_cosim.master import cosimulate, export_ssp, simulate_system_fmu
from pvard_cosim.orbits import period_map
from pvard_cosim.parameters import check

# --- systems, names, types and values: every entry point refuses them alike ------------------

SYSTEM = r"system {} is not one of CompliantLDS, CompliantSDS, RigidSDS"


@pytest.mark.parametrize("system, message", [
    (5, SYSTEM.format("5")), (None, SYSTEM.format("None")), (["CompliantSDS"], SYSTEM.format(r"\['CompliantSDS'\]")),
    ("compliantsds", SYSTEM.format("'compliantsds'") + r" \(did you mean CompliantSDS\?\)"),
    ("Foo", SYSTEM.format("'Foo'")),
], ids=repr)
def test_every_entry_point_names_the_systems_there_are(system, message):
    for run in (lambda: cosimulate(system, stop_time=0.01), lambda: simulate_system_fmu(system, stop_time=0.01),
                lambda: reference.solve(system, stop_time=0.01), lambda: export_ssp(system, "unused.ssp"),
                lambda: sweep.run(system, {"rpm": [100.0]}, progress=False), lambda: period_map(system)):
        with pytest.raises(ValueError, match=message):
            run()


@pytest.mark.parametrize("parameters, message", [
    ({"I": 2.5}, r"I = 2.5 must be a whole number in \[1, 2147483647\]"),
    ({"I": "20"}, r"I = '20' must be a whole number in \[1, 2147483647\]"),
    ({"I": True}, r"I = True must be a whole number"),
    ({"zeta": INF}, r"zeta = inf is outside the allowed range \[0, 100\]"),
    ({"zeta": NAN}, r"zeta = nan is outside the allowed range"),
    ({"rpm": 1e9}, r"rpm = 1e\+09 is outside the allowed range \[0, 20000\]"),
    ({"mu_e": 5}, r"mu_e = 5 is outside the allowed range \[0, 1\]"),
    ({"plates": 1000}, r"plates = 1000.*exceeds what the stack carries before it is flat"),
    ({"drill.formation.c": INF}, r"drill.formation.c = inf is outside the allowed range \(0, inf\)"),
    ({"zeeta": 0.1}, r"CompliantSDS has no parameter 'zeeta'; it has I, J, plates"),
], ids=lambda v: str(v)[:30])
def test_every_entry_point_refuses_the_same_bad_parameter_with_the_same_message(parameters, message):
    with pytest.raises(ValueError, match=message):
        cosimulate("CompliantSDS", stop_time=0.01, parameters=parameters)
    with pytest.raises(ValueError, match=message):
        sweep.run("CompliantSDS", {n: [v] for n, v in parameters.items()}, progress=False)
    if "." not in next(iter(parameters)):  # the reference models the top-level names only
        with pytest.raises(ValueError, match=message):
            reference.solve("CompliantSDS", stop_time=0.01, parameters=parameters)


@pytest.mark.parametrize("options, message", [
    (dict(parameters=[("I", 20)]), r"parameters = \[\('I', 20\)\] must be a table of name -> value"),
    (dict(parameters="I=20"), r"parameters = 'I=20' must be a table of name -> value"),
    (dict(tolerance="1e-5"), r"tolerance = '1e-5' must be a number in \(0, 1\)"),
    (dict(step="1e-3"), r"step = '1e-3' must be a finite time > 0 s"),
], ids=lambda v: str(v)[:30])
def test_arguments_of_the_wrong_type_are_named(options, message):
    with pytest.raises(ValueError, match=message):
        cosimulate("CompliantSDS", stop_time=0.01, **options)


@pytest.mark.parametrize("name, value", [("I", 2**32 + 20), ("J", 2**32 + 1), ("I", 2**31), ("I", 10**400)],
                         ids=["2**32+20", "2**32+1", "2**31", "10**400"])
def test_an_integer_an_fmi2integer_cannot_hold_is_refused_not_wrapped(name, value):
    # fmpy would pass 2**32 + 20 through a C int as 20: refused before it gets there
    with pytest.raises(ValueError, match=rf"{name} = .* is outside the allowed range \[1, 2147483647\]"):
        check("CompliantSDS", {name: value})


def test_a_deeply_nested_value_is_named_not_a_recursion_error():
    nested = 1.0
    for _ in range(3000):
        nested = [nested]
    with pytest.raises(ValueError, match=r"rpm = \[\[\[\[\[\[\[\.\.\.\]\]\]\]\]\]\] must be a number"):
        sweep.run("CompliantSDS", {"rpm": [nested]}, progress=False)


def test_a_ramp_too_short_to_be_one_is_refused():
    with pytest.raises(ValueError, match=r"ramp = 1e-300 revolutions: a ramp is 0 \(none\) or at least 1e-06"):
        cosimulate("CompliantSDS", stop_time=0.01, parameters={"ramp": 1e-300})


def test_checking_parameters_reads_the_declarations_of_the_system_fmu():
    from fmpy import read_model_description

    from pvard_cosim.parameters import check_value, declared

    variables = {v.name: v for v in read_model_description(str(FMUS / "CompliantSDS.fmu")).modelVariables}
    for name, spec in declared("CompliantSDS").items():
        v = variables[name]
        assert v.causality == "parameter" and spec.integer == (v.type == "Integer"), name
        assert spec.low == (float(v.min) if v.min is not None else -np.inf), name
    # a strict lower bound (a mass) is refused at the bound, an inclusive one (zeta) is not
    with pytest.raises(ValueError, match=r"drill.lower.m = 0 is outside the allowed range \(0, inf\)"):
        check_value("CompliantSDS", "drill.lower.m", 0.0)
    assert check_value("CompliantSDS", "zeta", 0.0) == 0.0


# --- points and run times --------------------------------------------------------------------

def test_two_identical_points_are_refused():
    with pytest.raises(ValueError, match=r"point 2 of 2 \(rpm = 100\): it repeats point 1"):
        sweep.run_points("RigidSDS", [{"rpm": 100.0}, {"rpm": 100}], progress=False)


@pytest.mark.parametrize("options, message", [
    (dict(stop_time=0), r"stop_time = 0 must be a finite time > 0 s"),
    (dict(stop_time=-1), r"stop_time = -1 must be a finite time > 0 s"),
    (dict(stop_time=INF), r"stop_time = inf must be a finite time > 0 s"),
    (dict(stop_time=0.1, output_interval=0), r"output_interval = 0 must be a finite time > 0 s"),
    (dict(stop_time=0.1, output_interval=-1), r"output_interval = -1 must be a finite time > 0 s"),
    # 1e9 rows of about ten columns would be 80 GB: refused before a byte is allocated
    (dict(stop_time=1e6), r"stop_time = 1e\+06 s at 0.001 s per row is 1e\+09 rows \(about 80 GB\)"),
])
def test_run_times_that_cannot_be_simulated_are_refused_up_front(options, message):
    for run in (reference.solve, cosimulate):
        with pytest.raises(ValueError, match=message):
            run("CompliantSDS", **options)


def test_a_step_longer_than_the_run_is_refused():
    with pytest.raises(ValueError, match=r"step = 10 s is longer than the run, stop_time = 3 s"):
        cosimulate("CompliantSDS", stop_time=3.0, step=10.0)


def test_a_stack_longer_than_the_sds_string_is_refused_as_no_tool():
    # I = 1e6 discs compressed 597 m statically without a word
    with pytest.raises(ValueError, match=r"a stack of I = 1000000 x J = 1 discs is 2.36e\+03 m long, longer than the "
                                         r"whole SDS drill string \(12 in, Table 2\)"):
        check("CompliantSDS", {"I": 1000000})
    check("CompliantSDS", {"I": 20, "J": 2})  # the study's tool, J = 2: 70 mm
    check("CompliantSDS", {"I": 30, "J": 3})  # the advisor's largest: 139 mm
