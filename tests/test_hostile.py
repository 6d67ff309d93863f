"""Round two of bad input (issue "Round two of bad input and rough edges"), by the campaign's
categories: extreme physics, the Python API, stores, the CLI. Each case is one clear line
naming the value and what is allowed, or the right result; a new verb or parameter joins the
category it belongs to."""

import dataclasses

import numpy as np
import pytest

from pvard_cosim import validation
from pvard_cosim.master import cosimulate, simulate_system_fmu

# --- extreme physics: the default path gives the right answer or refuses -----------------

FAST = {"rpm": 20000.0, "lobes": 12, "plates": 0}  # a lobe passes every 0.25 ms


def swing(frame, since):
    return float(np.ptp(frame.loc[frame["time"] > since, "x_top"]))


def test_the_default_step_follows_the_excitation_and_matches_the_system_fmu():
    # at the master's 1 ms the bit's motion was sampled 4 times per lobe and aliased: x_top
    # swung by 0.24 m; at 100 samples per period the coupling is within the validation's 1 %
    cosim = cosimulate("CompliantSDS", stop_time=0.3, parameters=FAST)
    floor = simulate_system_fmu("CompliantSDS", stop_time=0.3, parameters=FAST)
    assert cosim.attrs["master"]["step"] <= 0.25e-3 / 100 and floor.attrs["master"]["step"] <= 0.25e-3 / 100
    assert swing(cosim, 0.2) == pytest.approx(swing(floor, 0.2), rel=0.01)


def test_a_step_too_coarse_for_the_excitation_is_refused_and_a_coarse_one_warned():
    with pytest.raises(ValueError, match=r"step = 0.001 s gives 0.25 samples per period of the rock's excitation "
                                         r"\(0.00025 s: 60 / rpm / lobes\); at least 10"):
        cosimulate("CompliantSDS", stop_time=0.01, parameters=FAST, step=1e-3)
    with pytest.raises(ValueError, match=r"output_interval = 0.001 s gives 0.25 samples"):
        simulate_system_fmu("CompliantSDS", stop_time=0.01, parameters=FAST, output_interval=1e-3)
    with pytest.warns(UserWarning, match=r"step = 1e-05 s gives 25 samples per period"):
        cosimulate("CompliantSDS", stop_time=0.01, parameters=FAST, step=1e-5)


def test_a_step_longer_than_the_run_is_refused():
    with pytest.raises(ValueError, match=r"step = 10 s is longer than the run, stop_time = 3 s"):
        cosimulate("CompliantSDS", stop_time=3.0, step=10.0)


def test_validation_marks_an_inaccurate_run_and_records_a_refused_step():
    case = dataclasses.replace(validation.CASES[0], stop_time=1.5)  # defaults: 200 rpm, one lobe, 0.3 s
    table = validation.run_case(case, steps=(0.02, 2.0), masters=("jacobi",), progress=lambda line: None)
    coarse, refused = (row for _, row in table.iterrows())
    assert coarse["amplitude_error"] > validation.ACCURATE  # 15 samples per period: Jacobi is far off
    assert validation.verdict(coarse).startswith("ran, amplitude off by")
    assert validation.verdict(refused) == "refused: step = 2 s is longer than the run, stop_time = 1.5 s"
