"""Co-simulation masters on fmpy for the component FMUs of a system.

    pvard_cosim.cosimulate("CompliantSDS", master="adaptive", step=1e-3, stop_time=5.0)
"""

import numpy as np
import pandas as pd
import sympy as sp

from .algorithms import MASTERS, Master
from .coupled import Diverged
from .coupling import plan
from .ssp import export_ssp


def cosimulate(system, *, master="gauss-seidel", step=1e-3, stop_time, parameters=None, tolerance=None,
               extrapolation=None):
    """Co-simulate ``system``'s component FMUs; a DataFrame with ``time`` and the system outputs
    (``x_top``, ``delta_stack``, ``F_bit``, ...: the names and meaning of the system FMU). The run
    is kept as ``result.attrs["master"]`` (counters: steps, rejected, do_steps, wall_time)."""
    if master not in MASTERS:
        raise ValueError(f"master {master!r} is not one of {', '.join(MASTERS)}")
    the_plan = plan(system, parameters)
    runner = MASTERS[master](the_plan, step, tolerance, extrapolation)
    times, records = runner.run(stop_time)
    columns = {"time": times}
    recorded = runner.coupled.recorded
    for name, (expression, sources) in the_plan.outputs.items():
        symbols = list(sources)
        function = sp.lambdify(symbols, expression, "numpy")
        columns[name] = np.broadcast_to(function(*[records[:, recorded.index(sources[s])] for s in symbols]),
                                        times.shape).astype(float)
    result = pd.DataFrame(columns)
    result.attrs["master"] = {"name": master, "step": step, "extrapolation": runner.extrapolation, "steps": runner.steps, "rejected": runner.rejected,
                              "do_steps": runner.do_steps, "wall_time": runner.wall_time}
    return result


__all__ = ["cosimulate", "Diverged", "export_ssp", "Master", "MASTERS", "plan"]
