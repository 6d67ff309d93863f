"""What a coupling did with energy, from the loop's records. Per bond (the velocity link and the
force link of one connection) the loop records, cumulatively, the residual: the energy the two
FMUs of the connection received together over each step, zero for a perfect exchange (ECCO's
power residual). A source's bond carries the energy the source puts into the system.

A run whose coupling created more than ``REFUSED_SHARE`` of the energy exchanged with the
sources over a stretch of time is not physics: it is refused (:class:`Diverged`)."""

import numpy as np

from . import stepper
from .coupled import Diverged

REFUSED_SHARE = 0.1
RESIDUAL, CARRIED, EXCHANGED = range(len(stepper.ENERGIES))


class Energies:
    """Reads the energy columns of a run's records (see :meth:`Coupled.run`)."""

    def __init__(self, coupled):
        first, n = len(coupled.recorded), len(stepper.ENERGIES)
        self.column = {bond: first + n * k for k, bond in enumerate(coupled.bonds)}
        self.sources = [b for b in coupled.bonds if b in coupled.source_bonds]
        self.couplings = [b for b in coupled.bonds if b not in coupled.source_bonds]

    def coupling(self, rows):
        """Cumulative energy the coupling created, all coupling bonds together [J]."""
        return sum((rows[:, self.column[b] + RESIDUAL] for b in self.couplings), np.zeros(len(rows)))

    def source(self, rows):
        """Cumulative energy the sources put into the system [J]."""
        return sum((rows[:, self.column[b] + CARRIED] for b in self.sources), np.zeros(len(rows)))

    def check(self, times, rows):
        """Refuses a stretch of a run (its rows, the first one where it starts) whose coupling
        created more than REFUSED_SHARE of the energy exchanged with the sources."""
        if len(rows) < 2 or not self.sources:
            return
        exchanged = sum(rows[-1, self.column[b] + EXCHANGED] - rows[0, self.column[b] + EXCHANGED] for b in self.sources)
        created = {b: rows[-1, self.column[b] + RESIDUAL] - rows[0, self.column[b] + RESIDUAL] for b in self.couplings}
        if not created:
            return
        worst = max(created, key=lambda b: abs(created[b]))
        total = sum(abs(e) for e in created.values())
        if total > REFUSED_SHARE * exchanged:
            share = f"{total / exchanged:.0%} of" if exchanged > 0 else "while the sources exchanged none of"
            raise Diverged(f"co-simulation diverged between t = {times[0]:.6g} and {times[-1]:.6g} s: the coupling created "
                           f"{total:.3g} J ({created[worst]:+.3g} J on the interface {worst}), {share} the "
                           f"{exchanged:.3g} J exchanged with the sources (more than {REFUSED_SHARE:.0%} is not physics)")
