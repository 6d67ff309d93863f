"""Tests of pvard_cosim.analysis.steady_state: when a run has settled, and when it is stopped as unsettled."""

import numpy as np
import pandas as pd
import pytest

from pvard_cosim.analysis.steady_state import SETTLE, STALL_FROM, persistence, settled_time, stalled

MODE = pd.DataFrame({"omega": [20.0], "zeta": [0.02]})  # a lightly damped mode, decay rate 0.4 / s


def test_a_decaying_transient_is_waited_out_until_its_remainder_is_below_the_settle_threshold():
    # a steady response plus a free transient of the mode: settled once what the transient still
    # has to change (its size at the start of a revolution) is below SETTLE of the amplitude, two
    # revolutions running: between the moment it is and three revolutions later
    period, amplitude, transient = 0.3, 1e-3, 3e-4
    decay, omega = 0.02 * 20.0, 20.0 * np.sqrt(1 - 0.02**2)
    t = np.arange(0.0, 40.0 + 1e-9, period / 100)
    x = amplitude * np.sin(2 * np.pi * t / period) + transient * np.exp(-decay * t) * np.sin(omega * t)
    settled = settled_time(pd.DataFrame({"time": t, "x_top": x}), period, persistence(MODE, period))
    gone = np.log(transient / (SETTLE * amplitude)) / decay  # when the transient is down to SETTLE
    assert gone <= settled <= gone + 3 * period
    steady = pd.DataFrame({"time": t, "x_top": amplitude * np.sin(2 * np.pi * t / period)})
    assert settled_time(steady, period, persistence(MODE, period)) == pytest.approx(3 * period)


def test_a_run_that_cannot_settle_in_time_is_stopped_as_unsettled_and_one_that_can_runs_on():
    period, amplitude, longest = 0.3, 1e-3, 40.0
    t = np.arange(0.0, longest + 1e-9, period / 100)
    steady = amplitude * np.sin(2 * np.pi * t / period)
    persist = persistence(MODE, period)

    def verdicts(x, until):  # stalled() at each check (every revolution) up to ``until``
        return [stalled({"time": t[:n], "x_top": x[:n]}, period, persist, longest)
                for n in range(100, len(t), 100) if t[n - 1] <= until]

    # the mode's transient (0.4 / s) settles well within the run: never stopped
    decaying = steady + 3e-4 * np.exp(-0.4 * t) * np.sin(20.0 * t)
    settled = settled_time({"time": t, "x_top": decaying}, period, persist)
    assert settled < longest and not any(verdicts(decaying, settled))
    # a response that beats at 5 % for ever (a locked or chaotic one), or whose transient decays
    # at 0.05 / s (it would need 2.5 times the run): stopped when judged, and not before
    for never in (steady + 5e-5 * np.sin(21.0 * t), steady + 3e-4 * np.exp(-0.05 * t) * np.sin(20.0 * t)):
        judged = verdicts(never, longest)
        first = judged.index(True)
        assert (first + 1) * period == pytest.approx(STALL_FROM * longest, abs=period)
