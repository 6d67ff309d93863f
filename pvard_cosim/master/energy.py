"""What a coupling did with energy, from the loop's records. Per bond (the velocity link and the
force link of one connection) the loop records, cumulatively: the residual, what the two FMUs of
the connection received together at the step ends, zero for a perfect exchange (ECCO's power
residual, in absolute value); the energy carried; and its absolute value. A source's bond
carries the energy the source puts into the system.

A stretch of a run whose coupling residual exceeds the energy the sources exchanged with the
system over it (``REFUSED_SHARE`` of it) is a response no energy input can explain: it is refused
(:class:`Diverged`). Measured on the validation cases, over one-second stretches: an explicit
master that blows up goes from 1.1 to 100 and beyond (Jacobi at 1, 2 and 4 ms through the flat
stack: metres of motion); one that is merely inaccurate stays below 0.09 (Jacobi at 1 ms, 10 %
off); the interface-Jacobian master below 4e-5. Sweeps flag the inaccurate
rows (``ENERGY_TOLERANCE``, :mod:`pvard_cosim.analysis.steady_state`)."""

import numpy as np

from . import stepper
from .loop import Diverged

REFUSED_SHARE = 1.0
# What an accurate coupling keeps its residual within, as a share of the energy it carried.
# Calibrated on the validation cases: Jacobi's amplitude error is 10-20 times this ratio (at
# 1 ms: 1.0e-2 and 10 %); for Gauss-Seidel, whose exchange is semi-implicit, it is conservative
# (1 ms: 2.6e-3 and 0.65 %); the interface-Jacobian master at its tolerance 1e-5 stays below 5e-6.
ENERGY_TOLERANCE = 1e-3
NOISE = 1e-9  # J: residuals below this are rounding, whatever was exchanged
RESIDUAL, CARRIED, EXCHANGED = range(len(stepper.ENERGIES))


def share_of(residual, carried):
    """``residual`` over ``carried`` [J]: 0 where the residual is rounding (NOISE, as at a rock
    amplitude of 1e-12 m, where it flagged a sound row), infinite where nothing was carried."""
    if residual <= NOISE:
        return 0.0
    return residual / carried if carried > 0 else float("inf")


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
        return share_of(columns["energy_residual"][1] - columns["energy_residual"][0],
                        columns["energy_exchanged"][1] - columns["energy_exchanged"][0])

    def check(self, times, rows):
        """Refuses a stretch of a run (its rows, the first one where it starts) whose coupling
        residual exceeds REFUSED_SHARE of the energy the sources exchanged with the system."""
        if len(rows) < 2 or not self.couplings or not self.sources:
            return
        window = lambda bond, which: rows[-1, self.column[bond] + which] - rows[0, self.column[bond] + which]
        residual = {b: window(b, RESIDUAL) for b in self.couplings}
        total, exchanged = sum(residual.values()), sum(window(b, EXCHANGED) for b in self.sources)
        if total > REFUSED_SHARE * exchanged + NOISE:
            worst = max(residual, key=residual.get)
            share = f"{total / exchanged:.3g} times" if exchanged > 0 else "while the sources exchanged none of"
            raise Diverged(f"co-simulation diverged between t = {times[0]:.6g} and {times[-1]:.6g} s: the coupling's "
                           f"energy residual is {total:.3g} J ({residual[worst]:.3g} J on the interface {worst}), "
                           f"{share} the {exchanged:.3g} J the sources exchanged with the system: no energy input "
                           "explains such a response")
