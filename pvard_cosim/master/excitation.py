"""The step the rock's excitation needs. A fixed-step coupling samples the bit's motion once per
step; at fewer than a few samples per period of the excitation it aliases the motion into a
slower, wrong one (at 20000 rpm x 12 lobes a 1 ms step made x_top swing by 0.24 m where the
system FMU swings by 7 nm), and the energy check cannot see it: the exchange stays consistent,
it is the sampled motion that is wrong."""

import math
import warnings

from ..physics import excitation

# Samples per period of the excitation, at least, where the master chooses the step: the peak
# between two samples is missed by at most 1 - cos(pi / SAMPLES) of the amplitude (0.05 %).
SAMPLES = 100
# Fewer samples per period than this from a given step and a run is refused: at 15 samples
# (the "compliant" case at 20 ms) IJCSA is 1.5 % off the amplitude and Jacobi blows up.
FEWEST = 10


def period(values):
    """The period [s] of the rock's excitation (one lobe passing) at ``values`` (``rpm``,
    ``lobes``), or None where the string does not turn."""
    rpm, lobes = values.get("rpm", 0.0), values.get("lobes", 1)
    return excitation.period(rpm, lobes) if rpm > 0 else None


def sampling_step(period, step):
    """The step that puts a whole number of samples, at least SAMPLES, into each period and is no
    coarser than ``step``: every period then starts on a sample."""
    return period / max(SAMPLES, math.ceil(period / step - 1e-9))


def step_for(period, step, default, name="step"):
    """The communication step (``name``) of a run: ``step`` as given, checked against the
    excitation's ``period`` (refused below FEWEST samples per period, warned below SAMPLES); or,
    where none is given, the master's ``default`` made fine enough for SAMPLES per period."""
    if period is None:
        return step
    if step is None:
        return default if default <= period / SAMPLES else sampling_step(period, default)
    samples = period / step * (1 + 1e-9)  # period / SAMPLES is SAMPLES samples, whatever its last bit
    if samples < FEWEST:
        raise ValueError(f"{name} = {step:g} s gives {samples:.3g} samples per period of the rock's excitation "
                         f"({period:.3g} s: 60 / rpm / lobes); at least {FEWEST} are needed, {SAMPLES} for an accurate "
                         f"amplitude: {name} <= {period / SAMPLES:.3g} s, or leave it to the master")
    if samples < SAMPLES:
        warnings.warn(f"{name} = {step:g} s gives {samples:.3g} samples per period of the rock's excitation "
                      f"({period:.3g} s); expect amplitude errors of per cent; {SAMPLES} samples "
                      f"({name} <= {period / SAMPLES:.3g} s) keep the amplitude within 0.05 %", stacklevel=3)
    return step
