"""Operating maps: where the stack goes flat, lifts off, exceeds the tool's stroke or the bit
force goes negative, over a grid of two parameters. Against rpm each row of the other parameter
also gets a point at its natural frequency: at zeta / 3 the resonance is a few rpm wide and falls
between grid points."""

import math

import numpy as np
import pandas as pd

from ..master.algorithms import DEFAULT as MASTER
from ..modes import modes
from ..lumped import DEFAULTS
from ..parameters import check_value, check_whole, number_pair, shown

# What happens at a map's point, worst first. The SDS tool's travel is its stack's stroke: beyond
# it the stack is flat; the LDS tool's 32 mm is shorter than a stack of spring #1 (33 mm), which
# runs out of travel first.
CLASSES = [("failed run", lambda r: r["failed"]),
           ("bistable (two stable orbits)", lambda r: "bistable" in r and _known_true(r["bistable"])),
           ("stack flat", lambda r: bool(r["flat"])),
           ("over stroke", lambda r: r["stroke_used"] > 1), ("bit bounce", lambda r: r["F_bit_min"] < 0),
           ("stack lift-off", lambda r: bool(r["lift_off"])),
           # beside its resonance a point that is otherwise safe may have a second orbit that is not
           ("two orbits not ruled out", lambda r: "bistable" in r and pd.isna(r["bistable"])),
           ("fatigue-limited", lambda r: "long_life" in r and not bool(r["long_life"]) and r["stress_range"] > 0),
           ("safe", lambda r: True)]
OUTCOMES = [name for name, _ in CLASSES]


def outcomes(table):
    """The first of ``CLASSES`` each row of a sweep table falls in (an array of their names)."""
    from .point import failed

    table = table.assign(failed=failed(table))
    return np.array([next(name for name, test in CLASSES if test(row)) for _, row in table.iterrows()], dtype=object)


def _known_true(value):
    """True for a flag that is set; False for unset or unknown (NA: the judgement failed)."""
    return not pd.isna(value) and bool(value)


def operating_map(system, x="rpm", y="amplitude", x_range=(50.0, 600.0), y_range=(0.2e-3, 2e-3), points=12,
                  base=None, master=MASTER, step=None, scheduler=None, store=None, progress=True, bistable=True,
                  follow=True):
    """The sweep table of the map (:func:`pvard_cosim.sweep.run_points`); ``attrs["ridge"]``:
    (natural frequency, y) per row against rpm, for the figure."""
    from .grid import MAX_POINTS, points_of
    from .runner import run_points

    if x == y:
        raise ValueError(f"x and y are both {shown(x)}: a map needs two parameters")
    ranges = {}
    for axis, name, ends in (("x", x, x_range), ("y", y, y_range)):
        if name not in DEFAULTS[system]:
            raise ValueError(f"{axis} = {shown(name)} is not a parameter of {system}: one of "
                             f"{', '.join(DEFAULTS[system])}")
        low, high = ranges[axis] = number_pair(f"{axis}_range", ends, "a range (from, to) of two numbers")
        if not low < high:  # a map runs from low to high: a reversed one would lose the resonance points
            raise ValueError(f"{axis}_range = ({low:g}, {high:g}) must run from low to high (from < to)")
        for end in (low, high):  # the range's ends, named by their axis (the grid between them is then valid)
            try:
                check_value(system, name, end)
            except ValueError as error:
                raise ValueError(f"{axis}_range = ({low:g}, {high:g}): {error}") from None
    x_range, y_range = ranges["x"], ranges["y"]
    points = check_whole("points", points, low=2)  # a range's two ends at least
    if points**2 > MAX_POINTS:
        raise ValueError(f"points = {points} makes a map of {points**2:.3g} points; at most {MAX_POINTS:g} "
                         f"(points <= {math.isqrt(MAX_POINTS)})")
    grid = {x: np.linspace(*x_range, points).tolist(), y: np.linspace(*y_range, points).tolist()}
    base = dict(base or {})
    todo = points_of(system, grid, base)
    ridge = []
    if x == "rpm":
        for value in grid[y]:
            resonance = float(modes(system, {**base, y: value})["rpm"].iloc[0])
            ridge.append((resonance, value))
            if x_range[0] <= resonance <= x_range[1]:
                todo.append({**base, y: value, "rpm": resonance})
    table = run_points(system, todo, master=master, step=step, scheduler=scheduler, store=store, progress=progress,
                       bistable=bistable, follow=follow)
    table.attrs["ridge"] = ridge
    return table
