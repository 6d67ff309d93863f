"""The one-revolution map of a system: the state of its bodies at the start of a revolution ->
their state one excitation period T = 60 / rpm / lobes later, the rock in full motion (no ramp),
so that a periodic orbit is a fixed point. Two independent engines: the system FMU (its RODAS4,
each run started from the state through the bodies' ``s_start``/``v_start`` parameters) and the
reference ODE (Radau, a hybrid integration across the kinks).

The state is that of :func:`pvard_cosim.lumped.start_names`: positions of the bodies
from static equilibrium (+down) [m], then their velocities [m/s].
"""

import math

import numpy as np
import pandas as pd

from .. import engines
from ..engines import ORBITS
from ..parameters import check, check_system
from ..physics import excitation
from ..lumped import DEFAULTS, start_names
from ..master.plan import EXTREME_OUTPUTS

ENGINES = ORBITS
# Integrator tolerances of a period map: its round-off must stay well below the finite-difference
# steps of the monodromy matrix (1e-4 of the state's scale) and the orbit's residual (1e-7). The
# FMU's 1e-8 gives the Floquet multipliers to 1e-5 of an rtol 1e-10 map (1e-7: 5e-4, too near
# the 1e-3 that makes a multiplier marginal).
RTOL = {"fmu": 1e-8, "reference": 1e-9}
SAMPLES = 200  # per revolution, where a revolution is recorded for its metrics


class PeriodMap:
    """``map(rpm, x)`` -> the state one period later; ``map(rpm, x, record=True)`` also returns
    the revolution sampled (``time``, the system outputs). ``evaluations`` counts the runs and
    ``simulated`` their simulated seconds. ``scale(rpm)``: what one unit of each state is, for
    residuals and steps: the rock's amplitude for positions, its velocity amplitude for velocities."""

    def __init__(self, system, parameters):
        check_system(system)
        self.system = system
        self.parameters = check(system, {**(parameters or {}), "ramp": 0.0})
        self.names = start_names(system)
        self.lobes = int(self.parameters.get("lobes", DEFAULTS[system]["lobes"]))
        self.amplitude = float(self.parameters.get("amplitude", DEFAULTS[system]["amplitude"]))
        self.evaluations, self.simulated = 0, 0.0

    def period(self, rpm):
        return excitation.period(rpm, self.lobes)

    def omega(self, rpm):
        return 2 * math.pi / self.period(rpm)

    def scale(self, rpm):
        half = len(self.names) // 2
        position = max(self.amplitude, 1e-9)
        return np.array([position] * half + [position * self.omega(rpm)] * half)

    def __call__(self, rpm, x, record=False):
        if not (rpm > 0 and math.isfinite(rpm)):
            raise ValueError(f"rpm = {rpm:g} must be > 0 for a periodic orbit")
        self.evaluations += 1
        self.simulated += self.period(rpm)
        end, revolution = self._run(float(rpm), np.asarray(x, dtype=float), SAMPLES if record else 0)
        if not np.all(np.isfinite(end)):
            raise ArithmeticError(f"{self.system} at {rpm:g} rpm: the revolution ended in a non-finite state")
        return (end, revolution) if record else end


class FmuMap(PeriodMap):
    """The period map of the system FMU (Co-Simulation, its own RODAS4 at ``rtol``)."""

    engine = "fmu"

    def __init__(self, system, parameters=None, rtol=RTOL["fmu"]):
        super().__init__(system, parameters)
        from ..catalog import FMUS
        from ..master.instances import slave

        self.slave = slave(str(FMUS / f"{system}.fmu"), "orbits")  # not the masters' instance
        self.base = {**self.parameters, "rtol": rtol, "atol": rtol}
        self.state_vrs = [self.slave.vr(n.replace("_start", "")) for n in self.names]
        outputs = [u.variable.name for u in self.slave.description.outputs]
        # and the extremes the FMU keeps between the samples (a spike at a landing), as a run's columns
        tracked = [(f"{n}_{end}", f"{n}.{end}") for n in EXTREME_OUTPUTS if n in outputs for end in ("low", "high")
                   if f"{n}.{end}" in self.slave.variables]
        self.outputs = outputs + [column for column, _ in tracked]
        self.output_vrs = [self.slave.vr(n) for n in outputs + [variable for _, variable in tracked]]

    def _run(self, rpm, x, samples):
        """Every run on the same communication grid, recorded or not, so that runs from
        neighbouring states differ only by the state (the integrator's steps end on the grid)."""
        fmu = self.slave.fmu
        self.slave.start({**self.base, "rpm": rpm, **dict(zip(self.names, x))})
        period = self.period(rpm)
        rows = [[0.0, *fmu.getReal(self.output_vrs)]] if samples else []
        for k in range(SAMPLES):
            t0, t1 = period * k / SAMPLES, period * (k + 1) / SAMPLES
            fmu.doStep(currentCommunicationPoint=t0, communicationStepSize=t1 - t0)
            if samples:
                rows.append([t1, *fmu.getReal(self.output_vrs)])
        end = np.array(fmu.getReal(self.state_vrs))
        return end, (pd.DataFrame(rows, columns=["time", *self.outputs]) if samples else None)


class ReferenceMap(PeriodMap):
    """The period map of the reference ODE (:mod:`pvard_cosim.reference`): Radau at ``rtol``,
    across every kink as a hybrid system."""

    engine = "reference"

    def __init__(self, system, parameters=None, rtol=RTOL["reference"]):
        super().__init__(system, parameters)
        self.rtol = rtol
        self.models = {}

    def _model(self, rpm):
        from ..lumped import make

        if rpm not in self.models:
            self.models[rpm] = make(self.system, {**self.parameters, "rpm": rpm})
        return self.models[rpm]

    def _run(self, rpm, x, samples):
        return engines.reference_revolution(self.system, self._model(rpm), self.period(rpm), x, self.rtol, samples)


def period_map(system, parameters=None, engine="fmu", rtol=None):
    """The period map of ``system`` on ``engine`` ("fmu": the system FMU, or "reference")."""
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} is not one of {', '.join(ENGINES)}")
    kind = FmuMap if engine == "fmu" else ReferenceMap
    return kind(system, parameters, rtol or RTOL[engine])
