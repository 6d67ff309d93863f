"""Results written as they arrive, so that an interrupted sweep resumes with only the missing
points. ``.csv``: one appended, flushed line per point (a torn last line is dropped on resume);
``.parquet``: a folder with one file per point, each written to a temporary name and renamed."""

import hashlib
import json
import os
from pathlib import Path

import pandas as pd


def key(point):
    return json.dumps({k: float(v) for k, v in sorted(point.items())}, sort_keys=True)


class Store:
    def __init__(self, path):
        self.path = Path(path)
        self.parquet = self.path.suffix == ".parquet"
        if not self.parquet and self.path.suffix != ".csv":
            raise ValueError(f"store = {path}: use a .csv file or a .parquet folder")

    def load(self):
        if self.parquet:
            parts = sorted(self.path.glob("*.parquet")) if self.path.exists() else []
            return pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True) if parts else pd.DataFrame()
        if not self.path.exists() or self.path.stat().st_size == 0:
            return pd.DataFrame()
        text = self.path.read_text()
        if not text.endswith("\n"):  # killed in the middle of a line
            text = text[: text.rfind("\n") + 1]
            self.path.write_text(text)
        from io import StringIO

        return pd.read_csv(StringIO(text)) if text.count("\n") > 1 else pd.DataFrame()

    def done(self, names):
        table = self.load()
        if table.empty:
            return set()
        return {key({n: row[n] for n in names}) for _, row in table.iterrows()}

    def add(self, row):
        frame = pd.DataFrame([row])
        if self.parquet:
            self.path.mkdir(parents=True, exist_ok=True)
            name = hashlib.sha1(row["point_key"].encode()).hexdigest()[:16]
            temporary = self.path / f".{name}.tmp"
            frame.to_parquet(temporary, index=False)
            os.replace(temporary, self.path / f"{name}.parquet")
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new = not self.path.exists() or self.path.stat().st_size == 0
        if not new:  # append in the file's column order
            with open(self.path) as handle:
                header = handle.readline().rstrip("\n").split(",")
            if set(header) != set(frame.columns):
                raise ValueError(f"store {self.path} has the columns {', '.join(header)}; this row has "
                                 f"{', '.join(frame.columns)}: use another store for this sweep")
            frame = frame[header]
        with open(self.path, "a") as handle:
            frame.to_csv(handle, header=new, index=False)
            handle.flush()
            os.fsync(handle.fileno())
