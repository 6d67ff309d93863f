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


# --- numbers the pages quote come from runs: the main job's report, a command's output --------

def report_tables(path=ROOT / "docs" / "study" / "summary.md"):
    """{heading: (header cells, rows of cells)} of the first table under each ## heading of the
    main job's committed report."""
    tables, heading = {}, None
    for line in path.read_text().splitlines():
        if line.startswith("## "):
            heading = line[3:]
        elif line.startswith("|") and heading and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            header, rows = tables.setdefault(heading, (cells, []))
            if cells is not header:
                rows.append(cells)
    return tables


def cell(tables, heading, key, column):
    """The report's cell in ``column`` of the row whose first cells are ``key``."""
    header, rows = tables[heading]
    (row,) = [r for r in rows if tuple(r[:len(key)]) == key]
    return row[header.index(column)]


PEAK, AT, NATURAL = "peak amplitude [mm]", "resonance [rpm]", "natural frequency [rpm]"
F33, F34, F35, F36 = ("Figure 33: damping ratio", "Figure 34: excitation amplitude", "Figure 35: spring stacking",
                      "Figure 36: weight on bit")
# (page, its text with {} where it quotes the report, the cells quoted: (heading, row key, column))
QUOTES = [
    ("docs/results.md", "the peak falls from {} mm (ζ = 0.05) through {}, {}, {}, {} to {} mm (ζ = 1)",
     [(F33, (z,), PEAK) for z in ("0.05", "0.1", "0.15", "0.3", "0.5", "1")]),
    ("docs/results.md", "({}, {}, {}, {} rpm from ζ = 0.1 to 0.5, {} at ζ = 1",
     [(F33, (z,), AT) for z in ("0.1", "0.15", "0.3", "0.5", "1")]),
    ("docs/results.md", "is the curve's peak, {} mm at {} rpm", [(F33, ("0.05",), PEAK), (F33, ("0.05",), AT)]),
    ("README.md", "the upper one its peak, {} mm at {} rpm", [(F33, ("0.05",), PEAK), (F33, ("0.05",), AT)]),
    ("README.md", "a little below it ({} rpm at ζ = 0.15)", [(F33, ("0.15",), AT)]),
    ("docs/results.md", "near the linearised 296 rpm ({} mm at {} rpm, {} mm at {} rpm)",
     [(F34, (a,), c) for a in ("0.1", "0.5") for c in (PEAK, AT)]),
    ("docs/results.md", "({} mm at {} rpm; {} mm at {} rpm for 1.4 mm; {} mm at {} rpm for 1.8 mm)",
     [(F34, (a,), c) for a in ("1", "1.4", "1.8") for c in (PEAK, AT)]),
    ("docs/results.md", "J = 1: peaks at {} / {} / {} rpm for I = 15 / 20 / 25 (linearised {} / {} / {})",
     [(F35, ("1", i), AT) for i in ("15", "20", "25")] + [(F35, ("1", i), NATURAL) for i in ("15", "20", "25")]),
    ("docs/results.md", "J = 2: {} / {} / {} rpm (linearised {} / {} / {})",
     [(F35, ("2", i), AT) for i in ("15", "20", "25")] + [(F35, ("2", i), NATURAL) for i in ("15", "20", "25")]),
    ("docs/results.md", "peaks at {} / {} / {} / {} rpm for 0 / 2 / 4 / 6 plates (linearised {} / {} / {} / {})",
     [(F36, (p,), AT) for p in ("0", "2", "4", "6")] + [(F36, (p,), NATURAL) for p in ("0", "2", "4", "6")]),
    ("docs/results.md", "with {} mm of top motion", [("Rigid against compliant string", ("RigidSDS",), PEAK)]),
    ("docs/results.md", "resonates at {} rpm ({} mm) and isolates",
     [("Rigid against compliant string", ("CompliantSDS",), c) for c in (AT, PEAK)]),
]


@pytest.mark.parametrize("page, text, cells", QUOTES, ids=[f"{p}:{t[:40]}" for p, t, _ in QUOTES])
def test_a_number_a_page_quotes_is_the_main_jobs(page, text, cells):
    tables = report_tables()
    quoted = text.format(*(cell(tables, *c) for c in cells))
    assert quoted in " ".join((ROOT / page).read_text().split()), f"{page} no longer says: {quoted}"


def numbers(text):
    return [float(v) for v in re.findall(r"-?\d+\.\d+", text)]


@pytest.mark.slow
def test_the_orbits_page_shows_what_its_command_prints(tmp_path):
    # the page's block is the command's output; rerun, each number within two units of its last
    # printed digit (the integrator's last bits may differ between machines)
    page = (ROOT / "docs" / "orbits.md").read_text()
    block = re.search(r"```sh\n(pvard-cosim response [^\n]+)\n((?:# [^\n]*\n)+)```", page)
    # from a neutral folder: in a checkout, -m would import its package, which has no compiled loop
    done = subprocess.run([sys.executable, "-m", "pvard_cosim", *block[1].split()[1:], "--out", str(tmp_path)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    shown = [line[2:] for line in block[2].splitlines()]
    printed = done.stdout.splitlines()[:len(shown)]  # then its cost and the files it wrote
    assert [re.sub(r"\d", "0", s) for s in shown] == [re.sub(r"\d", "0", p) for p in printed]
    for want, got in zip(shown, printed):
        np_want, np_got = numbers(want), numbers(got)
        for a, b in zip(np_want, np_got):
            digits = len(f"{a}".split(".")[1])
            assert abs(a - b) <= 2 * 10 ** -digits, (want, got)
