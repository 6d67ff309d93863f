"""Archives we read (FMUs, SSPs) are refused, before anything is unpacked, when an entry would
land outside the folder they are unpacked into (absolute paths, drive letters, '..'), or when they
would unpack to more than the limits below (a zip bomb: 2 MB that unpack to gigabytes)."""

import os
import zipfile
from pathlib import PurePosixPath, PureWindowsPath

ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # the fixed timestamp of every entry we write: same content, same bytes
# What an archive may unpack to; PVARD_MAX_UNPACKED (bytes) raises the total for a larger one on
# purpose. Ours: an SSP of four FMUs with three platforms' binaries unpacks to under 3 MB.
MAX_TOTAL = 512 * 2**20
MAX_ENTRY = 256 * 2**20
MAX_ENTRIES = 10_000


def _allowed():
    """What an archive may unpack to in all: MAX_TOTAL, or PVARD_MAX_UNPACKED bytes."""
    given = os.environ.get("PVARD_MAX_UNPACKED")
    if given is None:
        return MAX_TOTAL
    try:
        allowed = int(given)
    except ValueError:
        allowed = 0
    if allowed <= 0:
        raise ValueError(f"PVARD_MAX_UNPACKED = {given!r} must be a whole number of bytes > 0")
    return allowed


def _size(count):
    return f"{count / 2**20:.0f} MiB" if count >= 2**20 else f"{count} bytes"


def check_members(path):
    """Raise ValueError naming the first entry of the zip at ``path`` that escapes its folder, or
    the limit the archive would pass unpacked (entries, one entry's size, the total)."""
    total_allowed = _allowed()
    with zipfile.ZipFile(path) as archive:
        members = archive.infolist()
        if len(members) > MAX_ENTRIES:
            raise ValueError(f"{path}: {len(members)} entries, more than the {MAX_ENTRIES} an archive may hold; "
                             "refusing it")
        total = 0
        for member in members:
            name = member.filename
            posix, windows = PurePosixPath(name), PureWindowsPath(name)
            if posix.is_absolute() or windows.is_absolute() or windows.drive or ".." in posix.parts or ".." in windows.parts:
                raise ValueError(f"{path}: entry {name!r} would be unpacked outside its folder; refusing the archive")
            if member.file_size > min(MAX_ENTRY, total_allowed):
                limit = "one entry may" if MAX_ENTRY <= total_allowed else "PVARD_MAX_UNPACKED allows"
                raise ValueError(f"{path}: entry {name!r} unpacks to {_size(member.file_size)}, more than the "
                                 f"{_size(min(MAX_ENTRY, total_allowed))} {limit}; refusing the archive")
            total += member.file_size
        if total > total_allowed:
            raise ValueError(f"{path}: unpacks to {_size(total)}, more than the {_size(total_allowed)} allowed "
                             "(PVARD_MAX_UNPACKED=<bytes> allows more); refusing the archive")
    return path
