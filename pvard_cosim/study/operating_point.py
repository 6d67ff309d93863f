"""The operating point the study's figures are drawn at: what the study leaves open (the plates
loading the stack of Figures 33-35, and which stiffness and mass its eq. xii means), as inferred
by the ``readings`` stage (:mod:`.readings`), which ranks every choice by the study's claims it
reproduces and says whether this one comes first."""

from ..physics.rig import OPERATING_PLATES

PLATES = OPERATING_PLATES  # inferred: the readings stage shows it reproduces the most of the study's claims
READING = "stack"
BASE = {"I": 20, "J": 1, "plates": PLATES, "amplitude": 0.5e-3}
INFERRED = (f"I = 20, J = 1, {PLATES} plates, eq. xii read with the stack's tangent stiffness and the top mass, rock "
            "amplitude 0.5 mm: inferred. The study does not say how many plates load the stack of Figures 33-35 nor "
            "which stiffness and mass its eq. xii means; the readings stage below ranks each reading x plates 0-4 by the "
            "study's claims it reproduces, and says whether this one comes first (on 2 cores it did: docs/study.md). "
            "The rigid string is compared at the same plates.")
SYSTEM = "CompliantSDS"


def natural(system, values):
    from ..modes import modes

    return modes(system, values).iloc[0]
