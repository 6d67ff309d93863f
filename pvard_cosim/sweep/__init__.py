"""Parameter sweeps: full-factorial grids (:mod:`.grid`), each point run to periodic steady state
and reduced to metrics (:mod:`.point`), on a local process pool (default), a Dask LocalCluster
("local") or a Dask cluster (its scheduler address) (:mod:`pvard_cosim.execution.workers`),
optionally into a resumable store (:mod:`.store`); :mod:`.runner` puts them together.

    pvard_cosim.sweep.run("CompliantSDS", {"zeta": [0.05, 0.15], "rpm": [100, 200, 300]})
"""

from ..execution.workers import CONNECT_TIMEOUT, Workers, connect
from .grid import MAX_POINTS, points_of, resonance_speeds, with_resonances
from .point import CHECK_EVERY, MAX_TIME, STATIC_TIME, failed, failed_row, simulate_point
from .runner import ENGINES, LARGE, STARTS, estimate, run, run_points

__all__ = ["run", "run_points", "points_of", "simulate_point", "failed", "failed_row", "with_resonances",
           "resonance_speeds", "estimate", "Workers", "connect", "ENGINES", "STARTS", "MAX_TIME", "MAX_POINTS",
           "STATIC_TIME", "CHECK_EVERY", "LARGE", "CONNECT_TIMEOUT"]
