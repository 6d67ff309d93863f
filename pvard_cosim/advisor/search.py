"""The search for the settings to use on a rig: which settings of the p-VARD tool vibrate the bit
most at the rig's speeds without flattening the stack, lifting it off, losing bit contact,
over-stroking the tool or breaking a disc, judged over their tolerance box (:mod:`.robust`).

Every setting is checked by the physics first (infeasible: counted, not run). The linearisation
at rest then gives each its natural frequency; a setting is run only at the speeds its resonance
can reach (within ``REACH`` of its natural frequency, widened by the mode's half-power bandwidth:
a peak leans at most 7 % with lift-off, Figure 34, and the speed tolerance is 3 %): a rig's fixed
speeds in that window, or five speeds across it inside a rig's range (the best ``REFINE``
settings then again on ``FINE`` speeds around their best). Candidates are judged over their box
in order of their nominal index, per rig speed (one group for a range), until the next cannot
beat the best worst case found there (the worst case is never above the nominal index). Where
none survives, the neighbours of the best nominal settings (:meth:`.rigs.Rig.neighbours`) are
run and judged too.
"""

import heapq
import itertools
import json
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from .. import sweep
from ..interrupted import Interrupted
from ..modes import modes
from ..parameters import check_grid, check_points, check_value, check_values, plain, shown
from ..progress import bar, say
from ..lumped import make
from .index import DEFINITION, broken, index_of
from .rigs import rig_of
from .robust import COLUMNS, EMPTY_COLUMN, MU_RANGE, TOLERANCES, check_box, worst_case, zero
from .store import Judgements
from .verdicts import order, verdicts

REACH = 0.15  # of a setting's natural frequency: the speeds its resonance can reach (and the bandwidth)
REFINE = 5    # best settings of a range refined
FINE = 9      # speeds of the refinement, over half the reach around the best
NEAREST = 5   # settings run at a rig speed that no setting's resonance reaches: the nearest
NEIGHBOURS = 3  # best nominal settings whose neighbours are tried where none survives
MAX_JUDGED = 200  # candidates judged per rig speed at most (the bound stops far sooner)
# settings searched at most: each is checked by the physics (~6 ms) and linearised before any
# run, so 1e4 take about a minute before the first co-simulation (the default SDS search is 1323)
MAX_SETTINGS = 10_000
GIVEN_APART = {"rpm": "rpm (or speeds)", "amplitude": "amplitude", "mu_e": "mu_range", "mu_s": "mu_range"}


def advise(system, *, rpm=None, speeds=None, hours=100.0, amplitude=0.5e-3, settings=None, mu_range=MU_RANGE,
           rpm_tolerance=TOLERANCES["rpm"], zeta_tolerance=TOLERANCES["zeta"],
           amplitude_tolerance=TOLERANCES["amplitude"], robust=True, neighbours=True, scheduler=None, progress=False,
           store=None):
    """The settings to use on ``system``'s rig, one row per evaluated (setting, speed), the
    recommended first, then the settings that survive their box, then the rejected (each with
    why), then those not judged. ``speeds`` / ``rpm``: advise at these instead of the rig's own
    (the SDS: 300 and 600 rpm; the LDS: any speed from 1 to 1000); a speed the rig cannot run is
    advised as asked, with a :class:`~.rigs.RigWarning`. ``mu_range``: the stack's friction
    coefficient over the box (nominal: its middle). ``robust=False``: ranked by the nominal index
    alone, nothing judged over the box; ``neighbours=False``: where nothing survives its box, no
    one-step changes of the best tried. ``store``: a folder where the runs and the judgements are
    kept as they arrive, so that an interrupted advice resumes.

    Columns: the setting, ``rpm``, the parts (``disc``, ``rubber_damping`` [N s/m] per rubber
    and ``rubbers`` in series, ``stack_height`` [mm], ``fits`` where the tool's space is known),
    the nominal ``index`` and the sweep's metrics, the constraints and their margins, and for a
    judged candidate ``worst_index`` with its ``tightest`` constraint, ``tightest_margin`` (in
    ``tightest_unit``), ``tightest_where``, ``stack_margin_mm``, ``box_long_life``, ``worst_case``;
    ``verdict`` and ``why``. ``attrs``: ``rig`` (what was searched), ``verdicts`` (a sentence per
    rig speed), the counts, ``definition``, ``box``."""
    rig = rig_of(system)
    targets = rig.targets(rpm, speeds)
    if isinstance(hours, bool) or not (isinstance(hours, (int, float)) and math.isfinite(hours) and hours > 0):
        raise ValueError(f"hours = {shown(hours)} must be a finite number of hours > 0")
    box = check_box(rpm_tolerance, zeta_tolerance, amplitude_tolerance, mu_range)
    fixed = check_values(system, {"amplitude": amplitude, "mu_e": box.nominal_mu, "mu_s": box.nominal_mu})
    ranges = _ranges(system, rig, settings)
    names = list(ranges)
    folder = None if store is None else Path(store)
    points_store = None if folder is None else folder / f"advice_{system}_points.csv"
    judgements = None if folder is None else Judgements(folder / f"advice_{system}_judged.jsonl", system)
    candidates = [dict(zip(names, values), **fixed) for values in itertools.product(*ranges.values())]
    feasible, refusal = [], None
    for candidate in candidates:
        try:
            feasible += check_points(system, [{**candidate, "rpm": targets.span[0]}])
        except ValueError as error:
            refusal = refusal or error
    if not feasible:
        raise ValueError(f"none of the {len(candidates)} settings is feasible; the first: {refusal}")
    planned = _plan(system, feasible, targets)
    search = Search(system, rig, targets, names, fixed, hours, box, scheduler, progress, points_store, judgements)
    try:
        search.evaluate([{**s, "rpm": r} for s, speeds in planned for r in speeds])
        if not targets.fixed:
            search.refine()
        if robust:
            search.judge()
            if neighbours:
                search.neighbours()
    except KeyboardInterrupt as stopped:
        kept = f"; what was computed is in {folder} and a rerun resumes" if folder else ""
        raise Interrupted(f"advise interrupted after {len(search.table)} points and {search.screened} boxes judged{kept}",
                          search.table) from None
    table = order(_with_parts(system, rig, search.table, names), targets, robust)
    table.attrs.update(rig=targets.attrs(), verdicts=verdicts(rig, targets, table, names) if robust else [],
                       settings=len(candidates), infeasible=len(candidates) - len(feasible),
                       pruned=sum(not speeds for _, speeds in planned), evaluated=int((~table["neighbour"]).sum()),
                       neighbours=int(table["neighbour"].sum()), screened=search.screened, followed=search.followed,
                       definition=DEFINITION,
                       box=box.key(), tolerances={"rpm": box.rpm, "zeta": box.zeta, "amplitude": box.amplitude},
                       mu=box.mu, names=names)
    return table


def _ranges(system, rig, settings):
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


def _plan(system, feasible, targets):
    """[(setting, the speeds it is run at)] : where its resonance reaches (none: pruned). A rig
    speed that no setting reaches gets the ``NEAREST`` settings whose resonance lies nearest it."""
    naturals = [(s, *_mode(system, s)) for s in feasible]
    planned = [(s, reach(targets, natural, band)) for s, natural, band in naturals]
    if targets.fixed:
        for speed in targets.speeds:
            if not any(speed in speeds for _, speeds in planned):
                nearest = sorted(range(len(naturals)), key=lambda k: abs(naturals[k][1] - speed))[:NEAREST]
                for k in nearest:
                    planned[k] = (planned[k][0], sorted({*planned[k][1], speed}))
    return planned


def _mode(system, setting):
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


class Search:
    """The rows of an advice as they are computed: the nominal runs, their refinement, the
    judgements over the box, the neighbours. Interrupted, ``table`` is what was done."""

    def __init__(self, system, rig, targets, names, fixed, hours, box, scheduler, progress, store, judgements):
        self.system, self.rig, self.targets, self.names, self.fixed = system, rig, targets, names, fixed
        self.hours, self.box, self.scheduler, self.progress = hours, box, scheduler, progress
        self.store, self.judgements = store, judgements
        self.table, self.screened, self.followed = pd.DataFrame(), 0, 0

    def evaluate(self, points, changes=None):
        """Run ``points`` (coexisting orbits are judged with the box, not per nominal point) and
        add their rated rows; ``changes``: point key -> the change that made it, for neighbours."""
        if not points:
            return
        try:
            rows = sweep.run_points(self.system, points, scheduler=self.scheduler, progress=self.progress,
                                    bistable=False, store=self.store)
        except Interrupted as stopped:
            self._add(stopped.result, changes)
            raise
        self._add(rows, changes)

    def _add(self, rows, changes):
        if rows.empty:
            return
        rows = index_of(self.system, rows, self.hours)
        change = rows["point_key"].map(lambda key: (changes or {}).get(key, ""))
        rows = rows.assign(neighbour=change != "", change=change)
        for column in COLUMNS:
            if column not in rows:
                rows[column] = EMPTY_COLUMN.get(column, np.nan)
        table = pd.concat([self.table, rows], ignore_index=True) if len(self.table) else rows
        self.table = table.drop_duplicates(self.names + ["rpm"], keep="first").reset_index(drop=True)

    def refine(self):
        """The best settings of a range again, on ``FINE`` speeds over half their reach around their best."""
        best = self.table.sort_values("index", ascending=False).drop_duplicates(self.names).head(REFINE)
        fine = []
        for _, row in best.iterrows():
            setting = self._setting(row)
            natural = _mode(self.system, {**setting, **self.fixed})[0]
            span = min((self.targets.high - self.targets.low) / 8, REACH / 2 * natural)
            for r in np.linspace(max(self.targets.low, row["rpm"] - span), min(self.targets.high, row["rpm"] + span), FINE):
                fine.append({**setting, **self.fixed, "rpm": float(round(r))})
        known = self._known()
        self.evaluate([p for p in _unique(fine) if (*(p[n] for n in self.names), p["rpm"]) not in known])

    def _setting(self, row):
        return {n: plain(row[n]) for n in self.names}

    def _known(self):
        """(setting values..., rpm) of every row run so far."""
        return {(*self._setting(r).values(), float(r["rpm"])) for _, r in self.table.iterrows()}

    def group(self, rpm):
        """The rig speed a candidate is judged against: its own, or the whole range."""
        return float(rpm) if self.targets.fixed else "range"

    def judge(self, labels=None):
        """The worst case over the box of the best candidates (``labels``: these rows, else
        every row with an index), best first per rig speed: each candidate's key is the most its
        worst case can be, its nominal index until :func:`~.robust.screen` bounds it, and the
        candidate with the highest key is screened, or followed (:func:`~.robust.follow`) once
        screened, until no key beats the best worst case found there (or ``MAX_JUDGED`` were
        screened there). The best is then the best of the box's, as if every candidate had been
        followed; far fewer are."""
        table = self.table
        labels = table.index[table["index"] > 0] if labels is None else labels
        heaps = {}
        for label in labels:
            heaps.setdefault(self.group(table.at[label, "rpm"]), []).append(
                (-float(table.at[label, "index"]), int(label), "screen"))
        state = {g: {"best": self._best(g), "screened": 0} for g in heaps}
        for heap in heaps.values():
            heapq.heapify(heap)
        judged = bar(len(labels), 0, self.progress, label="advise: judging", unit="box")

        def settle(label, stage, result):
            """Record a result; a screen's bound goes back into the heap, to be followed if it can beat the best."""
            g = self.group(self.table.at[label, "rpm"])
            for column, value in result.items():
                if column in COLUMNS:
                    self.table.at[label, column] = value
            if stage == "screen" and math.isnan(result["worst_index"]):
                heapq.heappush(heaps[g], (-min(result["upper"], float(self.table.at[label, "index"])), label, "follow"))
                return
            judged.update(1)
            if not math.isnan(result["worst_index"]):
                state[g]["best"] = max(state[g]["best"], result["worst_index"])

        for g, heap in heaps.items():  # what an interrupted advice judged counts first, whatever its bound
            for entry in list(heap):
                found = self._stored(self._call("follow", entry[1], math.inf))
                if found is not None and not math.isnan(found["worst_index"]):
                    heap.remove(entry)
                    state[g]["screened"] += 1
                    self.screened, self.followed = self.screened + 1, self.followed + 1
                    settle(entry[1], "follow", found)
            heapq.heapify(heap)

        def supply():
            """The next stage of the candidate with the highest key in the rig speed judged least so far."""
            for g in sorted(heaps, key=lambda g: state[g]["screened"]):
                s, heap = state[g], heaps[g]
                while heap and -heap[0][0] > s["best"] and (heap[0][2] == "follow" or s["screened"] < MAX_JUDGED):
                    _, label, stage = heapq.heappop(heap)
                    s["screened"] += stage == "screen"
                    self.screened += stage == "screen"
                    self.followed += stage == "follow"
                    call = self._call(stage, label, s["best"])
                    stored = self._stored(call)
                    if stored is None:
                        flying.add(label)
                        return call
                    settle(label, stage, stored)
            # what is left to judge: the candidates in flight, and those whose key beats their best
            left = {label for g in heaps for key, label, _ in heaps[g] if -key > state[g]["best"]}
            judged.total = judged.n + len(left | flying)
            judged.refresh()
            return None

        flying = set()
        with sweep.Workers(self.scheduler) as workers:
            for call, result in workers.stream(worst_case, supply):
                flying.discard(self._label(call))
                if isinstance(result, BaseException):
                    result = zero(f"the worker died: {result}")
                elif self.judgements is not None:
                    self.judgements.add(call[-1], result)
                settle(self._label(call), call[0], result)
        judged.close()
        say(self.progress, "advise: " + "; ".join(
            f"{g if g == 'range' else f'{g:g} rpm'}: {state[g]['screened']} screened, best worst-case index "
            f"{state[g]['best']:.3g}" for g in heaps))

    def _best(self, group):
        """The best worst case already found at ``group`` (0: none yet)."""
        judged = self.table.loc[[self.group(r) == group for r in self.table["rpm"]], "worst_index"]
        return float(judged.max()) if judged.notna().any() else 0.0

    def _call(self, stage, label, bound):
        row = self.table.loc[label]
        setting = {**self._setting(row), **self.fixed}
        rpm = float(row["rpm"])
        key = json.dumps({"stage": stage, "setting": setting, "rpm": rpm, "hours": self.hours, "box": self.box.key()},
                         sort_keys=True)
        return stage, self.system, setting, rpm, self.hours, self.box, bound, key

    def _label(self, call):
        setting, rpm = call[2], call[3]
        same = (self.table["rpm"] == rpm) & np.logical_and.reduce([self.table[n] == setting[n] for n in self.names])
        return self.table.index[same][0]

    def _stored(self, call):
        """A judgement already made (an interrupted advice's) that still answers ``call``: a
        screen always, a follow unless it was "at most" a value that could beat today's bound."""
        found = None if self.judgements is None else self.judgements.get(call[-1])
        if found is None or (call[0] == "follow" and math.isnan(found["worst_index"]) and not found["upper"] <= call[6]):
            return None
        return found

    def neighbours(self):
        """Where no candidate of a rig speed survives its box, the neighbours of its best nominal
        settings (one step in the parts a technician sets), run and judged."""
        for g in sorted({self.group(r) for r in self.table["rpm"]}, key=str):
            rows = self.table[[self.group(r) == g for r in self.table["rpm"]]]
            if (rows["worst_index"] > 0).any():
                continue
            best = rows[rows["index"] > 0].sort_values("index", ascending=False).drop_duplicates(self.names)
            points, known = [], self._known()
            for _, row in best.head(NEIGHBOURS).iterrows():
                setting = self._setting(row)
                for change, moved in self.rig.neighbours(setting):
                    point = {**moved, **self.fixed, "rpm": float(row["rpm"])}
                    if (*(point[n] for n in self.names), point["rpm"]) in known or not _feasible(self.system, point):
                        continue
                    known.add((*(point[n] for n in self.names), point["rpm"]))
                    points.append((change, point))
            self.evaluate([p for _, p in points], {sweep.store.key(p): change for change, p in points})
            fresh = self.table.index[self.table["neighbour"] & self.table["worst_index"].isna() & (self.table["index"] > 0)]
            if len(fresh):
                self.judge(fresh)


def _feasible(system, point):
    try:
        check_points(system, [point])
    except ValueError:
        return False
    return True


def _unique(points):
    seen, kept = set(), []
    for p in points:
        token = json.dumps(p, sort_keys=True)
        if token not in seen:
            seen.add(token)
            kept.append(p)
    return kept



def _with_parts(system, rig, table, names):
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
