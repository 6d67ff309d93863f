"""Tests of the README and docs pages: CI's test command, links and anchors, the API's signatures."""

# The README's test command is the one CI runs; the README and the docs pages link only to committed
# files and existing headings; the API page has the code's signatures.

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    command = next(line for line in ci.splitlines() if line.startswith("python3 -m venv"))
    assert command in readme


PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def committed_files():
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    return set(listed.stdout.split()) if listed.returncode == 0 else None


def anchors(page):
    """GitHub's heading anchors: lower case, punctuation dropped, spaces as hyphens."""
    headings = re.findall(r"^#+ (.+)$", re.sub(r"```.*?```", "", page.read_text(), flags=re.S), flags=re.M)
    return {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-") for h in headings}


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_every_relative_link_and_image_of_a_page_is_a_committed_file_and_its_anchor_exists(page):
    # a result a page shows must land with it: an ignore rule once kept docs/sweeps out
    links = [t for t in re.findall(r"\]\(([^)\s]+)\)", page.read_text()) if not re.match(r"[a-z]+://", t)]
    committed, missing = committed_files(), []
    for link in links:
        path, _, anchor = link.partition("#")
        target = (page.parent / path).resolve() if path else page
        name = target.relative_to(ROOT).as_posix() if target.is_relative_to(ROOT) else str(target)
        if not target.exists() or (committed is not None and path and name not in committed):
            missing.append(link)
        elif anchor and target.suffix == ".md" and anchor not in anchors(target):
            missing.append(link)
    assert not missing, missing


def test_the_readme_is_a_front_page_and_maps_every_docs_page():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.encode()) <= 10_000  # issue 20: a front page, the rest in docs/
    linked = set(re.findall(r"\]\(docs/([^)#\s]+\.md)", readme))
    pages = {p.name for p in (ROOT / "docs").glob("*.md")}
    assert pages <= linked, sorted(pages - linked)


def test_the_api_page_has_the_signatures_the_code_has():
    import inspect

    import pvard_cosim
    from pvard_cosim.advisor import advise
    from pvard_cosim.master import cosimulate, export_ssp, simulate_system_fmu
    from pvard_cosim.orbits import frequency_response

    page = (ROOT / "docs" / "api.md").read_text()
    functions = {"cosimulate": cosimulate, "simulate_system_fmu": simulate_system_fmu, "export_ssp": export_ssp,
                 "frequency_response": frequency_response, "advise": advise, "run": pvard_cosim.sweep.run,
                 "run_points": pvard_cosim.sweep.run_points, "solve": pvard_cosim.reference.solve,
                 "modes": pvard_cosim.modes.modes, "periodic_start": pvard_cosim.modes.periodic_start}
    stale = [name for name, f in functions.items() if f"{name}{inspect.signature(f)}" not in page]
    assert not stale, stale
    assert all(f"`pvard_cosim.{name}`" in page for name in pvard_cosim.__all__ if callable(getattr(pvard_cosim, name)))


def test_the_public_api_is_what_the_docs_say_and_loads_lazily(tmp_path):
    code = ("import sys, pvard_cosim; heavy = {'fmpy', 'scipy', 'pandas', 'sympy', 'matplotlib'} & set(sys.modules); "
            "assert not heavy, heavy; assert callable(pvard_cosim.advise) and callable(pvard_cosim.sweep.run); "
            "assert callable(pvard_cosim.reference.solve) and callable(pvard_cosim.modes.modes); "
            "assert callable(pvard_cosim.advise), 'importing the advisor shadows the function'; "
            "import pvard_cosim.advisor; assert callable(pvard_cosim.advise)")
    # run outside the checkout: there the source tree, without its compiled loop, would be imported
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path)


def test_every_subpackage_is_installed():
    # CI installs the wheel, not the tree: a package left out of pyproject is missing there only
    import tomllib
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {"pvard_cosim." + ".".join(p.parent.relative_to(ROOT / "pvard_cosim").parts)
             for p in (ROOT / "pvard_cosim").rglob("__init__.py") if p.parent != ROOT / "pvard_cosim"}
    assert found <= listed, sorted(found - listed)


@pytest.mark.parametrize("page", ["README.md", "docs/fmus.md"])
def test_the_fmpy_line_as_written_writes_its_rows(page, tmp_path):
    # fmpy, another tool's command line, run on our FMU exactly as the page writes it
    line = re.search(r"fmpy simulate\s+(\S+\.fmu) --output-file (\S+?)`?(\s|$)", (ROOT / page).read_text())
    fmu, out = line.group(1), line.group(2)
    subprocess.run([sys.executable, "-m", "fmpy", "simulate", str(ROOT / fmu), "--output-file", out], cwd=tmp_path,
                   check=True, capture_output=True)
    rows = (tmp_path / out).read_text().splitlines()
    assert rows[0] == '"time","x_top","delta_stack","F_bit"' and len(rows) > 100
