"""From a component to an .fmu: generate, compile (gcc here, zig for other platforms), zip.

The archive is deterministic: sorted entries, fixed timestamps and permissions, a GUID derived
from the generated content. Two builds of the same model give the same bytes.
"""

import hashlib
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..support.archives import ZIP_DATE
from ..support.files import write_whole
from ..blocks import causalize, flatten
from .codegen import finish_config, generate
from .description import model_description
from .macho import fat_binary
from .variables import variable_table

RUNTIME = resources.files("pvard_cosim.fmu") / "runtime"
GUID_NAMESPACE = uuid.UUID("7d3c5f0e-8a1b-4c2d-9e6f-0a1b2c3d4e5f")
CFLAGS = ["-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra"]
# FMI platform folder -> zig targets (several: one universal library) and library suffix. With
# zig, linux64 links against glibc 2.17 (RHEL 7, manylinux2014): gcc here would tie it to this
# machine's glibc (pow@GLIBC_2.29).
CROSS_TARGETS = {"linux64": (("x86_64-linux-gnu.2.17",), ".so"),
                 "win64": (("x86_64-windows-gnu",), ".dll"),
                 "darwin64": (("x86_64-macos", "aarch64-macos"), ".dylib")}


@dataclass(frozen=True)
class FmuSpec:
    """What to build: ``make()`` returns the root component; ``interface`` maps its flanges to
    VELOCITY_OUT / FORCE_OUT; ``experiment`` = (stop time, step, tolerance)."""

    identifier: str
    make: object
    interface: dict
    experiment: tuple = (1.0, 1e-3, 1e-6)


def generate_sources(spec, cse=True):
    """{file name: text} of the FMU's sources/ and its modelDescription.xml."""
    model = causalize(flatten(spec.make(), spec.interface))
    table = variable_table(model)
    config, model_c = generate(model, table, spec.identifier, cse)
    runtime = {p.name: p.read_text() for p in sorted(RUNTIME.iterdir(), key=lambda p: p.name)
               if p.name.endswith((".c", ".h"))}
    names = sorted(["model.c", "config.h", *runtime])
    c_files = [n for n in names if n.endswith(".c")]
    digest = hashlib.sha256()
    for text in (model_c, *config, *(runtime[n] for n in sorted(runtime))):
        digest.update(text.encode())
    placeholder = model_description(model, table, spec.identifier, "{GUID}", c_files, spec.experiment)
    digest.update(placeholder.encode())
    guid = "{" + str(uuid.uuid5(GUID_NAMESPACE, digest.hexdigest())) + "}"
    sources = {"model.c": model_c, "config.h": finish_config(config, guid), **runtime}
    return sources, placeholder.replace("{GUID}", guid, 1)


def compile_library(sources_dir, identifier, platform="linux64", extra_cflags=(), zig=False):
    """Compile every .c in ``sources_dir`` into binaries/<platform>/<identifier>.<ext>: with
    gcc for linux64 unless ``zig``, with zig for the other platforms."""
    sources_dir = Path(sources_dir)
    output = sources_dir.parent / "binaries" / platform
    output.mkdir(parents=True, exist_ok=True)
    if platform == "linux64" and not zig:
        library = output / f"{identifier}.so"
        library.write_bytes(_compile(sources_dir, ["gcc"], extra_cflags, library.name))
        return library
    targets, suffix = CROSS_TARGETS[platform]
    library = output / f"{identifier}{suffix}"
    zig = [sys.executable, "-m", "ziglang", "cc", "-s"]  # -s: no debug map, which would hold build paths
    images = [_compile(sources_dir, [*zig, "-target", t], extra_cflags, library.name)
              for t in targets]
    library.write_bytes(images[0] if len(images) == 1 else fat_binary(images))
    return library


def _compile(sources_dir, compiler, extra_cflags, name):
    """The shared library's bytes. Built in place under a relative name, so that no temporary
    path ends up inside it; the linker's side files (.pdb, .lib) are removed with it."""
    before = set(sources_dir.iterdir())
    c_files = sorted(p.name for p in before if p.suffix == ".c")
    command = [*compiler, *CFLAGS, *extra_cflags, "-o", name, *c_files, "-lm"]
    try:
        result = subprocess.run(command, cwd=sources_dir, capture_output=True, text=True)
        if result.returncode:
            raise RuntimeError(f"{' '.join(compiler)} failed:\n{result.stderr}")
        return (sources_dir / name).read_bytes()
    finally:
        for leftover in set(sources_dir.iterdir()) - before:
            leftover.unlink()


def cross_available():
    try:
        import ziglang  # noqa: F401
    except ImportError:
        return False
    return True


def build(spec, out_dir, *, cross=None, extra_cflags=(), cse=True):
    """Build ``spec`` into ``out_dir``/<identifier>.fmu and return its path. ``cross``: also
    win64 and darwin64 via zig, and linux64 for glibc 2.17 (default: when the ``cross`` extra is
    installed; else linux64 by gcc for this machine's glibc)."""
    sources, xml = generate_sources(spec, cse)
    cross = cross_available() if cross is None else cross
    with tempfile.TemporaryDirectory() as work:
        root = Path(work)
        (root / "sources").mkdir()
        for name, text in sources.items():
            (root / "sources" / name).write_text(text)
        (root / "modelDescription.xml").write_text(xml)
        for platform in CROSS_TARGETS if cross else ["linux64"]:
            compile_library(root / "sources", spec.identifier, platform, extra_cflags, zig=cross)
        path = Path(out_dir) / f"{spec.identifier}.fmu"
        path.parent.mkdir(parents=True, exist_ok=True)
        write_zip(root, path)
    return path


def write_zip(folder, path):
    files = sorted(p for p in Path(folder).rglob("*") if p.is_file())

    def write(temporary):
        with zipfile.ZipFile(temporary, "w") as archive:
            for file in files:
                info = zipfile.ZipInfo(file.relative_to(folder).as_posix(), ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                archive.writestr(info, file.read_bytes(), compresslevel=9)

    write_whole(path, write)
