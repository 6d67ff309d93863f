"""Is a sweep row the answer, or one of two? A row's run lands on one periodic orbit; where the
response folds, another stable orbit coexists at the same point and the rig's history picks
which one it shows. Each setting of a sweep (its parameters but the speed) whose response can
reach a kink is followed in speed by continuation on the system FMU
(:func:`pvard_cosim.orbits.frequency_response`), and every row of it learns the stable orbits at
its speed: ``bistable`` when there are two (or when the row's own orbit is not the one the
branch holds there), and ``other_amplitude``, the amplitude of the other.

Which settings are followed: a fold needs a kink (the stack lifting off or going flat, the bit
leaving the rock with the unilateral contact) on the branch; the branch is the linear response
until it touches one. So a setting is followed when one of its rows touches a kink, or when its
linearised response at the natural frequency comes within ``REACH`` of one; the others have one
orbit at every speed (a smooth, mildly nonlinear spring: no fold was found on any of the study's
curves without a kink). The continuation covers ``WINDOW`` times the natural frequency and every
row that touched a kink; a row outside it is far from resonance, where the rock leads the tool
quasi-statically (below) or the tool isolates it (above), and keeps a single orbit.
"""

import json
import math

import pandas as pd

from ..orbits.response import stable_amplitudes

from ..modes import linear_response, modes
from ..support.progress import bar, say
from ..lumped import DEFAULTS, make
from ..parameters import plain
from ..support.files import write_text
from .store import key

WINDOW = (0.6, 1.6)  # of the natural frequency: the continuation's speeds
REACH = 0.8          # the linear response's swing, of the way to a kink, that may fold
DIFFERENT = 0.1      # a row whose amplitude is this far from every stable orbit found is a third
MAX_ORBITS = 150     # per continuation: a branch that needs more (tori, period doublings) is left there
NOT_FOLLOWED = "may fold: not followed (screened only)"


def settings_of(table, names):
    """{setting key: (setting, row indices)} of a sweep table: rows that differ only in rpm
    (``names``: the sweep's parameters)."""
    found = {}
    for index, row in table.iterrows():
        setting = {n: plain(row[n]) for n in names if n != "rpm"}
        found.setdefault(key(setting), (setting, []))[1].append(index)
    return found



def may_fold(system, setting, rows):
    """Whether the setting's response can reach a kink: a row touched one, or the linearised
    response at the natural frequency comes within ``REACH`` of one."""
    return any(_touches(system, setting, row) for _, row in rows.iterrows()) or reach(system, setting) >= REACH


def reach(system, setting):
    """How far the linearised response at the natural frequency swings the stack, of the way to
    its nearer kink (lift-off or flat); 0 without a stack."""
    rpm = float(modes(system, setting)["rpm"].iloc[0])
    model = make(system, {**setting, "rpm": rpm})
    if not hasattr(model, "stack"):
        return 0.0
    response = linear_response(system, {**setting, "rpm": rpm})
    swing = float(abs(response[0] - response[1]))  # of the stack's compression: top minus lower body
    room = min(model.delta0, model.stack.stroke - model.delta0)
    return swing / room if room > 0 else math.inf


def _touches(system, setting, row):
    touched = bool(row.get("lift_off", False)) or bool(row.get("flat", False))
    return touched or (int(setting.get("contact", 0)) == 1 and row.get("F_bit_min", 1.0) <= 0)


def window_of(system, setting, rows):
    """The speeds to follow: ``WINDOW`` of the natural frequency, widened to every row that
    touched a kink."""
    natural = float(modes(system, setting)["rpm"].iloc[0])
    low, high = WINDOW[0] * natural, WINDOW[1] * natural
    touching = [float(r["rpm"]) for _, r in rows.iterrows() if _touches(system, setting, r) and r["rpm"] > 0]
    if touching:
        low, high = min(low, 0.8 * min(touching)), max(high, 1.25 * max(touching))
    return low, high


def analyse(system, setting, window):
    """The stable and unstable stretches of the setting's orbits over ``window`` (their speeds
    and amplitudes, to the folds) and the folds, from the continuation; run in a sweep worker.
    A continuation that fails says why in ``error`` (its rows then keep an unknown ``bistable``)."""
    from ..orbits import frequency_response

    try:
        response = frequency_response(system, rpm=window, parameters=setting, paths=False, max_points=MAX_ORBITS)
    except Exception as failure:  # the sweep's rows stand; only this judgement is missing
        return {"segments": [], "folds": [], "covered": [], "error": f"{type(failure).__name__}: {failure}"}
    return {"segments": response.attrs["segments"], "folds": response.attrs["folds"].to_dict("records"),
            "covered": response.attrs["covered"],
            "ended": response.attrs["ended"], "simulated_time": float(response.attrs["cost"]["simulated_time"]),
            "error": ""}


def covers(known, window):
    """Whether an analysis (a :class:`FollowedCurves` result) followed the setting over ``window``."""
    return bool(known and "covered" in known and not known.get("error")
                and known["window"][0] <= window[0] and window[1] <= known["window"][1])


def to_follow(system, setting, rows, curves):
    """The window to follow a setting over, given all its ``rows``, or None: it cannot fold, has
    no excited row, or ``curves`` holds its analysis (what :func:`judge` would run for it)."""
    if not (rows["rpm"] > 0).any() or not may_fold(system, setting, rows):
        return None
    window = window_of(system, setting, rows)
    return None if covers(curves.results.get(key(setting)), window) else window


def alongside(workers, system, calls, names, stored, curves):
    """The sweep's ``calls`` (of :func:`~pvard_cosim.sweep.simulate_point`) as ``(call, row)`` as
    they complete, while each setting whose rows are all in (``stored``: the rows already kept)
    and that may fold is followed in speed in the same workers, its analysis added to ``curves``:
    one setting's continuation runs beside the others' points instead of after all of them (what
    is left, a setting none of whose points ran here, :func:`judge` follows). The settings
    likeliest to fold (their linearised reach) run first."""
    def setting_of(point):
        return {n: point[n] for n in names if n != "rpm"}

    tokens = [key(setting_of(call[1])) for call in calls]
    rows = {}  # token -> the setting's rows so far
    for row in stored.to_dict("records"):
        rows.setdefault(key(setting_of(row)), []).append(row)
    pending = {token: tokens.count(token) for token in set(tokens)}
    settings = dict(zip(tokens, (setting_of(call[1]) for call in calls)))
    likeliest = {token: reach(system, setting) for token, setting in settings.items()}
    points = [call for _, call in sorted(zip(tokens, calls), key=lambda pair: -likeliest[pair[0]])]
    follows = []  # settings ready to follow: before the next point

    def supply():
        return ("curve", follows.pop(0)) if follows else ("point", points.pop(0)) if points else None

    for (kind, call), result in workers.stream(task, supply):
        if kind == "curve":
            if isinstance(result, BaseException):
                result = {"segments": [], "folds": [], "covered": [], "error": f"the worker died: {result}"}
            curves.add(key(call[1]), {**result, "window": list(call[2])})
            continue
        yield call, result
        token = key(setting_of(call[1]))
        pending[token] -= 1
        if not isinstance(result, BaseException):
            rows.setdefault(token, []).append(result)
            window = to_follow(system, setting_of(call[1]), pd.DataFrame(rows[token]), curves) \
                if pending[token] == 0 else None
            if window is not None:
                follows.append((system, setting_of(call[1]), window))


def task(kind, call):
    """A sweep worker's call: a point (:func:`~pvard_cosim.sweep.simulate_point`) or a setting to follow (:func:`analyse`)."""
    from .point import simulate_point

    return simulate_point(*call) if kind == "point" else analyse(*call)


def judge(system, table, names=None, scheduler=None, store=None, progress=False, follow=True, curves=None):
    """``table`` (a sweep's rows) with ``bistable`` (True, False, or NA where the continuation
    failed) and ``other_amplitude``; ``attrs["bistable"]``: per setting followed, its folds.
    ``names``: the sweep's parameters (default: the table's columns that are the system's).
    ``follow=False``: a setting that may fold is not followed, its rows' ``bistable`` is NA.
    ``curves``: the analyses so far (default: those kept beside ``store``)."""
    from ..execution.workers import Workers

    if names is None:
        names = [c for c in table.columns if c in DEFAULTS[system]]
    if "rpm" not in table:  # a grid that does not sweep the speed runs at the default one
        table = table.assign(rpm=float(DEFAULTS[system]["rpm"]))
    settings = settings_of(table, names)
    curves = FollowedCurves(store) if curves is None else curves
    calls, single = [], {}
    for token, (setting, indices) in settings.items():
        rows = table.loc[indices]
        if not (rows["rpm"] > 0).any():
            continue
        window = window_of(system, setting, rows) if may_fold(system, setting, rows) else None
        if window is None:
            single[token] = {"segments": [], "folds": [], "error": "", "followed": False}
        elif covers(curves.results.get(token), window):
            continue  # followed before: its result stands
        elif not follow:
            single[token] = {"segments": [], "folds": [], "error": NOT_FOLLOWED, "followed": False,
                             "window": list(window)}
        else:
            calls.append((system, setting, window))
    if calls:
        say(progress, f"sweep: following {len(calls)} setting(s) in speed for coexisting orbits (continuation on the "
                      "system FMU)")
    followed = bar(len(calls), 0, progress if calls else False, "orbits", unit="curve")
    with Workers(scheduler) as workers:
        for call, result in workers.run(analyse, calls):
            if isinstance(result, BaseException):
                result = {"segments": [], "folds": [], "covered": [], "error": f"the worker died: {result}"}
            curves.add(key(call[1]), {**result, "window": list(call[2])})
            followed.update(1)
    followed.close()
    return mark(table, {**curves.results, **single}, settings)


def mark(table, results, settings):
    """``bistable`` and ``other_amplitude`` for every row of ``table`` from the analyses."""
    table = table.copy()
    table["bistable"] = pd.array([False] * len(table), dtype="boolean")
    table["other_amplitude"] = math.nan
    followed = {}
    for token, (setting, indices) in settings.items():
        found = results.get(token)
        if found is None:
            continue
        window = found.get("window")
        if found.get("error"):  # not known where a fold could be: the window; beyond it one orbit
            inside = [i for i in indices if window is None or window[0] <= float(table.at[i, "rpm"]) <= window[1]]
            table.loc[inside, "bistable"] = pd.NA
        if found.get("followed", True):
            followed[token] = {"setting": setting, "folds": found.get("folds", []), "error": found.get("error", ""),
                               "window": window, "segments": found.get("segments", [])}
        for index in indices:
            rpm, amplitude = float(table.at[index, "rpm"]), float(table.at[index, "x_top_amplitude"])
            if window is None or not (window[0] <= rpm <= window[1]) or not math.isfinite(amplitude):
                continue  # outside the window: far from resonance, one orbit
            if not any(lo <= rpm <= hi for lo, hi in found.get("covered", [])):
                table.at[index, "bistable"] = pd.NA  # no branch reached this speed: not known
                continue
            stable = stable_amplitudes(found["segments"], rpm)
            others = [a for a in stable if abs(a - amplitude) > DIFFERENT * max(a, amplitude)]
            if others and (len(stable) >= 2 or len(others) == len(stable)):
                table.at[index, "bistable"] = True
                table.at[index, "other_amplitude"] = max(others, key=lambda a: abs(a - amplitude))
    table.attrs["bistable"] = followed
    return table


class FollowedCurves:
    """The continuations of a sweep's settings (their branches and folds): an on-disk cache beside
    its store (``<store>.orbits.json``), so that a resumed sweep does not follow a setting again."""

    def __init__(self, store_path):
        self.path = None if store_path is None else store_path.with_name(store_path.name + ".orbits.json")
        self.results = {}
        if self.path is not None and self.path.exists():
            try:
                self.results = json.loads(self.path.read_text())
            except (OSError, ValueError):
                self.results = {}

    def add(self, token, result):
        self.results[token] = result
        if self.path is not None:  # replaced whole, so that a kill leaves the old file or the new
            write_text(self.path, json.dumps(self.results, default=float))

