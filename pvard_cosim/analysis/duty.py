"""What a steady state does to the discs (:mod:`pvard_cosim.physics.fatigue`): the stresses of
the cycle at the critical point, the fatigue life in cycles and hours, and the preload."""

import math

from ..physics.fatigue import MPA, fatigue_life, preload_ok
from ..lumped import make

DUTY = ("stress_max", "stress_range", "cycles_to_failure", "hours_to_failure")  # numbers of a row
DUTY_FLAGS = ("preload_ok", "long_life")


def disc_duty(system, parameters, metrics):
    """stress_max and stress_range [MPa] at point II or III, cycles_to_failure (the 2e6 line when
    ``long_life``: fatigue resistant by the standard; NaN where not estimated), hours_to_failure
    at the excitation's frequency (rpm / 60 x lobes cycles per second), preload_ok (the static
    compression is at least the standard's minimum preload). NaN and False without a stack."""
    none = {**dict.fromkeys(DUTY, math.nan), **dict.fromkeys(DUTY_FLAGS, False)}
    model = make(system, parameters)
    stack = getattr(model, "stack", None)
    if stack is None or not all(math.isfinite(metrics[k]) for k in ("delta_stack_min", "delta_stack_max")):
        return none
    disc, series = stack.disc, stack.series
    per_disc = [min(max(metrics[k] / series, 0.0), disc.free_height) for k in ("delta_stack_min", "delta_stack_max")]
    life = fatigue_life(disc, *per_disc)
    frequency = model.rock.omega / (2 * math.pi)  # cycles per second of the excitation
    hours = life.cycles / frequency / 3600 if frequency > 0 else math.inf
    return {"stress_max": life.upper / MPA, "stress_range": life.stress_range / MPA, "cycles_to_failure": life.cycles,
            "hours_to_failure": hours, "preload_ok": preload_ok(disc, model.delta0 / series),
            "long_life": life.long_life}
