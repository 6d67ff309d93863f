"""The tool-setting advisor the study asks for (4.5, chapter 7): which settings of the p-VARD
tool (I, J, spring, plates or wob, zeta) vibrate the bit most over a target speed range without
flattening the stack, lifting it off, losing bit contact, over-stroking the tool or breaking a
disc, ranked by the p-VARD index.

**The p-VARD index** of an operating point is the dynamic downhole weight on bit over the static
one: (F_bit_max - F_bit_min) / 2 / F_bit_mean, dimensionless. The static downhole WOB is the bit's mean
force over the periodic orbit: the mean acceleration of every body is zero there, so it is the
weight of everything above the bit (the top weight, and the tool's lower body and the bit, about
100 N more than the top weight alone that an earlier release divided by). The study's references tie the p-VARD's
benefit to it: Molgaard et al. (2019) "reported an increase in Dynamic Downhole WOB when using a
p-VARD tool", with a higher rate of penetration (study, chapter 2 and 4.1); it is what the tool is
for, it is measured downhole in the lab, and it does not reward a top-mass swing that never
reaches the bit. It is set to zero where a hard constraint fails: the stack goes flat (the tool
is then as stiff as the string), lifts off, the bit loses contact (its force reaches zero), the
stroke exceeds the tool's travel, the fatigue life is shorter than the hours required (a stack
that does not fit the tool or cannot carry the weight is never run); and where the row is not to
be trusted (a failed run, a response that never settled). The index and every constraint's margin
are separate columns, so a user can re-rank.

**Robust to the rig**: a recommendation is judged at the tolerances of the rig it is for, not
at one nominal point. The *worst-case index* of a (setting, speed) is the lowest index of any
stable periodic orbit over its tolerance box: the speed anywhere within +-``rpm_tolerance``
(the drive's regulation), the rubbers' damping ratio and the rock's amplitude each at +-20 %
(their spread between rubbers and formations), found by continuation over the speed interval at
each corner of (zeta, amplitude) (:func:`pvard_cosim.orbits.frequency_response`). It is zero where
any orbit in the box breaks a constraint, where two stable orbits coexist (a bistable band: the
rig's history would pick), or where an orbit could not be found. The response grows with the
amplitude and falls with the damping, so the corners bound the box. Two stable orbits are looked
for over a wider window (``BAND_WINDOW`` beyond the interval), where the band's folds lie. The
worst case is never above the nominal index, so candidates are judged in order of their nominal
index until the next one cannot beat the best worst case found (branch and bound).

The advisor runs with the stack's friction (``mu``: lubricated steel discs, 0.1 at the edges and
between the nested discs; the handbooks' band is 0.1-0.15, docs/friction.md).

**The search**: every setting is checked by the physics first (infeasible: counted, not run);
the linearisation at rest then prunes the settings whose natural frequency is far from the target
range (more than ``WIDEN`` of the range beyond its ends, widened by the mode's half-power
bandwidth: no resonance can lift their index there); the rest are co-simulated at a coarse set of
speeds (the range's ends and middle, and the natural frequency), and the best ``REFINE`` settings
again on a finer grid around their best speed.
"""

import itertools
import math
import os
from collections.abc import Mapping

import numpy as np
import pandas as pd

from . import sweep
from .modes import modes
from .progress import say
from .parameters import check_grid, check_points, check_speed_range, check_value, check_values, shown
from .orbits import frequency_response
from .orbits.response import stable_amplitudes
from .reference.systems import DEFAULTS

# What the user may change, and over what, by default (SDS: the search; LDS: Table 6)
SETTINGS = {
    "CompliantSDS": {"I": list(range(10, 31)), "J": [1, 2, 3], "plates": list(range(0, 7)), "zeta": [0.05, 0.15, 0.5]},
    "CompliantLDS": {"spring": [1, 2, 3, 4], "I": [10, 15, 20], "J": [1, 2, 3], "wob": [5e3, 10e3, 20e3],
                     "zeta": [0.05, 0.15, 0.5]},
}
WIDEN = 0.1   # of the target range: how far beyond it a natural frequency still earns a co-simulation
MU = 0.1      # edge and surface friction of lubricated steel discs (docs/friction.md)
TOLERANCES = {"rpm": 0.03, "zeta": 0.2, "amplitude": 0.2}  # of the nominal, either side
BAND_WINDOW = 0.15  # beyond the speed interval, where a bistable band's folds are looked for
MAX_ROBUST = 400    # candidates judged at most (the bound stops far sooner)
# settings searched at most: each is checked by the physics (~6 ms) and linearised before any
# run, so 1e4 take about a minute before the first co-simulation (the default SDS search is 1323)
MAX_SETTINGS = 10_000
GIVEN_APART = {"rpm": "rpm (or speeds)", "amplitude": "amplitude", "mu_e": "mu", "mu_s": "mu"}
REFINE = 5    # best settings refined
FINE = 9      # speeds of the refinement, over a quarter of the range around the best
CONSTRAINTS = ("flat", "lift_off", "bit_contact_lost", "over_stroke", "fatigue_limited")
MARGINS = ("flat_margin", "lift_off_margin", "bit_contact_margin", "stroke_margin", "fatigue_margin")


def advise(system, *, rpm=(250.0, 350.0), speeds=None, hours=100.0, amplitude=0.5e-3, settings=None,
           mu=(MU, MU), rpm_tolerance=TOLERANCES["rpm"], zeta_tolerance=TOLERANCES["zeta"],
           amplitude_tolerance=TOLERANCES["amplitude"], robust=True, scheduler=None, progress=False):
    """One row per evaluated (setting, speed), the robust best first: the setting's names,
    ``rpm``, the nominal ``index``, ``hours_to_failure``, the constraint flags and their margins
    (positive: met), and, for the candidates judged at the rig's tolerances, ``worst_index``,
    ``worst_margin`` and ``worst_case`` (which tolerance, which side, which constraint).
    ``speeds``: a rig with fixed speeds (the SDS's 300 and 600 rpm) instead of a range.
    ``robust=False`` ranks by the nominal index alone (no candidate judged at the tolerances).
    ``attrs``: settings, infeasible, pruned, evaluated, judged (counts), ``definition``."""
    if not isinstance(system, str) or system not in SETTINGS:
        raise ValueError(f"advise: system {shown(system)} is not one of {', '.join(SETTINGS)} (a tool to set)")
    low, high, targets = _speeds(rpm, speeds)
    if isinstance(hours, bool) or not (isinstance(hours, (int, float)) and math.isfinite(hours) and hours > 0):
        raise ValueError(f"hours = {shown(hours)} must be a finite number of hours > 0")
    tolerances = {name: _tolerance(name, value) for name, value in
                  (("rpm", rpm_tolerance), ("zeta", zeta_tolerance), ("amplitude", amplitude_tolerance))}
    mu_e, mu_s = _friction(mu)
    fixed = check_values(system, {"amplitude": amplitude, "mu_e": mu_e, "mu_s": mu_s})
    ranges = _ranges(system, settings)
    names = list(ranges)
    candidates = [dict(zip(names, values), **fixed) for values in itertools.product(*ranges.values())]
    feasible, refusal = [], None
    for candidate in candidates:
        try:
            feasible += check_points(system, [{**candidate, "rpm": low}])
        except ValueError as error:
            refusal = refusal or error
    if not feasible:
        raise ValueError(f"none of the {len(candidates)} settings is feasible; the first: {refusal}")
    kept, speeds_of = [], {}
    for setting in feasible:
        mode = modes(system, setting).iloc[0]
        band = 2 * mode["zeta"] * mode["rpm"]
        if low * (1 - WIDEN) - band <= mode["rpm"] <= high * (1 + WIDEN) + band:
            kept.append(setting)
            natural = [mode["rpm"]] if targets is None and low <= mode["rpm"] <= high else []
            speeds_of[_key(setting, names)] = sorted({*(targets or (low, (low + high) / 2, high)), *natural})
    coarse = [{**s, "rpm": r} for s in kept for r in speeds_of[_key(s, names)]]
    table = _evaluate(system, coarse, hours, scheduler, progress)
    if targets is None and not table.empty:  # a range: refine the best around their best speed
        best = table.sort_values("index", ascending=False).drop_duplicates(names).head(REFINE)
        fine = []
        for _, row in best.iterrows():
            span = (high - low) / 8
            for r in np.linspace(max(low, row["rpm"] - span), min(high, row["rpm"] + span), FINE):
                fine.append({**{n: row[n] for n in names}, **fixed, "rpm": float(r)})
        if fine:
            table = pd.concat([table, _evaluate(system, fine, hours, scheduler, progress)], ignore_index=True)
            table = table.drop_duplicates(names + ["rpm"])
    if robust:
        table = judge_robustness(system, table, names, fixed, hours, tolerances, scheduler, progress)
    else:
        table = table.sort_values(["index", "hours_to_failure"], ascending=[False, False]).reset_index(drop=True)
    table.attrs.update(settings=len(candidates), infeasible=len(candidates) - len(feasible),
                       pruned=len(feasible) - len(kept), evaluated=len(table), definition=DEFINITION,
                       tolerances=tolerances, mu=(mu_e, mu_s))
    return table


def _speeds(rpm, speeds):
    """(low, high, the fixed speeds or None) from a range or a set of speeds."""
    if speeds is not None:
        try:
            targets = sorted({float(v) for v in speeds})
        except (TypeError, ValueError):
            raise ValueError(f"speeds = {speeds!r} must be a list of rotary speeds [rpm]") from None
        if not targets or not all(math.isfinite(v) and v > 0 for v in targets):
            raise ValueError(f"speeds = {speeds!r} must be one or more rotary speeds > 0 [rpm]")
        return targets[0], targets[-1], targets
    return (*check_speed_range(rpm), None)


def _ranges(system, settings):
    """The values searched per setting: the system's defaults, updated by ``settings``; every
    name a parameter of ``system`` other than those advise takes apart, every value checked as
    every entry point checks it, and at most MAX_SETTINGS combinations."""
    ranges = dict(SETTINGS[system])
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


def _tolerance(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 <= value < 1):
        raise ValueError(f"{name}_tolerance = {value!r} must be a share in [0, 1) of the nominal value")
    return float(value)


def _friction(mu):
    try:
        mu_e, mu_s = (float(v) for v in mu)
    except (TypeError, ValueError):
        raise ValueError(f"mu = {mu!r} must be (mu_e, mu_s), the edge and surface friction coefficients") from None
    for name, value in (("mu_e", mu_e), ("mu_s", mu_s)):
        if not (0 <= value <= 1):
            raise ValueError(f"{name} = {value:g} is outside the allowed range [0, 1]")
    return mu_e, mu_s


DEFINITION = ("p-VARD index = dynamic downhole WOB / static WOB = (F_bit_max - F_bit_min) / 2 / F_bit_mean; "
              "0 where the stack goes flat, lifts off, the bit loses contact, the stroke exceeds the travel "
              "or the fatigue life is below the hours required")


def _key(setting, names):
    return tuple(setting[n] for n in names)


def _evaluate(system, points, hours, scheduler, progress):
    if not points:
        return pd.DataFrame()
    # coexisting orbits are judged with the tolerances (judge_robustness), not per nominal point
    rows = sweep.run_points(system, points, scheduler=scheduler, progress=progress, bistable=False)
    return index_of(system, rows, hours)


def judge_robustness(system, table, names, fixed, hours, tolerances, scheduler, progress):
    """``table`` with the worst case over the tolerance box of its best candidates: judged in
    order of their nominal index, a batch (one per worker) at a time, until the next nominal
    index cannot beat the best worst case found (or ``MAX_ROBUST`` were judged)."""
    table = table.copy()
    for column, empty in (("worst_index", math.nan), ("worst_margin", math.nan), ("worst_case", "")):
        table[column] = empty
    if table.empty:
        return table
    order = table[table["index"] > 0].sort_values("index", ascending=False).index.tolist()
    state = {"best": 0.0, "judged": 0, "next": 0}

    def supply():
        """The next candidate, judged against the best worst case so far; None once none can beat it."""
        k = state["next"]
        if k >= len(order) or state["judged"] >= MAX_ROBUST or table.at[order[k], "index"] <= state["best"]:
            return None  # the worst case is never above the nominal index: none left can beat the best
        state["next"], state["judged"] = k + 1, state["judged"] + 1
        point = {**{n: _plain(table.at[order[k], n]) for n in names}, **fixed}
        return system, point, float(table.at[order[k], "rpm"]), hours, tolerances, state["best"], order[k]

    with sweep.Workers(scheduler) as workers:
        for call, result in workers.stream(worst_case, supply):
            if isinstance(result, BaseException):
                result = _zero(f"the worker died: {result}")
            for column, value in result.items():
                table.at[call[-1], column] = value
            if not math.isnan(result["worst_index"]):
                state["best"] = max(state["best"], result["worst_index"])
    best, judged = state["best"], state["judged"]
    order = order[state["next"]:]
    table.attrs["bound_reached"] = not order or table.at[order[0], "index"] <= best
    say(progress, f"advise: {judged} candidates judged at the rig's tolerances; best worst-case index {best:.3g}")
    table.attrs["judged"] = judged
    ranking = table.assign(_rank=table["worst_index"].fillna(-1.0))
    return ranking.sort_values(["_rank", "index", "hours_to_failure"], ascending=False).drop(columns="_rank") \
        .reset_index(drop=True)


def _plain(value):
    return value.item() if hasattr(value, "item") else value


def worst_case(system, setting, rpm, hours, tolerances, bound=0.0, row=None):
    """:func:`_worst_case`; an orbit that cannot be found is not a result: a zero index that says
    why (and the advisor goes on). ``row``: the caller's, passed through."""
    try:
        return _worst_case(system, setting, rpm, hours, tolerances, bound)
    except Exception as failure:
        return _zero(f"no orbit found ({type(failure).__name__}: {failure})")


def _worst_case(system, setting, rpm, hours, tolerances, bound=0.0):
    """The lowest index of the stable orbits over the tolerance box of (``setting``, ``rpm``),
    and the tightest margin and where; zero where an orbit in the box breaks a constraint, two
    stable orbits coexist, or an orbit cannot be found. Two single runs (the system FMU from the
    linearised orbit until it settles) screen first: the largest response in the box (damping
    low, amplitude high, at the speed nearest resonance) breaking a constraint is a zero; the
    smallest (damping high, amplitude low, farthest from resonance) bounds the worst case from
    above, so a box that cannot beat ``bound`` (the best found) is not followed further. Run in
    a sweep worker."""
    interval = (rpm * (1 - tolerances["rpm"]), rpm * (1 + tolerances["rpm"]))
    largest, smallest = _corner(setting, tolerances, -1, +1), _corner(setting, tolerances, +1, -1)
    natural = float(modes(system, largest[0])["rpm"].iloc[0])
    near = min(max(natural, interval[0]), interval[1])
    far = interval[0] if abs(interval[0] - natural) > abs(interval[1] - natural) else interval[1]
    first = _orbit_row(system, largest[0], near, hours)
    if first is not None and first["index"] == 0:
        return _zero(f"{_broken(first)} at rpm {near / rpm - 1:+.1%}, {largest[1]}")
    upper = _orbit_row(system, smallest[0], far, hours)
    if upper is not None and upper["index"] <= bound:
        return _at_most(upper["index"], f"rpm {far / rpm - 1:+.1%}, {smallest[1]}", bound)
    worst = {"worst_index": math.inf, "worst_margin": math.inf, "worst_case": ""}
    for zeta_side, amplitude_side in ((-1, +1), (+1, -1), (-1, -1), (+1, +1)):
        corner, where = _corner(setting, tolerances, zeta_side, amplitude_side)
        response = frequency_response(system, rpm=interval, parameters=corner, paths=False)
        if not response.attrs["folds"].empty:
            return _zero(f"{where}: the response folds at {response.attrs['folds']['rpm'].iloc[0]:.1f} rpm "
                         "(two stable orbits)")
        rated = index_of(system, response[response["stable"].astype(bool)].assign(**corner, converged=True, error=""),
                         hours)
        lowest = rated.loc[rated["index"].idxmin()]
        if lowest["index"] == 0:
            return _zero(f"{_broken(lowest)} at rpm {lowest['rpm'] / rpm - 1:+.1%}, {where}")
        worst["worst_index"] = min(worst["worst_index"], float(lowest["index"]))
        margins = rated[list(MARGINS)].min()
        tightest = margins.idxmin()
        if margins[tightest] < worst["worst_margin"]:
            at = rated.loc[rated[tightest].idxmin(), "rpm"]
            worst["worst_margin"] = float(margins[tightest])
            worst["worst_case"] = (f"{tightest.replace('_margin', '').replace('_', ' ')} margin {margins[tightest]:.3g} "
                                   f"at rpm {at / rpm - 1:+.1%}, {where}")
        if worst["worst_index"] <= bound:
            return _at_most(worst["worst_index"], worst["worst_case"], bound)
    # two stable orbits over a wider window, where the folds of a band around the interval lie
    # (looked for only where the box could beat the best: it is the most costly part)
    corner, where = largest
    window = (interval[0] * (1 - BAND_WINDOW), interval[1] * (1 + BAND_WINDOW))
    response = frequency_response(system, rpm=window, parameters=corner, paths=False)
    for r in np.linspace(*interval, 25):
        if len(stable_amplitudes(response, r)) >= 2:
            return _zero(f"two stable orbits at {r:.1f} rpm, {where} (a bistable band)")
    return worst


def _corner(setting, tolerances, zeta_side, amplitude_side):
    """(parameters, description) of a corner of the (zeta, amplitude) tolerances."""
    parameters = {**setting, "zeta": setting["zeta"] * (1 + zeta_side * tolerances["zeta"]),
                  "amplitude": setting["amplitude"] * (1 + amplitude_side * tolerances["amplitude"])}
    return parameters, (f"zeta {zeta_side * tolerances['zeta']:+.0%}, "
                        f"amplitude {amplitude_side * tolerances['amplitude']:+.0%}")


def _orbit_row(system, parameters, rpm, hours):
    """The index row of the orbit at ``rpm`` that a run from the linearised one reaches (the
    system FMU, to the sweep's settle rule: a stable orbit, the one a rig starting there sees;
    one that fails a physical check, beyond the tool's travel, rated zero), or None where the run
    does not settle (it says nothing of the box). A run that fails raises, as shooting did. A run
    costs a third of shooting for the orbit and measuring its stability."""
    row = sweep.simulate_point(system, {**parameters, "rpm": rpm}, engine="fmu")
    if math.isnan(row["x_top_amplitude"]):
        raise RuntimeError(row["error"])
    if math.isnan(row["settled_time"]):
        return None
    return index_of(system, pd.DataFrame([row]), hours).iloc[0]


def _zero(why):
    return {"worst_index": 0.0, "worst_margin": math.nan, "worst_case": why}


def _at_most(index, where, bound):
    """A box whose worst case is at most ``index`` (found at ``where``): it cannot beat ``bound``."""
    return {"worst_index": math.nan, "worst_margin": math.nan,
            "worst_case": f"at most {index:.3g} ({where}): cannot beat {bound:.3g}"}


def _broken(row):
    """Which constraint a zero-index orbit breaks, as a reader says it."""
    for flag, text in (("flat", "the stack goes flat"), ("lift_off", "the stack lifts off"),
                       ("bit_contact_lost", "the bit loses contact"), ("over_stroke", "the stroke runs out"),
                       ("fatigue_limited", "the discs' life is short")):
        if bool(row[flag]):
            return text
    return "no steady orbit"


def index_of(system, rows, hours):
    """``rows`` (a sweep table) with the p-VARD index, the constraint flags and their margins
    (positive: met, as a share of what bounds them)."""
    rows = rows.copy()
    wob = rows["F_bit_mean"]  # the static downhole WOB: the weight of everything above the bit
    names = [n for n in DEFAULTS[system] if n in rows]
    flat_at = pd.Series([sweep.strokes_of(system, {n: r[n] for n in names})[0] for _, r in rows.iterrows()],
                        index=rows.index)
    rows["dynamic_wob"] = (rows["F_bit_max"] - rows["F_bit_min"]) / 2
    rows["flat_margin"] = 1 - rows["delta_stack_max"] / flat_at
    rows["lift_off_margin"] = rows["delta_stack_min"] / flat_at
    rows["bit_contact_margin"] = rows["F_bit_min"] / wob
    rows["stroke_margin"] = 1 - rows["stroke_used"]
    long_life = rows["long_life"].astype(bool)
    rows["fatigue_margin"] = np.where(long_life, np.inf, rows["hours_to_failure"] / hours - 1)
    rows["bit_contact_lost"] = rows["F_bit_min"] <= 0
    rows["over_stroke"] = rows["stroke_used"] >= 1
    rows["fatigue_limited"] = ~long_life & ~(rows["hours_to_failure"] >= hours)
    rows["margin"] = rows[list(MARGINS)].min(axis=1)  # the tightest: how far the point is from losing its index
    violated = rows[list(CONSTRAINTS)].astype(bool).any(axis=1) | sweep.failed(rows) | ~rows["converged"].astype(bool)
    rows["index"] = np.where(violated, 0.0, rows["dynamic_wob"] / wob)
    return rows
