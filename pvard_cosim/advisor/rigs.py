"""The rigs a p-VARD tool is set for, as data: the speeds each runs, the parts its lab has for the
tool, and what a setting means in those parts.

From the study: the Small Drilling Simulator "only has two rotary speeds (300 rpm and 600 rpm)"
(start of chapter 6; its Milwaukee motor gives 80 Nm at 300 rpm and 40 Nm at 600 rpm, 4.2), its
weight on bit is the mechanism and suspended plates (4.2.1), its tool the 9712K86 disc with three
neoprene rubbers in series (Table 2). The Large Drilling Simulator runs "any speeds between 1 rpm
and 1000 rpm", its pneumatic cylinders "any WOB between 0 to 100 kN" (chapter 6), its tool one of
the four Table 6 springs in 5 in of stack space, with 32 mm of design travel and 2 in of 0.25 in
neoprene rings (6.2).
"""

import math
import warnings
from dataclasses import dataclass, field

from ..errors import PvardWarning
from ..physics import SPRINGS
from ..physics.rig import LDS_RUBBERS, LDS_STACK_SPACE, SDS_RUBBERS, SDS_SPEEDS
from ..physics.stack import stack_length

# The rubbers' damping ratios a setting takes: the study's range runs from neoprene's 0.05 (its
# default) to critical damping (Table 2, 0.05-1.00); the search takes the first three, and a
# neighbour of a setting the next one up or down.
ZETAS = (0.05, 0.15, 0.5, 1.0)
# The SDS's suspended plates, 0 to 6: the most the study's Figure 36 hangs (1.72 kN, as our
# examples/figure36.toml reproduces it); the study names no limit of the rack. Six plates on the
# softest stack searched (I = 10..30, J = 1) already sit at half its flat load.
SDS_PLATES = tuple(range(0, 7))
# The LDS's WOB: 5 kN doubling to 40 kN, the most that any Table 6 stack fitting the 5 in space
# carries at half its flat load (spring #4, J = 3: 62 kN flat); 0-100 kN is what the cylinders give.
LDS_WOB = (5e3, 10e3, 20e3, 40e3)
LDS_RPM = (1.0, 1000.0)


class RigWarning(PvardWarning):
    """A speed asked for that the rig cannot run: advised as asked, said once."""


@dataclass(frozen=True)
class Rig:
    """A rig and its p-VARD tool: ``speeds`` (the few it runs) or ``rpm`` (the range of speeds it
    runs), the ``search`` (parameter -> values: the parts its lab has, the advisor's default),
    the ``rubbers`` in series in its tool, and the ``stack_space`` its tool holds [m]."""

    name: str
    title: str
    system: str
    search: dict
    rubbers: int
    speeds: tuple = ()
    rpm: tuple = ()
    stack_space: float = math.inf
    wob: str = "plates"  # the setting that makes its weight on bit
    spoken: str = field(init=False)

    def __post_init__(self):
        spoken = (" and ".join(f"{v:g}" for v in self.speeds) + " rpm" if self.speeds
                  else f"any speed from {self.rpm[0]:g} to {self.rpm[1]:g} rpm")
        object.__setattr__(self, "spoken", spoken)

    def runs(self, rpm):
        """Whether the rig can run at ``rpm``."""
        if self.speeds:
            return any(math.isclose(rpm, s, rel_tol=1e-9) for s in self.speeds)
        return self.rpm[0] <= rpm <= self.rpm[1]

    def targets(self, rpm=None, speeds=None):
        """What to advise at: the rig's own speeds, or the ``speeds`` / ``rpm`` range asked for,
        with a :class:`RigWarning` (one line) where the rig cannot run them."""
        if speeds is not None and rpm is not None:
            raise ValueError(f"rpm = {rpm!r} and speeds = {speeds!r}: advise at the rig's speeds or over a range, "
                             "not both")
        if speeds is not None:
            targets = Targets(self, speeds=check_speeds(speeds))
            off = [v for v in targets.speeds if not self.runs(v)]
            if off:
                warnings.warn(f"the {self.name} runs {self.spoken}: {', '.join(f'{v:g}' for v in off)} rpm "
                              f"{'is' if len(off) == 1 else 'are'} advised as asked, not a speed it can run",
                              RigWarning, stacklevel=3)
            return targets
        if rpm is not None:
            from ..parameters import check_speed_range

            low, high = check_speed_range(rpm)
            if not (self.runs(low) and self.runs(high)) or self.speeds:
                warnings.warn(f"the {self.name} runs {self.spoken}: {low:g}-{high:g} rpm is advised as asked",
                              RigWarning, stacklevel=3)
            return Targets(self, low=low, high=high)
        if self.speeds:
            return Targets(self, speeds=self.speeds)
        return Targets(self, low=self.rpm[0], high=self.rpm[1])

    def disc(self, setting):
        """The catalogue part of ``setting``'s discs."""
        return "9712K86" if self.name == "SDS" else f"LDS-{int(setting['spring'])}"

    def stack_height(self, setting):
        """The stack's free height [m]: I groups of J nested discs, I (h + J t)."""
        return stack_length(SPRINGS[self.disc(setting)], int(setting["I"]), int(setting["J"]))

    def neighbours(self, setting):
        """(what changes, the setting) one step from ``setting`` in the parts a technician sets:
        one plate more or less (LDS: the next WOB), one disc more or less in series or in
        parallel, the next rubbers' damping up or down."""
        moves = []
        if self.wob == "plates":
            for step, word in ((1, "one plate more"), (-1, "one plate less")):
                moves.append((word, {**setting, "plates": int(setting["plates"]) + step}))
        else:
            ladder = sorted({*LDS_WOB, float(setting["wob"])})
            at = ladder.index(float(setting["wob"]))
            for k, word in ((at + 1, "the next WOB up"), (at - 1, "the next WOB down")):
                if 0 <= k < len(ladder):
                    moves.append((f"{word} ({ladder[k] / 1e3:g} kN)", {**setting, "wob": ladder[k]}))
        for name, what in (("I", "in series"), ("J", "in parallel")):
            for step, word in ((1, "more"), (-1, "less")):
                moves.append((f"one disc {word} {what}", {**setting, name: int(setting[name]) + step}))
        ladder = sorted({*ZETAS, float(setting["zeta"])})
        at = ladder.index(float(setting["zeta"]))
        for k, word in ((at + 1, "more"), (at - 1, "less")):
            if 0 <= k < len(ladder):
                moves.append((f"rubbers with {word} damping (zeta = {ladder[k]:g})", {**setting, "zeta": ladder[k]}))
        return [(word, moved) for word, moved in moves if _whole(moved)]


def _whole(setting):
    """Whether ``setting`` has at least one disc in series and in parallel, and no fewer than no plates."""
    return all(int(setting[n]) >= least for n, least in (("I", 1), ("J", 1), ("plates", 0)) if n in setting)


@dataclass(frozen=True)
class Targets:
    """The speeds an advice searches: the fixed ``speeds`` of a rig, or any in [``low``, ``high``]."""

    rig: Rig
    speeds: tuple = ()
    low: float = math.nan
    high: float = math.nan

    @property
    def fixed(self):
        return bool(self.speeds)

    @property
    def span(self):
        return (self.speeds[0], self.speeds[-1]) if self.fixed else (self.low, self.high)

    def attrs(self):
        """What was searched, as ``attrs["rig"]`` says it."""
        if self.fixed:
            return {"name": self.rig.name, "speeds": [float(v) for v in self.speeds]}
        return {"name": self.rig.name, "rpm": [float(self.low), float(self.high)]}

    def spoken(self):
        return (" and ".join(f"{v:g}" for v in self.speeds) + " rpm" if self.fixed
                else f"{self.low:g}-{self.high:g} rpm")


def check_speeds(speeds):
    """A rig's speeds: one or more finite rotary speeds > 0 [rpm], sorted, each once."""
    from ..parameters import shown

    try:
        if isinstance(speeds, (str, bytes)) or any(isinstance(v, (str, bool)) for v in speeds):
            raise TypeError
        listed = sorted({float(v) for v in speeds})
    except (TypeError, ValueError):
        raise ValueError(f"speeds = {shown(speeds)} must be a list of rotary speeds [rpm]") from None
    if not listed or not all(math.isfinite(v) and v > 0 for v in listed):
        raise ValueError(f"speeds = {shown(speeds)} must be one or more rotary speeds > 0 [rpm]")
    return tuple(listed)


SDS = Rig("SDS", "the Small Drilling Simulator", "CompliantSDS",
          search={"I": list(range(10, 31)), "J": [1, 2, 3], "plates": list(SDS_PLATES), "zeta": list(ZETAS[:3])},
          rubbers=SDS_RUBBERS, speeds=SDS_SPEEDS)
LDS = Rig("LDS", "the Large Drilling Simulator", "CompliantLDS",
          search={"spring": [1, 2, 3, 4], "I": [10, 15, 20], "J": [1, 2, 3], "wob": list(LDS_WOB),
                  "zeta": list(ZETAS[:3])},
          rubbers=LDS_RUBBERS, rpm=LDS_RPM, stack_space=LDS_STACK_SPACE, wob="wob")
RIGS = {rig.system: rig for rig in (SDS, LDS)}


def rig_of(system):
    """The rig of ``system``, or ValueError naming the systems there is a tool to set on."""
    from ..parameters import shown

    if not isinstance(system, str) or system not in RIGS:
        raise ValueError(f"advise: system {shown(system)} is not one of {', '.join(RIGS)} (a tool to set)")
    return RIGS[system]
