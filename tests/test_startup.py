"""Tests of the product's start-up: a fresh process runs from the FMUs without the build's imports."""

# Running needs the FMUs and their coupling descriptions, not the models that built them: a fresh
# process that co-simulates imports no sympy (nor matplotlib, nor pandas where it asks for no
# DataFrame), and gets the same numbers as the process that built the plan.

import csv
import json
import subprocess
import sys
import tempfile

import numpy as np

from pvard_cosim import cosimulate

BUILD_TIME = ("sympy", "networkx", "matplotlib")


def fresh(code):
    """The modules of ``BUILD_TIME`` and pandas that ``code`` imported, run in a new interpreter
    (from a neutral folder: the checkout's package has no compiled loop)."""
    probe = f"{code}\nimport sys, json; print(json.dumps([m for m in {BUILD_TIME + ('pandas',)!r} if m in sys.modules]))"
    with tempfile.TemporaryDirectory() as folder:
        done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, cwd=folder)
    assert done.returncode == 0, done.stderr
    return set(json.loads(done.stdout.splitlines()[-1]))


def test_a_first_cosimulation_imports_nothing_the_build_needs():
    assert fresh("import pvard_cosim; pvard_cosim.cosimulate('CompliantLDS', stop_time=0.05)") == {"pandas"}


def test_a_run_that_asks_for_no_dataframe_imports_no_pandas_and_gives_the_same_columns():
    assert fresh("import pvard_cosim; pvard_cosim.cosimulate('CompliantSDS', stop_time=0.05, as_frame=False)") == set()
    frame = cosimulate("CompliantSDS", stop_time=0.05)
    array = cosimulate("CompliantSDS", stop_time=0.05, as_frame=False)
    assert list(array.dtype.names) == list(frame.columns)
    for name in frame.columns:
        np.testing.assert_array_equal(array[name], frame[name].to_numpy())


def test_the_command_line_simulates_without_sympy_or_matplotlib(tmp_path):
    # pandas it needs for the steady-state line it prints (the modes that judge settling are a frame)
    out = tmp_path / "run.csv"
    code = ("from pvard_cosim.cli import main; "
            f"main(['simulate', 'CompliantSDS', '--stop-time', '0.05', '--no-plot', '--out', {str(out)!r}])")
    assert fresh(code) == {"pandas"}
    with open(out, newline="") as file:
        rows = list(csv.reader(file))
    frame = cosimulate("CompliantSDS", stop_time=0.05)
    assert rows[0] == list(frame.columns)
    np.testing.assert_array_equal(np.array(rows[1:], dtype=float), frame.to_numpy())
