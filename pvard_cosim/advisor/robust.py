"""A setting judged at its rig's tolerances and at what the model does not know.

**The box** of a (setting, speed): the speed anywhere within +-3 % (the drive's regulation), the
rubbers' damping ratio and the rock's amplitude each +-20 % (their spread between rubbers and
formations), and the stack's friction coefficient anywhere in 0.05-0.15 (mu_e = mu_s: lubricated
steel discs; the study gives no value for these, the handbooks' band is 0.1-0.15 dry, lower
greased: docs/friction.md).

**The worst case** over it is the lowest index of any stable periodic orbit in the box, found by
continuation over the speed interval at each of 18 samples of (zeta, amplitude, mu): zeta and mu
each at their low, nominal and high values, the amplitude at its ends
(:func:`pvard_cosim.orbits.frequency_response`). It is zero where any orbit in the box breaks a
constraint, where two stable orbits coexist (a bistable band: the rig's history would pick), or
where an orbit could not be found. The amplitude's ends bound it (the response grows with the
forcing at every speed), the dissipation's do not: on the flank above a peak that leans down
(lift-off softens the stack), less damping or friction leans the peak further away and the
response there falls, so zeta and mu are sampled at their middle too (docs/advisor.md has the
argument, and the check on a grid inside the box).

Two single runs screen first (the system FMU from the linearised orbit until it settles: the
orbit a rig starting there sees): the largest response in the box (damping and friction low,
amplitude high, at the speed nearest resonance) breaking a constraint is a zero; the smallest
(damping and friction high, amplitude low, farthest from resonance) bounds the worst case from
above, so a box that cannot beat the best found so far is not followed further.
"""

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import sweep
from ..modes import modes
from ..orbits import frequency_response
from ..orbits.response import stable_amplitudes
from ..parameters import number_pair
from .index import NAMES, broken, index_of, measured, tightest

TOLERANCES = {"rpm": 0.03, "zeta": 0.2, "amplitude": 0.2}
MU_RANGE = (0.05, 0.15)
BAND_WINDOW = 0.15  # beyond the speed interval, where a bistable band's folds are looked for
SIDES = {-1: "low", +1: "high"}


@dataclass(frozen=True)
class Corner:
    """A sample of a box: the parameters of its runs, and where it lies, as a reader says it."""

    parameters: dict
    zeta: int       # -1, 0, +1: the side of the damping ratio (0: as set)
    amplitude: int  # -1, +1: of the rock's amplitude
    mu: float       # the friction coefficient there

    def where(self, box):
        return (f"zeta {_side(self.zeta, box.zeta)}, rock {_side(self.amplitude, box.amplitude)}, "
                f"mu {self.mu:g}")


def _side(side, share):
    return "as set" if side == 0 else f"{side * share:+.0%}".replace("%", " %")


@dataclass(frozen=True)
class Box:
    """The tolerance box: shares of the nominal speed, damping ratio and amplitude either side,
    and the range of the stack's friction coefficient."""

    rpm: float = TOLERANCES["rpm"]
    zeta: float = TOLERANCES["zeta"]
    amplitude: float = TOLERANCES["amplitude"]
    mu: tuple = MU_RANGE

    @property
    def nominal_mu(self):
        return (self.mu[0] + self.mu[1]) / 2

    def interval(self, rpm):
        return rpm * (1 - self.rpm), rpm * (1 + self.rpm)

    def corner(self, setting, zeta, amplitude, mu):
        """The sample on the ``zeta``, ``amplitude`` and ``mu`` sides (-1, 0, +1; 0: the middle)."""
        value = {-1: self.mu[0], 0: self.nominal_mu, 1: self.mu[1]}[mu]
        parameters = {**setting, "zeta": setting["zeta"] * (1 + zeta * self.zeta),
                      "amplitude": setting["amplitude"] * (1 + amplitude * self.amplitude),
                      "mu_e": value, "mu_s": value}
        return Corner(parameters, zeta, amplitude, value)

    def largest(self, setting):
        """The corner of the largest response near resonance: the least dissipation, the most rock."""
        return self.corner(setting, -1, +1, -1)

    def smallest(self, setting):
        """The corner of the smallest response near resonance: the most dissipation, the least rock."""
        return self.corner(setting, +1, -1, +1)

    def samples(self, setting):
        """The 18 samples of (zeta, amplitude, mu) a box is judged at: zeta and mu low, nominal
        and high, the amplitude at its ends; the largest response first and the smallest second
        (the likeliest to break a constraint, and to bound the worst index: each may end the
        judgement early), then the other corners, then those with zeta or mu at the middle."""
        order = [(-1, +1, -1), (+1, -1, +1)]
        order += [s for s in itertools.product((-1, +1), repeat=3) if s not in order]
        order += [(z, a, m) for z in (-1, 0, 1) for a in (-1, 1) for m in (-1, 0, 1) if 0 in (z, m)]
        return [self.corner(setting, *sides) for sides in order]

    def key(self):
        return {"rpm": self.rpm, "zeta": self.zeta, "amplitude": self.amplitude, "mu": list(self.mu), "levels": 3}

    def spoken(self):
        return (f"rpm +-{self.rpm:.0%}, zeta +-{self.zeta:.0%}, amplitude +-{self.amplitude:.0%}, "
                f"mu {self.mu[0]:g}-{self.mu[1]:g}").replace("%", " %")


def check_box(rpm_tolerance, zeta_tolerance, amplitude_tolerance, mu_range):
    """The :class:`Box` of the tolerances given, or ValueError naming the one out of range."""
    shares = {}
    for name, value in (("rpm", rpm_tolerance), ("zeta", zeta_tolerance), ("amplitude", amplitude_tolerance)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 <= value < 1):
            raise ValueError(f"{name}_tolerance = {value!r} must be a share in [0, 1) of the nominal value")
        shares[name] = float(value)
    low, high = number_pair("mu_range", mu_range, "(low, high), the stack's friction coefficients")
    if not (0 <= low <= 1 and 0 <= high <= 1):
        raise ValueError(f"mu_range = ({low:g}, {high:g}) is outside the allowed range [0, 1]")
    if low > high:
        raise ValueError(f"mu_range = ({low:g}, {high:g}) is reversed: give (low, high) with low <= high")
    return Box(mu=(low, high), **shares)


def worst_case(stage, system, setting, rpm, hours, box, bound=0.0, key=None):
    """:func:`screen` (``stage`` "screen") or :func:`follow` ("follow"); an orbit that cannot
    be found is not a result: a zero index that says why (and the advisor goes on). ``key``: the
    caller's, passed through. Run in a sweep worker."""
    try:
        return (screen if stage == "screen" else follow)(system, setting, rpm, hours, box, bound)
    except Exception as failure:
        return zero(f"no orbit found ({type(failure).__name__}: {failure})")


def screen(system, setting, rpm, hours, box, bound=0.0):
    """Two runs that bound the worst case of (``setting``, ``rpm``) over ``box``: the largest
    response breaking a constraint is a zero (:func:`zero`); else the smallest response's index
    bounds it from above (:func:`at_most`; ``upper`` inf where that run does not settle)."""
    low, high = box.interval(rpm)
    largest, smallest = box.largest(setting), box.smallest(setting)
    natural = float(modes(system, largest.parameters)["rpm"].iloc[0])
    near = min(max(natural, low), high)
    far = low if abs(low - natural) > abs(high - natural) else high
    first = _orbit_row(system, largest.parameters, near, hours)
    if first is not None and first["index"] == 0:
        return zero(f"{broken(first)} at {_at(near, rpm)}, {largest.where(box)}")
    upper = _orbit_row(system, smallest.parameters, far, hours)
    if upper is None:
        return at_most(math.inf, "the smallest response did not settle", bound)
    return at_most(upper["index"], f"{_at(far, rpm)}, {smallest.where(box)}", bound)


def follow(system, setting, rpm, hours, box, bound=0.0):
    """The worst case of (``setting``, ``rpm``) over ``box``: ``worst_index`` (NaN where the box
    cannot beat ``bound``, the best found so far: then ``upper`` is what it is at most), the
    tightest constraint, its margin (as a share, and in mm, N or h), where in the box, the discs'
    life over the box, and a sentence that says it."""
    low, high = box.interval(rpm)
    rated = []
    for corner in box.samples(setting):
        response = frequency_response(system, rpm=(low, high), parameters=corner.parameters, paths=False)
        if not response.attrs["folds"].empty:
            return zero(f"the response folds at {response.attrs['folds']['rpm'].iloc[0]:.1f} rpm, {corner.where(box)} "
                        "(two stable orbits)")
        stable = response[response["stable"].astype(bool)]
        if stable.empty:
            return zero(f"no stable orbit over {low:.1f}-{high:.1f} rpm, {corner.where(box)}")
        orbits = index_of(system, stable.assign(**corner.parameters, converged=True, error=""), hours)
        lowest = orbits.loc[orbits["index"].idxmin()]
        if lowest["index"] == 0:
            return zero(f"{broken(lowest)} at {_at(lowest['rpm'], rpm)}, {corner.where(box)}")
        rated.append(orbits.assign(where=corner.where(box)))
        if lowest["index"] <= bound:
            return at_most(lowest["index"], f"{_at(lowest['rpm'], rpm)}, {corner.where(box)}", bound)
    # two stable orbits over a wider window, where the folds of a band around the interval lie
    # (looked for only where the box could beat the best: it is the most costly part)
    largest = box.largest(setting)
    window = (low * (1 - BAND_WINDOW), high * (1 + BAND_WINDOW))
    response = frequency_response(system, rpm=window, parameters=largest.parameters, paths=False)
    for r in np.linspace(low, high, 25):
        if len(stable_amplitudes(response, r)) >= 2:
            return zero(f"two stable orbits at {r:.1f} rpm, {largest.where(box)} (a bistable band)")
    return summary(pd.concat(rated, ignore_index=True), rpm)


def summary(orbits, rpm):
    """The worst case of a box whose every stable orbit (``orbits``, rated) keeps its index."""
    column, at = tightest(orbits)
    row = orbits.loc[at]
    value, unit = measured(row, column)
    stack = orbits[["flat_margin_mm", "lift_off_margin_mm"]].min().min()
    long_life = bool(orbits["long_life"].astype(bool).all())
    where = f"{_at(row['rpm'], rpm)}, {row['where']}"
    return {"worst_index": float(orbits["index"].min()), "worst_margin": float(row[column]),
            "tightest": NAMES[column], "tightest_margin": value, "tightest_unit": unit, "tightest_where": where,
            "stack_margin_mm": float(stack), "box_long_life": long_life,
            "box_hours": math.inf if long_life else float(orbits["hours_to_failure"].min()), "upper": math.nan,
            "upper_where": "", "worst_case": f"{NAMES[column]} margin {_amount(value, unit)} at {where}"}


def _amount(value, unit):
    return "long life" if unit == "h" and math.isinf(value) else f"{value:.3g} {unit}"


def _at(speed, rpm):
    return f"{speed:.1f} rpm ({speed / rpm - 1:+.1%})".replace("%", " %")


def _orbit_row(system, parameters, rpm, hours):
    """The index row of the orbit at ``rpm`` that a run from the linearised one reaches (the
    system FMU, to the sweep's settle rule: a stable orbit, the one a rig starting there sees;
    one that fails a physical check, beyond the tool's travel, rated zero), or None where the run
    does not settle (it says nothing of the box). A run that fails raises, as shooting would."""
    row = sweep.simulate_point(system, {**parameters, "rpm": rpm}, engine="fmu")
    if math.isnan(row["x_top_amplitude"]):
        raise RuntimeError(row["error"])
    if math.isnan(row["settled_time"]):
        return None
    return index_of(system, pd.DataFrame([row]), hours).iloc[0]


EMPTY = {"worst_margin": math.nan, "tightest": "", "tightest_margin": math.nan, "tightest_unit": "",
         "tightest_where": "", "stack_margin_mm": math.nan, "box_long_life": False, "box_hours": math.nan,
         "upper": math.nan, "upper_where": ""}
COLUMNS = ("worst_index", *EMPTY, "worst_case")
EMPTY_COLUMN = {"tightest": "", "tightest_unit": "", "tightest_where": "", "upper_where": "", "worst_case": "",
                "box_long_life": None}


def zero(why):
    """A box where a constraint breaks (or no orbit is found): a zero worst index, and why."""
    return {"worst_index": 0.0, **EMPTY, "worst_case": why}


def at_most(index, where, bound):
    """A box whose worst case is at most ``index`` (found at ``where``; the best so far: ``bound``)."""
    verdict = f"cannot beat {bound:.3g}" if index <= bound else "not followed"
    return {"worst_index": math.nan, **EMPTY, "upper": float(index), "upper_where": where,
            "worst_case": f"at most {index:.3g} ({where}): {verdict}"}

