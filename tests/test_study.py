"""The main job on a quick grid (0, 300, 600 rpm and the resonances): every figure and table it
writes, and its report checked as a person sees it, in headless Chromium (Debian's ``chromium``,
which .ci/run installs): every image loaded and the one the run wrote, every link resolves, no
console message; a screenshot is kept beside the report."""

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
from pvard_cosim.study import BASE

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# .ci/run installs Chromium and sets this: there a missing browser fails the test, not skips it
REQUIRED = os.environ.get("PVARD_REQUIRE_BROWSER") == "1"


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    assert main(["study", "--out", str(out), "--rpm-step", "300"]) == 0
    return out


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
    assert "296 rpm" in summary and "## Validation against the reference ODE" in summary


def test_the_report_checks_the_studys_claims_and_validates_within_the_stated_error(study):
    summary = (study / "summary.md").read_text()
    claims = summary[summary.index("## Against the study"):]
    for claim in ("resonance falls with I", "resonance rises with J", "resonance falls with weight on bit",
                  "damping lowers the resonant peak"):
        assert re.search(re.escape(claim) + r" \|[^\n]*\| reproduced", claims), claim
    assert re.search(r"stack friction[^\n]*\| disputed", claims)
    errors = re.findall(r"\| 0\.15 \| [\d.]+ \| [\d.]+ \| [\d.]+ \| ([\d.]+)% \|", summary)
    # the sweep's points against the reference: the validation's 1 % accuracy (validation.ACCURATE / 10)
    assert len(errors) == 3 and max(map(float, errors)) < 1.0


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
