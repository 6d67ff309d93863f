"""The worst cases an advice has judged, kept as they arrive, so that an interrupted advice
resumes with them: one JSON line per judgement, appended and flushed, after a first line that
says what made them (the package and the system FMU: :func:`pvard_cosim.sweep.store.made_by`).
A line torn by a kill, or that is not a judgement, is dropped when read; a file another build
made is refused, naming what differs."""

import json
import os
from pathlib import Path

from ..master.algorithms import DEFAULT
from ..support.files import writable_target, write_text
from ..sweep.store import made_by


class Judgements:
    def __init__(self, path, system):
        self.path = Path(path)
        maker = made_by(system, "fmu", DEFAULT, None, "periodic")  # the screens run the system FMU
        self.known = {}
        writable_target(self.path)  # a device, a folder, a link out: not appended to
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            text = self.path.read_text(errors="replace") if self.path.exists() else ""
            with open(self.path, "a"):
                pass
        except OSError as error:
            raise ValueError(f"{self.path} is not writable: {error.strerror or error}") from None
        lines = text.splitlines()
        if text and not text.endswith("\n"):  # torn by a kill: the next line must not join it
            lines = lines[:-1]
            write_text(self.path, "".join(line + "\n" for line in lines))
        records = [_parsed(line) for line in lines]
        if not lines or records[0] is None or "made_by" not in records[0]:
            if any(r is not None and "key" in r for r in records):
                raise ValueError(f"{self.path} does not say what made its judgements: use another folder")
            self._write([{"made_by": maker}], mode="w")
            return
        if records[0]["made_by"] != maker:
            differ = sorted(k for k in maker if records[0]["made_by"].get(k) != maker[k])
            raise ValueError(f"{self.path} holds another build's judgements ({', '.join(differ)} differ): "
                             "use another folder")
        self.known = {r["key"]: r["result"] for r in records[1:]
                      if r is not None and isinstance(r.get("key"), str) and isinstance(r.get("result"), dict)}

    def get(self, key):
        return self.known.get(key)

    def add(self, key, result):
        self.known[key] = result
        self._write([{"key": key, "result": result}])

    def _write(self, records, mode="a"):
        with open(self.path, mode) as handle:
            handle.write("".join(json.dumps(r, sort_keys=True) + "\n" for r in records))
            handle.flush()
            os.fsync(handle.fileno())


def _parsed(line):
    try:
        record = json.loads(line)
    except ValueError:
        return None
    return record if isinstance(record, dict) else None
