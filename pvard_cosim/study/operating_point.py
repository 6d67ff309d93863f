"""The operating point the study's figures are drawn at: what the study leaves open (the plates
loading the stack of Figures 33-35, and which stiffness and mass its eq. xii means), as inferred
by the ``readings`` stage (:mod:`.readings`), which ranks every choice by the study's claims it
reproduces and says whether this one comes first."""

from ..physics.rig import OPERATING_PLATES

PLATES = OPERATING_PLATES  # inferred: the readings stage shows it reproduces the most of the study's claims
READING = "stack"
BASE = {"I": 20, "J": 1, "plates": PLATES, "amplitude": 0.5e-3}
SYSTEM = "CompliantSDS"


def natural(system, values):
    from ..modes import modes

    return modes(system, values).iloc[0]
