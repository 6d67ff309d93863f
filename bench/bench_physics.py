"""Cost of the constitutive laws on 10^6 points, per point, and as a ratio to a baseline run in
the same process: numpy evaluating one cubic polynomial on the same array (the least any
Almen–László evaluation can cost).

    python bench/bench_physics.py
"""

import timeit

import numpy as np

from pvard_cosim.physics import SpringStack, spring

POINTS = 1_000_000


def best_of(call, repeat=7):
    return min(timeit.repeat(call, number=1, repeat=repeat))


def main():
    disc = spring("9712K86")
    stack = SpringStack(disc, 20, 2, mu_edge=0.3, mu_surface=0.1)
    delta = np.linspace(-0.1, 1.1, POINTS) * stack.stroke
    dbar = delta / 20
    direction = np.sign(np.sin(np.linspace(0, 40 * np.pi, POINTS)))
    baseline = best_of(lambda: np.polyval([0.5, -1.5, 1.0, 0.1], dbar))
    cases = {
        "DiscSpring.load": lambda: disc.load(dbar),
        "SpringStack.load (friction)": lambda: stack.load(delta, direction),
        "SpringStack.tangent_stiffness (friction)": lambda: stack.tangent_stiffness(delta, direction),
    }
    print(f"{'case':42s} {'ns/point':>9s} {'x baseline':>10s}")
    print(f"{'numpy cubic polyval (baseline)':42s} {baseline / POINTS * 1e9:9.1f} {1.0:10.1f}")
    for name, call in cases.items():
        seconds = best_of(call)
        print(f"{name:42s} {seconds / POINTS * 1e9:9.1f} {seconds / baseline:10.1f}")


if __name__ == "__main__":
    main()
