"""The points of a sweep: a grid's full factorial, checked before any work, and the speeds that
resolve a resonance a grid is too coarse for."""

import itertools

import numpy as np

from ..lumped import DEFAULTS
from ..modes import modes
from ..parameters import check_grid, check_points, check_system, shown
from .store import key

MAX_POINTS = 1_000_000  # a larger grid is split by the user: its points alone take gigabytes


def points_of(system, grid, base=None):
    """The full factorial of ``grid`` over ``base`` and the defaults; refused before any work when
    a name is unknown or a value invalid (:func:`pvard_cosim.parameters.check_points`)."""
    check_system(system)
    lists = check_grid(grid, MAX_POINTS)
    if base is not None and not isinstance(base, dict):
        raise ValueError(f"base = {shown(base)} must be a table of parameter -> value")
    both = [n for n in (base or {}) if n in lists]
    if both:  # the grid's values would win silently
        raise ValueError(f"{', '.join(map(shown, both))}: given both in base and in the grid; give each in one")
    points = [dict(base or {}, **dict(zip(lists, combination))) for combination in itertools.product(*lists.values())]
    return check_points(system, points)


def resonance_speeds(system, point, spacing):
    """Rotary speeds that resolve the resonance of ``point`` where a grid of ``spacing`` [rpm]
    cannot: around the linearised natural frequency, over three half-power bandwidths (2 zeta f)
    either side, a quarter bandwidth apart (a lightly damped peak is narrower than any grid).
    None where the grid already puts four points into the bandwidth."""
    mode = modes(system, point).iloc[0]
    band = 2 * mode["zeta"] * mode["rpm"]
    if band / 4 >= spacing:
        return []
    return [float(r) for r in mode["rpm"] + band / 4 * np.arange(-12, 13) if r > 0]


def with_resonances(system, points):
    """``points`` and, for each distinct setting of their other parameters, the
    :func:`resonance_speeds` that its rpm grid misses (judged by the grid's spacing around the
    natural frequency)."""
    settings = {}
    for point in points:
        setting = {n: v for n, v in point.items() if n != "rpm"}
        settings.setdefault(key(setting), (setting, []))[1].append(float(point.get("rpm", DEFAULTS[system]["rpm"])))
    extra = []
    for setting, speeds in settings.values():
        natural = modes(system, setting)["rpm"].iloc[0]
        speeds = np.unique(speeds)
        below, above = speeds[speeds <= natural], speeds[speeds > natural]
        spacing = (above[0] if len(above) else np.inf) - (below[-1] if len(below) else -np.inf)
        extra += [{**setting, "rpm": rpm} for rpm in resonance_speeds(system, setting, spacing)]
    seen, merged = set(), []
    for point in points + extra:
        if key(point) not in seen:
            seen.add(key(point))
            merged.append(point)
    return merged
