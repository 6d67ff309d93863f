"""Sweep configurations in TOML (see examples/): system (a name or a list), optional master,
step and start (the defaults meet the validation targets), [base], [grid] with lists or
{start, stop, num} ranges, how to draw it (``curves``, optional ``panels``: grid parameters, or
"system" for a list of systems), and ``resonances = true`` to add, for each curve, the speeds that
resolve its resonance where the rpm grid is too coarse there.

:func:`load` checks the whole file before any point runs: unknown keys, wrong types, every
system's grid points (:func:`pvard_cosim.sweep.points_of`), and what the figure draws."""

import math
import numbers
import tomllib

import numpy as np

from ..master.algorithms import DEFAULT as MASTER
from ..parameters import shown
from .grid import MAX_POINTS
from .runner import STARTS

KEYS = ("system", "master", "step", "start", "curves", "panels", "resonances", "base", "grid")


def load(path):
    """The configuration at ``path``, checked, with each system's points: ValueError naming the
    file and the key for anything wrong."""
    from ..master.algorithms import master_class
    from .grid import points_of

    config = _read(path)
    unknown = sorted(set(config) - set(KEYS))
    if unknown:
        raise ValueError(f"{path}: unknown key {', '.join(map(repr, unknown))}; a sweep configuration has "
                         f"{', '.join(KEYS)}")
    if "system" not in config or "grid" not in config:
        raise ValueError(f"{path}: a sweep configuration needs 'system' and a [grid] table")
    systems = config["system"] if isinstance(config["system"], list) else [config["system"]]
    if not systems or not all(isinstance(s, str) for s in systems):
        raise ValueError(f"{path}: system = {config['system']!r} must be a system name or a list of them")
    master = _typed(path, config, "master", str, MASTER)
    try:
        master_class(master)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    step = config.get("step")
    if step is not None and (isinstance(step, bool) or not isinstance(step, numbers.Real)
                             or not math.isfinite(step) or step <= 0):
        raise ValueError(f"{path}: step = {step!r} must be a finite time > 0 s")
    start = _typed(path, config, "start", str, "periodic")
    if start not in STARTS:
        raise ValueError(f"{path}: start = {start!r} is not one of {', '.join(STARTS)}")
    resonances = _typed(path, config, "resonances", bool, False)
    base = _typed(path, config, "base", dict, {})
    grid = _grid(path, _typed(path, config, "grid", dict, None))
    drawn = set(grid) | ({"system"} if len(systems) > 1 else set())
    curves, panels = (_typed(path, config, name, str, None) for name in ("curves", "panels"))
    for name, value in (("curves", curves), ("panels", panels)):
        if value is not None and value not in drawn:
            raise ValueError(f"{path}: {name} = {value!r} is not swept; it must be one of {', '.join(sorted(drawn))}")
    points = {}
    for system in systems:
        try:
            points[system] = points_of(system, grid, base)
        except ValueError as error:
            raise ValueError(f"{path}: system {system}: {error}") from None
    return {"system": config["system"], "grid": grid, "base": base, "master": master, "step": step, "start": start,
            "curves": curves, "panels": panels, "resonances": resonances, "points": points}


def _read(path):
    try:
        with open(path, "rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ValueError(f"{path}: is a folder, not a TOML file") from None
    except OSError as error:
        raise ValueError(f"{path}: cannot read it ({error.strerror or error})") from None
    except RecursionError:
        raise ValueError(f"{path}: nested deeper than a configuration can be (arrays or tables within each other "
                         "hundreds deep)") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: not valid TOML ({error})") from None


def _typed(path, config, name, kind, default):
    value = config.get(name, default)
    if value is not None and (not isinstance(value, kind) or (kind is not bool and isinstance(value, bool))):
        names = {str: "a string", bool: "true or false", dict: "a table"}
        raise ValueError(f"{path}: {name} = {value!r} must be {names[kind]}")
    return value


def _grid(path, table):
    if not table:
        raise ValueError(f"{path}: [grid] is empty; give each swept parameter a list or a {{start, stop, num}} range")
    grid = {}
    for name, values in table.items():
        if isinstance(values, dict):
            extra = sorted(set(values) - {"start", "stop", "num"})
            missing = sorted({"start", "stop", "num"} - set(values))
            if extra or missing:
                raise ValueError(f"{path}: grid.{name} range takes start, stop and num"
                                 + (f" (missing {', '.join(missing)})" if missing else "")
                                 + (f" (unknown {', '.join(extra)})" if extra else ""))
            num = values["num"]
            if isinstance(num, bool) or not isinstance(num, int) or num < 1:
                raise ValueError(f"{path}: grid.{name}.num = {shown(num)} must be a whole number >= 1")
            if num > MAX_POINTS:  # refused before its values are made (10**9 of them took 24 GB)
                raise ValueError(f"{path}: grid.{name}.num = {num} is more than a sweep runs ({MAX_POINTS:.0e} "
                                 "points): split the sweep")
            ends = (values["start"], values["stop"])
            if any(isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) for v in ends):
                raise ValueError(f"{path}: grid.{name} start and stop must be finite numbers, not {ends!r}")
            values = np.linspace(*ends, num).tolist()
        elif not isinstance(values, list) or not values:
            raise ValueError(f"{path}: grid.{name} = {values!r} must be a non-empty list or a {{start, stop, num}} range")
        grid[name] = values
    return grid
