"""Steady-state metrics of one run. Periodic steady state is detected, not assumed: a transient
left in the response changes by the factor q = exp(lambda T) per revolution (lambda an eigenvalue
of the linearisation, T the revolution), so what it still has to change, its size now, is its
change over the last revolution, max |x(t) - x(t - T)|, times |q| / |1 - q| (a geometric
series). The response is settled once that is below ``SETTLE`` of the amplitude for
``CYCLES_SETTLED`` revolutions running, with q of the mode that lingers most. The waveform
difference sees a transient at any phase of a beat (an amplitude or a mean does not, at the
beat's turning points).

Every row is also checked: the coupling's energy residual over the steady revolution must stay
within ``ENERGY_TOLERANCE`` of the energy the couplings carried, and the stack may not be
compressed beyond its flat length or separated by more than the tool's travel."""

import math

import numpy as np

SETTLE = 2e-3  # what the transient may still change, relative to the amplitude
CYCLES_SETTLED = 2  # ... for this many successive revolutions
# A running point that cannot settle in time stops as unsettled once its run is STALL_FROM of the
# longest run: the largest change over a revolution in the last quarter of the run against that in
# the quarter before gives the transient's decay rate, and a rate that does not bring the change
# below the settle rule by STALL_BEYOND times the longest run will not settle in it (an impacting
# flat stack, a locked or chaotic response, a multiplier near -1). The slowest points that settle
# in the study took 27 s of 40; a transient that jumps to another orbit first grows (one near a
# fold peaked at 9 s and settled at 22 s): not judged before 15 s.
STALL_FROM, STALL_BEYOND = 0.375, 1.5
from ..physics import excitation
from ..master.energy import ENERGY_TOLERANCE, share_of  # per steady revolution here
from ..travel import outside
from .duty import DUTY

METRICS = ("x_top_amplitude", "delta_stack_min", "delta_stack_max", "F_bit_min", "F_bit_mean", "F_bit_max",
           "stroke_used", "energy_dissipated_per_cycle", "energy_error", "settled_time") + DUTY  # the numbers of a row


def whole_revolutions(t, period):
    """How many whole revolutions the times ``t`` cover."""
    return int(math.floor(t[-1] / period + 1e-9))


def cycles(frame, period, last=None):
    """Index arrays of the whole revolutions in ``frame`` (a DataFrame or {name: array}; each
    includes both its ends); ``last``: only the last that many (a check of a running point reads
    no more)."""
    t = np.asarray(frame["time"])
    count = whole_revolutions(t, period)
    edges = np.arange(0 if last is None else max(count - last, 0), count + 1) * period
    starts = np.searchsorted(t, edges[:-1] - 1e-9 * period, side="left")
    ends = np.searchsorted(t, edges[1:] + 1e-9 * period, side="right")
    return [np.arange(a, b) for a, b in zip(starts, ends)]


def time_mean(values, t):
    """The mean over time (samples may be uneven)."""
    return float(np.trapezoid(values, t) / np.ptp(t)) if len(t) > 1 else float(values[0])


def persistence(modes, period):
    """min |1 - q| / |q| over the modes (rows with omega [rad/s] and zeta): how little a transient
    of the mode that lingers most changes over a revolution, per unit of what it has left."""
    omega, zeta = modes["omega"].to_numpy(), modes["zeta"].to_numpy()
    # |1 - q| / |q| = |1/q - 1|; a mode that decays by e^-50 in a revolution is gone: cap it there
    decay = np.minimum(zeta * omega * period, 50.0)
    turn = omega * np.sqrt(np.clip(1 - zeta**2, 0, None)) * period
    return float(np.min(np.abs(np.exp(decay - 1j * turn) - 1))) if len(omega) else 1.0


def settled_time(frame, period, persist, latest=False):
    """The end of the first of ``CYCLES_SETTLED`` successive revolutions after which the transient
    has less than ``SETTLE`` of the amplitude left to change; NaN if there is none. ``persist``:
    :func:`persistence` of the system's modes at this period. ``latest``: judge only the last
    revolutions (a run checked every revolution stops at the first that settles)."""
    x, t = np.asarray(frame["x_top"]), np.asarray(frame["time"])
    revolutions = cycles(frame, period, CYCLES_SETTLED + 1 if latest else None)
    skipped = whole_revolutions(t, period) - len(revolutions)  # revolutions[k] is the run's skipped + k
    first = max(1, len(revolutions) - CYCLES_SETTLED) if latest else 1
    below = 0
    for k in range(first, len(revolutions)):
        now = revolutions[k]
        change = np.max(np.abs(x[now] - np.interp(t[now] - period, t, x)))
        amplitude = np.ptp(x[now]) / 2
        below = below + 1 if change / persist < SETTLE * max(amplitude, 1e-15) else 0
        if below >= CYCLES_SETTLED:
            return (skipped + k + 1) * period
    return math.nan


def stalled(frame, period, persist, longest):
    """Whether a running point's transient, at the rate it decayed over the second half of its
    run so far, cannot meet the settle rule (:func:`settled_time`) by ``STALL_BEYOND`` x
    ``longest`` seconds (judged from ``STALL_FROM`` x ``longest`` on). A heuristic, and it errs
    towards "unsettled": a transient still growing then (leaving an unstable orbit late), or a
    beat of two decaying modes slower than the quarters, is taken as not settling though it might
    by ``longest``; none of the study's points was (every converged flag compared)."""
    x, t = np.asarray(frame["x_top"]), np.asarray(frame["time"])
    now = t[-1]
    if now < STALL_FROM * longest or now < 4 * period:
        return False
    tail = np.searchsorted(t, now / 2)
    change = np.abs(x[tail:] - np.interp(t[tail:] - period, t, x))
    middle = np.searchsorted(t[tail:], 0.75 * now)
    before, latest = np.max(change[:middle]), np.max(change[middle:])
    last = t >= now - period
    threshold = SETTLE * persist * max(np.ptp(x[last]) / 2, 1e-15)
    if latest < threshold:
        return False
    if latest >= before:
        return True
    rate = math.log(before / latest) / (now / 4)  # per second, between the quarters
    # from the start of the last quarter (its largest change may lie there)
    return 0.75 * now + math.log(latest / threshold) / rate > STALL_BEYOND * longest


def steady_state(frame, rpm, amplitude, flat_at, travel, persist=1.0):
    """The metrics of the steady state and when the response settled. Settled: the last
    revolution. Not settled within the run (NaN, converged = False; e.g. the impact oscillation
    of a flat stack): the worst over the revolutions of the second half of the run, so that a
    flat stack reached in some revolutions is not missed by the last one. ``flat``
    (compression >= ``flat_at``) and ``lift_off`` describe this steady state; ``stroke_used`` is
    the largest compression over the tool's ``travel``; the mean force and the energies are per
    revolution; ``energy_error`` is the coupling's energy residual over the energy the couplings
    carried (NaN for a run without coupling). ``problem`` says why a row is not to be trusted,
    or is empty. ``rpm``: the excitation's cycles per minute (the rotary speed times the rock's
    lobes): a "revolution" here is one cycle of the excitation."""
    if rpm <= 0 or amplitude == 0:
        period, window, settled = None, [np.arange(len(frame))], 0.0
    else:
        period = excitation.period(rpm)
        revolutions = cycles(frame, period)
        if len(revolutions) < CYCLES_SETTLED + 1:
            raise ValueError(f"the run covers {len(revolutions)} revolutions; at least {CYCLES_SETTLED + 1} are needed")
        settled = settled_time(frame, period, persist)
        window = revolutions[-1:] if not math.isnan(settled) else revolutions[len(revolutions) // 2:]
    metrics = window_metrics(frame, window, rpm, amplitude, flat_at, travel)
    metrics.update(settled_time=settled, converged=bool(not math.isnan(settled)))
    metrics["problem"] = _problem(metrics, flat_at, travel)
    return metrics


def window_metrics(frame, window, rpm, amplitude, flat_at, travel):
    """The metrics of the revolutions ``window`` (index arrays of ``frame``): the amplitude is
    the largest half swing of x_top over them, the others the extremes and means over all."""
    x, force, time = (frame[c].to_numpy() for c in ("x_top", "F_bit", "time"))
    steady = np.unique(np.concatenate(window))
    (stack_min, stack_max), (force_min, force_max) = (_extremes(frame, name, steady) for name in ("delta_stack", "F_bit"))
    metrics = {
        "x_top_amplitude": float(max(np.ptp(x[r]) for r in window) / 2),
        "delta_stack_min": stack_min, "delta_stack_max": stack_max,
        "F_bit_min": force_min, "F_bit_mean": time_mean(force[steady], time[steady]), "F_bit_max": force_max,
        # a stack never compressed over the window (no weight on it: the LDS at wob = 0) used none of it
        "stroke_used": max(stack_max, 0.0) / travel, "flat": bool(stack_max >= flat_at), "lift_off": bool(stack_min <= 0.0),
    }
    metrics["energy_dissipated_per_cycle"], metrics["energy_error"] = _energies(frame, window, rpm, amplitude)
    return metrics


def _extremes(frame, name, rows):
    """(least, greatest) of ``name`` over ``rows``: from the FMU's own extremes between the rows
    (``<name>_low``/``_high``: every integrator step, kinks located), where the run has them, else
    from the samples (which miss a spike at a landing between two of them)."""
    if f"{name}_low" in frame:
        return float(np.min(frame[f"{name}_low"].to_numpy()[rows])), float(np.max(frame[f"{name}_high"].to_numpy()[rows]))
    values = frame[name].to_numpy()[rows]
    return float(np.min(values)), float(np.max(values))


def _energies(frame, window, rpm, amplitude):
    """Per revolution: what the rock put in (in steady state what the string dissipates), and the
    coupling's energy residual over the energy the couplings carried (the worst revolution)."""
    if rpm <= 0 or amplitude == 0:
        return 0.0, math.nan
    time, force = frame["time"].to_numpy(), frame["F_bit"].to_numpy()
    omega = excitation.omega(rpm)
    work = float(np.mean([np.trapezoid(-force[r] * amplitude * omega * np.cos(omega * time[r]), time[r])
                          for r in window]))
    if "energy_residual" not in frame:
        return work, math.nan
    residual, exchanged = (frame[c].to_numpy() for c in ("energy_residual", "energy_exchanged"))
    share = [share_of(residual[r[-1]] - residual[r[0]], exchanged[r[-1]] - exchanged[r[0]]) for r in window]
    return work, float(max(share))


def _problem(metrics, flat_at, travel):
    if metrics["energy_error"] > ENERGY_TOLERANCE:
        return (f"the coupling's energy residual is {metrics['energy_error']:.2g} of the energy it carried over a "
                f"steady revolution (allowed {ENERGY_TOLERANCE:g}): the co-simulation is not accurate here")
    return outside(metrics["delta_stack_min"], metrics["delta_stack_max"], flat_at, travel)


def peak(rows, segments=()):
    """(amplitude [m], rpm) of the largest stable orbit known at a setting: its settled ``rows``
    (a sweep's, ``converged``) and the stable branches of its continuation ``segments``; None
    where neither has one. An unsettled run is no orbit, so never a peak."""
    settled = rows[rows["converged"].astype(bool) & (rows["rpm"] > 0)]
    found = list(zip(settled["x_top_amplitude"], settled["rpm"]))
    for segment in segments:
        if segment["stable"]:
            found += list(zip(segment["x_top_amplitude"], segment["rpm"]))
    return tuple(map(float, max(found))) if found else None
