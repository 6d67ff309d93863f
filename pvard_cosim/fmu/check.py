"""Is a committed FMU what the current code generates? Sources and modelDescription.xml are
compared; binaries are not (they depend on the compiler)."""

import zipfile
from pathlib import Path

from .build import generate_sources


def stale_fmus(specs, folder):
    """[(identifier, reason)] for every FMU in ``folder`` that differs from a fresh generation."""
    stale = []
    for spec in specs:
        path = Path(folder) / f"{spec.identifier}.fmu"
        if not path.exists():
            stale.append((spec.identifier, "missing"))
            continue
        sources, xml = generate_sources(spec)
        expected = {"modelDescription.xml": xml, **{f"sources/{n}": t for n, t in sources.items()}}
        with zipfile.ZipFile(path) as archive:
            present = {n for n in archive.namelist() if n == "modelDescription.xml" or n.startswith("sources/")}
            differing = sorted(n for n in expected if n not in present or archive.read(n).decode() != expected[n])
        extra = sorted(present - set(expected))
        if differing or extra:
            stale.append((spec.identifier, f"differs in {', '.join(differing + extra)}"))
    return stale
