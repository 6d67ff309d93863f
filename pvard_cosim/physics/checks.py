"""Argument checks shared by the physics constructors: every refusal names the parameter,
the value and the allowed range."""

import math
import numbers


def check_range(name, value, low=-math.inf, high=math.inf, *, low_open=False, high_open=False):
    """Return ``value`` as a float if it is finite and lies in the range, else raise ``ValueError``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} = {value!r} must be a real number in {_interval(low, high, low_open, high_open)}")
    value = float(value)
    below = value <= low if low_open else value < low
    above = value >= high if high_open else value > high
    if not math.isfinite(value) or below or above:
        raise ValueError(f"{name} = {value:g} is outside the allowed range {_interval(low, high, low_open, high_open)}")
    return value


def check_positive(name, value):
    return check_range(name, value, 0.0, low_open=True)


# The largest count a model takes: an FMU's Integer (fmi2Integer, 32 bits).
MAX_COUNT = 2**31 - 1


def check_count(name, value, low=1):
    """Stacking counts and plate numbers: whole numbers from ``low`` to MAX_COUNT."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) \
            or value != int(value) or not low <= value <= MAX_COUNT:
        raise ValueError(f"{name} = {value!r} must be a whole number from {low} to {MAX_COUNT}")
    return int(value)


def _interval(low, high, low_open, high_open):
    return f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open or math.isinf(high) else ']'}"
