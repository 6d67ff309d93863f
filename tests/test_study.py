"""Tests of pvard_cosim.study and its report: the main job as a quick study, rendered in Chromium."""

# The main job as a quick study (a few points per stage: 0, 300, 600 rpm and the resonances):
# every stage's figures and tables, its report checked as a person sees it, in headless Chromium
# (Debian's ``chromium``, which .ci/run installs): every image loaded and the one the run wrote,
# every link resolves, no console message; a screenshot is kept beside the report. Then the
# stages' resumption and ``--only``.

import html
import json
import os
import re
import shutil
import struct
import subprocess

import pandas as pd
import pytest

from pvard_cosim.cli import main
from pvard_cosim.modes import modes
from pvard_cosim.readings import reading_factor
from pvard_cosim.lumped import make
from pvard_cosim.study import NAMES
from pvard_cosim.study.operating_point import BASE, PLATES

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# .ci/run installs Chromium and sets this: there a missing browser fails the test, not skips it
REQUIRED = os.environ.get("PVARD_REQUIRE_BROWSER") == "1"


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    assert main(["study", "--out", str(out), "--quick"]) == 0
    return out


def stage_rows(summary):
    """{stage: (time, computed)} from the report's table of stages."""
    return {m.group(1): (m.group(2), m.group(3)) for m in
            re.finditer(r"^\| ([a-z0-9-]+) \| [^|]+ \| ([\d-]+) \| ([a-z ]+) \|$", summary, re.M)}


@pytest.mark.slow
def test_the_study_runs_every_stage_into_one_report(study):
    summary = (study / "summary.md").read_text()
    rows = stage_rows(summary)
    assert list(rows) == NAMES and all(computed == "this run" for _, computed in rows.values())
    for number in (33, 34, 35, 36):
        assert (study / f"figure{number}.png").exists() and f"## Figure {number}:" in summary
    assert (study / "rigid_vs_compliant.png").exists()
    assert len(list((study / "maps").glob("map_CompliantSDS_*.png"))) == 1
    assert len(list((study / "maps").glob("map_CompliantLDS_*.png"))) == 4  # springs #1-#4
    for system in ("CompliantSDS", "CompliantLDS"):
        assert (study / f"advice_{system}.png").exists() and not pd.read_csv(study / f"advice_{system}.csv").empty
    assert "Not run in this folder" not in summary


@pytest.mark.slow
def test_the_rigid_string_resonates_far_above_the_tool_at_the_same_plates(study):
    rigid = pd.read_csv(study / "rigid_vs_compliant_RigidSDS.csv")
    tool = pd.read_csv(study / "rigid_vs_compliant_CompliantSDS.csv")
    assert set(rigid["plates"]) == set(tool["plates"]) == {PLATES}
    for table, system in ((rigid, "RigidSDS"), (tool, "CompliantSDS")):
        peak = table.loc[table["x_top_amplitude"].idxmax(), "rpm"]
        natural = modes(system, {"plates": PLATES}).iloc[0]
        assert peak == pytest.approx(natural["rpm"], rel=4 * natural["zeta"])  # resolved: points around it
    assert rigid.loc[rigid["x_top_amplitude"].idxmax(), "rpm"] > 10 * tool.loc[tool["x_top_amplitude"].idxmax(), "rpm"]


@pytest.mark.slow
def test_the_readings_stage_tries_both_readings_at_each_plates_and_ranks_them(study):
    frame = pd.read_csv(study / "readings.csv")
    assert set(zip(frame["reading"], frame["plates"])) == {(r, p) for r in ("stack", "string") for p in (0, 4)}
    ranks = list(zip(-frame["reproduced"], frame["miss"]))
    assert ranks == sorted(ranks)  # by the claims reproduced, then the mean miss
    # the plates, not the reading, move the resonances and the rigid string
    for column in ("figure35_rpm", "rigid_omega"):
        for plates, rows in frame.groupby("plates"):
            assert rows[column].nunique() == 1
    flat = frame.set_index(["reading", "plates"])["flat_from"]
    for plates in (0, 4):  # more damping (the string reading's larger ratio) needs a larger rock to flatten
        assert flat["string", plates] >= flat["stack", plates]
    for reading in ("stack", "string"):  # more static load leaves less of the stroke: flat sooner
        assert flat[reading, 4] <= flat[reading, 0]
    assert "Ranked by the claims reproduced" in (study / "summary.md").read_text()


def test_the_figures_grids_are_the_examples_at_the_operating_point():
    # one file per figure: what `pvard-cosim sweep examples/figure<N>.toml` runs is what the study draws
    from pathlib import Path

    from pvard_cosim.study.figures import FIGURES, GRIDS, configuration

    examples = Path(__file__).resolve().parents[1] / "examples"
    for number in FIGURES:
        config = configuration(number)
        assert (examples / f"figure{number}.toml").is_symlink()  # to the package's grid, not a copy
        assert (examples / f"figure{number}.toml").read_bytes() == (GRIDS / f"figure{number}.toml").read_bytes()
        if "plates" not in config["grid"]:  # Figure 36 sweeps the plates itself
            assert config["base"]["plates"] == PLATES, number


@pytest.mark.parametrize("plates", [0, 4])
def test_the_string_reading_of_eq_xii_is_the_stack_reading_with_the_moving_mass(plates):
    # the stack is ~1800 times softer than the string and the formation: the series stiffness is
    # the stack's within 0.1 %, so sqrt(k m) grows by sqrt(all the moving mass / the top mass)
    values = {"I": 20, "J": 1, "plates": plates, "zeta": 0.15}
    model = make("CompliantSDS", values)
    moving = model.m_top + model.m_lower + model.m_bit
    assert reading_factor("CompliantSDS", values, "string") == pytest.approx((moving / model.m_top) ** 0.5, rel=1e-3)
    assert reading_factor("CompliantSDS", values, "stack") == 1.0


@pytest.mark.slow
def test_study_writes_every_figure_and_a_summary(study):
    # each curve's resonance is resolved on the coarse grid: a quarter of its half-power bandwidth
    # apart around its natural frequency
    summary = (study / "summary.md").read_text()
    for number in (20, 40, 41, 42, 43):
        assert (study / "spring_curves" / f"figure_{number}.png").exists()
        assert f"Figure {number}" in summary
    assert (study / "figure33.png").exists()
    table = pd.read_csv(study / "figure33.csv")
    assert {0.0, 300.0, 600.0} <= set(table["rpm"])
    for zeta, rows in table.groupby("zeta"):
        mode = modes("CompliantSDS", {**BASE, "zeta": zeta}).iloc[0]
        band = 2 * mode["zeta"] * mode["rpm"]
        extra = rows.loc[~rows["rpm"].isin([0.0, 300.0, 600.0]), "rpm"]
        assert len(extra) and (abs(extra - mode["rpm"]) <= 3 * band + 1e-9).all()
        peak = rows.loc[rows["x_top_amplitude"].idxmax(), "rpm"]
        if rows["flat"].any():  # a flat stack is as stiff as the string: the resonance leans up
            assert peak >= mode["rpm"]
        elif rows["lift_off"].any():  # a stack that lifts off loses its stiffness: it leans down
            assert peak <= mode["rpm"]
        elif zeta <= 0.15:  # a resolved peak sits at the natural frequency, within a quarter bandwidth
            assert peak == pytest.approx(mode["rpm"], abs=band / 4 + 1e-9)
    assert "296" in summary and "## Validation against the reference ODE" in summary


@pytest.mark.slow
def test_the_report_checks_the_studys_claims_and_validates_within_the_stated_error(study):
    summary = (study / "summary.md").read_text()
    claims = summary[summary.index("## Against the study"):]
    for claim in ("resonance falls with I", "resonance rises with J", "resonance falls with weight on bit",
                  "damping lowers the resonant peak"):
        assert re.search(re.escape(claim) + r"[^|\n]* \|[^\n]*\| reproduced", claims), claim
    # the quick study's amplitudes are 0.5 mm apart: too coarse to tell 1.4 from 1.45 mm
    assert re.search(r"the springs go flat[^\n]*\| (reproduced|disputed): not flat at 1\.4 mm", claims)
    assert re.search(r"stack friction[^\n]*\| disputed", claims)
    errors = re.findall(r"\| 0\.15 \| [\d.]+ \| [\d.]+ \| [\d.]+ \| ([\d.]+)% \|", summary)
    # the sweep's points against the reference: the validation's 1 % accuracy (validation.ACCURATE / 10)
    assert len(errors) == 3 and max(map(float, errors)) < 1.0


@pytest.mark.slow
def test_the_report_opens_with_what_was_simulated_the_settings_to_use_and_the_claims(study):
    summary = (study / "summary.md").read_text()
    headings = re.findall(r"^## (.*)$", summary, re.M)
    assert headings[:3] == ["What was simulated", "The settings to use", "Against the study"]
    assert headings[-1] == "What was run"  # the run's metadata and stage times close it
    opening = summary[summary.index("## What was simulated"):summary.index("## The settings to use")]
    assert "9712K86" in opening and "Small Drilling Simulator" in opening and "Large Drilling Simulator" in opening
    settings = summary[summary.index("## The settings to use"):summary.index("## Against the study")]
    assert "**SDS**" in settings and "**LDS**" in settings  # each rig's recommendation, from the advice stage
    advice = summary[summary.index("## Advice: the tool settings to use"):]
    assert "**SDS**" not in advice.split("## ")[1]  # said once, at the top
    claims = summary[summary.index("## Against the study"):summary.index("## Disc-spring curves")]
    assert re.search(r"does not alter the range of system resonance[^\n]*\| (reproduced|disputed): every amplitude", claims)
    assert re.search(r"can resonate successfully at 300 rpm[^\n]*\| yes \|", claims)  # what the point was inferred from


def test_a_report_renders_strong_emphasis_and_answers_in_both_forms(tmp_path):
    from pvard_cosim.report import Report, inline

    assert inline("**SDS** *the study*, 2 * 3, a*b") == "<strong>SDS</strong> <em>the study</em>, 2 * 3, a*b"
    report = Report("r")
    report.answer("**SDS**: 20 x 1")
    markdown, page = report.markdown(), report.html()
    assert "**SDS**: 20 x 1" in markdown and '<p class="answer"><strong>SDS</strong>: 20 x 1</p>' in page


@pytest.mark.slow
def test_the_report_is_one_self_contained_page(study):
    page = (study / "index.html").read_text()
    assert "<script" not in page  # nothing to run, nothing to fetch
    assert not re.search(r"""(src|href)=["'](https?:)?//""", page)
    assert "@import" not in page and "url(" not in page


def png_size(path):
    with open(path, "rb") as f:
        header = f.read(24)
    assert header[:8] == b"\x89PNG\r\n\x1a\n", path
    return struct.unpack(">II", header[16:24])


HARNESS = """<!DOCTYPE html><html><body><pre id="result">pending</pre>
<iframe id="page" src="{page}" width="1280" height="900"></iframe>
<script>
const frame = document.getElementById("page");
frame.addEventListener("load", () => {{
  const d = frame.contentDocument, images = [...d.images];
  Promise.all(images.map(i => i.complete ? null : new Promise(r => {{ i.onload = i.onerror = r; }}))).then(() => {{
    document.getElementById("result").textContent = JSON.stringify({{
      title: d.title,
      images: images.map(i => ({{src: i.getAttribute("src"), width: i.naturalWidth, height: i.naturalHeight}})),
      links: [...d.querySelectorAll("a[href]")].map(a => a.getAttribute("href")),
      ids: [...d.querySelectorAll("[id]")].map(e => e.id)}});
  }});
}});
</script></body></html>"""


def chromium(*args):
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--allow-file-access-from-files",
                           "--virtual-time-budget=10000", "--enable-logging=stderr", "--v=0", *args],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None and not REQUIRED, reason="chromium is not installed (.ci/run installs it)")
def test_the_report_renders_in_a_real_browser(study, tmp_path):
    assert CHROMIUM, "PVARD_REQUIRE_BROWSER=1 but no chromium on PATH"
    report = study / "index.html"
    harness = tmp_path / "harness.html"  # reads the report's DOM once it and its images loaded
    harness.write_text(HARNESS.format(page=report.as_uri()))
    rendered = chromium("--dump-dom", harness.as_uri())
    found = re.search(r'<pre id="result">(.*?)</pre>', rendered.stdout, re.S)
    assert found and found.group(1) != "pending", rendered.stderr[-2000:]
    seen = json.loads(html.unescape(found.group(1)))
    assert seen["title"] == "pvard-cosim study report"
    # every image loaded at its own size, and they are the figures this run wrote
    for image in seen["images"]:
        assert (image["width"], image["height"]) == png_size(study / image["src"]), image
    written = {p.relative_to(study).as_posix() for p in study.rglob("*.png")}
    assert {i["src"] for i in seen["images"]} == written
    # every link resolves: an anchor to an element of the page, a file to one in the folder
    for link in seen["links"]:
        assert link[1:] in seen["ids"] if link.startswith("#") else (study / link).is_file(), link
    assert {p.relative_to(study).as_posix() for p in study.rglob("*.csv")} <= set(seen["links"])
    console = [line for line in rendered.stderr.splitlines() if ":CONSOLE" in line]
    assert not console, console
    shot = chromium(f"--screenshot={study / 'screenshot.png'}", "--window-size=1280,3200", report.as_uri())
    assert shot.returncode == 0 and png_size(study / "screenshot.png") == (1280, 3200), shot.stderr[-2000:]


@pytest.mark.slow
def test_a_stopped_study_resumes_and_only_runs_what_is_asked(study):
    # run last: it rewrites the report. A stage whose part is saved is not run again ...
    assert main(["study", "--out", str(study), "--quick", "--only", "figure34"]) == 0
    rows = stage_rows((study / "summary.md").read_text())
    assert rows["figure34"][1] == "an earlier run" and rows["maps"][1] == "an earlier run"
    # ... and one stopped before its part was saved resumes from its stores: no point runs again
    stored = len(pd.read_csv(study / "figure34.csv"))
    (study / "stages" / "figure34.json").unlink()
    (study / "stages" / "advice.json").unlink()
    assert main(["study", "--out", str(study), "--quick", "--only", "figure34"]) == 0
    summary = (study / "summary.md").read_text()
    rows = stage_rows(summary)
    assert rows["figure34"][1] == "this run" and rows["advice"] == ("-", "not run")
    assert len(pd.read_csv(study / "figure34.csv")) == stored
    assert f"`pvard-cosim study --out {study} --rpm-step 300 --quick --only advice` runs it" in summary


@pytest.mark.slow
def test_every_column_the_study_writes_is_in_the_data_dictionary(study):
    from pvard_cosim.columns import COLUMNS, GROUPS
    from pvard_cosim.study.data import columns_of

    assert set(columns_of(study)) <= set(COLUMNS)
    grouped = [n for names in GROUPS.values() for n in names]
    assert sorted(grouped) == sorted(COLUMNS)  # each column on the page once
    assert "not in the data dictionary" not in (study / "summary.md").read_text()


def test_the_data_page_is_the_dictionary():
    from pathlib import Path

    from pvard_cosim.columns import page

    assert (Path(__file__).parents[1] / "docs" / "data.md").read_text() == page()


def test_the_studys_estimate_follows_this_machines_pace():
    from pvard_cosim.study.estimate import PACE_AFTER, Estimate

    estimate = Estimate(["figure34", "advice"], quick=False)
    measured = dict(estimate.expected)
    assert estimate.left() == pytest.approx(sum(measured.values()))
    estimate.after("figure34", 2 * measured["figure34"])  # this machine ran it at half the measured speed
    pace = 2.0 if measured["figure34"] >= PACE_AFTER else 1.0
    assert estimate.left() == pytest.approx(pace * measured["advice"])


def test_a_bar_with_nothing_left_to_do_is_not_drawn():
    from pvard_cosim.support.progress import bar

    assert bar(162, 162, "stage 8 of 11: validation").disable  # a resumed store: no "100% 162/162"
    assert bar(0, 0, "stage 9 of 11: readings").disable        # no "0point"
    shown = bar(3, 0, "stage 9 of 11: readings")
    assert not shown.disable and not shown.leave               # under the study: removed once done
    shown.close()
