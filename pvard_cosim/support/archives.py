"""Archives we read (FMUs, SSPs) are refused when an entry would land outside the folder they
are unpacked into (absolute paths, drive letters, '..')."""

import zipfile
from pathlib import PurePosixPath, PureWindowsPath

ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # the fixed timestamp of every entry we write: same content, same bytes


def check_members(path):
    """Raise ValueError naming the first entry of the zip at ``path`` that escapes its folder."""
    with zipfile.ZipFile(path) as archive:
        for name in archive.namelist():
            posix, windows = PurePosixPath(name), PureWindowsPath(name)
            if posix.is_absolute() or windows.is_absolute() or windows.drive or ".." in posix.parts or ".." in windows.parts:
                raise ValueError(f"{path}: entry {name!r} would be unpacked outside its folder; refusing the archive")
    return path
