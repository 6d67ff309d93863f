"""Do the corners of the advisor's box bound its inside? For each recommendation of an advice
table (``advice_<system>.csv``, as ``pvard-cosim advise`` writes it), the index of the orbit a rig
reaches on a grid of 3 points per side of (speed, zeta, amplitude, mu) inside the box (81 points),
co-simulated by the sweep, against the worst case the advisor found at the corners.

    python examples/advice_inside_box.py docs/advice/advice_CompliantSDS.csv

Prints, per recommendation, the lowest index inside and where, whether any point breaks a
constraint, and whether the index falls monotonically along each side of the box towards the
corner of the least response (more damping, more friction, less rock).
"""

import itertools
import sys

import numpy as np
import pandas as pd

from pvard_cosim import sweep
from pvard_cosim.advisor import CONSTRAINTS, RIGS, Box, index_of


def inside(system, row, box=Box(), sides=3, hours=100.0):
    setting = {n: row[n].item() if hasattr(row[n], "item") else row[n] for n in (*RIGS[system].search, "amplitude")}
    steps = np.linspace(-1, 1, sides)
    points = []
    for r, z, a, m in itertools.product(steps, repeat=4):
        mu = box.mu[0] + (m + 1) / 2 * (box.mu[1] - box.mu[0])
        points.append({**setting, "rpm": float(row["rpm"]) * (1 + r * box.rpm), "zeta": setting["zeta"] * (1 + z * box.zeta),
                       "amplitude": setting["amplitude"] * (1 + a * box.amplitude), "mu_e": mu, "mu_s": mu})
    rows = sweep.run_points(system, points, bistable=False, progress=False)
    return index_of(system, rows, hours)


def monotone(rows, column, others):
    """Along ``column``, at every combination of the ``others``: the share of lines where the
    index moves one way only (towards less response as the damping, friction grow, the rock falls)."""
    lines = rows.sort_values(column).groupby([rows[o].round(9) for o in others])["index"]
    return float(np.mean([bool(np.all(np.diff(v.to_numpy()) >= -1e-9) or np.all(np.diff(v.to_numpy()) <= 1e-9))
                          for _, v in lines]))


def main(path):
    table = pd.read_csv(path)
    system = "CompliantLDS" if "spring" in table else "CompliantSDS"
    for _, row in table[table["verdict"] == "recommended"].iterrows():
        rows = inside(system, row)
        lowest = rows.loc[rows["index"].idxmin()]
        flags = rows[list(CONSTRAINTS)].astype(bool).any(axis=1)
        print(f"{system} at {row['rpm']:g} rpm: worst case at the corners {row['worst_index']:.4f}; inside "
              f"({len(rows)} points) lowest {lowest['index']:.4f} at rpm {lowest['rpm']:.1f}, zeta {lowest['zeta']:.3g}, "
              f"amplitude {lowest['amplitude'] * 1e3:.3g} mm, mu {lowest['mu_e']:.3g}; {int(flags.sum())} points break "
              "a constraint; the index moves one way along "
              + ", ".join(f"{c}: {monotone(rows, c, [o for o in ('rpm', 'zeta', 'amplitude', 'mu_e') if o != c]):.0%}"
                          for c in ("zeta", "amplitude", "mu_e"))
              + " of the lines")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/advice/advice_CompliantSDS.csv")
