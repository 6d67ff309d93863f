"""The error of a run's reported extremes (the stack's range, the bit force's) against the
reference ODE sampled every 20 us, at points where the stack lands every revolution: the
system FMU and the co-simulation at its default step and at 0.2 ms, each read from the FMUs'
own extremes between the samples (``*_low``/``*_high``) and from the samples alone.

    python tools/extremes_error.py [lds] [sds]   # both: about 10 min on 2 cores (the reference's fine output)
"""

import sys

import numpy as np

from pvard_cosim import cosimulate, reference
from pvard_cosim.master import simulate_system_fmu

POINTS = {  # issue 29's LDS point, whose bit bounces; Figure 34's lift-off point (validation's)
    "lds": ("CompliantLDS, spring 3, I = 20, J = 2, wob 5 kN, zeta 0.15, a 0.5 mm, 604 rpm", "CompliantLDS",
            {"spring": 3, "I": 20, "J": 2, "wob": 5e3, "zeta": 0.15, "amplitude": 0.5e-3, "rpm": 604.0}),
    "sds": ("CompliantSDS, zeta 0.15, a 1.4 mm, 280 rpm (Figure 34: the stack lifts off and lands)", "CompliantSDS",
            {"plates": 0, "zeta": 0.15, "amplitude": 1.4e-3, "rpm": 280.0}),
}
STOP, REVOLUTIONS, FINE = 8.0, 3, 2e-5


def extremes(frame, rpm, tracked):
    """(amplitude, F_bit min, F_bit max, delta min, delta max) over the last revolutions."""
    t = frame["time"].to_numpy()
    last = t >= t[-1] - REVOLUTIONS * 60.0 / rpm
    column = lambda name, end: frame[f"{name}_{end}" if tracked else name].to_numpy()[last]
    return (np.ptp(frame["x_top"].to_numpy()[last]) / 2, column("F_bit", "low").min(), column("F_bit", "high").max(),
            column("delta_stack", "low").min(), column("delta_stack", "high").max())


def main(names):
    for label, system, parameters in (POINTS[name] for name in names or POINTS):
        truth = extremes(reference.solve(system, stop_time=STOP, parameters=parameters, output_interval=FINE),
                         parameters["rpm"], False)
        swing = truth[2] - truth[1]
        print(f"{label}: reference amplitude {truth[0] * 1e3:.4f} mm, bit force {truth[1]:.1f} to {truth[2]:.1f} N, "
              f"stack {truth[3] * 1e3:.4f} to {truth[4] * 1e3:.4f} mm")
        print("| engine | read from | amplitude | F_bit min | F_bit max | stack min | stack max |")
        print("|---|---|---|---|---|---|---|")
        runs = {"system FMU": simulate_system_fmu(system, stop_time=STOP, parameters=parameters),
                "co-simulation, 1 ms": cosimulate(system, stop_time=STOP, parameters=parameters),
                "co-simulation, 0.2 ms": cosimulate(system, stop_time=STOP, parameters=parameters, step=2e-4)}
        for name, run in runs.items():
            for tracked in (True, False):
                found = extremes(run, parameters["rpm"], tracked)
                print(f"| {name} | {'its extremes' if tracked else 'its samples'} | {(found[0] / truth[0] - 1) * 100:+.3f} % | "
                      f"{found[1]:.1f} N ({found[1] - truth[1]:+.1f}) | {found[2]:.1f} N ({found[2] - truth[2]:+.1f}) | "
                      f"{(found[3] - truth[3]) * 1e6:+.2f} um | {(found[4] - truth[4]) * 1e6:+.2f} um |")
        print(f"(force differences in N; the bit force swings {swing:.0f} N)\n")


if __name__ == "__main__":
    main(sys.argv[1:])
