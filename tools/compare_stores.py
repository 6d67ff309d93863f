"""Two main-job folders compared store by store, point by point: whether a change kept the answers.

    python tools/compare_stores.py docs/study results

Each CSV of the second folder against the same file of the first, rows matched by their grid
values (a store's rows come in the order they finished; rows only one side has are counted: a
sweep that stops a group at its first answer runs a timing-dependent few more), the advice tables apart (their rows follow the
judgement's order). Prints per file "same" or the columns that differ with their largest
difference, and per file the rows that differ by more than ``MOVED`` of their amplitude with their
converged flag: a settled row that moves is a changed answer, an unsettled one (an impacting stack
whose run never repeats) is not a value to begin with. Last, each stage's part of the report
(``stages/<stage>.json``: its texts, tables and figures' captions) block by block.
"""

import json
import sys
from pathlib import Path

import pandas as pd

TIMING = ("wall", "seconds", "elapsed", "cpu")
MOVED = 1e-4  # of a row's amplitude: the report prints amplitudes to 0.01 mm of about 10 mm


def keys_of(table):
    """A row's point: the grid columns (a store's first columns, up to its first metric) to 9
    digits (a resonance speed's last bits differ between runs and so does its ``point_key``)."""
    first = list(table.columns).index("x_top_amplitude") if "x_top_amplitude" in table else 3
    grid = table[table.columns[:first]]
    keys = grid.apply(lambda c: c.map(lambda v: f"{v:.9g}" if isinstance(v, float) else str(v))).agg("|".join, axis=1)
    return (keys + ("|" + table["branch"].astype(str) if "branch" in table else "")).to_numpy()


def compare(old, new):
    a, b = pd.read_csv(old), pd.read_csv(new)
    if list(a.columns) != list(b.columns):
        return f"columns differ: {list(a.columns)} against {list(b.columns)}", None
    a, b = (t.set_axis(keys_of(t)) for t in (a, b))
    first, second = a.index.difference(b.index), b.index.difference(a.index)
    only = [f"{len(first)} rows only in the first, {len(second)} only in the second"] if len(first) or len(second) else []
    common = a.index.intersection(b.index)
    a, b = a.loc[common], b.loc[common]
    differ = []
    for column in a.columns:
        if any(word in column for word in TIMING):
            continue
        x, y = a[column], b[column]
        if x.dtype.kind in "fib" and y.dtype.kind in "fib":
            x, y = x.astype(float), y.astype(float)
            unequal = ~((x == y) | (x.isna() & y.isna()))  # equal infinities are equal
            if unequal.any():
                differ.append(f"{column} {(x - y).abs()[unequal].max():.3g}")
        else:
            unequal = x.fillna("").astype(str) != y.fillna("").astype(str)
            if unequal.any():
                differ.append(f"{column} ({int(unequal.sum())} rows)")
    moved = None
    if "x_top_amplitude" in a and "converged" in a:
        share = (a["x_top_amplitude"] - b["x_top_amplitude"]).abs() / a["x_top_amplitude"].abs()
        rows = a[share > MOVED]
        moved = (f"{len(rows)} of the {len(common)} rows in both move by > {MOVED:g} of their amplitude, "
                 f"{int(rows['converged'].astype(bool).sum())} of them settled")
    said = "same" if not differ and not only else "differ: " + ", ".join(only + differ)
    return said, moved


def compare_in_order(old, new):
    """An advice table, whose order is the judgement's: the same rows in the same order, cell by cell."""
    a, b = pd.read_csv(old), pd.read_csv(new)
    if a.shape != b.shape or list(a.columns) != list(b.columns):
        return f"differ: {a.shape} against {b.shape}"
    columns = [c for c in a.columns if not any(word in c for word in TIMING)]
    cells = a[columns].astype(object).fillna("NA").astype(str) != b[columns].astype(object).fillna("NA").astype(str)
    changed = sorted({c for c in columns if cells[c].any()})
    return "same, row by row" if not changed else f"differ in {int(cells.values.sum())} cells: {', '.join(changed)}"


def main(old, new):
    old, new = Path(old), Path(new)
    for path in sorted(new.rglob("*.csv")):
        relative = path.relative_to(new)
        if relative.name.startswith("advice_") and relative.parent == Path(".") and (old / relative).exists():
            print(f"{relative}: {compare_in_order(old / relative, path)}")  # an advice table: row by row
            continue
        if not (old / relative).exists():
            print(f"{relative}: new")
            continue
        said, moved = compare(old / relative, path)
        print(f"{relative}: {said}" + (f"; {moved}" if moved else ""))
    for path in sorted(old.rglob("*.csv")):
        if not (new / path.relative_to(old)).exists():
            print(f"{path.relative_to(old)}: gone")
    for path in sorted((old / "stages").glob("*.json")):  # each stage's part of the report
        other = new / "stages" / path.name
        if other.exists():
            a, b = (json.loads(p.read_text())["blocks"] for p in (path, other))
            changed = [k for k, (x, y) in enumerate(zip(a, b)) if x != y]
            print(f"report stage {path.stem}: " + ("the same blocks (its time apart)" if a == b else
                  f"{len(a)} against {len(b)} blocks, blocks {changed} differ"))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(*sys.argv[1:])
