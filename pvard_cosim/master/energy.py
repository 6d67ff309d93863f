"""What a coupling did with energy, from the loop's records. Per bond (the velocity link and the
force link of one connection) the loop records, cumulatively: the residual, what the two FMUs of
the connection received together at the step ends, zero for a perfect exchange (ECCO's power
residual, in absolute value); the energy carried; and its absolute value. A source's bond
carries the energy the source puts into the system.

A stretch of a run whose coupling residual exceeds ``REFUSED_SHARE`` of the energy the couplings
carried is not physics: the exchange made up more than half of what it passed on. It is refused
(:class:`Diverged`). Measured on the validation cases, over one-second stretches: an explicit
master that blows up reaches 0.6-1.0 within seconds (Gauss-Seidel at 1 ms through the flat stack,
Jacobi at 0.4 ms on the compliant case); one that is merely inaccurate stays below 0.15
(Gauss-Seidel at 1 ms, 5 % off); the interface-Jacobian master below 1e-5. Sweeps flag the
inaccurate rows (:mod:`pvard_cosim.sweep.metrics`)."""

import numpy as np

from . import stepper
from .coupled import Diverged

REFUSED_SHARE = 0.5
# What an accurate coupling keeps its residual within, as a share of the energy it carried.
# Calibrated on the validation cases: the explicit masters' amplitude error is 10-20 times this
# ratio (Gauss-Seidel at 1 ms: 2.7e-3 and 4.9 %; at 0.2 ms: 4.9e-4 and 0.95 %; Jacobi at 1 ms:
# 1.0e-2 and 10 %), the interface-Jacobian master at its tolerance 1e-5 stays below 5e-6.
ENERGY_TOLERANCE = 1e-3
NOISE = 1e-9  # J: residuals below this are rounding, whatever was exchanged
RESIDUAL, CARRIED, EXCHANGED = range(len(stepper.ENERGIES))


class Energies:
    """Reads the energy columns of a run's records (see :meth:`Coupled.run`)."""

    def __init__(self, coupled):
        first, n = len(coupled.recorded), len(stepper.ENERGIES)
        self.column = {bond: first + n * k for k, bond in enumerate(coupled.bonds)}
        self.sources = [b for b in coupled.bonds if b in coupled.source_bonds]
        self.couplings = [b for b in coupled.bonds if b not in coupled.source_bonds]

    def _sum(self, rows, bonds, which):
        return sum((rows[:, self.column[b] + which] for b in bonds), np.zeros(len(rows)))

    def columns(self, rows):
        """The frame's energy columns, cumulative from t = 0 [J]: ``energy_residual`` and
        ``energy_exchanged`` of the couplings, ``energy_source`` put in by the sources."""
        return {"energy_residual": self._sum(rows, self.couplings, RESIDUAL),
                "energy_exchanged": self._sum(rows, self.couplings, EXCHANGED),
                "energy_source": self._sum(rows, self.sources, CARRIED)}

    def share(self, rows):
        """The coupling's energy residual over the energy the couplings carried, over ``rows``."""
        columns = self.columns(rows[[0, -1]])
        carried = columns["energy_exchanged"][1] - columns["energy_exchanged"][0]
        residual = columns["energy_residual"][1] - columns["energy_residual"][0]
        if residual <= NOISE:
            return 0.0
        return residual / carried if carried > 0 else float("inf")

    def check(self, times, rows):
        """Refuses a stretch of a run (its rows, the first one where it starts) whose coupling
        residual exceeds REFUSED_SHARE of the energy the couplings carried."""
        if len(rows) < 2 or not self.couplings:
            return
        window = lambda bond, which: rows[-1, self.column[bond] + which] - rows[0, self.column[bond] + which]
        residual = {b: window(b, RESIDUAL) for b in self.couplings}
        total, carried = sum(residual.values()), sum(window(b, EXCHANGED) for b in self.couplings)
        if total > REFUSED_SHARE * carried + NOISE:
            worst = max(residual, key=residual.get)
            raise Diverged(f"co-simulation diverged between t = {times[0]:.6g} and {times[-1]:.6g} s: the coupling's "
                           f"energy residual is {total:.3g} J ({residual[worst]:.3g} J on the interface {worst}), "
                           f"{total / carried:.0%} of the {carried:.3g} J the couplings carried (more than "
                           f"{REFUSED_SHARE:.0%} is made up, not physics)")
