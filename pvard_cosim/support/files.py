"""Files written whole: the content goes to a temporary file beside the target, which then
replaces it in one rename, so that a kill leaves the old file or the new, never a torn one."""

import os
from pathlib import Path


def write_whole(path, write):
    """``write(temporary)``, then ``temporary`` renamed to ``path``. The temporary name is this
    process's own (two runs writing the same path do not share one), and it is removed if
    ``write`` fails."""
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_text(path, text):
    write_whole(path, lambda temporary: temporary.write_text(text, encoding="utf-8"))
