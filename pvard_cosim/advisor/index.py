"""The p-VARD index of an operating point and the constraints that zero it.

**The index** is the dynamic downhole weight on bit over the static one: (F_bit_max - F_bit_min)
/ 2 / F_bit_mean, dimensionless. The static downhole WOB is the bit's mean force over the periodic
orbit: the mean acceleration of every body is zero there, so it is the weight of everything above
the bit (the top weight, and the tool's lower body and the bit). The study's references tie the
p-VARD's benefit to it: Molgaard et al. (2019) "reported an increase in Dynamic Downhole WOB when
using a p-VARD tool", with a higher rate of penetration (study, chapters 2 and 4.1); it is measured
downhole in the lab, and it does not reward a top-mass swing that never reaches the bit.

It is zero where a hard constraint fails: the stack goes flat (the tool is then as stiff as the
string), lifts off, the bit loses contact (its force reaches zero), the stroke exceeds the tool's
travel, the fatigue life is shorter than the hours required; and where the row is not to be
trusted (a failed run, a response that never settled). Each constraint's margin is a column,
as a share of what bounds it (positive: met) and, for the tool's travel, in mm.
"""

import math

import numpy as np
import pandas as pd

from ..lumped import DEFAULTS
from ..sweep.point import failed
from ..travel import strokes_of

CONSTRAINTS = ("flat", "lift_off", "bit_contact_lost", "over_stroke", "fatigue_limited")
MARGINS = ("flat_margin", "lift_off_margin", "bit_contact_margin", "stroke_margin", "fatigue_margin")
# Each margin in what a technician measures: mm of stack or tool travel, N of bit force, hours of life
MEASURED = {"flat_margin": ("flat_margin_mm", "mm"), "lift_off_margin": ("lift_off_margin_mm", "mm"),
            "stroke_margin": ("stroke_margin_mm", "mm"), "bit_contact_margin": ("F_bit_min", "N"),
            "fatigue_margin": ("hours_to_failure", "h")}
NAMES = {"flat_margin": "flat", "lift_off_margin": "lift-off", "bit_contact_margin": "bit contact",
         "stroke_margin": "stroke", "fatigue_margin": "disc life"}
BROKEN = (("flat", "the stack goes flat"), ("lift_off", "the stack lifts off"),
          ("bit_contact_lost", "the bit loses contact"), ("over_stroke", "the stroke runs out"),
          ("fatigue_limited", "the discs' life is short"))

DEFINITION = ("p-VARD index = dynamic downhole WOB / static WOB = (F_bit_max - F_bit_min) / 2 / F_bit_mean; "
              "0 where the stack goes flat, lifts off, the bit loses contact, the stroke exceeds the travel "
              "or the fatigue life is below the hours required")


def index_of(system, rows, hours):
    """``rows`` (a sweep table, or orbits) with the p-VARD index, the constraint flags, their
    margins (positive: met, as a share of what bounds them; the travel's also in mm) and the
    tightest of them (``margin``)."""
    rows = rows.copy()
    wob = rows["F_bit_mean"]  # the static downhole WOB: the weight of everything above the bit
    names = [n for n in DEFAULTS[system] if n in rows]
    strokes = [strokes_of(system, {n: r[n] for n in names}) for _, r in rows.iterrows()]
    flat_at = pd.Series([s[0] for s in strokes], index=rows.index, dtype=float)
    travel = pd.Series([s[1] for s in strokes], index=rows.index, dtype=float)
    rows["dynamic_wob"] = (rows["F_bit_max"] - rows["F_bit_min"]) / 2
    rows["flat_margin"] = 1 - rows["delta_stack_max"] / flat_at
    rows["lift_off_margin"] = rows["delta_stack_min"] / flat_at
    rows["bit_contact_margin"] = rows["F_bit_min"] / wob
    rows["stroke_margin"] = 1 - rows["stroke_used"]
    rows["flat_margin_mm"] = (flat_at - rows["delta_stack_max"]) * 1e3
    rows["lift_off_margin_mm"] = rows["delta_stack_min"] * 1e3
    rows["stroke_margin_mm"] = rows["stroke_margin"] * travel * 1e3
    long_life = rows["long_life"].astype(bool)
    rows["fatigue_margin"] = np.where(long_life, np.inf, rows["hours_to_failure"] / hours - 1)
    rows["bit_contact_lost"] = rows["F_bit_min"] <= 0
    rows["over_stroke"] = rows["stroke_used"] >= 1
    rows["fatigue_limited"] = ~long_life & ~(rows["hours_to_failure"] >= hours)
    rows["margin"] = rows[list(MARGINS)].min(axis=1)  # the tightest: how far the point is from losing its index
    violated = rows[list(CONSTRAINTS)].astype(bool).any(axis=1) | failed(rows) | ~rows["converged"].astype(bool)
    rows["index"] = np.where(violated, 0.0, rows["dynamic_wob"] / wob)
    return rows


def broken(row):
    """Which constraint a zero-index row breaks, as a reader says it."""
    for flag, text in BROKEN:
        if bool(row[flag]):
            return text
    return "no steady orbit"


def tightest(rows):
    """(margin column, row label) of the tightest margin over ``rows`` (index_of's), by share."""
    margins = rows[list(MARGINS)]
    column = margins.min().idxmin()
    return column, margins[column].idxmin()


def measured(row, column):
    """(value, unit) of the margin ``column`` of ``row`` in what a technician measures."""
    name, unit = MEASURED[column]
    value = float(row[name])
    return (math.inf if column == "fatigue_margin" and bool(row["long_life"]) else value), unit
