"""Co-simulation masters on fmpy for the component FMUs of a system.

    pvard_cosim.cosimulate("CompliantSDS", master="adaptive", step=1e-3, stop_time=5.0)
"""

import numpy as np
import pandas as pd
import sympy as sp

from .algorithms import DEFAULT, MASTERS, Master, master_class
from .coupled import Diverged
from .coupling import plan
from .ssp import export_ssp


def cosimulate(system, *, master=DEFAULT, step=None, stop_time, parameters=None, tolerance=None,
               extrapolation=None, until=None, every=None):
    """Co-simulate ``system``'s component FMUs; a DataFrame with ``time``, the system outputs
    (``x_top``, ``delta_stack``, ``F_bit``, ...: the names and meaning of the system FMU) and,
    cumulative from t = 0 [J], ``coupling_energy`` (what the coupling created: zero for a
    perfect exchange) and ``source_energy`` (what the rock put in). The default master and step
    meet the validation targets (validation.md). The run is kept as ``result.attrs["master"]``
    (counters: steps, rejected, passes, jacobians, do_steps per FMU, wall_time). With
    ``until(frame) -> bool``, checked every ``every`` seconds of simulated time, the run ends at
    the first check that returns true (or at ``stop_time``). A run that blows up, does not
    converge, or whose coupling creates energy no source explains raises :class:`Diverged`."""
    kind = master_class(master)
    if until is not None and not (every or 0) > 0:
        raise ValueError(f"every = {every} must be > 0 s when until is given")
    the_plan = plan(system, parameters)
    runner = kind(the_plan, step, tolerance, extrapolation)
    frame_of = _frames(the_plan, runner)
    times, records = runner.run(stop_time, until and (lambda t, r: until(frame_of(t, r))), every)
    result = frame_of(times, records)
    result.attrs["master"] = {"name": master, "step": runner.step, "tolerance": runner.tolerance,
                              "extrapolation": runner.extrapolation, **runner.counters()}
    return result


def _frames(the_plan, runner):
    """A function of (times, records) -> the DataFrame of the system outputs and the energies."""
    recorded = runner.coupled.recorded
    functions = {}
    for name, (expression, sources) in the_plan.outputs.items():
        symbols = list(sources)
        columns = [recorded.index(sources[s]) for s in symbols]
        functions[name] = (sp.lambdify(symbols, expression, "numpy"), columns)

    def frame_of(times, records):
        columns = {"time": times}
        for name, (function, indices) in functions.items():
            columns[name] = np.broadcast_to(function(*[records[:, k] for k in indices]), times.shape).astype(float)
        columns["coupling_energy"] = runner.energies.coupling(records)
        columns["source_energy"] = runner.energies.source(records)
        return pd.DataFrame(columns)
    return frame_of


__all__ = ["cosimulate", "Diverged", "export_ssp", "Master", "MASTERS", "plan"]
