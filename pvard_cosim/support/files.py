"""Files written whole: the content goes to a temporary file beside the target, which then
replaces it in one rename, so that a kill leaves the old file or the new, never a torn one; and
only over what is ours to replace: a regular file, or nothing yet."""

import csv
import io
import os
from pathlib import Path

import numpy as np


def writable_target(path, name=""):
    """``path`` if a command may write it: nothing there yet, a regular file, or a link to one in
    the same folder. A device, a folder, a socket or pipe, or a link leading out of its folder is
    refused (ValueError naming ``name``, e.g. "--out"), so that the rename never replaces what is
    not the command's: check it before any work."""
    path = Path(path)
    shown = f"{name} {path}" if name else str(path)
    try:
        if path.is_symlink():
            target = path.resolve()
            if target.parent != path.parent.resolve():
                raise ValueError(f"{shown}: is a link to {target}, outside its folder; it is not written over")
            path = target
        if path.exists() and not path.is_file():
            kind = ("a folder" if path.is_dir() else "a device" if path.is_char_device() or path.is_block_device()
                    else "a socket or a pipe" if path.is_socket() or path.is_fifo() else "not a regular file")
            raise ValueError(f"{shown}: is {kind}, not a file to write; it is not written over")
    except OSError as error:  # a name too long, a folder not to be read
        raise ValueError(f"{shown}: cannot write it ({error.strerror or error})") from None
    return Path(path)


def write_whole(path, write):
    """``write(temporary)``, then ``temporary`` renamed to ``path`` (:func:`writable_target`
    first). The temporary name is this process's own (two runs writing the same path do not share
    one), and it is removed if ``write`` fails."""
    path = writable_target(path)
    temporary = _temporary(path)
    try:
        write(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_text(path, text):
    write_whole(path, lambda temporary: temporary.write_text(text, encoding="utf-8"))


def write_frame(path, frame):
    """A DataFrame as CSV, whole (no index column)."""
    write_whole(path, lambda temporary: frame.to_csv(temporary, index=False))


class GrowingCSV:
    """A CSV written as its rows arrive, whole or not at all: a long run's rows go to this
    process's temporary beside ``path`` as they are computed, so that after a Ctrl-C only the
    last stretch is left to write; :meth:`keep` renames it to ``path``, :meth:`drop` removes it.
    Rows are numbered: a stretch that comes again (a Ctrl-C between writing it and counting it)
    is written once."""

    def __init__(self, path):
        self.path = writable_target(path)
        self.temporary = _temporary(self.path)
        self.file = open(self.temporary, "wb")
        self.mark = (0, 0)  # the bytes and the rows written whole: set together, after a stretch

    def append(self, first, columns):
        """Rows ``first``, ``first + 1``, ... as {name: column} (or a DataFrame or a structured
        array): those not written yet are."""
        names = list(getattr(columns, "dtype", None) and columns.dtype.names or columns)
        offset, count = self.mark
        if count < first:
            raise ValueError(f"{self.path}: rows {count} to {first - 1} were never given")
        values = [np.asarray(columns[name])[count - first:].tolist() for name in names]
        text = io.StringIO()
        rows = csv.writer(text, lineterminator="\n")
        if offset == 0:
            rows.writerow(names)
        rows.writerows(zip(*values))
        self.file.seek(offset)  # past what a stretch cut short by a Ctrl-C left
        self.file.truncate()
        self.file.write(text.getvalue().encode())
        self.mark = (self.file.tell(), count + len(values[0]))

    def keep(self):
        self.file.close()
        os.replace(self.temporary, self.path)

    def drop(self):
        self.file.close()
        self.temporary.unlink(missing_ok=True)


def _temporary(path):
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")
