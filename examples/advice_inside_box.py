"""Do the samples of the advisor's box bound its inside? For each recommendation of an advice
table (``advice_<system>.csv``, as ``pvard-cosim advise`` writes it), the index of the orbit a rig
reaches on a grid of 3 points per side of (speed, zeta, amplitude, mu) inside the box (81 points),
co-simulated by the sweep, against the worst case the advisor found by continuation.

    python examples/advice_inside_box.py docs/advice/advice_CompliantSDS.csv

Prints, per recommendation, the lowest index at the grid's corners and anywhere on it (the same
engine, so that the two compare), whether any point breaks a constraint, and how far the index
reverses along each side of the box (where the corners do not bound the inside).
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


def reversal(rows, column, others):
    """Along ``column``, at every combination of the ``others``: the largest reversal of the
    index (the smaller of its total rise and its total fall along the line), as a share of the
    line's largest index, and how many lines reverse by more than 1e-3 of it."""
    shares = []
    for _, line in rows.groupby([rows[o].round(9) for o in others]):
        steps = np.diff(line.sort_values(column)["index"].to_numpy())
        shares.append(abs(min(steps[steps > 0].sum(), -steps[steps < 0].sum())) / line["index"].abs().max())
    return max(shares), sum(s > 1e-3 for s in shares), len(shares)


def main(path):
    table = pd.read_csv(path)
    system = "CompliantLDS" if "spring" in table else "CompliantSDS"
    for _, row in table[table["verdict"] == "recommended"].iterrows():
        rows = inside(system, row)
        middle = np.column_stack([np.isclose(rows[c], v) for c, v in
                                  (("rpm", row["rpm"]), ("zeta", row["zeta"]), ("amplitude", row["amplitude"]),
                                   ("mu_e", rows["mu_e"].median()))]).any(axis=1)
        lowest = rows.loc[rows["index"].idxmin()]
        flags = rows[list(CONSTRAINTS)].astype(bool).any(axis=1)
        print(f"{system} at {row['rpm']:g} rpm: the advisor's worst case {row['worst_index']:.4f}; the grid's "
              f"({len(rows)} points) lowest at its 16 corners {rows.loc[~middle, 'index'].min():.4f}, anywhere "
              f"{lowest['index']:.4f} (at {lowest['rpm']:.1f} rpm, zeta {lowest['zeta']:.3g}, amplitude "
              f"{lowest['amplitude'] * 1e3:.3g} mm, mu {lowest['mu_e']:.3g}); {int(flags.sum())} points break a "
              "constraint")
        for column in ("zeta", "amplitude", "mu_e"):
            share, lines, count = reversal(rows, column, [c for c in ("rpm", "zeta", "amplitude", "mu_e") if c != column])
            print(f"  along {column}: {lines} of {count} lines reverse by more than 1e-3 of the index, the most by "
                  f"{share:.2%}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/advice/advice_CompliantSDS.csv")
