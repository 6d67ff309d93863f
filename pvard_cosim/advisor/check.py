"""A recommendation checked again over its box, apart from the search that made it: every
stable orbit over its speed interval at each of the box's 18 samples, by continuation on the
system FMU; or, on the independent reference ODE, the orbit of each sample nearest a constraint
converged again there (a continuation of the reference over the interval costs minutes a sample:
the friction's regularisation makes it stiff)."""

import numpy as np
import pandas as pd

from ..execution.workers import Workers
from ..orbits import frequency_response
from ..orbits.period_map import period_map
from ..orbits.response import orbit_metrics, stable_orbits
from ..orbits.shooting import Orbit
from .index import index_of
from .robust import Box

ACCEPTED = 1e-6  # of the state's scale: the reference's orbit, by chord Newton from the FMU's
ITERATIONS = 6


def recheck(system, setting, rpm, box=Box(), hours=100.0, engine="fmu", scheduler=None):
    """The rated orbits of ``setting`` (its parameters, ``amplitude`` included) over the speed
    interval of ``rpm`` at every sample of ``box`` (:meth:`~.robust.Box.samples`): each row an
    orbit with the sweep's metrics, the index and the margins, and ``corner`` (where in the box).
    ``engine="fmu"``: every stable orbit the continuation finds; ``"reference"``: per sample the one nearest a constraint on the
    FMU, converged again on the reference ODE from the FMU's state with the FMU's monodromy
    (its stability is the FMU's), beside the FMU's ``fmu_x_top_amplitude`` and ``fmu_margin``. The
    samples run on the sweep's workers."""
    if engine not in ("fmu", "reference"):
        raise ValueError(f"engine = {engine!r} is not one of fmu, reference")
    calls = [(system, corner.parameters, box.interval(rpm), hours, engine, corner.where(box))
             for corner in box.samples(setting)]
    found = []
    with Workers(scheduler) as workers:
        for call, result in workers.run(_corner, calls):
            if isinstance(result, BaseException):
                raise RuntimeError(f"{call[-1]}: the worker died ({result})")
            found.append(result)
    return pd.concat(found, ignore_index=True)


def _corner(system, parameters, interval, hours, engine, where):
    response = frequency_response(system, rpm=interval, parameters=parameters, paths=False)
    stable = response[response["stable"].astype(bool)]
    if not response.attrs["folds"].empty or stable.empty:
        why = "folds (two stable orbits)" if stable.size else "has no stable orbit"
        raise ArithmeticError(f"{system} at {where}: the response over {interval[0]:.1f}-{interval[1]:.1f} rpm {why}")
    rated = index_of(system, stable.assign(**parameters, converged=True, error=""), hours).assign(corner=where)
    if engine == "fmu":
        return rated
    tightest = rated.loc[rated["margin"].idxmin()]
    fmu = stable_orbits(response, float(tightest["rpm"]))[0]
    pmap = period_map(system, parameters, "reference")
    x, scale = fmu.state.copy(), pmap.scale(fmu.rpm)
    step = np.linalg.inv(fmu.monodromy - np.eye(len(x)))
    for _ in range(ITERATIONS):  # chord Newton: the FMU's matrix, the reference's map
        end, revolution = pmap(fmu.rpm, x, record=True)
        residual = float(np.max(np.abs((end - x) / scale)))
        if residual < ACCEPTED:
            break
        x = x - step @ (end - x)
    else:
        raise ArithmeticError(f"{system} at {fmu.rpm:.2f} rpm, {where}: the reference ODE did not reach the FMU's "
                              f"orbit (residual {residual:.2g} of the state's scale)")
    orbit = Orbit(fmu.rpm, x, fmu.multipliers, residual, 0, revolution)
    metrics = orbit_metrics(system, {**parameters, "rpm": fmu.rpm}, pmap, orbit)
    row = pd.DataFrame([{**parameters, "rpm": fmu.rpm, **metrics, "converged": True, "error": ""}])
    return index_of(system, row, hours).assign(corner=where, fmu_x_top_amplitude=float(tightest["x_top_amplitude"]),
                                               fmu_margin=float(tightest["margin"]))

