"""The main job's overall estimate: each stage's measured wall time on 2 cores (``costs.json``,
written by tools/stage_costs.py from a folder the main job made), scaled by how fast this machine
ran the stages already done, so that one display tells the whole job's time left."""

import json
from pathlib import Path

COSTS = json.loads((Path(__file__).parent / "costs.json").read_text())
PACE_AFTER = 15.0  # s of expected work done before this machine's pace replaces the measured one


def duration(seconds):
    """A time a person reads: 40 s, 6.5 min, 1.2 h."""
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.1f} min" if seconds < 5400 else f"{seconds / 3600:.1f} h"


class Estimate:
    """The time left of the stages ``names`` still to run (full or ``quick`` grids)."""

    def __init__(self, names, quick):
        measured = COSTS["quick" if quick else "full"]
        self.expected = {name: measured.get(name, 0.0) for name in names}
        self.spent = self.planned = 0.0
        self.at_start = self.left()

    def pace(self):
        """This machine's seconds per measured second, once enough is done to tell."""
        return self.spent / self.planned if self.planned >= PACE_AFTER else 1.0

    def left(self):
        return sum(self.expected.values()) * self.pace()

    def before(self, name):
        """What the stage line says before stage ``name`` runs."""
        return f"about {duration(self.expected[name] * self.pace())}; the study about {duration(self.left())} to go"

    def after(self, name, seconds):
        self.spent += seconds
        self.planned += self.expected.pop(name)
