"""The README's test command is the one CI runs, and every file it links to is in the repository."""

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    command = next(line for line in ci.splitlines() if line.startswith("python3 -m venv"))
    assert command in readme


def test_every_relative_link_and_image_of_the_readme_is_a_committed_file():
    # a result the README shows must land with it: an ignore rule once kept docs/sweeps out
    readme = (ROOT / "README.md").read_text()
    targets = {t.split("#")[0] for t in re.findall(r"\]\(([^)\s]+)\)", readme)
               if not re.match(r"[a-z]+://", t) and not t.startswith("#")}
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    committed = set(listed.stdout.split()) if listed.returncode == 0 else None
    missing = sorted(t for t in targets if not (ROOT / t).exists() or (committed is not None and t not in committed))
    assert targets and not missing, missing


def test_every_subpackage_is_installed():
    # CI installs the wheel, not the tree: a package left out of pyproject is missing there only
    import tomllib
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {"pvard_cosim." + ".".join(p.parent.relative_to(ROOT / "pvard_cosim").parts)
             for p in (ROOT / "pvard_cosim").rglob("__init__.py") if p.parent != ROOT / "pvard_cosim"}
    assert found <= listed, sorted(found - listed)
