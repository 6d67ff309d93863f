"""Files written whole: the content goes to a temporary file beside the target, which then
replaces it in one rename, so that a kill leaves the old file or the new, never a torn one; and
only over what is ours to replace: a regular file, or nothing yet."""

import os
from pathlib import Path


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
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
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
