"""The tool-setting advisor the study asks for (4.5, chapter 7): the settings of the p-VARD tool
to use on a rig, in the parts its lab sets, that vibrate the bit most at the rig's speeds and keep
doing so over the rig's tolerances and what the model does not know.

- :mod:`.rigs`: each rig as data: its speeds, its parts, what a setting means in them;
- :mod:`.index`: the p-VARD index and the constraints that zero it;
- :mod:`.robust`: the worst case over a setting's tolerance box;
- :mod:`.search`: :func:`advise`, the search;
- :mod:`.verdicts`: each row's verdict, and a sentence per rig speed;
- :mod:`.store`: the judgements kept as they arrive, for a resumed advice;
- :mod:`.check`: :func:`recheck`, a recommendation checked again over its box, on either engine.
"""

from .check import recheck
from .index import CONSTRAINTS, DEFINITION, MARGINS, index_of
from .rigs import RIGS, Rig, RigWarning, rig_of
from .robust import MU_RANGE, TOLERANCES, Box
from .search import advise

__all__ = ["advise", "recheck", "index_of", "CONSTRAINTS", "DEFINITION", "MARGINS", "RIGS", "Rig", "RigWarning", "rig_of",
           "MU_RANGE", "TOLERANCES", "Box"]
