"""One check of what a user gives a run, shared by every entry point (``cosimulate``, the
reference, sweeps, maps, the CLI, TOML files), so that a bad value is refused before any work
with the same message everywhere: the parameter's name, the value and the allowed range.

A system's parameters are the ones its system FMU declares: top-level names
(``I``, ``zeta``, ``rpm``, ...) and the paths of its components' parameters (``top.s_start``,
``drill.formation.c``). A value must be a real number (``True`` and ``"20"`` are not), finite,
whole where the model says Integer, inside the declared range, and the physics must hold it
(the stack carries the weight before it is flat, an LDS stack fits the tool: the constructors of
:mod:`pvard_cosim.physics` say so).
"""

import itertools
import math
import numbers
import reprlib
from collections.abc import Iterable, Mapping, Sized
from dataclasses import dataclass
from functools import lru_cache

from .catalog import FMUS, description, model_variables, systems
from .lumped import make, start_names
from .physics.rig import MAX_RPM

# What one run may record: rows x about ten columns x 8 bytes, ~1 GB. A longer run is refused
# before it starts; a coarser output interval makes it fit.
MAX_ROWS = 10_000_000
INT_MIN, INT_MAX = -2**31, 2**31 - 1  # an fmi2Integer


@dataclass(frozen=True)
class Declared:
    name: str
    integer: bool
    low: float
    high: float
    low_open: bool
    unit: str

    def range(self):
        low, high = (f"{v:g}" if math.isinf(v) or not self.integer else str(int(v)) for v in (self.low, self.high))
        return f"{'(' if self.low_open else '['}{low}, {high}{')' if math.isinf(self.high) else ']'}"


def declaration(name, variable, strict=False):
    """The :class:`Declared` of an FMU's ScalarVariable (fmpy's), under ``name``; an Integer's
    range is at most what an fmi2Integer (32 bits) holds."""
    low = -math.inf if variable.min is None else float(variable.min)
    high = math.inf if variable.max is None else float(variable.max)
    integer = variable.type == "Integer"
    if integer:
        low, high = max(low, INT_MIN), min(high, INT_MAX)
    return Declared(name, integer, low, high, strict, variable.unit or "1")


@lru_cache(maxsize=None)
def declared(system):
    """``{name: Declared}`` of ``system``: its top-level parameters first, then its components',
    as its system FMU declares them (the strict lower bounds from its coupling description)."""
    coupling = description(system)
    variables = model_variables(FMUS / f"{system}.fmu")
    strict = set(coupling["strict"])
    return {name: declaration(name, variables[name], name in strict) for name in coupling["parameters"]}


def check_system(system):
    """``system`` if it names one of our systems, or ValueError naming the ones there are."""
    known = systems()
    if isinstance(system, str) and system in known:
        return system
    close = [k for k in known if isinstance(system, str) and k.lower() == system.strip().lower()]
    hint = f" (did you mean {close[0]}?)" if close else ""
    raise ValueError(f"system {shown(system)} is not one of {', '.join(known)}{hint}")


def top_level(system):
    return [n for n in declared(system) if "." not in n]


def check_value(system, name, value):
    """``value`` of parameter ``name`` as the model takes it (int for an Integer), or ValueError."""
    known = declared(check_system(system))
    if name not in known:
        raise ValueError(f"{system} has no parameter {shown(name)}; it has {', '.join(top_level(system))} "
                         "(and the paths of its components' parameters, e.g. top.s_start)")
    return check_declared(known[name], value)


def check_declared(spec, value):
    """``value`` as the declaration ``spec`` takes it: a real number (int for an Integer), finite,
    inside the declared range; or ValueError naming it."""
    name = spec.name
    kind = "a whole number" if spec.integer else "a number"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} = {shown(value)} must be {kind} in {spec.range()}")
    try:
        value = float(value)
    except OverflowError:  # an int beyond any float
        value = math.inf if value > 0 else -math.inf
    below = value <= spec.low if spec.low_open else value < spec.low
    if not math.isfinite(value) or below or value > spec.high:
        raise ValueError(f"{name} = {value:g} is outside the allowed range {spec.range()}")
    if spec.integer:
        if value != int(value):
            raise ValueError(f"{name} = {value:g} must be a whole number in {spec.range()}")
        return int(value)
    return value


def check_values(system, parameters):
    """Every value of ``parameters`` checked by :func:`check_value`; the physics not yet."""
    check_system(system)
    if parameters is not None and not isinstance(parameters, Mapping):
        raise ValueError(f"parameters = {shown(parameters)} must be a table of name -> value, e.g. {{'I': 20}}")
    return {name: check_value(system, name, value) for name, value in (parameters or {}).items()}


def check(system, parameters):
    """``parameters`` checked value by value and then by the physics; returned as the model takes them."""
    values = check_values(system, parameters)
    check_physics(system, values)
    return values


# Parameters that enter no limit together with another one: the rock's motion and the rubbers'
# damping. A grid's physics is checked once per setting of the others.
UNCOUPLED = ("rpm", "amplitude", "zeta")


def check_physics(system, values):
    """The physics' limits of an already checked set of values: the lumped model is built from
    them (it knows the top-level names and the start state)."""
    own = set(start_names(system))
    make(system, {n: v for n, v in values.items() if "." not in n or n in own})


def plain(value):
    """A NumPy scalar (a table's cell) as the Python number it holds; anything else as it is."""
    return value.item() if hasattr(value, "item") else value


def shown(value):
    """``value`` as an error message shows it: its repr, cut short where long or deeply nested."""
    return reprlib.repr(value)


def check_grid(grid, limit, what="grid"):
    """``grid`` (parameter -> values) as parameter -> list of distinct values, its full factorial
    at most ``limit`` points; refused, naming the entry, before more than ``limit`` values of an
    entry are materialised (a range or a generator of 1e12 speeds is refused, not listed)."""
    if not isinstance(grid, Mapping) or not grid:
        raise ValueError(f"{what} = {shown(grid)} must be a non-empty table of parameter -> list of values")
    lists = {}
    for name, values in grid.items():
        if not isinstance(name, str):
            raise ValueError(f"{what} key {shown(name)} must be a parameter's name (a string)")
        if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, Iterable):
            raise ValueError(f"{what}[{name!r}] = {shown(values)} must be a non-empty list of values")
        listed = list(itertools.islice(values, limit + 1)) if not isinstance(values, Sized) or len(values) <= limit \
            else values
        if len(listed) > limit:
            raise ValueError(f"{what}[{name!r}] has more than {limit:.0e} values, the most the {what} takes: split it")
        if not listed:
            raise ValueError(f"{what}[{name!r}] = {shown(values)} must be a non-empty list of values")
        numbers_seen = [float(v) for v in listed if isinstance(v, numbers.Real) and not isinstance(v, bool)]
        if len(set(numbers_seen)) < len(numbers_seen):
            twice = next(v for v in numbers_seen if numbers_seen.count(v) > 1)
            raise ValueError(f"{what}[{name!r}] lists {twice:g} more than once: each value is run once")
        lists[name] = listed
    count = math.prod(len(v) for v in lists.values())
    if count > limit:
        raise ValueError(f"the {what} has {count:,} points; at most {limit:,}: split it")
    return lists


def check_points(system, points):
    """Each point of a sweep checked as :func:`check`, quickly for large grids: every distinct
    value once, the physics once per setting of the coupled parameters. Returns the points as
    the model takes them; the first bad one is refused, named by its position."""
    seen_values, seen_settings, seen_points, checked = {}, set(), {}, []
    for index, point in enumerate(points):
        try:
            if not isinstance(point, dict):
                raise ValueError(f"a point must be a dict of parameter values, not {shown(point)}")
            values = {}
            for name, value in point.items():
                if not isinstance(value, (numbers.Number, str)):  # a list, a dict...: refused, not cached
                    values[name] = check_value(system, name, value)
                    continue
                token = (name, type(value).__name__, value)
                if token not in seen_values:
                    seen_values[token] = check_value(system, name, value)
                values[name] = seen_values[token]
            setting = {n: v for n, v in values.items() if n not in UNCOUPLED}
            token = tuple(sorted(setting.items()))
            if token not in seen_settings:
                check_physics(system, setting)
                seen_settings.add(token)
            token = tuple(sorted(values.items()))
            if token in seen_points:
                raise ValueError(f"it repeats point {seen_points[token] + 1}: each point is run once")
            seen_points[token] = index
        except ValueError as error:
            raise ValueError(f"point {index + 1} of {len(points)} ({_shown(point)}): {error}") from None
        checked.append(values)
    return checked


def _shown(point):
    # a name as long as a page is cut short too
    return (", ".join(f"{n if len(str(n)) <= 40 else shown(n)} = {shown(v)}" for n, v in point.items())
            if isinstance(point, dict) else shown(point))


def check_time(name, value, *, zero=False):
    """A duration or step [s]: a finite number > 0 (>= 0 with ``zero``)."""
    try:  # an int beyond a float's range (10**400) is not finite either
        finite = not isinstance(value, bool) and isinstance(value, numbers.Real) and math.isfinite(value)
    except OverflowError:
        finite = False
    if not finite or value < 0 or (value == 0 and not zero):
        raise ValueError(f"{name} = {shown(value)} must be a finite time {'>=' if zero else '>'} 0 s")
    return float(value)


def check_flag(name, value):
    """A switch: True or False (a string "no" is not False)."""
    if not isinstance(value, bool):
        raise ValueError(f"{name} = {shown(value)} must be True or False")
    return value


def check_whole(name, value, low=1):
    """A count of the API's own (points, orbits): a whole number >= ``low``, not a bool."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
        raise ValueError(f"{name} = {shown(value)} must be a whole number >= {low}")
    return int(value)


def check_run(stop_time, output_interval=None, step=None):
    """A run's times: stop_time, output_interval and step finite and > 0, and no more rows to
    record than :data:`MAX_ROWS`."""
    stop_time = check_time("stop_time", stop_time)
    if step is not None:
        step = check_time("step", step)
        if step > stop_time:
            raise ValueError(f"step = {step:g} s is longer than the run, stop_time = {stop_time:g} s")
    if output_interval is not None:
        output_interval = check_time("output_interval", output_interval)
    check_rows(stop_time, output_interval or step)
    return stop_time, output_interval, step


def check_rows(stop_time, interval):
    """No more rows to record than :data:`MAX_ROWS` at one per ``interval`` [s] (None: unknown yet)."""
    if interval is not None and stop_time / interval > MAX_ROWS:
        raise ValueError(f"stop_time = {stop_time:g} s at {interval:g} s per row is {stop_time / interval:.3g} rows "
                         f"(about {stop_time / interval * 80 / 1e9:.3g} GB); at most {MAX_ROWS:.0e}: "
                         "shorten the run or raise output_interval")


def number_pair(name, value, what):
    """``value`` as two floats (low, high), or a ValueError saying it must be ``what``."""
    try:
        if isinstance(value, (str, bytes)) or any(isinstance(v, (str, bool)) for v in value):
            raise TypeError
        low, high = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {shown(value)} must be {what}") from None
    return low, high


def check_speed_range(rpm):
    """(low, high) [rpm] of a speed range: two finite numbers, 0 < low < high."""
    low, high = number_pair("rpm", rpm, "a range (low, high) [rpm]")
    if not (math.isfinite(low) and math.isfinite(high) and 0 < low < high <= MAX_RPM):
        raise ValueError(f"rpm = ({low:g}, {high:g}) must be a range 0 < low < high <= {MAX_RPM:g} [rpm]")
    return low, high
