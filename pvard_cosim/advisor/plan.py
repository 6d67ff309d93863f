"""What an advice runs, before any run: the values searched per setting (the rig's parts, or the
user's), which settings the physics admits, the speeds each is run at (where the linearisation
says its resonance can reach), and the parts a setting means on the rig (the disc, the rubbers'
damping, the stack's height)."""

import json
import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from ..lumped import make
from ..modes import modes
from ..parameters import check_grid, check_points, check_value, plain, shown


REACH = 0.15  # of a setting's natural frequency: the speeds its resonance can reach (and the bandwidth)

NEAREST = 5   # settings run at a rig speed that no setting's resonance reaches: the nearest

# settings searched at most: each is checked by the physics (~6 ms) and linearised before any
# run, so 1e4 take about a minute before the first co-simulation (the default SDS search is 1323)
MAX_SETTINGS = 10_000

GIVEN_APART = {"rpm": "rpm (or speeds)", "amplitude": "amplitude", "mu_e": "mu_range", "mu_s": "mu_range"}


def ranges_of(system, rig, settings):
    """The values searched per setting: the rig's, updated by ``settings``; every name a
    parameter of ``system`` other than those advise takes apart, every value checked as every
    entry point checks it, and at most MAX_SETTINGS combinations."""
    ranges = dict(rig.search)
    if settings is not None and not isinstance(settings, Mapping):
        raise ValueError(f"settings = {shown(settings)} must be a table of parameter -> list of values")
    if settings:
        for name in settings:
            if name in GIVEN_APART:
                raise ValueError(f"settings: {name} is advise's own argument {GIVEN_APART[name]}, not a tool setting")
        ranges.update(check_grid(settings, MAX_SETTINGS, "settings"))
    for name, values in ranges.items():
        for value in values:
            check_value(system, name, value)
    count = math.prod(len(v) for v in ranges.values())
    if count > MAX_SETTINGS:
        raise ValueError(f"the search has {count:.3g} settings; at most {MAX_SETTINGS:.0e}: narrow a setting's values")
    return ranges


def plan(system, feasible, targets):
    """[(setting, the speeds it is run at)] : where its resonance reaches (none: pruned). A rig
    speed that no setting reaches gets the ``NEAREST`` settings whose resonance lies nearest it."""
    naturals = [(s, *mode_of(system, s)) for s in feasible]
    planned = [(s, reach(targets, natural, band)) for s, natural, band in naturals]
    if targets.fixed:
        for speed in targets.speeds:
            if not any(speed in speeds for _, speeds in planned):
                nearest = sorted(range(len(naturals)), key=lambda k: abs(naturals[k][1] - speed))[:NEAREST]
                for k in nearest:
                    planned[k] = (planned[k][0], sorted({*planned[k][1], speed}))
    return planned


def mode_of(system, setting):
    """(natural frequency [rpm], half-power bandwidth [rpm]) of the setting's slowest mode."""
    mode = modes(system, setting).iloc[0]
    return float(mode["rpm"]), float(2 * mode["zeta"] * mode["rpm"])


def reach(targets, natural, band):
    """The speeds of ``targets`` a resonance at ``natural`` (half-power bandwidth ``band``) can
    reach: a rig's fixed speeds inside its window, or five whole rpm across the window's part
    of a range (its ends, the natural frequency, and half-way between)."""
    low, high = natural * (1 - REACH) - band, natural * (1 + REACH) + band
    if targets.fixed:
        return [s for s in targets.speeds if low <= s <= high]
    low, high = max(low, targets.low), min(high, targets.high)
    if low > high:
        return []
    centre = min(max(natural, low), high)
    return sorted({float(np.clip(round(r), targets.low, targets.high))
                   for r in (low, (low + centre) / 2, centre, (centre + high) / 2, high)})


def feasible(system, point):
    try:
        check_points(system, [point])
    except ValueError:
        return False
    return True


def unique(points):
    seen, kept = set(), []
    for p in points:
        token = json.dumps(p, sort_keys=True)
        if token not in seen:
            seen.add(token)
            kept.append(p)
    return kept


def with_parts(system, rig, table, names):
    """``table`` with the parts each row's setting means on ``rig``: the ``disc`` (catalogue
    part), ``rubber_damping`` b = 2 zeta sqrt(k m) [N s/m] of each of the ``rubbers`` in series
    (eq. xii, with the stack's tangent stiffness at the static operating point and the top mass,
    as the models take it), ``stack_height`` [mm], and ``fits`` where the tool's space is known."""
    if table.empty:
        return table
    parts = {}
    for _, row in table.drop_duplicates(names).iterrows():
        setting = {n: plain(row[n]) for n in names}
        model = make(system, {**setting, "amplitude": float(row["amplitude"])})
        height = rig.stack_height(setting)
        parts[json.dumps(setting, sort_keys=True)] = {
            "disc": rig.disc(setting), "rubber_damping": model.b * rig.rubbers, "rubbers": rig.rubbers,
            "stack_height": height * 1e3, **({"fits": height <= rig.stack_space} if math.isfinite(rig.stack_space) else {})}
    keys = [json.dumps({n: plain(r[n]) for n in names}, sort_keys=True) for _, r in table.iterrows()]
    added = pd.DataFrame([parts[k] for k in keys], index=table.index)
    return pd.concat([table.drop(columns=[c for c in added if c in table]), added], axis=1)
