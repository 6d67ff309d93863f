"""The main job: the whole study, stage by stage, into one folder with one report (``index.html``,
and ``summary.md`` for terminals).

Each stage writes its data (CSV stores that resume point by point) and its part of the report
(``stages/<name>.json``, with the time it took). A stage whose part is there is not run again,
so a study stopped by Ctrl-C continues where it stopped; ``only`` runs a subset and the report
shows every stage done in the folder, and says how to run the ones that are not."""

import datetime
import importlib
import json
import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from .. import __version__
from ..report import Report
from ..support.files import write_text
from .context import Context
from .estimate import Estimate, duration


@dataclass(frozen=True)
class Stage:
    name: str      # for --only
    title: str     # the report's heading
    module: str    # the function that runs it, (Context, Report) -> None, adding its blocks: imported when
    function: str  # it runs, so that the command line lists the stages without loading the models
    after: tuple = ()  # the stages whose data it reads
    revision: int = 1  # raised when what the stage saves changes: a part saved before is redone

    def run(self, context, report):
        getattr(importlib.import_module(f"{__name__}.{self.module}"), self.function)(context, report)


STAGES = (
    Stage("spring-curves", "Disc-spring curves", "figures", "spring_curves_stage"),
    # revision 2: a peak is the largest stable orbit (a settled run or a followed branch), never an unsettled run;
    # 3: a peak no continuation followed is refined between the grid speeds beside it; mm and kN; the rig's speeds;
    # 4 (every stage that reports a run's extremes): the stack's range and the bit force from the FMU's own extremes
    # between the samples, every integrator step with its kinks located (a landing's spike)
    Stage("figure33", "Figure 33: damping ratio", "figures", "figure33", revision=4),
    Stage("figure34", "Figure 34: excitation amplitude", "figures", "figure34", revision=4),
    Stage("figure35", "Figure 35: spring stacking", "figures", "figure35", revision=4),
    Stage("figure36", "Figure 36: weight on bit", "figures", "figure36", revision=4),
    Stage("rigid", "Rigid against compliant string", "figures", "rigid_vs_compliant", revision=4),  # 3: refined peaks
    Stage("responses", "Where a curve folds: every stable orbit", "figures", "responses",
          ("figure33", "figure34", "figure35", "figure36"), revision=2),
    Stage("validation", "Validation against the reference ODE", "figures", "validation"),
    Stage("readings", "The study's open choices: eq. xii x plates", "readings", "readings"),
    Stage("maps", "Operating maps: SDS and LDS", "maps", "maps", revision=3),  # 2: the SDS map followed; failures said
    Stage("advice", "Advice: the tool settings to use", "advice", "advice", revision=3),  # 2: its verdicts as answers
)
NAMES = [stage.name for stage in STAGES]
RPM_STEP, QUICK_RPM_STEP = 10, 300


def stages_of(only):
    """The stages named in ``only`` (names, or None for all), in the study's order."""
    if only is None:
        return list(STAGES)
    unknown = sorted(set(only) - set(NAMES))
    if unknown or not only:
        raise ValueError(f"only = {', '.join(unknown) or 'nothing'}: the stages are {', '.join(NAMES)}")
    return [stage for stage in STAGES if stage.name in only]


def run(out, rpm_step=RPM_STEP, scheduler=None, only=None, quick=False, command=None, progress=True):
    """The study into the folder ``out`` (``only``: a list of stage names); returns the paths of
    summary.md and index.html. ``quick``: a few points per stage, to try the machinery (its
    numbers are not the study's). ``command``: how it was started, for the report."""
    chosen = stages_of(only)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    settings = {"version": __version__, "rpm_step": rpm_step, "quick": quick}
    done = {}
    to_run = [s.name for s in chosen if _load(out, s, _key(s, settings, {n: True for n in s.after})) is None]
    estimate = Estimate(to_run, quick)
    if progress and to_run:
        print(f"study: {len(to_run)} of {len(STAGES)} stages to run, about {duration(estimate.at_start)} "
              f"(their measured times on 2 cores{', quick' if quick else ''}; corrected by this machine's pace as "
              "they finish)", file=sys.stderr)
    began = time.perf_counter()
    for k, stage in enumerate(STAGES, 1):
        # a stage that reads others' data is redone when more of them are done
        key = _key(stage, settings, done)
        saved = _load(out, stage, key)
        if stage in chosen and saved is None:
            label = f"stage {k} of {len(STAGES)}: {stage.name}" if progress else False
            if progress:
                print(f"{label}: {stage.title} ({estimate.before(stage.name)})", file=sys.stderr)
            part = Report(stage.title)
            started = time.perf_counter()
            stage.run(Context(out, scheduler, rpm_step, quick, label), part)
            saved = {"settings": key, "seconds": time.perf_counter() - started, "blocks": part.blocks,
                     "when": "this run"}
            _save(out, stage, saved)
            estimate.after(stage.name, saved["seconds"])
        done[stage.name] = saved
    if progress and to_run:
        print(f"study: {len(to_run)} stages run in {duration(time.perf_counter() - began)} (estimated "
              f"{duration(estimate.at_start)} at the start)", file=sys.stderr)
    again = " ".join([f"--rpm-step {rpm_step}"] + (["--quick"] if quick else []))
    rerun = f"pvard-cosim study --out {out} {again} --only"
    from .claims import claims  # the models and pandas: loaded by the report, not by listing the stages
    from .data import data
    from .opening import settings_to_use, what_was_simulated

    report = Report("pvard-cosim study report")
    report.heading("What was simulated")
    what_was_simulated(report)
    report.heading("The settings to use")
    answers = [tuple(b) for part in done.values() if part for b in part["blocks"] if b[0] == "answer"]
    settings_to_use(report, answers, f"The advice was not run in this folder: `{rerun} advice` runs it.")
    report.heading("Against the study")
    claims(Context(out, scheduler, rpm_step, quick, False), report, {n for n, part in done.items() if part})
    for stage in STAGES:
        report.heading(stage.title)
        if done[stage.name] is None:
            report.text(f"Not run in this folder: `{rerun} {stage.name}` runs it.")
        else:  # its recommendations opened the report
            report.blocks += [tuple(block) for block in done[stage.name]["blocks"] if block[0] != "answer"]
    report.heading("Data")
    data(report, out)
    _what_was_run(report, out, rpm_step, scheduler, quick, command, done)
    return report.write(out)


def _what_was_run(report, out, rpm_step, scheduler, quick, command, done):
    report.heading("What was run")
    report.table(["", "this run"], [
        ["package", f"pvard-cosim {__version__}"],
        ["date", datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")],
        ["machine", f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
                    f"Python {platform.python_version()}"],
        ["command", f"`{command or f'pvard_cosim.study.run({str(out)!r}, rpm_step={rpm_step})'}`"],
        ["engine", f"Dask scheduler {scheduler}" if scheduler else "a local process pool, one worker per core"],
        ["grids", "quick: a few points per stage, to try the machinery; its numbers are not the study's" if quick
         else f"Figure 33 every {rpm_step} rpm, Figures 34-36 every {2 * rpm_step} rpm, plus the resonances"],
    ])
    report.table(["stage", "what", "time [s]", "computed"], [
        [stage.name, stage.title, f"{done[stage.name]['seconds']:.0f}" if done[stage.name] else "-",
         done[stage.name]["when"] if done[stage.name] else "not run"] for stage in STAGES])


def _key(stage, settings, done):
    """What a stage's saved part must have been made with: the study's settings, the stages it
    reads that are done, and its revision."""
    key = {**settings, "after": [n for n in stage.after if done[n]]} if stage.after else dict(settings)
    if stage.revision > 1:
        key["revision"] = stage.revision
    return key


def _path(out, stage):
    return out / "stages" / f"{stage.name}.json"


def _load(out, stage, settings):
    """The stage's saved part, if it was made with these settings."""
    try:
        saved = json.loads(_path(out, stage).read_text())
    except (OSError, ValueError):
        return None
    if saved.get("settings") != settings:
        return None
    return {**saved, "when": "an earlier run"}


def _save(out, stage, saved):
    path = _path(out, stage)
    path.parent.mkdir(exist_ok=True)
    write_text(path, json.dumps({k: v for k, v in saved.items() if k != "when"}))  # the old part or the new
