"""What the command line writes and prints: its output paths checked before any work (and the
folders it made removed again when it ends in a user error), results written whole, and the
summaries a terminal reads."""

import csv
import os
from pathlib import Path

from ..support.files import write_text, write_whole

MADE = []  # folders this command made: removed again, if still empty, when it ends in a user error


def writable_folder(path):
    """``path`` as a folder a command can write into, made if missing: checked before any work."""
    folder = Path(path)
    missing = [p for p in (folder, *folder.parents) if not p.exists()]
    try:
        folder.mkdir(parents=True, exist_ok=True)
        MADE.extend(missing)
        probe = folder / ".pvard-cosim-writable"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as error:
        raise ValueError(f"--out {path}: cannot write there ({error.strerror or error})") from None
    return folder


def writable_file(path):
    """``path`` as a file a command can write (its name, and the file itself where it exists),
    its folder made if missing: checked before any work."""
    file = Path(path)
    writable_folder(file.parent)
    try:
        if file.is_dir():
            raise ValueError(f"--out {path}: is a folder; give a file name")
        if file.exists():
            if not os.access(file, os.W_OK):
                raise PermissionError(13, "it is read-only")
        else:
            file.write_bytes(b"")
            file.unlink()
    except OSError as error:
        raise ValueError(f"--out {path}: cannot write it ({error.strerror or error})") from None
    return file


def unmake():
    """The folders this command made and left empty, removed (deepest first)."""
    for folder in MADE:
        try:
            folder.rmdir()
        except OSError:  # not empty (something was written), or gone
            pass
    MADE.clear()


def write_csv(result, path):
    """A DataFrame or a structured array (``as_frame=False``) as CSV, one header row of names:
    written whole or not at all."""
    def write(temporary):
        if hasattr(result, "to_csv"):
            result.to_csv(temporary, index=False)
            return
        with open(temporary, "w", newline="") as file:
            rows = csv.writer(file)
            rows.writerow(result.dtype.names)
            rows.writerows(result.tolist())

    write_whole(path, write)


def response_summary(table):
    """The folds and the bands of speed with two stable orbits, as a terminal reads them."""
    folds = table.attrs["folds"]
    lines = ["folds (where the rig jumps):" if len(folds) else "no fold: one stable orbit at every speed"]
    for _, fold in folds.iterrows():
        lines.append(f"  {fold['kind']} at {fold['rpm']:.2f} rpm, amplitude {fold['x_top_amplitude'] * 1e3:.3f} mm")
    for direction in ("up", "down"):
        path = table.attrs[direction]
        for k in path.index[path["jump"].astype(bool)]:
            before, after = path.loc[k - 1], path.loc[k]
            lines.append(f"  ramping {direction}: jumps between {before['rpm']:.2f} and {after['rpm']:.2f} rpm from "
                         f"{before['x_top_amplitude'] * 1e3:.3f} to {after['x_top_amplitude'] * 1e3:.3f} mm")
    for ended in table.attrs["ended"]:
        lines.append(f"  continuation {ended}")
    return "\n".join(lines)


def box_text(counts):
    tolerances, mu = counts["tolerances"], counts["mu"]
    return (f"rpm +-{tolerances['rpm']:.0%}, zeta +-{tolerances['zeta']:.0%}, amplitude +-{tolerances['amplitude']:.0%}, "
            f"friction mu {mu[0]:g}-{mu[1]:g}")


def replacement_tag(replace):
    """A store name's part that tells one replacement from another: component, FMU, a digest."""
    import hashlib

    digest = hashlib.sha256(repr(sorted((c, str(g)) for c, g in replace.items())).encode())
    for given in replace.values():
        digest.update(Path(given if isinstance(given, str) else given[0]).read_bytes())
    names = "_".join(f"{c}={Path(g if isinstance(g, str) else g[0]).stem}" for c, g in sorted(replace.items()))
    return f"{names}-{digest.hexdigest()[:8]}"


__all__ = ["MADE", "writable_folder", "writable_file", "unmake", "write_csv", "write_text", "response_summary",
           "box_text", "replacement_tag"]
