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

from ..analysis.duty import DUTY_FLAGS
from ..analysis.steady_state import METRICS
from ..parameters import shown
from ..support.files import writable_target, write_text, write_whole

NUMBERS = METRICS + ("simulated_time", "macro_steps", "fmu_steps")  # read back as floats (NaN allowed)
FLAGS = ("converged", "flat", "lift_off") + DUTY_FLAGS
# Columns judged over the whole sweep after its points (.bistable), written into the store when
# it is complete; a row that arrives before its judgement leaves them empty.
JUDGED = ("bistable", "other_amplitude")


def key(point):
    return json.dumps({k: float(v) for k, v in sorted(point.items())}, sort_keys=True)


# What a stored number may be: finite, or NaN where it was not computed (a failed row, the rigid
# system's stack); infinite only for a fatigue life (a stress range below the endurance limit);
# never negative for an amplitude, a stroke, a residual, a time or a count; and known in every
# row marked converged (a settled run has its amplitude, its bit forces and when it settled).
MAY_BE_INFINITE = ("cycles_to_failure", "hours_to_failure")
# J: an energy below this is rounding (master.energy.NOISE), whatever was exchanged: -3e-15 J
# per cycle at a setting that barely moves is no steady state creating energy
ROUNDING_ENERGY = 1e-9
NOT_NEGATIVE = ("x_top_amplitude", "stroke_used", "energy_error", "settled_time", "stress_range", "simulated_time",
                "macro_steps", "fmu_steps") + MAY_BE_INFINITE
# A row without an error whose top mass swings more than this is no run's: the top moves at most
# the rock's amplitude plus the tool's travel (32 mm on the LDS, the stack's I h on the SDS).
MAX_AMPLITUDE = 1.0  # m
FIELD_LIMIT = 2**30  # characters of one CSV field (the csv module's default, 131 072, is less than a long log)
KNOWN_WHEN_CONVERGED = ("x_top_amplitude", "F_bit_min", "F_bit_mean", "F_bit_max", "settled_time")


class Store:
    """Opened (and checked writable) before the first point runs. ``made_by``: what computes
    its rows (system, engine, master, step, start, versions: :func:`made_by`), recorded beside
    it (``<store>.made_by.json``) when it is new; a store another sweep made is refused, naming
    what differs, so that its rows never pass for this sweep's."""

    def __init__(self, path, made_by=None):
        self.path = Path(path)
        self.parquet = self.path.suffix == ".parquet"
        if not self.parquet and self.path.suffix != ".csv":
            raise ValueError(f"store = {path}: use a .csv file or a .parquet folder")
        writable_target(self.path.with_name(self.path.name + ".made_by.json"), "store =")
        if not self.parquet:
            writable_target(self.path, "store =")  # a device, a folder, a link out: not appended to
        elif self.path.exists() and not self.path.is_dir() or self.path.is_symlink():
            raise ValueError(f"store = {path}: a .parquet store is a folder of its own; this is not one")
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
        if made_by is not None:
            self._check_maker(made_by)

    def _check_maker(self, made_by):
        record = self.path.with_name(self.path.name + ".made_by.json")
        rows = any(self.path.glob("*.parquet")) if self.parquet else self.path.stat().st_size > 0
        if record.exists():
            try:
                stored = json.loads(record.read_text(encoding="utf-8"))
            except (OSError, ValueError, RecursionError) as error:  # garbage, not UTF-8, a folder, 10^5 [[[ deep
                raise ValueError(f"{record}: cannot be read as the record of what made the store's rows "
                                 f"({getattr(error, 'strerror', None) or error}); move it and the store aside") from None
            if not isinstance(stored, dict):
                raise ValueError(f"{record}: is not a record of what made the store's rows (a JSON object), but "
                                 f"{shown(stored)}; move it and the store aside")
        elif rows:
            raise ValueError(f"store {self.path} does not say what made its rows (an earlier version wrote it): "
                             "use another store for this sweep")
        else:
            write_text(record, json.dumps(made_by, indent=1, sort_keys=True) + "\n")
            return
        differ = list(_differences(stored, made_by))
        if differ:
            raise ValueError(f"store {self.path} holds another sweep's rows ({'; '.join(differ)}): "
                             "use another store for this sweep")

    def check_parameters(self, names, results):
        """Refuse, before any work, a store whose rows set other parameters than ``names`` (its
        columns other than the ``results`` a run writes): another sweep's, made with another base."""
        if self.parquet:
            part = next(iter(sorted(self.path.glob("*.parquet"))), None)
            try:
                header = list(pd.read_parquet(part).columns) if part else []
            except Exception:  # an unreadable part is dropped and recomputed when the store is read
                header = []
        else:
            with open(self.path, newline="", errors="replace") as handle:
                header = next(csv.reader(handle), [])
        stored = [c for c in header if c not in results]
        # (no points: nothing to compare; a header that is not a store's: set aside when the store is read)
        if names and header and _header_problem(header) is None and set(stored) != set(names):
            missing, extra = sorted(set(names) - set(stored)), sorted(set(stored) - set(names))
            said = "; ".join(part for part in (f"its rows do not set {', '.join(missing)}" if missing else "",
                                               f"its rows set {', '.join(extra)}, which this sweep does not"
                                               if extra else "") if part)
            raise ValueError(f"store {self.path} holds another sweep's rows ({said}): use another store for this sweep")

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
            write_whole(self.path / f"{name}.parquet", lambda temporary: frame.to_parquet(temporary, index=False))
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
                write_whole(self.path / f"{name}.parquet",
                            lambda temporary: pd.DataFrame([row[columns]]).to_parquet(temporary, index=False))
            return
        if changed.any() or list(stored.columns) != columns:
            write_whole(self.path, lambda temporary: stored[columns].to_csv(temporary, index=False))

    def _load_csv(self):
        if not self.path.exists() or self.path.stat().st_size == 0:
            return pd.DataFrame()
        text = self.path.read_text(errors="replace")
        csv.field_size_limit(max(csv.field_size_limit(), FIELD_LIMIT))  # a long FMU log in ``error`` is a field
        records = list(csv.reader(io.StringIO(text)))
        header, lines = records[0], records[1:]
        problem = _header_problem(header)
        if problem:
            aside = self.path.with_suffix(".csv.unreadable")
            if aside.exists() and not aside.is_file():  # not ours to replace (a folder of that name)
                raise ValueError(f"store {self.path}: {problem}; it would be moved aside to {aside.name}, which is "
                                 "not a file of ours: move that, or the store, aside")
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
            write_text(self.path, buffer.getvalue())
        if dropped:
            warnings.warn(f"store {self.path}: {len(dropped)} row(s) dropped and recomputed ({'; '.join(dropped)})",
                          stacklevel=3)
        if not kept:
            return pd.DataFrame()
        return _unique(_typed(pd.read_csv(io.StringIO(self.path.read_text()))), self.path)

    def _load_parquet(self):
        frames, dropped = [], []
        for part in sorted(self.path.glob("*.parquet")):
            if not part.is_file():  # not a part we wrote (a folder of the user's): left alone
                continue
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
        return _unique(_typed(pd.concat(frames, ignore_index=True)), self.path) if frames else pd.DataFrame()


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
        value = _number(row[name])
        if value is None:
            return f"{name} = {row[name]!r} is not a number"
        if math.isinf(value) and name not in MAY_BE_INFINITE:
            return f"{name} = {row[name]!r} is not finite"
        if value < 0 and name in NOT_NEGATIVE:
            return f"{name} = {row[name]!r} is negative"
    for name in FLAGS:
        if str(row[name]) not in ("True", "False", "true", "false", "1", "0", "1.0", "0.0"):
            return f"{name} = {row[name]!r} is not a flag"
    converged = str(row["converged"]).lower() in ("true", "1", "1.0")
    if converged:
        unknown = [name for name in KNOWN_WHEN_CONVERGED if math.isnan(_number(row[name]))]
        if unknown:
            return f"marked converged without {', '.join(unknown)}"
        if str(row.get("error") or "") not in ("", "nan"):
            return "marked converged with an error"
    return _physics_problem({name: _number(row[name]) for name in NUMBERS}, converged,
                            str(row.get("error") or "") not in ("", "nan"))


def _physics_problem(values, converged, failed):
    """Why a row's numbers cannot be a run's (their physics), or None: an extreme beyond its mean,
    a steady state that creates energy, a top mass swinging more than any tool travels."""
    for low, high in (("F_bit_min", "F_bit_mean"), ("F_bit_mean", "F_bit_max"), ("delta_stack_min", "delta_stack_max")):
        a, b = values[low], values[high]
        if a > b + 1e-9 * max(abs(a), abs(b), 1.0):  # NaN compares false: an unknown is no contradiction
            return f"{low} = {a:g} is above {high} = {b:g}"
    if converged and values["energy_dissipated_per_cycle"] < -ROUNDING_ENERGY:
        return (f"energy_dissipated_per_cycle = {values['energy_dissipated_per_cycle']:g} J in a steady state: "
                "the string only dissipates what the rock puts in")
    if not failed and values["x_top_amplitude"] > MAX_AMPLITUDE:
        return (f"x_top_amplitude = {values['x_top_amplitude']:g} m with no error: the travel check marks a top "
                f"mass swinging beyond any tool (over {MAX_AMPLITUDE:g} m)")
    return None


def _differences(stored, now):
    """What differs between two records of :func:`made_by`, in words, the system first."""
    order = ["system", "engine", "master", "step", "start", "replace", "package", "fmus"]
    for name in order + sorted((set(stored) | set(now)) - set(order)):
        there, here = stored.get(name), now.get(name)
        if there == here:
            continue
        if name == "fmus" and set(there or {}) == set(here or {}):
            yield f"rebuilt since: {', '.join(sorted(k for k in here if there[k] != here[k]))}"
        elif name == "fmus":
            yield f"FMUs {', '.join(sorted(there or {})) or 'none'} there, {', '.join(sorted(here or {})) or 'none'} here"
        else:
            yield f"{name} = {there!r} there, {here!r} here"


def _unique(table, path):
    """One row per point: a point stored twice (two sweeps appending at once) counts once, the later row."""
    repeated = table["point_key"].duplicated(keep="last")
    if repeated.any():
        warnings.warn(f"store {path}: {int(repeated.sum())} point(s) stored more than once; the last row of each is kept",
                      stacklevel=4)
    return table[~repeated].reset_index(drop=True)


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


def made_by(system, engine, master, step, start, replace=None):
    """What computes a sweep's rows, as its store records it: the system, the engine and (for
    the co-simulation) the master and any replacement FMU (by content), the step, the start, and the
    versions of this package and of the FMUs that run (their GUIDs: a rebuilt model has a new one)."""
    from .. import __version__
    from ..master.algorithms import master_class
    from ..catalog import FMUS, description, model_description

    step = float(step or master_class(master).default_step)  # as simulate_point takes it

    fmus = {}
    if engine != "reference":
        names = [f"{system}.fmu"] if engine == "fmu" else sorted(set(description(system)["components"].values()))
        fmus = {name: model_description(FMUS / name).guid for name in names}
    replaced = {}
    for child, spec in sorted((replace or {}).items()):
        path, names = (spec, None) if isinstance(spec, (str, os.PathLike)) else spec
        replaced[child] = {"fmu": hashlib.sha1(Path(path).read_bytes()).hexdigest()[:16], "names": names}
    return {"system": system, "engine": engine, "master": master if engine == "cosimulation" else None,
            "step": step, "start": start, "replace": replaced or None, "package": __version__, "fmus": fmus}
