"""Steady-state metrics of one run: periodic steady state is detected cycle by cycle (the
top-displacement amplitude and mean change by less than ``SETTLE`` of the amplitude between
successive revolutions), not assumed from the duration."""

import math

import numpy as np

SETTLE = 2e-3  # relative cycle-to-cycle change that counts as settled
CYCLES_SETTLED = 3  # ... for this many successive revolutions


def cycles(frame, period):
    """Index arrays of the whole revolutions in ``frame``."""
    t = frame["time"].to_numpy()
    count = int(math.floor(t[-1] / period + 1e-9))
    return [np.flatnonzero((t >= k * period - 1e-12) & (t <= (k + 1) * period + 1e-12)) for k in range(count)]


def steady_state(frame, rpm, amplitude, stroke):
    """The metrics of the last revolution, and when the response settled (NaN and converged =
    False when it did not within the run)."""
    x, delta, force = (frame[c].to_numpy() for c in ("x_top", "delta_stack", "F_bit"))
    if rpm <= 0 or amplitude == 0:
        period, last, settled = None, np.arange(len(x)), 0.0
    else:
        period = 60.0 / rpm
        revolutions = cycles(frame, period)
        if len(revolutions) < CYCLES_SETTLED + 1:
            raise ValueError(f"the run covers {len(revolutions)} revolutions; at least {CYCLES_SETTLED + 1} are needed")
        stats = np.array([(np.ptp(x[r]) / 2, np.mean(x[r])) for r in revolutions])
        scale = max(stats[-1, 0], 1e-12)
        change = np.max(np.abs(np.diff(stats, axis=0)), axis=1) / scale
        settled_cycle = _first_run_below(change, SETTLE, CYCLES_SETTLED)
        settled = math.nan if settled_cycle is None else (settled_cycle + 1) * period
        last = revolutions[-1]
    time = frame["time"].to_numpy()
    metrics = {
        "x_top_amplitude": float(np.ptp(x[last]) / 2),
        "delta_stack_min": float(np.min(delta[last])), "delta_stack_max": float(np.max(delta[last])),
        "F_bit_min": float(np.min(force[last])), "F_bit_mean": float(np.mean(force[last])),
        "F_bit_max": float(np.max(force[last])),
        "stroke_used": float(np.max(delta[last]) / stroke),
        "settled_time": settled, "converged": bool(not math.isnan(settled)),
    }
    metrics["flat"] = bool(np.max(delta) >= stroke)      # anywhere in the run
    metrics["lift_off"] = bool(np.min(delta) <= 0.0)
    if period is None:
        metrics["energy_dissipated_per_cycle"] = 0.0
    else:
        # in steady state what the rock puts in per revolution is what the string dissipates
        omega = 2 * math.pi * rpm / 60
        rock_velocity = amplitude * omega * np.cos(omega * time[last])
        metrics["energy_dissipated_per_cycle"] = float(np.trapezoid(-force[last] * rock_velocity, time[last]))
    return metrics


def _first_run_below(values, limit, length):
    run = 0
    for k, value in enumerate(values):
        run = run + 1 if value < limit else 0
        if run >= length:
            return k - length + 1
    return None
