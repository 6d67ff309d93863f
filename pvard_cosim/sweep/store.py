"""Results written as they arrive, so that an interrupted sweep resumes with only the missing
points. ``.csv``: one appended, flushed line per point; ``.parquet``: a folder with one file per
point, each written to a temporary name and renamed.

What is read back is checked before it counts as done: a row torn by a kill, a value that is not
a number, a row whose key does not match its values, a Parquet part that does not read, a header
that is not this sweep's. Such rows are dropped from the store and their points recomputed, with
a warning that says how many and why; nothing else is touched.
"""

import csv
import hashlib
import io
import json
import math
import os
import warnings
from pathlib import Path

import pandas as pd

from .duty import DUTY_FLAGS
from .metrics import METRICS

NUMBERS = METRICS + ("simulated_time", "macro_steps", "fmu_steps")  # read back as floats (NaN allowed)
FLAGS = ("converged", "flat", "lift_off") + DUTY_FLAGS
# Columns judged over the whole sweep after its points (.bistable), written into the store when
# it is complete; a row that arrives before its judgement leaves them empty.
JUDGED = ("bistable", "other_amplitude")


def key(point):
    return json.dumps({k: float(v) for k, v in sorted(point.items())}, sort_keys=True)


class Store:
    """Opened (and checked writable) before the first point runs."""

    def __init__(self, path):
        self.path = Path(path)
        self.parquet = self.path.suffix == ".parquet"
        if not self.parquet and self.path.suffix != ".csv":
            raise ValueError(f"store = {path}: use a .csv file or a .parquet folder")
        try:
            if self.parquet:
                self.path.mkdir(parents=True, exist_ok=True)
                probe = self.path / ".writable"
                probe.write_bytes(b"")
                probe.unlink()
            else:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                with open(self.path, "a"):
                    pass
        except OSError as error:
            raise ValueError(f"store = {path} is not writable: {error.strerror or error}") from None

    def load(self):
        """The stored rows that hold up; the others are removed from the store, with a warning."""
        return self._load_parquet() if self.parquet else self._load_csv()

    def done(self):
        """The point keys of the rows that hold up."""
        table = self.load()
        return set() if table.empty else set(table["point_key"])

    def add(self, row):
        frame = pd.DataFrame([row])
        if self.parquet:
            name = hashlib.sha1(row["point_key"].encode()).hexdigest()[:16]
            temporary = self.path / f".{name}.tmp"
            frame.to_parquet(temporary, index=False)
            os.replace(temporary, self.path / f"{name}.parquet")
            return
        new = not self.path.exists() or self.path.stat().st_size == 0
        if not new:  # append in the file's column order
            with open(self.path, newline="") as handle:
                header = next(csv.reader(handle), [])
            for column in JUDGED:
                if column in header and column not in frame:
                    frame[column] = pd.NA  # not judged yet
            if set(header) != set(frame.columns):
                raise ValueError(f"store {self.path} has the columns {', '.join(header)}; this row has "
                                 f"{', '.join(frame.columns)}: use another store for this sweep")
            frame = frame[header]
        with open(self.path, "a") as handle:
            frame.to_csv(handle, header=new, index=False)
            handle.flush()
            os.fsync(handle.fileno())

    def judged(self, table):
        """Write the stored rows again with the judged columns (:data:`JUDGED`) of ``table``'s
        rows (other rows of the store keep theirs), each file replaced whole: the store then is
        the sweep's result, and still resumes."""
        stored = self.load()
        judged = table.set_index("point_key")[list(JUDGED)]
        before = stored.reindex(columns=list(JUDGED)).astype(object)
        for column in JUDGED:
            known = stored[column] if column in stored else pd.Series(pd.NA, index=stored.index, dtype=object)
            stored[column] = stored["point_key"].map(judged[column]).astype(object).where(
                stored["point_key"].isin(judged.index), known)
        changed = ~(before.fillna("NA").astype(str) == stored[list(JUDGED)].astype(object).fillna("NA").astype(str)
                    ).all(axis=1)
        columns = [c for c in stored.columns if c != "point_key"] + ["point_key"]
        if self.parquet:  # only the parts whose judgement changed: the others stay as they were
            for _, row in stored[changed].iterrows():
                name = hashlib.sha1(row["point_key"].encode()).hexdigest()[:16]
                temporary = self.path / f".{name}.tmp"
                pd.DataFrame([row[columns]]).to_parquet(temporary, index=False)
                os.replace(temporary, self.path / f"{name}.parquet")
            return
        if changed.any() or list(stored.columns) != columns:
            temporary = self.path.with_suffix(".csv.tmp")
            stored[columns].to_csv(temporary, index=False)
            os.replace(temporary, self.path)

    def _load_csv(self):
        if not self.path.exists() or self.path.stat().st_size == 0:
            return pd.DataFrame()
        text = self.path.read_text(errors="replace")
        records = list(csv.reader(io.StringIO(text)))
        header, lines = records[0], records[1:]
        problem = _header_problem(header)
        if problem:
            aside = self.path.with_suffix(".csv.unreadable")
            os.replace(self.path, aside)
            warnings.warn(f"store {self.path}: {problem}; moved to {aside.name}, every point is recomputed",
                          stacklevel=3)
            return pd.DataFrame()
        torn = not text.endswith("\n")
        kept, dropped = [], []
        for number, fields in enumerate(lines, start=2):
            row = dict(zip(header, fields)) if len(fields) == len(header) else None
            reason = "torn" if row is None or (torn and number == len(lines) + 1) else _row_problem(row)
            (dropped.append(f"line {number}: {reason}") if reason else kept.append(fields))
        if dropped or torn:
            buffer = io.StringIO()
            csv.writer(buffer, lineterminator="\n").writerows([header] + kept)
            temporary = self.path.with_suffix(".csv.tmp")
            temporary.write_text(buffer.getvalue())
            os.replace(temporary, self.path)
        if dropped:
            warnings.warn(f"store {self.path}: {len(dropped)} row(s) dropped and recomputed ({'; '.join(dropped)})",
                          stacklevel=3)
        if not kept:
            return pd.DataFrame()
        return _typed(pd.read_csv(io.StringIO(self.path.read_text())))

    def _load_parquet(self):
        frames, dropped = [], []
        for part in sorted(self.path.glob("*.parquet")):
            try:
                frame = pd.read_parquet(part)
                problem = _header_problem(list(frame.columns)) or (
                    "not one row" if len(frame) != 1 else _row_problem(frame.iloc[0].to_dict()))
            except Exception as error:  # a part that does not read is a part to recompute, whatever the cause
                problem = f"unreadable ({type(error).__name__})"
            if problem:
                dropped.append(f"{part.name}: {problem}")
                part.unlink()
            else:
                frames.append(frame)
        if dropped:
            warnings.warn(f"store {self.path}: {len(dropped)} part(s) dropped and recomputed ({'; '.join(dropped)})",
                          stacklevel=3)
        return _typed(pd.concat(frames, ignore_index=True)) if frames else pd.DataFrame()


def _header_problem(header):
    missing = [c for c in ("point_key", "error", *FLAGS, *NUMBERS) if c not in header]
    return f"the header lacks {', '.join(missing)}: not a sweep store of this version" if missing else None


def _row_problem(row):
    """Why a stored row cannot be trusted, or None."""
    try:
        point = json.loads(row["point_key"])
    except (TypeError, ValueError):
        return "point_key is not a point"
    if not isinstance(point, dict):
        return "point_key is not a point"
    for name, value in point.items():
        stored = _number(row.get(name))
        if stored is None or not math.isclose(stored, value, rel_tol=1e-12, abs_tol=0.0):
            return f"{name} = {row.get(name)!r} does not match its point_key"
    for name in NUMBERS:
        if _number(row[name]) is None:
            return f"{name} = {row[name]!r} is not a number"
    for name in FLAGS:
        if str(row[name]) not in ("True", "False", "true", "false", "1", "0", "1.0", "0.0"):
            return f"{name} = {row[name]!r} is not a flag"
    return None


def _number(value):
    """A float from a stored value (empty and 'nan' are NaN), or None when it is not a number."""
    if value is None:
        return None
    if isinstance(value, str) and value.strip() == "":
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


def _typed(table):
    for name in FLAGS:
        table[name] = table[name].astype(str).str.lower().isin(("true", "1", "1.0"))
    return table
