"""Steady-state metrics of one run: periodic steady state is detected cycle by cycle (the
top-displacement amplitude and mean change by less than ``SETTLE`` of the amplitude between
successive revolutions, for ``CYCLES_SETTLED`` revolutions), not assumed from the duration."""

import math

import numpy as np

SETTLE = 2e-3  # relative cycle-to-cycle change that counts as settled
CYCLES_SETTLED = 3  # ... for this many successive revolutions
METRICS = ("x_top_amplitude", "delta_stack_min", "delta_stack_max", "F_bit_min", "F_bit_mean", "F_bit_max",
           "stroke_used", "energy_dissipated_per_cycle", "settled_time")  # the numbers of a row


def cycles(frame, period):
    """Index arrays of the whole revolutions in ``frame`` (each includes both its ends)."""
    t = frame["time"].to_numpy()
    count = int(math.floor(t[-1] / period + 1e-9))
    edges = np.arange(count + 1) * period
    starts = np.searchsorted(t, edges[:-1] - 1e-12, side="left")
    ends = np.searchsorted(t, edges[1:] + 1e-12, side="right")
    return [np.arange(a, b) for a, b in zip(starts, ends)]


def time_mean(values, t):
    """The mean over time (samples may be uneven)."""
    return float(np.trapezoid(values, t) / np.ptp(t)) if len(t) > 1 else float(values[0])


def revolution_means(t, x, period, count):
    """The mean of the piecewise-linear x(t) over each of ``count`` revolutions, integrated
    exactly between the revolution boundaries (which fall between samples: summing whole
    samples instead gives an error of order step / period that beats with the sampling)."""
    cumulative = np.concatenate(([0.0], np.cumsum(np.diff(t) * (x[1:] + x[:-1]) / 2)))
    edges = np.arange(count + 1) * period
    i = np.clip(np.searchsorted(t, edges, side="right") - 1, 0, len(t) - 2)
    s, h = edges - t[i], t[i + 1] - t[i]
    integral = cumulative[i] + x[i] * s + (x[i + 1] - x[i]) * s ** 2 / (2 * h)
    return np.diff(integral) / period


def settled_time(frame, period):
    """When the response became periodic: the start of the first of ``CYCLES_SETTLED``
    successive revolution-to-revolution changes below ``SETTLE``; NaN if it has not."""
    x, t = frame["x_top"].to_numpy(), frame["time"].to_numpy()
    revolutions = cycles(frame, period)
    if len(revolutions) < CYCLES_SETTLED + 1:
        return math.nan
    stats = np.column_stack(([np.ptp(x[r]) / 2 for r in revolutions], revolution_means(t, x, period, len(revolutions))))
    scale = max(stats[-1, 0], 1e-12)
    change = np.max(np.abs(np.diff(stats, axis=0)), axis=1) / scale
    below = 0
    for k, value in enumerate(change):
        below = below + 1 if value < SETTLE else 0
        if below >= CYCLES_SETTLED:
            return (k - CYCLES_SETTLED + 2) * period
    return math.nan


def steady_state(frame, rpm, amplitude, flat_at, travel, since=0.0):
    """The metrics of the steady state and when the response settled. Settled: the last
    revolution. Not settled within the run (NaN, converged = False; e.g. the impact oscillation
    of a flat stack): the worst over every revolution from ``since`` (once the start has died
    away), so that a flat stack reached in some revolutions is not missed by the last one.
    ``flat`` (compression >= ``flat_at``) and ``lift_off`` describe this steady state, not the
    start-up (which the study's impulsive start exaggerates); ``stroke_used`` is the largest
    compression over the tool's ``travel``; the mean force and the energy are per revolution."""
    x, delta, force = (frame[c].to_numpy() for c in ("x_top", "delta_stack", "F_bit"))
    time = frame["time"].to_numpy()
    if rpm <= 0 or amplitude == 0:
        period, window, settled = None, [np.arange(len(x))], 0.0
    else:
        period = 60.0 / rpm
        revolutions = cycles(frame, period)
        if len(revolutions) < CYCLES_SETTLED + 1:
            raise ValueError(f"the run covers {len(revolutions)} revolutions; at least {CYCLES_SETTLED + 1} are needed")
        settled = settled_time(frame, period)
        window = revolutions[-1:] if not math.isnan(settled) else \
            [r for r in revolutions[:-1] if time[r[0]] >= since - 1e-12] + revolutions[-1:]
    steady = np.unique(np.concatenate(window))
    metrics = {
        "x_top_amplitude": float(max(np.ptp(x[r]) for r in window) / 2),
        "delta_stack_min": float(np.min(delta[steady])), "delta_stack_max": float(np.max(delta[steady])),
        "F_bit_min": float(np.min(force[steady])), "F_bit_mean": time_mean(force[steady], time[steady]),
        "F_bit_max": float(np.max(force[steady])),
        "stroke_used": float(np.max(delta[steady]) / travel),
        "settled_time": settled, "converged": bool(not math.isnan(settled)),
        "flat": bool(np.max(delta[steady]) >= flat_at), "lift_off": bool(np.min(delta[steady]) <= 0.0),
    }
    if period is None:
        metrics["energy_dissipated_per_cycle"] = 0.0
    else:
        # in steady state what the rock puts in per revolution is what the string dissipates
        omega = 2 * math.pi * rpm / 60
        work = [np.trapezoid(-force[r] * amplitude * omega * np.cos(omega * time[r]), time[r]) for r in window]
        metrics["energy_dissipated_per_cycle"] = float(np.mean(work))
    return metrics
