"""The report's data section: every CSV the study's folder holds, and the data dictionary of their
columns (:mod:`pvard_cosim.columns`), each column with the files that have it."""

import csv

from ..columns import COLUMNS


def columns_of(out):
    """{column: [files that have it]} over the CSVs in ``out``, in the order first met."""
    found = {}
    for path in sorted(out.rglob("*.csv")):
        with open(path, newline="") as file:
            header = next(csv.reader(file), [])
        for name in header:
            found.setdefault(name, []).append(path.relative_to(out).as_posix())
    return found


def data(report, out):
    report.files(sorted(p.relative_to(out) for p in out.rglob("*.csv")))
    found = columns_of(out)
    report.text("Every column of these files, its unit as stored (SI: the tables and figures above show mm and kN) "
                "and what it means (docs/data.md groups them):")
    rows = []
    for name, files in found.items():
        unit, meaning = COLUMNS.get(name, ("?", "not in the data dictionary (pvard_cosim/columns.py)"))
        where = files[0] if len(files) == 1 else f"{len(files)} files"
        rows.append([f"`{name}`", unit or "-", meaning, where])
    report.table(["column", "unit", "meaning", "in"], rows)
