"""Tests of the runtime's RODAS4 integrator (fmu/runtime/rosenbrock.c): its order, L-stability and event location."""

import math

import numpy as np
import pytest

from runtime_helpers import CFLAGS, RUNTIME, TESTS, run


@pytest.fixture(scope="session")
def rodas4_check(tmp_path_factory):
    target = tmp_path_factory.mktemp("rodas4") / "rodas4_check"
    run(["gcc", *CFLAGS[:6], f"-I{RUNTIME}", TESTS / "rodas4_check.c",
         RUNTIME / "rosenbrock.c", "-o", target, "-lm"])
    return target


def check_output(program, mode):
    return [line.split() for line in run([program, mode]).stdout.splitlines()]


def test_rodas4_has_order_four(rodas4_check):
    errors = {}
    for problem, n, error in check_output(rodas4_check, "order"):
        errors.setdefault(problem, []).append(float(error))
    for problem, e in errors.items():
        orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
        # The error falls 2^4 = 16x per halving of h; 0.3 leaves room for the
        # pre-asymptotic start (h = 0.1) of the nonlinear problem.
        assert np.all(np.abs(orders - 4.0) < 0.3), (problem, orders)


def test_rodas4_is_l_stable_on_very_stiff_problems(rodas4_check):
    result = {key: float(value) for key, value in check_output(rodas4_check, "stiff")}
    # Eigenvalues down to -1e9: explicitly stable steps would be < 2e-9 s, 5e5 per call.
    # L-stable: a few steps per call, limited by the smooth solution cos(t) only.
    assert result["accepted"] + result["rejected"] < 5 * result["calls"]
    assert result["error"] < 1e-6  # rtol of the check


def test_rodas4_locates_kinks_and_crossings(rodas4_check):
    result = {key: float(value) for key, value in check_output(rodas4_check, "kink")}
    rtol, atol, interval = 1e-6, 1e-9, 2.0
    tol_event = 1e-6 * interval  # location tolerance of the integrator
    assert result["events"] == 2
    # y crosses 0.25 at 1 - sqrt(1/2); the numerical y may be off by its tolerance, which
    # shifts the crossing by that over |y'| = sqrt(1/2)
    shift = (atol + rtol * 0.25) / math.sqrt(0.5)
    assert -shift <= result["first"] - (1.0 - math.sqrt(0.5)) <= tol_event + shift
    assert 0.0 <= result["second"] - 1.0 <= tol_event  # z = 1 - t: the secant is exact
    assert result["error"] < atol + rtol * 0.5
