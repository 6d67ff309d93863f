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
import os
from pathlib import Path

import numpy as np
import pandas as pd

from .. import sweep
from ..execution.workers import Workers
from ..errors import Interrupted
from ..parameters import check_flag, check_points, check_values, plain, shown
from ..support.progress import bar, say
from .index import DEFINITION, index_of
from .plan import REACH, feasible, mode_of, plan, ranges_of, unique, with_parts
from .rigs import rig_of
from .robust import COLUMNS, EMPTY_COLUMN, MU_RANGE, TOLERANCES, check_box, worst_case, zero
from .store import Judgements
from .verdicts import order, verdicts

REFINE = 5    # best settings of a range refined
FINE = 9      # speeds of the refinement, over half the reach around the best
NEIGHBOURS = 3  # best nominal settings whose neighbours are tried where none survives
MAX_JUDGED = 200  # candidates judged per rig speed at most (the bound stops far sooner)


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
    check_flag("robust", robust)
    check_flag("neighbours", neighbours)
    if store is not None and not isinstance(store, (str, os.PathLike)):
        raise ValueError(f"store = {shown(store)} must be the path of a folder")
    if isinstance(hours, bool) or not (isinstance(hours, (int, float)) and math.isfinite(hours) and hours > 0):
        raise ValueError(f"hours = {shown(hours)} must be a finite number of hours > 0")
    box = check_box(rpm_tolerance, zeta_tolerance, amplitude_tolerance, mu_range)
    fixed = check_values(system, {"amplitude": amplitude, "mu_e": box.nominal_mu, "mu_s": box.nominal_mu})
    ranges = ranges_of(system, rig, settings)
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
    planned = plan(system, feasible, targets)
    search = Search(system, rig, targets, names, fixed, hours, box, scheduler, progress, points_store, judgements)
    try:
        search.evaluate([{**s, "rpm": r} for s, speeds in planned for r in speeds])
        if not targets.fixed:
            search.refine()
        if robust:
            search.judge()
            if neighbours:
                search.neighbours()
    except KeyboardInterrupt:
        kept = f"; what was computed is in {folder} and a rerun resumes" if folder else ""
        raise Interrupted(f"advise interrupted after {len(search.table)} points and {search.screened} boxes judged{kept}",
                          search.table) from None
    table = order(with_parts(system, rig, search.table, names), targets, robust)
    table.attrs.update(rig=targets.attrs(), verdicts=verdicts(rig, targets, table, names) if robust else [],
                       settings=len(candidates), infeasible=len(candidates) - len(feasible),
                       pruned=sum(not speeds for _, speeds in planned), evaluated=int((~table["neighbour"]).sum()),
                       neighbours=int(table["neighbour"].sum()), screened=search.screened, followed=search.followed,
                       definition=DEFINITION,
                       box=box.key(), tolerances={"rpm": box.rpm, "zeta": box.zeta, "amplitude": box.amplitude},
                       mu=box.mu, names=names)
    return table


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
            natural = mode_of(self.system, {**setting, **self.fixed})[0]
            span = min((self.targets.high - self.targets.low) / 8, REACH / 2 * natural)
            for r in np.linspace(max(self.targets.low, row["rpm"] - span), min(self.targets.high, row["rpm"] + span), FINE):
                fine.append({**setting, **self.fixed, "rpm": float(round(r))})
        known = self._known()
        self.evaluate([p for p in unique(fine) if (*(p[n] for n in self.names), p["rpm"]) not in known])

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
        with Workers(self.scheduler) as workers:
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
                    if (*(point[n] for n in self.names), point["rpm"]) in known or not feasible(self.system, point):
                        continue
                    known.add((*(point[n] for n in self.names), point["rpm"]))
                    points.append((change, point))
            self.evaluate([p for _, p in points], {sweep.store.key(p): change for change, p in points})
            fresh = self.table.index[self.table["neighbour"] & self.table["worst_index"].isna() & (self.table["index"] > 0)]
            if len(fresh):
                self.judge(fresh)


