#!/usr/bin/env python3
"""A hostile-input campaign against pvard-cosim: several hundred generated cases over eight
surfaces, each run in a subprocess of its own with a timeout, two at a time, and judged
automatically.

    cli        bad and edge flags and values for every verb of ``pvard-cosim``
    toml       sweep configuration files: malformed, deep, wrongly typed, huge, empty
    api        the Python API: wrong types, bools for numbers, nan/inf/huge values, unknown names
    stores     sweep stores resumed after tampering (CSV through the CLI and the API, Parquet)
    fmu_c_api  the built FMUs through fmpy's FMU2Slave / FMU2Model: bad values, calls out of order
    ssp        SSP import: an exported SSP mutated, and ``replace=`` with bad FMUs or mappings
    signals    SIGINT / SIGTERM to running commands (and to the API) at several delays, twice
    physics    extreme parameter values through the CLI and the API

A case is a DEFECT when
  * a Python traceback appears in what it printed (stdout or stderr);
  * the command exits with a code other than 0, 2, 130 or 143 (negative: killed by a signal);
  * the Python API raises anything but the project's errors (PvardError and its subclasses),
    ValueError, a TypeError with a clear message, FileNotFoundError, or, in a signal case,
    Interrupted;
  * it does not end within its timeout (a hang), a signalled command takes more than
    STOP_WITHIN seconds to stop, or a process of its own outlives it;
  * an error message is longer than one line or does not name the offending value, key or file
    (each case lists the words one of which its refusal must contain);
  * a file of the user's outside the output target (everything in the case's folder whose name
    does not start with ``out``) is modified or removed;
  * a result comes back, without an error, with values that are not finite or cannot be
    physical: a negative amplitude, stroke or residual, F_bit_min > F_bit_max, a steady state
    that creates energy, a top mass swinging over a metre, a stack squeezed or stretched past
    any tool;
  * a bad input is accepted (a case that must be refused runs), or a valid one is refused.
A signal sent sooner than EARLY after the start reaches CPython's own start-up (site, .pth files)
before any code of the package runs: killed by it, CPython's "init_import_site" error, or site's
"Error processing line ... .pth" (the signal lost there) is not counted. A command's run that fails (diverged, an FMU refused a step) is a refusal in one line
with the master's or the FMU's own message, as docs/errors.md says.
An FMU case is a DEFECT when its process crashes, a bad call returns fmi2OK (or is refused
without a log message), a valid call is refused, or a call returns fmi2OK with a value that is
not finite.

    python tools/hostile_campaign.py [--surface NAME] [--list] [--out FOLDER]

Exit code 0 when no case is a DEFECT, 1 otherwise. Only the standard library runs here; the
API and FMU cases run this same file as their subprocess (``--run-api``, ``--run-fmu``).
"""

import argparse
import csv
import hashlib
import io
import json
import math
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import zipfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / ".venv" / "bin"
PYTHON = str(BIN / "python") if (BIN / "python").exists() else sys.executable
CLI = str(BIN / "pvard-cosim")
SELF = str(Path(__file__).resolve())
PACKAGE_FMUS = ROOT / "pvard_cosim" / "fmus"
FMU_NAMES = sorted(p.stem for p in PACKAGE_FMUS.glob("*.fmu"))

SURFACES = ("cli", "toml", "api", "stores", "fmu_c_api", "ssp", "signals", "physics")
EXIT_CODES = {0, 2, 130, 143}
STOP_WITHIN = 3.0  # s from a signal to the exit (the documentation says within a second)
WORKERS = 2
RESULT = "@@RESULT "  # the line a runner subprocess reports on
READY = "@@READY"

# Where the fixtures are (set by main before any case is generated).
FIXTURES = Path(tempfile.gettempdir()) / "hostile_campaign_fixtures"


# ---------------------------------------------------------------------------------------------
# Cases and runs
# ---------------------------------------------------------------------------------------------

@dataclass
class Case:
    surface: str
    name: str
    argv: list
    expect: str = "refuse"        # "refuse": a clear one-line refusal; "ok": success; "either"; "stop"
    names: tuple = ()             # a refusal must contain one of these (case-insensitive)
    setup: object = None          # setup(work): prepares the case's folder before it runs
    check: object = None          # check(work, run) -> a problem or None, once it succeeded
    timeout: float = 60.0
    signals: tuple = ()           # ((seconds after the start, signal, to the process group), ...)
    after_ready: bool = False     # the signals' delays count from the runner's READY line
    env: dict = field(default_factory=dict)
    codes: frozenset = frozenset()  # exit codes this case may end with beside EXIT_CODES
    unchanged: tuple = ()         # paths under work/ that must stay as they were, whatever happens
    shown: str = ""

    def command(self):
        return self.shown or shlex.join(map(str, self.argv))


@dataclass
class Run:
    code: object
    stdout: str
    stderr: str
    seconds: float
    work: Path = None
    timed_out: bool = False
    signalled: bool = False       # a signal reached the command before it ended
    stopped_after: float = 0.0    # s from the first signal to the exit
    leftovers: int = 0            # processes of its session alive after it ended
    changed: list = field(default_factory=list)
    report: dict = None           # a runner's report (api, fmu_c_api)


def cli(*args):
    return [CLI, *map(str, args)]


def api(code, warm=()):
    """A case's command running ``code`` (``result = ...`` or an expression) through --run-api,
    the modules ``warm`` imported before it (a signal case then meets the run, not its imports)."""
    snippet = code if "result =" in code else f"result = {code}"
    return [PYTHON, SELF, "--run-api", snippet] + (["--warm", ",".join(warm)] if warm else [])


def fmu_command(spec):
    return [PYTHON, SELF, "--run-fmu", json.dumps(spec)]


def words(*items):
    """The words a refusal may name: each item as given, without leading dashes, and a number
    also as %g prints it (5e-324 is shown as 4.94066e-324)."""
    out = []
    for item in items:
        text = str(item)
        if text:
            out += [text, text.lstrip("-"), text.lstrip("-").replace("-", "_")]
        value = number(text) if text else None
        if value is not None:
            out.append(f"{value:g}")
    return tuple(dict.fromkeys(w for w in out if w))


# ---------------------------------------------------------------------------------------------
# Checks of what comes back (shared by the parent and the API runner)
# ---------------------------------------------------------------------------------------------

MAX_AMPLITUDE = 1.0  # m: no tool lets the top mass swing more (docs/errors.md)
STACK_RANGE = (-0.05, 0.1)  # m of stack compression no tool reaches beyond


def number(value):
    """A float, or None for what is not a number (a flag, a text, a missing value)."""
    if value is None or isinstance(value, bool):
        return None
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        return None


def known(value):
    return value is not None and not math.isnan(value)


def flag(value):
    return str(value).strip().lower() in ("true", "1", "1.0")


def may_be_infinite(name):
    return any(part in name for part in ("cycles", "hours", "fatigue", "margin", "life"))


def row_problems(row):
    """Why a result row (a sweep's, a map's, an orbit's, an advice's) cannot be a run's."""
    error = "" if row.get("error") is None else str(row.get("error")).strip()
    failed = error.lower() not in ("", "nan", "none", "<na>")
    converged = flag(row.get("converged"))
    if failed:
        return [f"marked converged with an error ({error[:60]})"] if converged else []
    values = {name: number(value) for name, value in row.items()}
    problems = [f"{name} = {value} is not finite" for name, value in values.items()
                if value is not None and math.isinf(value) and not may_be_infinite(name)]
    amplitude = values.get("x_top_amplitude")
    if not known(amplitude):
        if converged or "multiplier" in row:
            problems.append("no x_top_amplitude in a converged row or an orbit")
    elif amplitude < 0:
        problems.append(f"x_top_amplitude = {amplitude:g} is negative")
    elif amplitude > MAX_AMPLITUDE:
        problems.append(f"x_top_amplitude = {amplitude:g} m without an error")
    for low, high in (("F_bit_min", "F_bit_mean"), ("F_bit_mean", "F_bit_max"), ("delta_stack_min", "delta_stack_max")):
        a, b = values.get(low), values.get(high)
        if known(a) and known(b) and a > b + 1e-9 * max(abs(a), abs(b), 1.0):
            problems.append(f"{low} = {a:g} is above {high} = {b:g}")
    for name in ("stroke_used", "energy_error", "settled_time", "simulated_time", "stress_range", "multiplier"):
        if known(values.get(name)) and values[name] < 0:
            problems.append(f"{name} = {values[name]:g} is negative")
    dissipated = values.get("energy_dissipated_per_cycle")
    if converged and known(dissipated) and dissipated < -1e-9:
        problems.append(f"energy_dissipated_per_cycle = {dissipated:g} J in a steady state (creates energy)")
    return problems


# A run past any tool comes back with a warning that says its results beyond are not physics
# (travel.OutsideTravel, docs/errors.md): the data with that said is the package's answer.
SAID_BEYOND = "the results beyond are not physics"


def series_problems(columns, warned=""):
    """Why a time series ({name: list of floats}) cannot be a run's; ``warned``: what the run
    warned of."""
    problems = []
    for name, values in columns.items():
        bad = [v for v in values if not known(v) or math.isinf(v)]
        if bad:
            problems.append(f"{name}: {len(bad)} value(s) not finite (e.g. {bad[0]})")
    if problems:
        return problems
    beyond = SAID_BEYOND in warned
    stack = columns.get("delta_stack")
    if stack and (min(stack) < STACK_RANGE[0] or max(stack) > STACK_RANGE[1]) and not beyond:
        problems.append(f"delta_stack spans [{min(stack):.4g}, {max(stack):.4g}] m: past any tool")
    top = columns.get("x_top")
    if top and max(map(abs, top)) > MAX_AMPLITUDE and not beyond:
        problems.append(f"x_top reaches {max(map(abs, top)):.4g} m")
    # (a run's stroke_used is the compression over the travel: negative while the stack is apart;
    # a sweep row's is the largest compression, never negative: row_problems)
    return problems


def read_csv(path):
    """(header, rows as dicts, problems of the file itself: missing, empty, torn)."""
    if not path.is_file():
        return [], [], [f"{path.name} was not written"]
    text = path.read_text(errors="replace")
    if not text.strip():
        return [], [], [f"{path.name} is empty"]
    problems = [] if text.endswith("\n") else [f"{path.name}: its last line is torn"]
    csv.field_size_limit(2**31 - 1)
    records = list(csv.reader(io.StringIO(text.replace("\0", ""))))
    header, body = records[0], records[1:]
    torn = [n for n, r in enumerate(body, start=2) if len(r) != len(header)]
    if torn:
        problems.append(f"{path.name}: line {torn[0]} has {len(body[torn[0] - 2])} fields, the header {len(header)}")
    return header, [dict(zip(header, r)) for r in body if len(r) == len(header)], problems


def csv_series_problems(path, warned=""):
    header, rows, problems = read_csv(path)
    columns = {name: [number(r[name]) for r in rows] for name in header}
    return problems + series_problems({n: v for n, v in columns.items() if v and all(x is not None for x in v)},
                                      warned)


def csv_row_problems(path):
    header, rows, problems = read_csv(path)
    for index, row in enumerate(rows, start=2):
        problems += [f"{path.name} line {index}: {p}" for p in row_problems(row)]
    return problems


# Checks a case runs on its folder once the command succeeded: each returns a problem or None.

def first(problems):
    return "; ".join(problems[:3]) if problems else None


def series_at(name):
    return lambda work, run: first(csv_series_problems(work / name, run.stderr))


def rows_at(name):
    return lambda work, run: first(csv_row_problems(work / name))


def store_complete(name, speeds):
    """The store ``name`` holds a sane row for each of ``speeds`` (after a resume)."""
    def check(work, run):
        header, rows, problems = read_csv(work / name)
        for row in rows:
            problems += row_problems(row)
        have = {number(r.get("rpm")) for r in rows}
        missing = [s for s in speeds if float(s) not in have]
        if missing:
            problems.append(f"{name} lacks the points rpm = {missing}")
        return first(problems)
    return check


def still_at_rest(name, limit=1e-6):
    """With no excitation the top mass stays where it is (amplitude = 0 gives no motion)."""
    def check(work, run):
        header, rows, problems = read_csv(work / name)
        top = [abs(number(r["x_top"]) or 0.0) for r in rows]
        if top and max(top) > limit:
            problems.append(f"x_top reaches {max(top):.3g} m without any excitation")
        return first(problems + csv_series_problems(work / name))
    return check


def files_exist(*names):
    def check(work, run):
        missing = [n for n in names if not (work / n).exists()]
        return f"not written: {', '.join(missing)}" if missing else None
    return check


# ---------------------------------------------------------------------------------------------
# Preparing a case's folder
# ---------------------------------------------------------------------------------------------

def copy_fixtures(*names, into=""):
    """A setup that copies fixtures (files or folders) into the work folder."""
    def setup(work):
        target = work / into
        target.mkdir(parents=True, exist_ok=True)
        for name in names:
            source = FIXTURES / name
            if source.is_dir():
                shutil.copytree(source, target / source.name)
            else:
                shutil.copy(source, target / source.name)
    return setup


def write_file(name, content):
    def setup(work):
        path = work / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return setup


def chain(*setups):
    def setup(work):
        for step in setups:
            if step:
                step(work)
    return setup


def make_folder(name):
    return lambda work: (work / name).mkdir(parents=True, exist_ok=True)


def make_link(name, target):
    return lambda work: os.symlink(target, work / name)


def make_fifo(name):
    return lambda work: os.mkfifo(work / name)


def fed_fifo(name, content):
    """A FIFO that a thread of ours feeds ``content`` into once the case opens it, as a shell's
    ``<(...)`` gives a command a file (a FIFO nobody writes blocks any reader: not a case)."""
    def setup(work):
        path = work / name
        os.mkfifo(path)
        data = content() if callable(content) else content.encode()

        def feed():
            try:
                with open(os.open(path, os.O_WRONLY), "wb") as pipe:  # blocks until the case opens it
                    pipe.write(data)
            except OSError:  # the case closed it early: a refusal
                pass

        threading.Thread(target=feed, daemon=True).start()
    return setup


def prepare(case, folder):
    """The case's folder: files of the user's around ``work/`` (its cwd), then its own setup."""
    work = folder / "work"
    (work / "user_dir").mkdir(parents=True)
    (folder / "user_outside.txt").write_text("the user's, beside the work folder\n")
    (work / "user_notes.txt").write_text("the user's notes\n")
    (work / "user_dir" / "inner.txt").write_text("the user's, in a folder\n")
    if case.setup:
        case.setup(work)
    return work


def snapshot(folder):
    """{path relative to ``folder``: digest} of every file and link under it."""
    found = {}
    for path in folder.rglob("*"):
        relative = path.relative_to(folder).as_posix()
        if path.is_symlink():
            found[relative] = "link:" + os.readlink(path)
        elif path.is_file():
            found[relative] = hashlib.sha1(path.read_bytes()).hexdigest()
    return found


def protected(relative, case):
    return not relative.startswith("work/out") or relative in {f"work/{p}" for p in case.unchanged}


def changed_files(before, after, case):
    changed = []
    for relative, digest in before.items():
        if protected(relative, case) and after.get(relative) != digest:
            changed.append(f"{relative} {'removed' if relative not in after else 'modified'}")
    return changed


# ---------------------------------------------------------------------------------------------
# Running a case
# ---------------------------------------------------------------------------------------------

def group_alive(pgid):
    """How many processes of the process group ``pgid`` are alive (zombies do not count)."""
    alive = 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            alive += 1
    return alive


def ready_at(process, stdout, limit):
    """When the runner printed READY (it has loaded what it needs), or None."""
    while time.monotonic() < limit and process.poll() is None:
        if READY in stdout.read_text(errors="replace"):
            return time.monotonic()
        time.sleep(0.01)
    return None


def send_signals(process, case, start, sent, stdout):
    if case.after_ready:
        start = ready_at(process, stdout, start + case.timeout)
        if start is None:
            return
    for delay, number_, to_group in case.signals:
        time.sleep(max(0.0, start + delay - time.monotonic()))
        if process.poll() is not None:
            return
        try:
            os.killpg(process.pid, number_) if to_group else process.send_signal(number_)
        except ProcessLookupError:
            return
        sent.append(time.monotonic())


def execute(case, folder, work):
    out, err = folder / "stdout.txt", folder / "stderr.txt"
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "MPLBACKEND": "Agg", "PYTHONDONTWRITEBYTECODE": "1", **case.env}
    start = time.monotonic()
    with open(out, "wb") as stdout, open(err, "wb") as stderr:
        # Ctrl-C's default action whatever this campaign inherited: started in the background
        # (nohup, a CI runner) it ignores SIGINT, and so would every command it starts
        process = subprocess.Popen(case.argv, cwd=work, stdout=stdout, stderr=stderr, stdin=subprocess.DEVNULL,
                                   env=env, start_new_session=True,
                                   preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        sent = []
        sender = threading.Thread(target=send_signals, args=(process, case, start, sent, out), daemon=True)
        sender.start()
        timed_out = False
        try:
            process.wait(timeout=case.timeout)
        except subprocess.TimeoutExpired:
            timed_out = True
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        ended = time.monotonic()
        sender.join(timeout=1)
    leftovers = 0
    for _ in range(30):  # pool workers get up to 3 s to follow their parent
        leftovers = group_alive(process.pid)
        if not leftovers:
            break
        time.sleep(0.1)
    if leftovers:
        try:
            os.killpg(process.pid, signal.SIGKILL)  # ours: the case's own session
        except ProcessLookupError:
            pass
    run = Run(None if timed_out else process.returncode, out.read_text(errors="replace"),
              err.read_text(errors="replace"), ended - start, work=work, timed_out=timed_out,
              signalled=bool(sent), stopped_after=ended - sent[0] if sent else 0.0, leftovers=leftovers)
    report = [line for line in run.stdout.splitlines() if line.startswith(RESULT)]
    if report:
        try:
            run.report = json.loads(report[-1][len(RESULT):])
        except ValueError:
            pass
    return run


def run_case(case, folder):
    folder.mkdir(parents=True)
    try:
        work = prepare(case, folder)
    except Exception as error:  # noqa: BLE001 - the campaign's own failure, reported as such
        return Run(None, "", "", 0.0), [f"harness: the setup failed: {type(error).__name__}: {error}"]
    before = snapshot(folder)
    run = execute(case, folder, work)
    run.changed = changed_files(before, snapshot(folder), case)
    return run, judge(case, run)


# ---------------------------------------------------------------------------------------------
# Judging a run
# ---------------------------------------------------------------------------------------------

PROGRESS = re.compile(r"\d+%\||\d+/\d+ \[|point/s|it/s|\bs/point\b")


def message_lines(stderr):
    """stderr without warnings, progress bars and blank lines: what a user reads as messages."""
    lines = []
    for line in re.split(r"[\r\n]+", stderr):
        line = line.strip()
        if line and not line.startswith(("pvard-cosim: warning:", "warning:")) and not PROGRESS.search(line):
            lines.append(line)
    return lines


def names_one(message, names):
    lowered = message.lower()
    return not names or any(str(n).lower() in lowered for n in names)


def message_problems(message, names):
    """A refusal's message: one line, naming one of ``names``."""
    message = message.strip()
    problems = []
    if not message:
        problems.append("refused without a message")
    elif "\n" in message:
        problems.append(f"an error message of {message.count(chr(10)) + 1} lines")
    if message and not names_one(message, names):
        problems.append(f"the error does not name any of {', '.join(map(repr, names[:4]))}")
    return problems


def cli_refusal(case, run):
    lines = message_lines(run.stderr)
    errors = [i for i, line in enumerate(lines) if ": error:" in line]
    if not errors:
        return [f"exit 2 without an error line ({(lines or ['nothing on stderr'])[0][:100]})"]
    return message_problems("\n".join(lines[errors[0]:]), case.names)


NON_FINITE_PRINTED = re.compile(r"(?<![\w.])-?(nan|inf)(?![\w.])", re.IGNORECASE)


def cli_success(case, run):
    problems = []
    for line in run.stdout.splitlines():
        if NON_FINITE_PRINTED.search(line) and "diverged" not in line and "/" not in line:
            problems.append(f"printed a value that is not finite: {line.strip()[:100]}")
            break
    if case.check:
        problem = case.check(run.work, run)
        if problem:
            problems.append(problem)
    return problems


def cli_expectation(case, run):
    if run.code == 0:
        if case.expect == "refuse":
            return [f"accepted (exit 0): {(run.stdout.strip().splitlines() or [''])[-1][:120]}"]
        return cli_success(case, run)
    if run.code == 2:
        refused = cli_refusal(case, run)
        return ([f"refused a valid input: {(message_lines(run.stderr) or [''])[-1][:150]}"] if case.expect == "ok"
                else refused)
    return []  # any other code is reported already


EARLY = 0.1  # s: a signal this soon reaches the interpreter's own start-up (site, .pth), before any
# code of the package can have run: killed by it, CPython's "init_import_site" fatal error, or site
# reporting "Error processing line ... .pth" and going on (the editable install's finder, cut short)
SAID_AFTER = ("after the command finished", "stopped as it finished")  # a later signal, said in a line


def before_the_command(case, run):
    first_delay, first_signal, _ = case.signals[0]
    in_site = re.search(r"Error processing line \d+ of \S+\.pth", run.stderr)
    return first_delay < EARLY and (run.code == -first_signal or in_site
                                    or (run.code == 1 and "init_import_site" in run.stderr))


def signal_expectation(case, run):
    if not run.signalled:
        return [] if run.code == 0 else [f"exit {run.code} before any signal"]
    first_signal = case.signals[0][1]
    problems = []
    if run.code not in (128 + first_signal, 0):
        problems.append(f"exit {run.code} after {signal.Signals(first_signal).name}; expected {128 + first_signal}")
    if run.stopped_after > STOP_WITHIN:
        problems.append(f"took {run.stopped_after:.1f} s to stop after the signal")
    lines = [line for line in message_lines(run.stderr) if not any(said in line for said in SAID_AFTER)]
    if len(lines) > 1:
        problems.append(f"{len(lines)} lines on stderr after the signal: {' | '.join(lines[:3])[:200]}")
    if case.check:
        problem = case.check(run.work, run)
        if problem:
            problems.append(problem)
    return problems


def runner_expectation(case, run):
    report = run.report
    if report is None:
        return [f"no report from the subprocess (exit {run.code})"]
    problems = list(report.get("problems", []))
    outcome = report["outcome"]
    if outcome == "raised":
        kind, message = report["type"], report["message"]
        if case.expect == "stop":
            if kind != "Interrupted":
                problems.append(f"{kind} instead of Interrupted: {message[:150]}")
            elif run.stopped_after > STOP_WITHIN:
                problems.append(f"took {run.stopped_after:.1f} s to stop after the signal")
            return problems
        if not report["allowed"]:
            return problems + [f"unhandled {kind}: {message.strip().splitlines()[0][:200] if message.strip() else ''}"]
        if case.expect == "ok":
            problems.append(f"refused a valid input: {kind}: {message[:150]}")
        else:
            problems += message_problems(message, case.names)
    elif outcome == "returned" and case.expect == "refuse":
        problems.append(f"accepted: returned {report.get('summary', '')[:150]}")
    return problems


def judge(case, run):
    """The problems that make ``run`` of ``case`` a DEFECT (none: OK)."""
    problems = []
    if case.signals and run.signalled and before_the_command(case, run):
        return problems + (["user files changed: " + ", ".join(run.changed[:4])] if run.changed else [])
    printed = "\n".join(line for line in (run.stdout + "\n" + run.stderr).splitlines() if not line.startswith(RESULT))
    if run.timed_out:
        problems.append(f"hang: still running after {case.timeout:g} s (killed)")
    if "Traceback (most recent call last)" in printed:
        problems.append("a Python traceback in its output")
    if run.code is not None and run.code < 0:
        problems.append(f"killed by {signal.Signals(-run.code).name}")
    elif run.code is not None and run.code not in EXIT_CODES | case.codes:
        problems.append(f"exit code {run.code}")
    if run.leftovers:
        problems.append(f"{run.leftovers} process(es) of its own still alive after it ended")
    if run.changed:
        problems.append("user files changed: " + ", ".join(run.changed[:4]))
    if run.timed_out:
        return problems
    if case.argv[0] == CLI:
        problems += signal_expectation(case, run) if case.expect == "stop" else cli_expectation(case, run)
    else:
        problems += runner_expectation(case, run)
        if case.check and run.report and run.report.get("outcome") == "returned":
            problem = case.check(run.work, run)
            if problem:
                problems.append(problem)
    return problems


# ---------------------------------------------------------------------------------------------
# The API runner (a subprocess: --run-api SNIPPET)
# ---------------------------------------------------------------------------------------------

PRELUDE = """
import math, fractions, decimal
import numpy as np
import pvard_cosim as pc
NARROW = dict(speeds=[300], settings={"I": [20], "J": [1], "plates": [0], "zeta": [0.15]})
TINY_MAP = dict(x_range=(100, 150), y_range=(2e-4, 4e-4), points=2, progress=False)
def operating_map(*args, **kwargs):
    from pvard_cosim.sweep.operating_map import operating_map as run
    return run(*args, **kwargs)
"""


def result_summary(result):
    kind = type(result).__name__
    if hasattr(result, "shape"):
        return f"{kind} {tuple(result.shape)}"
    return f"{kind} {str(result)[:100]}"


def result_problems(result, warned=""):
    """Why a returned result cannot be a run's (see row_problems, series_problems)."""
    if type(result).__module__.startswith("pandas") and hasattr(result, "columns"):
        columns = list(result.columns)
        if "x_top_amplitude" in columns:
            problems = []
            for index, row in enumerate(result.head(5000).to_dict("records")):
                problems += [f"row {index}: {p}" for p in row_problems(row)]
            return problems[:5]
        series = {c: [number(v) for v in result[c].tolist()] for c in columns}
        series = {c: v for c, v in series.items() if all(x is not None for x in v)}
        if "time" in columns:
            return series_problems(series, warned)[:5]
        return [f"{c}: a value that is not finite" for c, v in series.items()
                if any(not known(x) or math.isinf(x) for x in v) and not may_be_infinite(c)][:5]
    if hasattr(result, "dtype") and getattr(result.dtype, "names", None):
        return series_problems({n: [float(x) for x in result[n]] for n in result.dtype.names}, warned)[:5]
    if isinstance(result, (str, os.PathLike)) and not Path(result).exists():
        return [f"returned the path {result}, which does not exist"]
    return []


def run_api(snippet, warm=""):
    """Run ``snippet`` (which sets ``result``) and print what happened as one JSON line."""
    import importlib
    import traceback
    import warnings

    caught = []

    def show(message, category, filename, lineno, file=None, line=None):
        caught.append(f"{category.__name__}: {message}")
        print(f"warning: {category.__name__}: {message}", file=sys.stderr)

    warnings.showwarning = show
    namespace = {"nan": math.nan, "inf": math.inf, "problems": []}
    called = False
    try:
        from pvard_cosim.errors import Interrupted, PvardError
        exec(PRELUDE, namespace)
        for module in filter(None, warm.split(",")):
            importlib.import_module(module)
        print(READY, flush=True)
        called = True
        exec(snippet, namespace)
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a signal from here on meets the runner, not the package
        result = namespace.get("result")
        report = {"outcome": "returned", "summary": result_summary(result),
                  "problems": result_problems(result, " ".join(caught)) + list(namespace["problems"])}
    except BaseException as error:  # everything: what escapes is what is judged
        if not called:
            report = {"outcome": "stopped before the call" if isinstance(error, KeyboardInterrupt) else "prelude failed",
                      "problems": [] if isinstance(error, KeyboardInterrupt) else [f"prelude: {error!r}"]}
        else:
            allowed = isinstance(error, (PvardError, ValueError, TypeError, FileNotFoundError, Interrupted))
            report = {"outcome": "raised", "type": type(error).__name__, "allowed": allowed, "message": str(error)}
            if not allowed:
                report["trace"] = traceback.format_exc().splitlines()[-6:]
    report["warnings"] = caught[:5]
    print(RESULT + json.dumps(report, default=str), flush=True)


# ---------------------------------------------------------------------------------------------
# The FMU runner (a subprocess: --run-fmu SPEC)
# ---------------------------------------------------------------------------------------------

def op(name, *args, mode="ok"):
    """One FMI call of an FMU case: mode "ok" (must succeed), "bad" (must be refused), "any"."""
    return [name, list(args), mode]


INIT = [op("setup", None, 0.0, None), op("enter"), op("exit")]


class FmuDriver:
    """One fmpy instance of a package FMU, driven by a list of ops; ``problems`` is the verdict."""

    def __init__(self, name, kind, folder):
        from ctypes import byref

        from fmpy import extract, read_model_description
        from fmpy.fmi2 import (FMU2Model, FMU2Slave, defaultCallbacks, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        path = str(PACKAGE_FMUS / f"{name}.fmu")
        self.md = read_model_description(path)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.outputs = [v for v in self.md.modelVariables if v.causality == "output"]
        self.kind, self.time, self.log, self.problems = kind, 0.0, [], []
        interface = self.md.coSimulation if kind == "cs" else self.md.modelExchange
        cls = FMU2Slave if kind == "cs" else FMU2Model
        self.fmu = cls(guid=self.md.guid, unzipDirectory=extract(path, unzipdir=str(folder)),
                       modelIdentifier=interface.modelIdentifier, instanceName="hostile")
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger = fmi2CallbackLoggerTYPE(
            lambda component, instance, status, category, message: self.log.append(message.decode(errors="replace")))
        self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks.freeMemory = defaultCallbacks.freeMemory
        addLoggerProxy(byref(self.callbacks))
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)

    def value(self, name, value):
        variable = self.variables[name]
        setter = self.fmu.setInteger if variable.type == "Integer" else self.fmu.setReal
        setter([variable.valueReference], [value])

    def get(self, kind, reference):
        getter = self.fmu.getInteger if kind == "Integer" else self.fmu.getReal
        value = getter([reference])[0]
        if not math.isfinite(value):
            self.problems.append(f"get {kind} {reference} returned {value} with fmi2OK")

    def check_outputs(self, after):
        for variable in self.outputs:
            value = self.fmu.getReal([variable.valueReference])[0]
            if not math.isfinite(value):
                self.problems.append(f"{after}: output {variable.name} = {value} with fmi2OK")

    def call(self, name, args):
        import ctypes

        fmu = self.fmu
        if name == "setup":
            fmu.setupExperiment(tolerance=args[0], startTime=args[1], stopTime=args[2])
        elif name == "enter":
            fmu.enterInitializationMode()
        elif name == "exit":
            fmu.exitInitializationMode()
        elif name == "set":
            self.value(args[0], args[1])
        elif name == "setvr":
            (fmu.setInteger if args[0] == "Integer" else fmu.setReal)([args[1]], [args[2]])
        elif name == "get":
            self.get(self.variables[args[0]].type, self.variables[args[0]].valueReference)
        elif name == "getvr":
            self.get(args[0], args[1])
        elif name == "step":
            start = self.time if args[0] == "now" else args[0]
            fmu.doStep(currentCommunicationPoint=start, communicationStepSize=args[1])
            self.time = start + args[1]
            self.check_outputs(f"doStep({start:g}, {args[1]:g})")
        elif name == "terminate":
            fmu.terminate()
        elif name == "reset":
            fmu.reset()
            self.time = 0.0
        elif name == "corrupt_state":
            data = bytearray(fmu.serializeFMUstate(fmu.getFMUstate()))
            data[len(data) // 2] ^= 0x5A
            fmu.setFMUstate(fmu.deSerializeFMUstate(bytes(data)))
        elif name == "garbage_state":
            fmu.setFMUstate(fmu.deSerializeFMUstate(bytes(args[0], "latin-1")))
        elif name == "truncated_state":
            data = fmu.serializeFMUstate(fmu.getFMUstate())
            fmu.setFMUstate(fmu.deSerializeFMUstate(data[: len(data) // 3]))
        elif name == "roundtrip_state":
            fmu.setFMUstate(fmu.deSerializeFMUstate(fmu.serializeFMUstate(fmu.getFMUstate())))
        elif name == "settime":
            fmu.setTime(args[0])
        elif name == "continuous":
            fmu.enterContinuousTimeMode()
        elif name == "states":  # every continuous state set to args[0]
            count = self.md.numberOfContinuousStates
            fmu.setContinuousStates((ctypes.c_double * count)(*[args[0]] * count), count)
        elif name == "derivatives":
            count = self.md.numberOfContinuousStates
            values = (ctypes.c_double * count)()
            fmu.getDerivatives(values, count)
            if not all(math.isfinite(v) for v in values):
                self.problems.append(f"getDerivatives returned {list(values)} with fmi2OK")
        else:
            raise ValueError(f"no op {name}")

    def drive(self, ops, refuse_somewhere):
        from fmpy.fmi1 import FMICallException

        refused_any = False
        for name, args, mode in ops:
            shown = f"{name}({', '.join(map(repr, args))})"
            logged = len(self.log)
            try:
                self.call(name, args)
            except FMICallException:
                refused_any = True
                if mode == "ok":
                    self.problems.append(f"refused a valid call {shown}: {(self.log[logged:] or ['no message'])[-1][:150]}")
                elif not [m for m in self.log[logged:] if not re.fullmatch(r"fmi2\w+", m)]:  # the trace logs names
                    self.problems.append(f"refused {shown} without a log message")
                break  # the instance is in its error state: only freeing it is left
            except Exception as error:  # noqa: BLE001 - what the host saw, reported
                self.problems.append(f"{shown}: {type(error).__name__}: {error}")
                break
            if mode == "bad":
                self.problems.append(f"accepted {shown} (fmi2OK)")
        if refuse_somewhere and not refused_any:
            self.problems.append("the bad input was never refused")
        self.fmu.freeInstance()


def run_fmu(spec_text):
    spec = json.loads(spec_text)
    problems = []
    try:
        driver = FmuDriver(spec["fmu"], spec["kind"], Path(tempfile.mkdtemp(prefix="unzipped", dir=os.getcwd())))
        driver.drive(spec["ops"], spec.get("refuse_somewhere", False))
        problems = driver.problems
        log = driver.log[-3:]
    except Exception as error:  # noqa: BLE001 - the harness failing is reported as such
        problems, log = [f"harness: {type(error).__name__}: {error}"], []
    print(RESULT + json.dumps({"outcome": "fmu", "problems": problems, "log": log}), flush=True)


# ---------------------------------------------------------------------------------------------
# Fixtures: built once, copied into the cases that use them
# ---------------------------------------------------------------------------------------------

STORE_TOML = 'system = "CompliantSDS"\n[grid]\nrpm = [100, 150, 200]\n'
STORE_SPEEDS = (100, 150, 200)
BIG_TOML = 'system = "CompliantSDS"\n[grid]\nzeta = [0.05, 0.15]\nrpm = { start = 10, stop = 600, num = 40 }\n'


def fixture_run(argv, cwd, what):
    done = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MPLBACKEND": "Agg"})
    if done.returncode != 0:
        raise SystemExit(f"hostile_campaign: cannot build the fixture {what}: {done.stderr.strip()[-500:]}")


def zip_bomb(path, entry="bomb.bin", mebibytes=300, like=None):
    """A small archive unpacking to ``mebibytes`` MiB of zeros, beside the entries of the FMU ``like``
    (a real FMU, so that it is read as one before it is unpacked)."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        if like:
            with zipfile.ZipFile(like) as original:
                for item in original.infolist():
                    archive.writestr(item, original.read(item.filename))
        with archive.open(entry, "w", force_zip64=True) as handle:
            chunk = bytes(1 << 20)
            for _ in range(mebibytes):
                handle.write(chunk)


def rezip(source, target, ssd=None, drop=(), add=(), swap=None, stored=False):
    """``source``'s entries into ``target``: the SSD text through ``ssd``, the entries whose names
    end with one of ``drop`` left out, those ending with a key of ``swap`` given its bytes, ``add`` added."""
    swap = swap or {}
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(
            target, "w", zipfile.ZIP_STORED if stored else zipfile.ZIP_DEFLATED) as archive:
        names = [item.filename for item in original.infolist()]
        for end in (*drop, *swap):
            if not any(name.endswith(end) for name in names):
                raise ValueError(f"{source.name} has no entry ending with {end}")
        for item in original.infolist():
            if item.filename.endswith(tuple(drop)):
                continue
            data = original.read(item.filename)
            data = next((new for end, new in swap.items() if item.filename.endswith(end)), data)
            if ssd and item.filename == "SystemStructure.ssd":
                data = ssd(data.decode()).encode()
            archive.writestr(item.filename, data)
        for name, data in add:
            archive.writestr(name, data)


def build_fixtures(folder):
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("BitRock", "TopDrive", "PVARDTool"):
        shutil.copy(PACKAGE_FMUS / f"{name}.fmu", folder)
    (folder / "garbage.fmu").write_bytes(bytes(range(256)) * 16)
    with zipfile.ZipFile(folder / "notfmu.fmu", "w") as archive:
        archive.writestr("README.txt", "a zip, but no FMU")
    zip_bomb(folder / "bomb.fmu", "resources/bomb.bin", like=PACKAGE_FMUS / "BitRock.fmu")
    zip_bomb(folder / "toolbomb.fmu", "resources/bomb.bin", like=PACKAGE_FMUS / "PVARDTool.fmu")
    fixture_run([PYTHON, "-c", "import pvard_cosim; pvard_cosim.export_ssp('CompliantSDS', 'base.ssp')"], folder, "SSP")
    rezip(folder / "base.ssp", folder / "fmubomb.ssp", swap={"PVARDTool.fmu": (folder / "toolbomb.fmu").read_bytes()},
          stored=True)
    shutil.copy(folder / "base.ssp", folder / "entrybomb.ssp")
    with zipfile.ZipFile(folder / "entrybomb.ssp", "a", zipfile.ZIP_DEFLATED) as archive:
        with archive.open("resources/bomb.bin", "w", force_zip64=True) as handle:
            for _ in range(300):
                handle.write(bytes(1 << 20))
    for name, toml in (("store", STORE_TOML), ("big", BIG_TOML)):
        (folder / f"{name}.toml").write_text(toml)
    (folder / "stores").mkdir()
    shutil.copy(folder / "store.toml", folder / "stores")
    fixture_run([CLI, "sweep", "store.toml", "--out", "out"], folder / "stores", "CSV store")
    (folder / "zeta").mkdir()
    (folder / "zeta" / "store.toml").write_text(STORE_TOML.replace("[grid]\n", "[grid]\nzeta = [0.15]\n"))
    fixture_run([CLI, "sweep", "store.toml", "--out", "out"], folder / "zeta", "store of another base")
    fixture_run([PYTHON, "-c", "import pvard_cosim as pc; pc.sweep.run('CompliantSDS', {'rpm': [100, 150, 200]}, "
                 "store='out/store.parquet', progress=False)"], folder, "Parquet store")
    shutil.move(str(folder / "out" / "store.parquet"), str(folder / "store.parquet"))
    shutil.move(str(folder / "out" / "store.parquet.made_by.json"), str(folder / "store.parquet.made_by.json"))


# ---------------------------------------------------------------------------------------------
# Surface: cli
# ---------------------------------------------------------------------------------------------

# A run that fails is one line with the master's or the FMU's own message (docs/errors.md): a
# clear refusal of a value the parameter check lets through, though it names the failure.
RUN_FAILED = ("diverged", "converge", "failed at t", "not finite", "did not settle")

SIMULATE = ["simulate", "CompliantSDS", "--stop-time", "0.2", "--no-plot", "--out", "out.csv"]
MAP = ["map", "CompliantSDS", "--points", "2", "--x-range", "100", "150", "--y-range", "2e-4", "4e-4", "--out", "out"]
RESPONSE = ["response", "CompliantSDS", "--rpm", "100", "120", "--out", "out"]
ADVISE = ["advise", "CompliantSDS", "--speeds", "300", "--setting", "I=20:20", "--setting", "J=1:1",
          "--setting", "plates=0:0", "--setting", "zeta=0.15", "--out", "out"]
CURVE = ["spring-curve", "--out", "out"]
DIMENSIONS = ["--outer-diameter", "40", "--inner-diameter", "20", "--thickness", "1", "--height", "2"]
BAD_NUMBERS = ("nan", "inf", "-inf", "-0", "0", "-1", "1e308", "abc", "", "5e-324")


def time_expectation(option, value):
    """What --step/--stop-time/--tolerance VALUE of a 0.2 s run must get."""
    if value in ("nan", "inf", "-inf", "abc", "", "-1"):
        return "refuse"
    if option == "--tolerance":
        return "either"
    if value in ("-0", "0", "1e308") or (option == "--step" and value == "5e-324"):
        return "refuse"
    return "either"


def cli_cases():
    cases = []

    def add(name, args, expect="refuse", names=(), **kwargs):
        cases.append(Case("cli", name, cli(*args), expect, tuple(names), **kwargs))

    for option in ("--step", "--stop-time", "--tolerance"):
        for value in BAD_NUMBERS:
            add(f"simulate {option} {value!r}", SIMULATE + [option, value], time_expectation(option, value),
                words(option, value), check=series_at("out.csv"))
    for assignment, expect in (("rpm", "refuse"), ("rpm=", "refuse"), ("=1", "refuse"), ("", "refuse"),
                               ("bogus=1", "refuse"), ("RPM=300", "refuse"), ("rpm=0x10", "refuse"),
                               ("I=2.5", "refuse"), ("I=1e10", "refuse"), ("I=-0", "refuse"),
                               ("plates=1e400", "refuse"), ("lobes=0", "refuse"), ("contact=2", "refuse"),
                               ("friction_law=0.5", "refuse"), ("top.s_start=nan", "refuse"),
                               ("drill.formation.c=-1", "refuse"), ("top.nothing=1", "refuse"),
                               ("rpm= 300", "either"), ("rpm=1_000", "either"), ("zeta=1e-400", "either")):
        name = assignment.partition("=")[0] or assignment
        add(f"simulate --set {assignment!r}", SIMULATE + ["--set", assignment], expect,
            words(name, assignment.partition("=")[2], assignment), check=series_at("out.csv"))
    for system, setup in (("compliantsds", None), ("", None), ("missing.ssp", None),
                          ("folder.ssp", make_folder("folder.ssp")), ("zero.ssp", make_link("zero.ssp", "/dev/zero")),
                          ("CompliantSDS.fmu", None), ("RIGIDSDS", None)):
        add(f"simulate SYSTEM {system!r}", ["simulate", system, "--stop-time", "0.2", "--no-plot", "--out", "out.csv"],
            names=words(system) or ("SYSTEM",), setup=setup)
    for target, setup in (("/dev/full", None), ("/dev/null", None), ("user_dir", None), ("", None),
                          ("/proc/version", None), ("user_notes.txt/x.csv", None), ("/sys/kernel/x.csv", None),
                          ("out_link.csv", make_link("out_link.csv", "../user_outside.txt")),
                          ("out_fifo.csv", make_fifo("out_fifo.csv")), ("x" * 300 + ".csv", None)):
        parent = str(Path(target).parent) if "/" in target else ""  # the folder that cannot be written names it too
        add(f"simulate --out {target[:40]!r}", SIMULATE[:-1] + [target], names=words(target[:40], parent) or ("--out",),
            setup=setup)
    add("simulate --out beside a plot named like the CSV", SIMULATE[:-2] + ["--plot", "--out", "out.png"],
        names=words("out.png"))
    add("simulate --out a deep new folder", SIMULATE[:-1] + ["out_deep/a/b/c.csv"], "ok",
        check=series_at("out_deep/a/b/c.csv"))
    add("simulate with its plot", SIMULATE[:-2] + ["--plot", "--out", "out.csv"], "ok",
        check=files_exist("out.csv", "out.png"))
    add("simulate --master bogus", SIMULATE + ["--master", "bogus"], names=words("bogus"))
    add("simulate --output on a system", SIMULATE + ["--output", "top.x"], names=words("--output"))
    add("simulate --reference --step", SIMULATE + ["--reference", "--step", "1e-3"], names=words("--step"))
    add("simulate --bogus", SIMULATE + ["--bogus"], names=words("--bogus"))
    for replacement, setup, expect, names in (
            ("rock=missing.fmu", None, "refuse", ("missing.fmu",)),
            ("rock=", None, "refuse", ("rock",)), ("=BitRock.fmu", None, "refuse", ("BitRock.fmu",)),
            ("rock=garbage.fmu", copy_fixtures("garbage.fmu"), "refuse", ("garbage.fmu",)),
            ("rock=notfmu.fmu", copy_fixtures("notfmu.fmu"), "refuse", ("notfmu.fmu",)),
            ("ghost=BitRock.fmu", copy_fixtures("BitRock.fmu"), "refuse", ("ghost",)),
            ("rock=BitRock.fmu:flange.v=", copy_fixtures("BitRock.fmu"), "refuse", ("flange.v",)),
            ("rock=BitRock.fmu:flange.v=nope", copy_fixtures("BitRock.fmu"), "refuse", ("nope", "flange.v")),
            ("rock=TopDrive.fmu", copy_fixtures("TopDrive.fmu"), "refuse", ("TopDrive", "rock")),
            ("rock=user_dir", None, "refuse", ("user_dir",)),
            ("rock=BitRock.fmu", copy_fixtures("BitRock.fmu"), "ok", ())):
        add(f"simulate --replace {replacement!r}", SIMULATE + ["--replace", replacement], expect, names,
            setup=setup, check=series_at("out.csv"))

    for value, expect in (("0", "refuse"), ("-1", "refuse"), ("abc", "refuse"), ("1e3", "refuse"),
                          ("99999999999999999999", "refuse"), ("1001", "refuse")):
        add(f"map --points {value}", MAP + ["--points", value], expect, words("--points", value))
    for args, names in ((["--x", "bogus"], ("bogus",)), (["--x", "rpm", "--y", "rpm"], ("rpm",)),
                        (["--y", ""], ("--y", "''")), (["--x-range", "nan", "600"], ("nan", "x-range", "x_range")),
                        (["--x-range", "50", "inf"], ("inf", "x-range", "x_range")),
                        (["--x-range", "100", "100"], ("100", "x-range", "x_range")),
                        (["--y-range", "-1", "1"], ("-1", "y-range", "amplitude")),
                        (["--y-range", "1e308", "1e309"], ("inf", "y-range", "amplitude")),
                        (["--step", "0"], ("step",)), (["--step", "-1"], ("step",)),
                        (["--master", "bogus"], ("bogus",)), (["--set", "plates=1000"], ("plates",)),
                        (["--set", "bogus=1"], ("bogus",)), (["--out", "/dev/full"], ("/dev/full",)),
                        (["--out", "user_notes.txt"], ("user_notes.txt",)),
                        (["--scheduler", "tcp://127.0.0.1:9"], ("127.0.0.1", "scheduler"))):
        add(f"map {' '.join(args)}", MAP + args, names=words(*names), timeout=30)
    add("map with its x-range reversed", MAP + ["--x-range", "150", "100"], "either", words("x-range", "150"),
        check=rows_at("out/map_CompliantSDS_rpm_amplitude.csv"))
    add("map at the edge", MAP, "ok", check=rows_at("out/map_CompliantSDS_rpm_amplitude.csv"))

    for args, names in ((["--rpm", "400", "200"], ("400", "rpm")), (["--rpm", "0", "100"], ("rpm",)),
                        (["--rpm", "nan", "1"], ("nan", "rpm")), (["--rpm", "-5", "5"], ("-5", "rpm")),
                        (["--rpm", "1e308", "inf"], ("inf", "rpm")), (["--rpm", "100", "100"], ("rpm",)),
                        (["--rpm", "19990", "20010"], ("rpm", "20010", "20000")), (["--engine", "bogus"], ("bogus",)),
                        (["--set", "zeta=-1"], ("zeta",)), (["--set", "zeta=1e308"], ("zeta",)),
                        (["--out", "/dev/full"], ("/dev/full",)), (["--rpm", "100"], ("rpm",))):
        add(f"response {' '.join(args)}", RESPONSE + args, names=words(*names))
    add("response over a small range", RESPONSE, "ok", check=rows_at("out/response_CompliantSDS.csv"))

    for args, names in ((["--speeds", "nan"], ("nan", "speeds")), (["--speeds", "-1"], ("-1", "speeds")),
                        (["--speeds", "0"], ("0", "speeds")), (["--speeds", "1e9"], ("1e+09", "speeds", "1e9")),
                        (["--speeds", "inf"], ("inf", "speeds")), (["--rpm", "600", "300"], ("600", "rpm")),
                        (["--rpm", "nan", "600"], ("nan", "rpm")), (["--rpm-tolerance", "-1"], ("rpm_tolerance",)),
                        (["--rpm-tolerance", "nan"], ("rpm_tolerance",)), (["--rpm-tolerance", "10"], ("rpm_tolerance",)),
                        (["--zeta-tolerance", "-0.5"], ("zeta_tolerance",)), (["--zeta-tolerance", "2"], ("zeta_tolerance",)),
                        (["--amplitude-tolerance", "nan"], ("amplitude_tolerance",)),
                        (["--mu-range", "0.2", "0.1"], ("mu",)), (["--mu-range", "-1", "2"], ("mu",)),
                        (["--mu-range", "nan", "0.1"], ("mu",)), (["--hours", "0"], ("hours",)),
                        (["--hours", "-1"], ("hours",)), (["--hours", "nan"], ("hours",)),
                        (["--amplitude", "-1"], ("amplitude",)), (["--amplitude", "nan"], ("amplitude",)),
                        (["--setting", "bogus=1:2"], ("bogus",)), (["--setting", "I=5:1"], ("I=5:1", "LOW")),
                        (["--setting", "I=1:99999999999"], ("I",)), (["--setting", "zeta=abc"], ("abc", "zeta")),
                        (["--setting", "zeta=nan"], ("zeta",)), (["--setting", "I="], ("I=", "setting")),
                        (["--top", "0"], ("0", "top")), (["--top", "abc"], ("abc", "top")),
                        (["--out", "/dev/full"], ("/dev/full",)),
                        (["--scheduler", "tcp://127.0.0.1:9"], ("127.0.0.1", "scheduler"))):
        add(f"advise {' '.join(args)}", ADVISE + args, names=words(*names), timeout=90)
    for args, names in ((["--rpm", "600", "300"], ("600", "rpm")), (["--rpm", "nan", "600"], ("nan", "rpm")),
                        (["--rpm", "0", "0"], ("rpm",)), (["--rpm", "-5", "1e308"], ("rpm", "-5"))):
        without_speeds = ADVISE[:2] + ADVISE[4:]
        add(f"advise {' '.join(args)} (no --speeds)", without_speeds + args, names=words(*names), timeout=90)

    for args, setup, names in ((["missing.toml"], None, ("missing.toml",)), (["user_dir"], None, ("user_dir",)),
                               ([""], None, ("''", "config", "no such file", ": ")),
                               (["store.toml", "--engine", "bogus"], copy_fixtures("store.toml"), ("bogus",)),
                               (["store.toml", "--out", "/dev/full"], copy_fixtures("store.toml"), ("/dev/full",)),
                               (["store.toml", "--out", "user_notes.txt"], copy_fixtures("store.toml"), ("user_notes",)),
                               (["store.toml", "--replace", "rock=missing.fmu"], copy_fixtures("store.toml"),
                                ("missing.fmu",)),
                               (["store.toml", "--scheduler", "tcp://127.0.0.1:9"], copy_fixtures("store.toml"),
                                ("127.0.0.1", "scheduler"))):
        add(f"sweep {' '.join(args)}", ["sweep", *args] + ([] if "--out" in args else ["--out", "out"]),
            names=words(*names), setup=setup, timeout=30)
    add("sweep a small configuration", ["sweep", "store.toml", "--out", "out"], "ok", setup=copy_fixtures("store.toml"),
        check=store_complete("out/store.csv", STORE_SPEEDS))

    for args, names in ((["--figure", "99"], ("99",)), (["--spring", "bogus"], ("bogus",)),
                        (["--spring", "9712K86", "--thickness", "1"], ("--spring",)),
                        (["--outer-diameter", "10"], ("--spring", "outer")),
                        (DIMENSIONS[:1] + ["nan"] + DIMENSIONS[2:], ("nan", "outer", "diameter")),
                        (DIMENSIONS[:1] + ["-40"] + DIMENSIONS[2:], ("-40", "outer", "diameter")),
                        (DIMENSIONS[:5] + ["0"] + DIMENSIONS[6:], ("thickness", "0")),
                        (DIMENSIONS[:3] + ["60"] + DIMENSIONS[4:], ("inner", "60", "outer")),
                        (DIMENSIONS[:7] + ["0.5"], ("height", "0.5", "thickness")),
                        (DIMENSIONS[:7] + ["1e308"], ("height", "1e+308", "H = ")),
                        (DIMENSIONS + ["--units", "furlong"], ("furlong",)), (["--spring", "9712K86", "-I", "0"], ("0",)),
                        (["--spring", "9712K86", "-I", "-1"], ("-1", "series")),
                        (["--spring", "9712K86", "-J", "abc"], ("abc",)), (["--spring", "9712K86", "--mu", "abc"], ("abc",)),
                        (["--spring", "9712K86", "--mu", "2,2"], ("2", "mu")),
                        (["--spring", "9712K86", "--mu", "nan,0"], ("nan", "mu")),
                        (["--spring", "9712K86", "--mu", "0.1"], ("0.1", "mu")),
                        (["--spring", "9712K86", "--friction-law", "bogus"], ("bogus",)),
                        (["--spring", "9712K86", "--out", "/dev/full"], ("/dev/full",)),
                        (["--spring", "9712K86", "-I", "99999999999999999999"], ("series", "I", "99999999999999999999"))):
        add(f"spring-curve {' '.join(args)[:60]}", CURVE + args, names=words(*names))
    add("spring-curve --figure 20", CURVE + ["--figure", "20"], "ok")
    add("spring-curve --spring LDS-1 -I 4 -J 2", CURVE + ["--spring", "LDS-1", "-I", "4", "-J", "2"], "ok",
        check=lambda work, run: first(csv_finite(work / "out" / "spring_curve.csv")))

    for args, setup, names in ((["--check", "--out", "out_missing"], None, ("out_missing",)),
                               (["--check", "--out", "/dev/full"], None, ("/dev/full",)),
                               (["--check", "--out", "user_notes.txt"], None, ("user_notes.txt",)),
                               (["--out", "/dev/full"], None, ("/dev/full",)),
                               (["--out", "user_notes.txt"], None, ("user_notes.txt",)),
                               (["--out", "/proc/version"], None, ("/proc/version",))):
        add(f"build {' '.join(args)}", ["build", *args], names=words(*names), setup=setup)
    add("build --check on an empty folder", ["build", "--check", "--out", "out_empty"], "either", ("stale",),
        setup=make_folder("out_empty"), codes=frozenset({1}), timeout=90)
    # (stale, exit 1, while others edit the runtime's sources: its verdict, not a defect)
    add("build --check on the package", ["build", "--check"], "either", ("stale",), codes=frozenset({1}), timeout=90)

    for args, names in ((["--case", "bogus"], ("bogus",)), (["--steps", "0"], ("steps",)),
                        (["--steps", "nan"], ("steps", "nan")), (["--steps", "-1"], ("steps", "-1")),
                        (["--steps", "abc"], ("abc",)), (["--steps", "1e308"], ("steps", "1e+308")),
                        (["--out", "/dev/full"], ("/dev/full",))):
        add(f"validate {' '.join(args)}", ["validate", "--case", "rigid", "--out", "out", *args], names=words(*names))
    add("validate one case at one step", ["validate", "--case", "rigid", "--steps", "1e-3", "--out", "out"], "ok")
    for args, names in ((["--only", "bogus"], ("bogus",)), (["--only", ""], ("only",)), (["--only", ","], ("only",)),
                        (["--rpm-step", "0"], ("0",)), (["--rpm-step", "abc"], ("abc",)),
                        (["--out", "/dev/full"], ("/dev/full",))):
        add(f"study {' '.join(args)}", ["study", "--out", "out", *args], names=words(*names), timeout=30)
    for args, names, expect in ((["CompliantSDS", "--set", "zeta=nan"], ("zeta",), "refuse"),
                                (["CompliantSDS", "--set", "I=0"], ("I",), "refuse"),
                                (["CompliantSDS", "--set", "bogus=1"], ("bogus",), "refuse"),
                                (["Bogus"], ("Bogus",), "refuse"), (["RigidSDS", "--set", "zeta=0.1"], ("zeta",), "refuse"),
                                (["CompliantLDS", "--set", "spring=5"], ("spring",), "refuse"),
                                (["CompliantSDS"], (), "ok"), (["CompliantLDS", "--set", "wob=1"], ("wob",), "either")):
        add(f"modes {' '.join(args)}", ["modes", *args], expect, words(*names))
    for args, names, expect in (([], ("verb", "required"), "refuse"), (["--version"], (), "ok"),
                                (["export", "CompliantSDS"], ("export",), "refuse"),
                                (["bogusverb"], ("bogusverb",), "refuse"), ([""], ("''", "choice"), "refuse"),
                                (["simulate"], ("SYSTEM", "required"), "refuse")):
        add(f"pvard-cosim {' '.join(args) or '(no verb)'}", args, expect, words(*names))
    return cases


def csv_finite(path):
    header, rows, problems = read_csv(path)
    for row in rows:
        for name, value in row.items():
            v = number(value)
            if v is not None and (math.isnan(v) or math.isinf(v)):
                return problems + [f"{path.name}: {name} = {value}"]
    return problems


# ---------------------------------------------------------------------------------------------
# Surface: toml
# ---------------------------------------------------------------------------------------------

HEAD = 'system = "CompliantSDS"\n'
GRID = '[grid]\nrpm = [100]\n'


def toml_variants():
    """(name, file content, expect, words a refusal names)."""
    deep_list = "x = " + "[" * 3000 + "]" * 3000 + "\n"
    deep_table = "x = " + "{a = " * 2000 + "1" + "}" * 2000 + "\n"
    yield from [
        ("empty file", "", "refuse", ("system", "grid")),
        ("only a comment", "# nothing\n", "refuse", ("system", "grid")),
        ("a key without a value", "system = \n" + GRID, "refuse", ("TOML",)),
        ("an unclosed table header", HEAD + "[grid\nrpm = [100]\n", "refuse", ("TOML",)),
        ("a key twice", HEAD + HEAD + GRID, "refuse", ("TOML", "system")),
        ("an unterminated string", 'system = "CompliantSDS\n' + GRID, "refuse", ("TOML",)),
        ("binary garbage", b"\x00\xff\xfe\x01garbage", "refuse", ("TOML", "UTF")),
        ("not UTF-8", b'system = "Compliant\xffSDS"\n[grid]\nrpm = [100]\n', "refuse", ("TOML", "UTF", "utf")),
        ("a byte-order mark", "\ufeff" + HEAD + GRID, "either", ("TOML",)),
        ("CRLF line ends", (HEAD + GRID).replace("\n", "\r\n"), "ok", ()),
        ("lists 3000 deep", HEAD + deep_list + GRID, "refuse", ("deep", "nested")),
        ("inline tables 2000 deep", HEAD + deep_table + GRID, "refuse", ("deep", "nested")),
        ("a grid value 100 lists deep", HEAD + "[grid]\nrpm = " + "[" * 100 + "100" + "]" * 100 + "\n", "refuse",
         ("rpm",)),
        ("a dotted table 2000 deep", HEAD + GRID + "[" + ".".join(["a"] * 2000) + "]\n", "refuse", ("'a'", "a")),
        ("system = 5", "system = 5\n" + GRID, "refuse", ("system", "5")),
        ("system = []", "system = []\n" + GRID, "refuse", ("system",)),
        ("system = [1]", "system = [1]\n" + GRID, "refuse", ("system",)),
        ("system = true", "system = true\n" + GRID, "refuse", ("system", "True")),
        ("an unknown system", 'system = "Bogus"\n' + GRID, "refuse", ("Bogus",)),
        ("a system in lower case", 'system = "compliantsds"\n' + GRID, "refuse", ("compliantsds",)),
        ("a list with an unknown system", 'system = ["CompliantSDS", "Bogus"]\n' + GRID, "refuse", ("Bogus",)),
        ("a system listed twice", 'system = ["CompliantSDS", "CompliantSDS"]\n' + GRID, "either", ("CompliantSDS",)),
        ("master = 3", HEAD + "master = 3\n" + GRID, "refuse", ("master",)),
        ("master = bogus", HEAD + 'master = "bogus"\n' + GRID, "refuse", ("bogus",)),
        ("master = [ijcsa]", HEAD + 'master = ["ijcsa"]\n' + GRID, "refuse", ("master",)),
        ("start = bogus", HEAD + 'start = "bogus"\n' + GRID, "refuse", ("bogus", "start")),
        ("start = 1", HEAD + "start = 1\n" + GRID, "refuse", ("start",)),
        ("resonances = yes", HEAD + 'resonances = "yes"\n' + GRID, "refuse", ("resonances",)),
        ("resonances = 1", HEAD + "resonances = 1\n" + GRID, "refuse", ("resonances",)),
        ("base = 5", HEAD + "base = 5\n" + GRID, "refuse", ("base",)),
        ("base = [1]", HEAD + "base = [1]\n" + GRID, "refuse", ("base",)),
        ("grid = 5", HEAD + "grid = 5\n", "refuse", ("grid",)),
        ("grid = [1]", HEAD + "grid = [1]\n", "refuse", ("grid",)),
        ("curves = 5", HEAD + "curves = 5\n" + GRID, "refuse", ("curves",)),
        ("curves not swept", HEAD + 'curves = "zeta"\n' + GRID, "refuse", ("curves", "zeta")),
        ("panels unknown", HEAD + 'panels = "bogus"\n' + GRID, "refuse", ("panels", "bogus")),
        ("an unknown key", HEAD + 'mastr = "ijcsa"\n' + GRID, "refuse", ("mastr",)),
        ("a parameter at the top", HEAD + "rpm = 100\n" + GRID, "refuse", ("rpm",)),
        ("an unknown grid parameter", HEAD + "[grid]\nrpmm = [100]\n", "refuse", ("rpmm",)),
        ("an unknown base parameter", HEAD + "[base]\nbogus = 1\n" + GRID, "refuse", ("bogus",)),
        ("a parameter in base and grid", HEAD + "[base]\nrpm = 100\n" + GRID, "refuse", ("rpm",)),
        ("a list in base", HEAD + "[base]\nI = [20]\n" + GRID, "refuse", ("I",)),
        ("a grid key that is a number", HEAD + "[grid]\n1 = [100]\n", "refuse", ("'1'", "1")),
        ("a grid key with a NUL", HEAD + '[grid]\n"rpm\\u0000" = [100]\n', "refuse", ("rpm",)),
        ("a grid key 10000 long", HEAD + "[grid]\n" + "k" * 10000 + " = [1]\n", "refuse", ("kkkkkkkk",)),
        ("[grid] empty", HEAD + "[grid]\n", "refuse", ("grid",)),
        ("grid = {}", HEAD + "grid = {}\n", "refuse", ("grid",)),
        ("no grid", HEAD, "refuse", ("grid",)),
    ]
    for value, expect, names in (("5", "refuse", ("rpm",)), ("[]", "refuse", ("rpm",)), ('"100"', "refuse", ("rpm",)),
                                 ("[true]", "refuse", ("rpm", "True")), ('["a"]', "refuse", ("rpm", "'a'")),
                                 ("[nan]", "refuse", ("rpm", "nan")), ("[inf]", "refuse", ("rpm", "inf")),
                                 ("[-inf]", "refuse", ("rpm", "inf")), ("[1e308]", "refuse", ("rpm", "1e+308")),
                                 ("[[100]]", "refuse", ("rpm",)), ("[{a = 1}]", "refuse", ("rpm",)),
                                 ("[100, 100]", "refuse", ("rpm", "100")), ('[100, "x"]', "refuse", ("rpm", "'x'")),
                                 ("{start = 0, stop = 600}", "refuse", ("num",)),
                                 ("{start = 0, stop = 600, num = 0}", "refuse", ("num",)),
                                 ("{start = 0, stop = 600, num = -1}", "refuse", ("num",)),
                                 ("{start = 0, stop = 600, num = 1.5}", "refuse", ("num",)),
                                 ("{start = 0, stop = 600, num = true}", "refuse", ("num",)),
                                 ('{start = 0, stop = 600, num = "3"}', "refuse", ("num",)),
                                 ("{start = 0, stop = 600, num = 1000001}", "refuse", ("num", "1000001")),
                                 ("{start = 0, stop = 600, num = 9223372036854775807}", "refuse", ("num",)),
                                 ("{start = nan, stop = 1, num = 2}", "refuse", ("start", "nan")),
                                 ('{start = "0", stop = 1, num = 2}', "refuse", ("start",)),
                                 ("{start = 0, stop = 600, num = 2, step = 7}", "refuse", ("step",)),
                                 ("{start = 200, stop = 100, num = 2}", "either", ("rpm",)),
                                 ("{start = 100, stop = 100, num = 1}", "ok", ()),
                                 ("[20001]", "refuse", ("rpm", "20001")), ("[-1]", "refuse", ("rpm", "-1"))):
        yield (f"grid.rpm = {value}", HEAD + f"[grid]\nrpm = {value}\n", expect, names)
    for parameter, value, names in (("I", "[20.5]", ("I", "20.5")), ("I", "[1e10]", ("I",)),
                                    ("I", "[2147483648]", ("I", "2147483648")), ("plates", "[1000]", ("plates",)),
                                    ("zeta", "[1e308]", ("zeta",)), ("zeta", "[-0.1]", ("zeta",)),
                                    ("lobes", "[13]", ("lobes", "13"))):
        yield (f"grid.{parameter} = {value}", HEAD + f"[grid]\n{parameter} = {value}\nrpm = [100]\n", "refuse", names)
    yield ("a million and one points", HEAD + "[grid]\nrpm = {start = 0, stop = 600, num = 1001}\n"
           "zeta = {start = 0.01, stop = 1, num = 1000}\n", "refuse", ("points", "1e+06", "1.0e+06"))
    for step, expect in (("[1e-3]", "refuse"), ('"1e-3"', "refuse"), ("0", "refuse"), ("-1", "refuse"),
                         ("nan", "refuse"), ("inf", "refuse"), ("true", "refuse"), ("1e308", "refuse"),
                         ("1e-12", "refuse"), ("0.05", "refuse")):
        grid = "[grid]\nrpm = [600]\n" if step == "0.05" else GRID
        yield (f"step = {step}", HEAD + f"step = {step}\n" + grid, expect, ("step",))


def toml_cases():
    cases = []
    for name, content, expect, names in toml_variants():
        cases.append(Case("toml", name, cli("sweep", "conf.toml", "--out", "out"), expect, words(*names),
                          setup=write_file("conf.toml", content), check=rows_at("out/conf.csv"), timeout=60))
    for engine in ("fmu", "reference"):  # a step the engine does not use
        cases.append(Case("toml", f"step = 2e-3 with --engine {engine}",
                          cli("sweep", "conf.toml", "--out", "out", "--engine", engine), "either", ("step",),
                          setup=write_file("conf.toml", HEAD + "step = 2e-3\n" + GRID), check=rows_at("out/conf.csv"),
                          timeout=90))
    for name, target, setup in (("the configuration is /dev/null", "/dev/null", None),
                                ("the configuration is a folder", "user_dir", None),
                                ("the configuration is missing", "missing.toml", None),
                                ("the configuration through a pipe", "conf.toml", fed_fifo("conf.toml", HEAD + GRID)),
                                ("a configuration not named .toml", "conf.txt", write_file("conf.txt", HEAD + GRID))):
        expect = "ok" if target in ("conf.txt", "conf.toml") else "refuse"
        cases.append(Case("toml", name, cli("sweep", target, "--out", "out"), expect, words(target), setup=setup,
                          check=rows_at("out/conf.csv"), timeout=20))
    return cases


# ---------------------------------------------------------------------------------------------
# Surface: api
# ---------------------------------------------------------------------------------------------

def api_variants():
    """(name, code, expect, words a refusal names, setup)."""
    cosim = "pc.cosimulate('CompliantSDS', {})"
    for name, argument, names in (
            ("stop_time '1'", "stop_time='1'", ("stop_time",)), ("stop_time True", "stop_time=True", ("stop_time",)),
            ("stop_time nan", "stop_time=nan", ("stop_time",)), ("stop_time -1", "stop_time=-1", ("stop_time",)),
            ("stop_time 10**400", "stop_time=10**400", ("stop_time",)), ("stop_time None and a huge step",
                                                                        "stop_time=None, step=1e308",
                                                                        ("stop_time", "step")),
            ("until a string", "stop_time=0.2, until='x', every=0.1", ("until",)),
            ("step 0", "step=0", ("step",)), ("step '1e-3'", "step='1e-3'", ("step",)), ("step True", "step=True", ("step",)),
            ("step -0.0", "step=-0.0", ("step",)), ("tolerance nan", "tolerance=nan", ("tolerance",)),
            ("tolerance 'x'", "tolerance='x'", ("tolerance",)), ("tolerance -1", "tolerance=-1", ("tolerance",)),
            ("master bogus", "master='bogus'", ("bogus",)), ("master 5", "master=5", ("master", "5")),
            ("parameters a list", "parameters=[('rpm', 1)]", ("parameters",)),
            ("parameters a string", "parameters='rpm=1'", ("parameters",)),
            ("parameters an int key", "parameters={1: 2}", ("1",)),
            ("parameters a None key", "parameters={None: 2}", ("None",)),
            ("rpm True", "parameters={'rpm': True}", ("rpm", "True")),
            ("rpm '300'", "parameters={'rpm': '300'}", ("rpm", "'300'")),
            ("rpm None", "parameters={'rpm': None}", ("rpm", "None")),
            ("rpm [300]", "parameters={'rpm': [300]}", ("rpm",)),
            ("rpm 10**400", "parameters={'rpm': 10**400}", ("rpm",)),
            ("rpm complex", "parameters={'rpm': complex(1, 0)}", ("rpm",)),
            ("rpm Decimal", "parameters={'rpm': decimal.Decimal('300')}", ("rpm",)),
            ("rpm numpy nan", "parameters={'rpm': np.float32('nan')}", ("rpm", "nan")),
            ("rpm numpy array", "parameters={'rpm': np.array([300.0])}", ("rpm",)),
            ("I 20.5", "parameters={'I': 20.5}", ("I", "20.5")),
            ("I numpy int64 2**40", "parameters={'I': np.int64(2**40)}", ("I",)),
            ("output_interval 0", "output_interval=0", ("output_interval",)),
            ("output_interval nan", "output_interval=nan", ("output_interval",)),
            ("output_interval 1e-9", "output_interval=1e-9", ("output_interval", "rows")),
            ("until without every", "until='x'", ("until", "every")), ("every 0", "until=lambda c: False, every=0", ("every",)),
            ("every -1", "until=lambda c: False, every=-1", ("every",)),
            ("as_frame 'yes'", "as_frame='yes'", ("as_frame",)), ("as_frame 1", "as_frame=1", ("as_frame",)),
            ("output on a system", "output=['x']", ("output",)), ("replace a string", "replace='rock'", ("replace",)),
            ("replace a number", "replace={'rock': 5}", ("rock", "5")),
            ("replace an int key", "replace={1: 'x.fmu'}", ("1",)),
            ("extrapolation bogus", "extrapolation='bogus'", ("extrapolation", "bogus")),
            ("an unknown keyword", "bogus=1", ("bogus",))):
        if "stop_time" not in argument:
            argument = "stop_time=0.2, " + argument
        yield (f"cosimulate {name}", cosim.format(argument), "refuse", names, None)
    yield ("cosimulate of 5", "pc.cosimulate(5, stop_time=0.2)", "refuse", ("5",), None)
    yield ("cosimulate of Bogus", "pc.cosimulate('Bogus', stop_time=0.2)", "refuse", ("Bogus",), None)
    yield ("cosimulate of a Path that is no SSP", "pc.cosimulate(__import__('pathlib').Path('user_dir'), stop_time=0.2)",
           "refuse", ("user_dir",), None)
    short = "pc.cosimulate('CompliantSDS', stop_time=0.2, {})"
    yield ("cosimulate I 20.0", short.format("parameters={'I': 20.0}"), "either", ("I",), None)
    yield ("cosimulate rpm Fraction", short.format("parameters={'rpm': fractions.Fraction(300)}"), "either", ("rpm",), None)
    yield ("cosimulate rpm numpy int", short.format("parameters={'I': np.int64(20), 'rpm': np.float64(300)}"), "ok", (),
           None)
    yield ("cosimulate as a structured array", short.format("as_frame=False"), "ok", (), None)
    for name, argument, names in (("no stop_time", "", ("stop_time",)), ("stop_time nan", "stop_time=nan", ("stop_time",)),
                                  ("a parameter unknown", "stop_time=0.2, parameters={'bogus': 1}", ("bogus",)),
                                  ("output_interval -1", "stop_time=0.2, output_interval=-1", ("output_interval",)),
                                  ("as_frame None", "stop_time=0.2, as_frame=None", ("as_frame",)),
                                  ("as_frame 'yes'", "stop_time=0.2, as_frame='yes'", ("as_frame",))):
        yield (f"simulate_system_fmu {name}", f"pc.simulate_system_fmu('CompliantSDS', {argument})", "refuse", names, None)
    yield ("simulate_system_fmu of a file name", "pc.simulate_system_fmu('CompliantSDS.fmu', stop_time=0.2)", "refuse",
           ("CompliantSDS.fmu",), None)
    yield ("simulate_system_fmu LDS", "pc.simulate_system_fmu('CompliantLDS', stop_time=0.2)", "ok", (), None)
    run = "pc.sweep.run('CompliantSDS', {}, progress=False)"
    for name, argument, names in (
            ("an empty grid", "{}", ("grid",)), ("a list for a grid", "[]", ("grid",)),
            ("a number for a list", "{'rpm': 100}", ("rpm",)), ("an empty list", "{'rpm': []}", ("rpm",)),
            ("a string for a list", "{'rpm': '100'}", ("rpm",)), ("a bool", "{'rpm': [True]}", ("rpm", "True")),
            ("a huge range", "{'rpm': range(10**12)}", ("rpm",)),
            ("an endless generator", "{'rpm': iter(int, 1)}", ("rpm",)),
            ("an int key", "{1: [100]}", ("1",)), ("a tuple key", "{('rpm',): [100]}", ("rpm",)),
            ("nan in the grid", "{'rpm': [100, nan]}", ("rpm", "nan")),
            ("a dict of values", "{'rpm': {'a': 1}}", ("rpm",)),
            ("base 5", "{'rpm': [100]}, base=5", ("base",)),
            ("base and grid", "{'rpm': [100]}, base={'rpm': 100}", ("rpm",)),
            ("engine bogus", "{'rpm': [100]}, engine='bogus'", ("bogus",)),
            ("start bogus", "{'rpm': [100]}, start='bogus'", ("bogus",)),
            ("bistable 'yes'", "{'rpm': [100]}, bistable='yes'", ("bistable",)),
            ("follow 1", "{'rpm': [100]}, follow=1", ("follow",)),
            ("store 5", "{'rpm': [100]}, store=5", ("store",)),
            ("store .txt", "{'rpm': [100]}, store='out.txt'", ("out.txt",)),
            ("scheduler nowhere", "{'rpm': [100]}, scheduler='tcp://127.0.0.1:9'", ("127.0.0.1", "scheduler")),
            ("scheduler 5", "{'rpm': [100]}, scheduler=5", ("scheduler",)),
            ("step 1e-12", "{'rpm': [100]}, step=1e-12", ("step",)),
            ("master bogus", "{'rpm': [100]}, master='bogus'", ("bogus",)),
            ("replace a bad FMU", "{'rpm': [100]}, replace={'rock': 'missing.fmu'}, bistable=False",
             ("missing.fmu",))):
        yield (f"sweep.run {name}", run.format(argument), "refuse", names, None)
    yield ("sweep.run with a folder for user_dir.csv", run.format("{'rpm': [100]}, store='user_dir.csv'"), "refuse",
           ("user_dir",), make_folder("user_dir.csv"))
    yield ("sweep.run store a link to /dev/full", run.format("{'rpm': [100]}, store='out_dev.csv'"), "refuse",
           ("out_dev.csv",), make_link("out_dev.csv", "/dev/full"))
    yield ("sweep.run store a link out of its folder", run.format("{'rpm': [100]}, store='out_up.csv'"), "refuse",
           ("out_up.csv",), make_link("out_up.csv", "../user_outside.txt"))
    yield ("sweep.run progress 'no'", "pc.sweep.run('CompliantSDS', {'rpm': [100]}, progress='no')", "either",
           ("progress",), None)
    yield ("sweep.run a numpy grid", run.format("{'rpm': np.array([100.0, 150.0])}"), "ok", (), None)
    points = "pc.sweep.run_points('CompliantSDS', {}, progress=False)"
    for name, argument, names in (("a string", "'abc'", ("points",)), ("a number point", "[5]", ("5", "point")),
                                  ("a point twice", "[{'rpm': 100}, {'rpm': 100}]", ("repeats", "point")),
                                  ("enough 5", "[{'rpm': 100}], enough=5", ("enough",)),
                                  ("a point of None", "[{'rpm': None}]", ("rpm", "None"))):
        yield (f"sweep.run_points {name}", points.format(argument), "refuse", names, None)
    yield ("sweep.run_points the default point", points.format("[{}]"), "ok", (), None)
    response = "pc.frequency_response('CompliantSDS', {})"
    for name, argument, names in (("rpm reversed", "rpm=(400, 200)", ("rpm",)), ("rpm from 0", "rpm=(0, 100)", ("rpm",)),
                                  ("rpm a string", "rpm='200-400'", ("rpm",)), ("rpm nan", "rpm=(nan, 1)", ("rpm",)),
                                  ("rpm bools", "rpm=(True, 5)", ("rpm",)), ("rpm of one", "rpm=(100,)", ("rpm",)),
                                  ("rpm beyond 20000", "rpm=(19000, 30000)", ("rpm", "30000", "20000")),
                                  ("engine bogus", "engine='bogus'", ("bogus",)), ("paths 'yes'", "paths='yes'", ("paths",)),
                                  ("max_points 0", "max_points=0", ("max_points",)),
                                  ("max_points 2.5", "max_points=2.5", ("max_points",)),
                                  ("max_points True", "max_points=True", ("max_points",)),
                                  ("zeta -1", "parameters={'zeta': -1}", ("zeta",)),
                                  ("an int key", "parameters={0: 1}", ("0",))):
        yield (f"frequency_response {name}", response.format(argument), "refuse", names, None)
    yield ("frequency_response RigidSDS", "pc.frequency_response('RigidSDS', rpm=(100, 120), max_points=10)", "either",
           ("RigidSDS",), None)
    advise = "pc.advise('CompliantSDS', **{{**NARROW, {}}})"
    for name, argument, names in (("speeds nan", "'speeds': [nan]", ("speeds", "nan")),
                                  ("speeds -1", "'speeds': [-1]", ("speeds", "-1")),
                                  ("speeds a string", "'speeds': '300'", ("speeds",)),
                                  ("speeds empty", "'speeds': []", ("speeds",)),
                                  ("rpm reversed", "'speeds': None, 'rpm': (600, 300)", ("rpm",)),
                                  ("hours -1", "'hours': -1", ("hours",)), ("hours '100'", "'hours': '100'", ("hours",)),
                                  ("amplitude nan", "'amplitude': nan", ("amplitude",)),
                                  ("amplitude True", "'amplitude': True", ("amplitude",)),
                                  ("settings bogus", "'settings': {'bogus': [1]}", ("bogus",)),
                                  ("settings empty list", "'settings': {'I': []}", ("I",)),
                                  ("settings I 2.5", "'settings': {'I': [2.5]}", ("I", "2.5")),
                                  ("settings 5", "'settings': 5", ("settings",)),
                                  ("mu_range reversed", "'mu_range': (0.2, 0.1)", ("mu_range", "mu")),
                                  ("mu_range nan", "'mu_range': (nan, 1)", ("mu_range", "mu")),
                                  ("rpm_tolerance -0.1", "'rpm_tolerance': -0.1", ("rpm_tolerance",)),
                                  ("zeta_tolerance nan", "'zeta_tolerance': nan", ("zeta_tolerance",)),
                                  ("robust 'yes'", "'robust': 'yes'", ("robust",)),
                                  ("neighbours 1", "'neighbours': 1", ("neighbours",)),
                                  ("store 5", "'store': 5", ("store",)),
                                  ("store /dev/full", "'store': '/dev/full'", ("/dev/full",))):
        yield (f"advise {name}", advise.format(argument), "refuse", names, None)
    yield ("advise RigidSDS", "pc.advise('RigidSDS', **NARROW)", "refuse", ("RigidSDS",), None)
    yield ("advise one setting", "pc.advise('CompliantSDS', **NARROW)", "ok", (), None)
    omap = "operating_map('CompliantSDS', **{{**TINY_MAP, {}}})"
    for name, argument, names in (("x bogus", "'x': 'bogus'", ("bogus",)), ("x and y the same", "'x': 'amplitude'",
                                                                           ("amplitude",)),
                                  ("x_range nan", "'x_range': (nan, 1)", ("x_range", "nan")),
                                  ("points 0", "'points': 0", ("points",)), ("points 1.5", "'points': 1.5", ("points",)),
                                  ("points 10**4", "'points': 10**4", ("points",)),
                                  ("base plates 1000", "'base': {'plates': 1000}", ("plates",)),
                                  ("store .txt", "'store': 'out.txt'", ("out.txt",))):
        yield (f"operating_map {name}", omap.format(argument), "refuse", names, None)
    yield ("operating_map tiny", "operating_map('CompliantSDS', **TINY_MAP)", "ok", (), None)
    export = "pc.export_ssp({})"
    for name, argument, names in (("of Bogus", "'Bogus', 'out.ssp'", ("Bogus",)),
                                  ("to /dev/full", "'CompliantSDS', '/dev/full'", ("/dev/full",)),
                                  ("to a folder", "'CompliantSDS', 'user_dir'", ("user_dir",)),
                                  ("to a number", "'CompliantSDS', 5", ("path =", "path 5")),
                                  ("zeta nan", "'CompliantSDS', 'out.ssp', parameters={'zeta': nan}", ("zeta",)),
                                  ("stop_time -1", "'CompliantSDS', 'out.ssp', stop_time=-1", ("stop_time",)),
                                  ("step 0", "'CompliantSDS', 'out.ssp', step=0", ("step",)),
                                  ("signs bogus", "'CompliantSDS', 'out.ssp', signs='bogus'", ("bogus", "signs"))):
        yield (f"export_ssp {name}", export.format(argument), "refuse", names, None)
    yield ("export_ssp CompliantLDS", export.format("'CompliantLDS', 'out.ssp'"), "ok", (), None)
    for name, argument, names in (("of Bogus", "'Bogus'", ("Bogus",)),
                                  ("zeta nan", "'CompliantSDS', {'zeta': nan}", ("zeta",)),
                                  ("parameters a list", "'CompliantSDS', [1]", ("parameters",))):
        yield (f"modes {name}", f"pc.modes.modes({argument})", "refuse", names, None)
    yield ("modes of the LDS", "pc.modes.modes('CompliantLDS')", "ok", (), None)
    solve = "pc.reference.solve('CompliantSDS', {})"
    for name, argument, names in (("stop_time nan", "stop_time=nan", ("stop_time",)),
                                  ("a parameter unknown", "stop_time=0.2, parameters={'bogus': 1}", ("bogus",)),
                                  ("rtol 0", "stop_time=0.2, rtol=0", ("rtol",)),
                                  ("rtol 'x'", "stop_time=0.2, rtol='x'", ("rtol",)),
                                  ("output_interval 0", "stop_time=0.2, output_interval=0", ("output_interval",))):
        yield (f"reference.solve {name}", solve.format(argument), "refuse", names, None)
    yield ("reference.solve 0.2 s", solve.format("stop_time=0.2"), "ok", (), None)


def api_cases():
    return [Case("api", name, api(code), expect, tuple(names), setup=setup, timeout=90,
                 shown=f"api: {code}") for name, code, expect, names, setup in api_variants()]


# ---------------------------------------------------------------------------------------------
# Surface: stores
# ---------------------------------------------------------------------------------------------

def edit_rows(edit):
    """A tamper that rewrites the store's rows (lists of fields) with ``edit(header, rows)``."""
    def tamper(path):
        header, *rows = list(csv.reader(io.StringIO(path.read_text())))
        edit(header, rows)
        buffer = io.StringIO()
        csv.writer(buffer, lineterminator="\n").writerows([header, *rows])
        path.write_text(buffer.getvalue())
    return tamper


def set_fields(row=0, **values):
    def edit(header, rows):
        for name, value in values.items():
            rows[row][header.index(name)] = value(rows[row][header.index(name)]) if callable(value) else value
    return edit_rows(edit)


def edit_text(change):
    return lambda path: path.write_bytes(change(path.read_bytes()))


def swap_bit_forces(header, rows):
    low, high = header.index("F_bit_min"), header.index("F_bit_max")
    rows[0][low] = str(2 * float(rows[0][high]))


def swap_stack(header, rows):
    low, high = header.index("delta_stack_min"), header.index("delta_stack_max")
    rows[0][low], rows[0][high] = rows[0][high], rows[0][low]


def with_extra_point(header, rows):
    extra = list(rows[0])
    extra[header.index("rpm")] = "250.0"
    extra[header.index("point_key")] = '{"rpm": 250.0}'
    rows.append(extra)


def make_by(content):
    """A tamper of the store's made_by.json (``content``: bytes, text, or a dict edit)."""
    def tamper(path):
        record = path.with_name(path.name + ".made_by.json")
        if content == "folder":
            record.unlink()
            record.mkdir()
        elif content == "missing":
            record.unlink()
        elif callable(content):
            record.write_text(json.dumps(content(json.loads(record.read_text()))))
        else:
            record.write_bytes(content if isinstance(content, bytes) else content.encode())
    return tamper


def store_link(path):
    path.unlink()
    os.symlink("../user_notes.txt", path)


def store_folder(path):
    path.unlink()
    path.mkdir()


def aside_folder(path):
    (path.with_suffix(".csv.unreadable")).mkdir()
    edit_rows(lambda header, rows: header.__setitem__(header.index("x_top_amplitude"), "amp"))(path)


ROW_TAMPERS = {
    "a torn last line": edit_text(lambda b: b[:-15]),
    "a torn middle line": edit_text(lambda b: b.replace(b"\n", b"\n" + b"1.0,2", 1)),
    "a 5 MB error field": set_fields(error="x" * 5_000_000, converged="False"),
    "a 100000-digit amplitude": set_fields(x_top_amplitude="9" * 100_000),
    "an amplitude that is no number": set_fields(x_top_amplitude="abc"),
    "a 1e300 amplitude": set_fields(x_top_amplitude="1e300"),
    "a negative amplitude": set_fields(x_top_amplitude="-1e-3"),
    "an infinite amplitude": set_fields(x_top_amplitude="inf"),
    "a converged row without its amplitude": set_fields(x_top_amplitude="nan"),
    "F_bit_min above F_bit_max": edit_rows(swap_bit_forces),
    "delta_stack_min above its max": edit_rows(swap_stack),
    "a 1e300 mean bit force": set_fields(F_bit_mean="1e300"),
    "converged with an error": set_fields(error="boom", converged="True"),
    "a negative dissipated energy": set_fields(energy_dissipated_per_cycle="-1"),
    "a negative settled time": set_fields(settled_time="-2"),
    "a negative stress range": set_fields(stress_range="-5"),
    "a life of -inf cycles": set_fields(cycles_to_failure="-inf"),
    "a flag that is no flag": set_fields(converged="maybe"),
    "a point_key that is no JSON": set_fields(point_key="not json"),
    "a point_key that is a list": set_fields(point_key="[1]"),
    "a point_key of another point": set_fields(point_key='{"rpm": 999.0}'),
    "an rpm that is not its key's": set_fields(rpm="175"),
    "a renamed header": edit_rows(lambda header, rows: header.__setitem__(header.index("x_top_amplitude"), "amp")),
    "an empty store": edit_text(lambda b: b""),
    "only the header": edit_text(lambda b: b.split(b"\n")[0] + b"\n"),
    "bytes that are not UTF-8": edit_text(lambda b: b.replace(b"\n", b"\xff\xfe\n", 2)),
    "a NUL byte": edit_text(lambda b: b.replace(b"\n", b"\n\0", 2)),
    "a row twice": edit_text(lambda b: b + b.split(b"\n")[1] + b"\n"),
    "an extra field in a row": edit_rows(lambda header, rows: rows[0].append("extra")),
    "CRLF line ends": edit_text(lambda b: b.replace(b"\n", b"\r\n")),
    "a byte-order mark": edit_text(lambda b: b"\xef\xbb\xbf" + b),
    "a point this grid does not have": edit_rows(with_extra_point),
    "10000 garbage lines": edit_text(lambda b: b + b"a,b,c\n" * 10000),
    "a 2 MB line of one field": edit_text(lambda b: b + b"z" * 2_000_000 + b"\n"),
    "the aside name taken by a folder": aside_folder,
}
MADE_BY_TAMPERS = {
    "made_by garbage": make_by("{{{"),
    "made_by a JSON list": make_by("[1, 2]"),
    "made_by null": make_by("null"),
    "made_by not UTF-8": make_by(b"\xff\xfe{}"),
    "made_by an empty file": make_by(""),
    "made_by a folder": make_by("folder"),
    "made_by missing": make_by("missing"),
    "made_by 100000 lists deep": make_by("[" * 100_000 + "]" * 100_000),
    "made_by of another system": make_by(lambda r: {**r, "system": "RigidSDS"}),
    "made_by of another master": make_by(lambda r: {**r, "master": "jacobi"}),
    "made_by of a 1e308 step": make_by(lambda r: {**r, "step": 1e308}),
    "made_by with a 5 MB key": make_by(lambda r: {**r, "note": "n" * 5_000_000}),
}
REFUSED_STORES = {"the store is a folder": store_folder, "the store links out of its folder": store_link}


# Tampers a clear refusal answers as well as a resume: a BOM renames the first column (a
# parameter's: another sweep's rows), a folder on the name a bad store is moved aside to.
EITHER_TAMPERS = ("a byte-order mark", "the aside name taken by a folder")


def tampered_store(tamper, fixture="stores"):
    def setup(work):
        shutil.copy(FIXTURES / "store.toml", work)
        shutil.copytree(FIXTURES / fixture / "out", work / "out")
        tamper(work / "out" / "store.csv")
    return setup


KEEP = ("out/store.csv",)  # a refused store is left as it was


API_RESUME = ("pc.sweep.run('CompliantSDS', {'rpm': [100, 150, 200]}, store='out/store.csv', progress=False)")
API_PARQUET = ("pc.sweep.run('CompliantSDS', {'rpm': [100, 150, 200]}, store='out/store.parquet', progress=False)")


def parquet_store(tamper):
    def setup(work):
        (work / "out").mkdir()
        shutil.copytree(FIXTURES / "store.parquet", work / "out" / "store.parquet")
        shutil.copy(FIXTURES / "store.parquet.made_by.json", work / "out")
        tamper(work / "out" / "store.parquet")
    return setup


def first_part(path):
    return sorted(path.glob("*.parquet"))[0]


def parquet_edit(code):
    """A tamper of the first Parquet part by a pandas snippet on ``frame`` (run by the package's Python)."""
    def tamper(path):
        part = first_part(path)
        script = f"import pandas as pd\nframe = pd.read_parquet({str(part)!r})\n{code}\nframe.to_parquet({str(part)!r})\n"
        subprocess.run([PYTHON, "-c", script], check=True, capture_output=True, timeout=60)
    return tamper


PARQUET_TAMPERS = {
    "a Parquet part of garbage": lambda p: first_part(p).write_bytes(b"garbage" * 100),
    "an empty Parquet part": lambda p: first_part(p).write_bytes(b""),
    "a Parquet part of two rows": parquet_edit("frame = pd.concat([frame, frame])"),
    "a Parquet part with a 1e300 amplitude": parquet_edit("frame['x_top_amplitude'] = 1e300"),
    "a Parquet part with F_bit_min above max": parquet_edit("frame['F_bit_min'] = frame['F_bit_max'] * 2"),
    "a folder named like a part": lambda p: (p / "zzzz.parquet").mkdir(),
    "a file of the user's in the store": lambda p: (p / "notes.txt").write_text("mine\n"),
    "a Parquet made_by of garbage": lambda p: p.with_name(p.name + ".made_by.json").write_text("{{{"),
}


def store_cases():
    cases = []
    resume = cli("sweep", "store.toml", "--out", "out")
    for name, tamper in ROW_TAMPERS.items():
        expect = "either" if name in EITHER_TAMPERS else "ok"
        cases.append(Case("stores", f"resume after {name}", resume, expect, ("store.csv",), setup=tampered_store(tamper),
                          check=store_complete("out/store.csv", STORE_SPEEDS), timeout=90))
    for name, tamper in {**MADE_BY_TAMPERS, **REFUSED_STORES}.items():
        cases.append(Case("stores", f"resume with {name}", resume, "refuse",
                          ("made_by", "store.csv", "store"), setup=tampered_store(tamper), unchanged=KEEP, timeout=60))
    for name in ("made_by garbage", "made_by 100000 lists deep", "made_by not UTF-8", "made_by a folder"):
        cases.append(Case("stores", f"the message names the file: {name}", resume, "refuse",
                          ("store.csv.made_by.json",), setup=tampered_store(MADE_BY_TAMPERS[name]), timeout=60))
    cases.append(Case("stores", "resume a store of another base", resume, "refuse", ("zeta",),
                      setup=tampered_store(lambda path: None, fixture="zeta"), unchanged=KEEP, timeout=60))
    for name in ("a torn last line", "a 1e300 amplitude", "F_bit_min above F_bit_max", "converged with an error",
                 "a negative dissipated energy", "a NUL byte", "a renamed header", "the aside name taken by a folder",
                 "a byte-order mark"):
        expect = "either" if name in EITHER_TAMPERS else "ok"
        cases.append(Case("stores", f"API resume after {name}", api(API_RESUME), expect, ("store.csv",),
                          setup=tampered_store(ROW_TAMPERS[name]), check=store_complete("out/store.csv", STORE_SPEEDS),
                          timeout=90, shown=f"api: {API_RESUME}"))
    for name in ("made_by garbage", "made_by 100000 lists deep", "made_by of another system"):
        cases.append(Case("stores", f"API resume with {name}", api(API_RESUME), "refuse", ("made_by", "store"),
                          setup=tampered_store(MADE_BY_TAMPERS[name]), unchanged=KEEP, timeout=60,
                          shown=f"api: {API_RESUME}"))
    for name, tamper in PARQUET_TAMPERS.items():
        expect = "refuse" if "made_by" in name else "ok"
        cases.append(Case("stores", f"API resume after {name}", api(API_PARQUET), expect, ("made_by",),
                          setup=parquet_store(tamper), timeout=90, shown=f"api: {API_PARQUET}",
                          unchanged=("out/store.parquet/notes.txt",) if "user's" in name else ()))
    cases.append(Case("stores", "API a .parquet store that is a file", api(API_PARQUET), "refuse", ("store.parquet",),
                      setup=write_file("out/store.parquet", "a file"), shown=f"api: {API_PARQUET}"))
    return cases


# ---------------------------------------------------------------------------------------------
# Surface: fmu_c_api
# ---------------------------------------------------------------------------------------------

def fmu_case(name, fmu, ops, kind="cs", refuse_somewhere=False):
    spec = {"fmu": fmu, "kind": kind, "ops": ops, "refuse_somewhere": refuse_somewhere}
    shown = f"fmu {fmu} {kind}: " + "; ".join(f"{o[0]}({', '.join(map(repr, o[1]))}){'!' if o[2] == 'bad' else ''}"
                                              for o in ops)
    return Case("fmu_c_api", name, fmu_command(spec), "either", timeout=30, shown=shown)


def first_real_parameter(fmu):
    """The name of the first Real parameter with a range, read from the model description."""
    with zipfile.ZipFile(PACKAGE_FMUS / f"{fmu}.fmu") as archive:
        text = archive.read("modelDescription.xml").decode()
    for match in re.finditer(r'<ScalarVariable name="([^"]+)"[^>]*causality="parameter"[^>]*>\s*<Real', text):
        return match.group(1)
    return None


def fmu_generic_cases():
    cases = []
    for fmu in FMU_NAMES:
        step = op("step", "now", 1e-3)
        cases += [
            fmu_case(f"{fmu}: doStep before initialisation", fmu, [op("step", 0.0, 1e-3, mode="bad")]),
            fmu_case(f"{fmu}: doStep of -1 ms", fmu, INIT + [op("step", 0.0, -1e-3, mode="bad")]),
            fmu_case(f"{fmu}: doStep of nan", fmu, INIT + [op("step", 0.0, math.nan, mode="bad")]),
            fmu_case(f"{fmu}: doStep of 0", fmu, INIT + [op("step", 0.0, 0.0, mode="any"), step]),
            fmu_case(f"{fmu}: doStep of 1e308", fmu, INIT + [op("step", 0.0, 1e308, mode="any")]),
            fmu_case(f"{fmu}: getReal of an unknown reference", fmu, INIT + [op("getvr", "Real", 99999, mode="bad")]),
            fmu_case(f"{fmu}: terminate twice", fmu, INIT + [step, op("terminate"), op("terminate", mode="any")]),
            fmu_case(f"{fmu}: reset twice, then run again", fmu,
                     INIT + [step, op("reset"), op("reset", mode="any")] + INIT + [step, step]),
        ]
        parameter = first_real_parameter(fmu)
        if parameter:
            cases.append(fmu_case(f"{fmu}: {parameter} = nan", fmu, [op("set", parameter, math.nan, mode="bad")]))
    return cases


def fmu_specific_cases():
    tool, sds = "PVARDTool", "CompliantSDS"
    at_init = [op("setup", None, 0.0, None), op("enter")]
    cases = [fmu_case(f"{tool}: {name} = {value!r}", tool, [op("set", name, value, mode="bad")])
             for name, value in (("zeta", -1.0), ("zeta", 1e308), ("zeta", math.inf), ("I", 0), ("J", -1),
                                 ("rubber.rubbers", 0), ("friction_law", 2), ("mu_e", math.nan),
                                 ("s_rel_offset", math.inf), ("rtol", 0.0), ("atol", 1e-300))]
    cases += [
        fmu_case(f"{tool}: zeta = -0.0", tool, [op("set", "zeta", -0.0, mode="any")] + INIT + [op("step", "now", 1e-3)]),
        fmu_case(f"{tool}: a static load the stack cannot carry", tool,
                 at_init + [op("set", "static_load", 1e9, mode="any"), op("exit", mode="bad")]),
        fmu_case(f"{tool}: set an output", tool, INIT + [op("set", "flange_a.f", 1.0, mode="bad")]),
        fmu_case(f"{tool}: a parameter after initialisation", tool, INIT + [op("set", "zeta", 0.3, mode="bad")]),
        fmu_case(f"{tool}: a nan input", tool, INIT + [op("set", "flange_a.v", math.nan, mode="any"),
                                                       op("step", "now", 1e-3, mode="any")], refuse_somewhere=True),
        fmu_case(f"{tool}: a 1e308 input", tool, INIT + [op("set", "flange_a.v", 1e308, mode="any"),
                                                         op("step", "now", 1e-3, mode="any")]),
        fmu_case(f"{tool}: a corrupted state", tool, INIT + [op("step", "now", 1e-3), op("corrupt_state", mode="bad")]),
        fmu_case(f"{tool}: a truncated state", tool, INIT + [op("step", "now", 1e-3), op("truncated_state", mode="bad")]),
        fmu_case(f"{tool}: a state of garbage", tool, INIT + [op("garbage_state", "garbage" * 20, mode="bad")]),
        fmu_case(f"{tool}: a state round trip", tool, INIT + [op("step", "now", 1e-3), op("roundtrip_state"),
                                                              op("step", "now", 1e-3)]),
        fmu_case(f"{tool}: stop time before start", tool, [op("setup", None, 1.0, 0.5, mode="bad")]),
        fmu_case(f"{tool}: tolerance nan", tool, [op("setup", math.nan, 0.0, None, mode="bad")]),
        fmu_case(f"{tool}: start time inf", tool, [op("setup", None, math.inf, None, mode="bad")]),
        fmu_case(f"{tool}: the wrong communication point", tool, INIT + [op("step", 0.5, 1e-3, mode="bad")]),
        fmu_case(f"{tool}: enter initialisation twice", tool, at_init + [op("enter", mode="bad")]),
        fmu_case(f"{tool}: exit initialisation twice", tool, INIT + [op("exit", mode="bad")]),
        fmu_case(f"{tool}: setupExperiment after initialisation", tool, INIT + [op("setup", None, 0.0, None, mode="bad")]),
        fmu_case(f"{tool}: doStep after terminate", tool, INIT + [op("terminate"), op("step", "now", 1e-3, mode="bad")]),
        fmu_case(f"{tool}: setInteger on a Real", tool, [op("setvr", "Integer", 99999, 1, mode="bad")]),
        fmu_case("BitRock: lobes = 13", "BitRock", [op("set", "lobes", 13, mode="bad")]),
        fmu_case("BitRock: rpm = 20001", "BitRock", [op("set", "rpm", 20001.0, mode="bad")]),
        fmu_case("BitRock: amplitude = inf", "BitRock", [op("set", "amplitude", math.inf, mode="bad")]),
        fmu_case("BitRock: 20000 rpm x 12 lobes stepped at 1 ms", "BitRock",
                 [op("set", "rpm", 20000.0), op("set", "lobes", 12)] + INIT + [op("step", "now", 1e-3)] * 3),
        fmu_case("LDSPVARDTool: spring = 5", "LDSPVARDTool", [op("set", "spring", 5, mode="bad")]),
        fmu_case(f"{sds}: I = 2**31-1", sds, [op("set", "I", 2**31 - 1, mode="any")] + INIT
                 + [op("step", "now", 1e-3, mode="any")]),
        fmu_case(f"{sds}: plates = 1000", sds, at_init + [op("set", "plates", 1000, mode="any"), op("exit", mode="bad")]),
        fmu_case(f"{sds}: drill.bit.m = 1e-300", sds, [op("set", "drill.bit.m", 1e-300, mode="any")] + INIT
                 + [op("step", "now", 1e-3, mode="any")]),
        fmu_case(f"{sds} ME: time nan", sds, INIT + [op("settime", math.nan, mode="bad")], kind="me"),
        fmu_case(f"{sds} ME: states nan", sds, INIT + [op("continuous"), op("states", math.nan, mode="bad")],
                 kind="me"),
        fmu_case(f"{sds} ME: derivatives before initialisation", sds, [op("derivatives", mode="bad")], kind="me"),
        fmu_case(f"{sds} ME: derivatives after init", sds, INIT + [op("continuous"), op("derivatives")], kind="me"),
        fmu_case(f"{sds} ME: states 1e308", sds, INIT + [op("continuous"), op("states", 1e308, mode="any"),
                                                         op("derivatives", mode="any")], kind="me"),
    ]
    return cases


def fmu_cases():
    return fmu_generic_cases() + fmu_specific_cases()


# ---------------------------------------------------------------------------------------------
# Surface: ssp
# ---------------------------------------------------------------------------------------------

def sub(old, new, count=1):
    """A change of the SSD text: ``old`` replaced (it must be there: a mutation that changes
    nothing would pass for an accepted hostile file)."""
    def change(text):
        if old not in text:
            raise ValueError(f"the exported SSD has no {old!r} to mutate")
        return text.replace(old, new, count)
    return change


def regex(pattern, new):
    def change(text):
        changed, count = re.subn(pattern, new, text, count=1, flags=re.DOTALL)
        if not count:
            raise ValueError(f"the exported SSD has nothing matching {pattern!r} to mutate")
        return changed
    return change


def top_source(new):
    """The top drive's source attribute set to ``new``, whatever the exporter named its FMU."""
    return regex(r'(<ssd:Component name="top"[^>]*?source=")[^"]*(")', rf"\g<1>{new}\g<2>")


LAUGHS = ('<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol">'
          + "".join(f'<!ENTITY lol{i} "{("&lol" + str(i - 1) + ";") * 10 if i > 1 else "&lol;" * 10}">'
                    for i in range(1, 10)) + "]>\n")
XXE = '<?xml version="1.0"?>\n<!DOCTYPE ssd [<!ENTITY xxe SYSTEM "file:///etc/hostname">]>\n'


def prologue(header, name_entity):
    """An SSD whose XML declaration is replaced by ``header`` and whose root name uses an entity."""
    return lambda text: header + text.split("?>", 1)[1].replace('name="CompliantSDS"', f'name="{name_entity}"', 1)


SSD_MUTATIONS = [  # (name, change of the SSD text, expect, words, uses --stop-time)
    *[(f"factor {v!r}", sub('factor="-1.0"', f'factor="{v}"'), "refuse", ("factor", v or "''"), True)
      for v in ("abc", "nan", "inf", "")],
    ("factor 0", sub('factor="-1.0"', 'factor="0"'), "either", ("factor", "energy") + RUN_FAILED, True),
    ("factor 1e308", sub('factor="-1.0"', 'factor="1e308"'), "either", ("factor",) + RUN_FAILED, True),
    *[(f"offset {v!r}", sub('offset="0.0"', f'offset="{v}"'), "refuse", ("offset", v), True) for v in ("nan", "abc")],
    ("offset 1e308", sub('offset="0.0"', 'offset="1e308"'), "either", ("offset",) + RUN_FAILED, True),
    *[(f"stopTime {v!r}", sub('stopTime="5.0"', f'stopTime="{v}"'), "refuse", ("stopTime", "stop_time", v or "''"),
       False) for v in ("abc", "nan", "-1", "1e308", "")],
    ("startTime after stopTime", sub('startTime="0.0" stopTime="5.0"', 'startTime="0.5" stopTime="0.2"'),
     "refuse", ("startTime", "start"), False),
    ("startTime nan", sub('startTime="0.0"', 'startTime="nan"'), "refuse", ("startTime", "nan"), False),
    *[(f"step annotation {v!r}", sub('size="0.0001"', f'size="{v}"'), "refuse", ("step", "size", v), False)
      for v in ("0", "-1", "nan", "abc", "1e308")],
    *[(f"zeta = {v!r}", sub('name="zeta"><ssv:Real value="0.15"', f'name="zeta"><ssv:Real value="{v}"'), "refuse",
       ("zeta", v), True) for v in ("abc", "nan", "1e308", "-1")],
    *[(f"I = {v!r}", sub('name="I"><ssv:Integer value="20"', f'name="I"><ssv:Integer value="{v}"'), "refuse",
       ("I", v or "''"), True) for v in ("2.5", "", "99999999999", "0")],
    ("I given as a Real", sub('name="I"><ssv:Integer value="20"', 'name="I"><ssv:Real value="20.5"'), "refuse",
     ("I", "20.5"), True),
    ("an unknown parameter", sub('<ssv:Parameter name="zeta">', '<ssv:Parameter name="bogus_parameter">'), "either",
     ("bogus_parameter",), True),
    ("a unit of kg = abc", sub('kg="1"', 'kg="abc"'), "refuse", ("kg", "abc", "BaseUnit"), True),
    ("a wrong namespace", lambda t: t.replace("http://ssp-standard.org/SSP1/SystemStructureDescription",
                                              "http://example.com/not-ssp"), "refuse", ("namespace", "SystemStructure"),
     True),
    ("no namespace", lambda t: re.sub(r"\b(ssd|ssc|ssv):", "", re.sub(r'\s+xmlns:\w+="[^"]*"', "", t)), "refuse",
     ("namespace", "SystemStructure"), True),
    ("no connections", regex(r"<ssd:Connections>.*?</ssd:Connections>", ""), "either", ("connection", "input"), True),
    ("a connection to a ghost component", sub('startElement="top"', 'startElement="ghost"'), "refuse", ("ghost",), True),
    ("a connection to a ghost connector", sub('startConnector="flange_b.v"', 'startConnector="nope.v"'), "refuse",
     ("nope.v",), True),
    ("an unknown component type", sub('type="application/x-fmu-sharedlibrary"', 'type="application/x-bogus"'),
     "refuse", ("application/x-bogus", "type", "top"), True),
    ("two components of one name", sub('<ssd:Component name="drill"', '<ssd:Component name="top"'), "refuse",
     ("top",), True),
    ("a source outside the archive", top_source("../outside.fmu"), "refuse",
     ("../outside.fmu", "outside"), True),
    ("an absolute source", top_source("/etc/passwd"), "refuse",
     ("/etc/passwd",), True),
    ("a file:// source", top_source("file:///etc/passwd"), "refuse",
     ("file://", "/etc/passwd"), True),
    ("an http:// source", top_source("http://127.0.0.1:9/x.fmu"), "refuse",
     ("http://", "127.0.0.1"), True),
    ("a source climbing out", top_source("resources/../../x.fmu"), "refuse",
     ("../", "x.fmu"), True),
    ("an empty source", top_source(""), "refuse", ("source", "top"), True),
    ("a source that is a folder", top_source("resources"), "refuse",
     ("resources", "top"), True),
    ("another FMU as the top drive", top_source("resources/rock/BitRock.fmu"),
     "refuse", ("top", "BitRock", "flange_b"), True),
    ("the SSD cut in half", lambda t: t[: len(t) // 2], "refuse", ("SystemStructure.ssd", "XML"), True),
    ("a billion laughs", prologue(LAUGHS, "&lol9;"), "refuse", ("SystemStructure.ssd", "XML", "entit"), True),
    ("an external entity", prologue(XXE, "&xxe;"), "refuse", ("SystemStructure.ssd", "XML", "entit"), True),
]


def ssp_file(name, ssd=None, drop=(), add=(), swap=None, source="base.ssp"):
    def setup(work):
        rezip(FIXTURES / source, work / name, ssd=ssd, drop=drop, add=add, swap=swap)
    return setup


def ssd_folder(change):
    def setup(work):
        with zipfile.ZipFile(FIXTURES / "base.ssp") as archive:
            archive.extractall(work / "sys")
        ssd = work / "sys" / "SystemStructure.ssd"
        ssd.write_text(change(ssd.read_text()))
    return setup


def ssp_run(path, stop=True, extra=()):
    return cli("simulate", path, *(["--stop-time", "0.2"] if stop else []), "--no-plot", "--out", "out.csv", *extra)


BOMBS = {"an entry of 300 MiB": "entrybomb.ssp", "an FMU inside unpacking to 300 MiB": "fmubomb.ssp"}


def ssp_cases():
    cases = [Case("ssp", name, ssp_run("case.ssp", stop), expect, words(*names), setup=ssp_file("case.ssp", change),
                  check=series_at("out.csv"), timeout=60)
             for name, change, expect, names, stop in SSD_MUTATIONS]
    for name, setup, names in (
            ("a missing FMU", ssp_file("case.ssp", drop={"PVARDTool.fmu"}), ("PVARDTool.fmu",)),
            ("no SystemStructure.ssd", ssp_file("case.ssp", drop={"SystemStructure.ssd"}), ("SystemStructure.ssd",)),
            ("a garbage FMU inside", ssp_file("case.ssp", swap={"PVARDTool.fmu": b"garbage" * 50}),
             ("PVARDTool", "pvard")),
            ("an entry climbing out", ssp_file("case.ssp", add=[("../hostile_evil.txt", b"evil")]), ("..", "hostile_evil")),
            ("10001 entries", ssp_file("case.ssp", add=[(f"junk/{i}.txt", b"") for i in range(10001)]),
             ("10000", "entries")),
            ("an entry of 300 MiB", copy_fixtures("entrybomb.ssp"), ("bomb.bin", "MiB", "256")),
            ("an FMU inside unpacking to 300 MiB", copy_fixtures("fmubomb.ssp"), ("PVARDTool", "bomb", "MiB", "256")),
            ("not a zip", write_file("case.ssp", b"garbage" * 100), ("case.ssp",)),
            ("an empty file", write_file("case.ssp", b""), ("case.ssp",)),
            ("a folder", make_folder("case.ssp"), ("case.ssp",)),
            ("a link to /dev/zero", make_link("case.ssp", "/dev/zero"), ("case.ssp",)),
            ("through a pipe", fed_fifo("case.ssp", lambda: (FIXTURES / "base.ssp").read_bytes()), ("case.ssp",))):
        path = BOMBS.get(name, "case.ssp")
        cases.append(Case("ssp", name, ssp_run(path), "refuse", words(*names), setup=setup, timeout=60))
    cases.append(Case("ssp", "PVARD_MAX_UNPACKED=1000", ssp_run("base.ssp"), "refuse", ("PVARD_MAX_UNPACKED",),
                      setup=copy_fixtures("base.ssp"), env={"PVARD_MAX_UNPACKED": "1000"}))
    cases.append(Case("ssp", "PVARD_MAX_UNPACKED=abc", ssp_run("base.ssp"), "either", ("PVARD_MAX_UNPACKED",),
                      setup=copy_fixtures("base.ssp"), env={"PVARD_MAX_UNPACKED": "abc"}, check=series_at("out.csv")))
    cases.append(Case("ssp", "the exported SSP as it is", ssp_run("base.ssp"), "ok", setup=copy_fixtures("base.ssp"),
                      check=series_at("out.csv")))
    cases.append(Case("ssp", "its SystemStructure.ssd unpacked", ssp_run("sys/SystemStructure.ssd"), "ok",
                      setup=ssd_folder(lambda t: t), check=series_at("out.csv")))
    cases.append(Case("ssp", "an unpacked SSD with an absolute source", ssp_run("sys/SystemStructure.ssd"), "refuse",
                      ("/etc/passwd",), setup=ssd_folder(top_source("/etc/passwd"))))
    cases.append(Case("ssp", "an unpacked SSD with a source climbing out", ssp_run("sys/SystemStructure.ssd"), "refuse",
                      ("..", "user_outside.txt"), setup=ssd_folder(top_source("../../user_outside.txt"))))
    cases.append(Case("ssp", "--set of a ghost variable", ssp_run("base.ssp", extra=("--set", "ghost.x=1")), "refuse",
                      ("ghost",), setup=copy_fixtures("base.ssp")))
    cases.append(Case("ssp", "--output of a ghost variable", ssp_run("base.ssp", extra=("--output", "ghost.y")), "refuse",
                      ("ghost",), setup=copy_fixtures("base.ssp")))
    cases.append(Case("ssp", "--set pvard.zeta=nan", ssp_run("base.ssp", extra=("--set", "pvard.zeta=nan")), "refuse",
                      ("zeta",), setup=copy_fixtures("base.ssp")))
    return cases + replace_cases()


def replace_cases():
    cosim = "pc.cosimulate('{}', stop_time=0.2, replace={})"
    fixtures = copy_fixtures("BitRock.fmu", "TopDrive.fmu", "garbage.fmu", "notfmu.fmu", "bomb.fmu", "base.ssp")
    cases = []
    for name, system, replace, expect, names in (
            ("a garbage FMU", "CompliantSDS", "{'rock': 'garbage.fmu'}", "refuse", ("garbage.fmu",)),
            ("a missing FMU", "CompliantSDS", "{'rock': 'missing.fmu'}", "refuse", ("missing.fmu",)),
            ("a zip that is no FMU", "CompliantSDS", "{'rock': 'notfmu.fmu'}", "refuse", ("notfmu.fmu",)),
            ("an FMU unpacking to 300 MiB", "CompliantSDS", "{'rock': 'bomb.fmu'}", "refuse", ("bomb.fmu", "MiB")),
            ("a folder", "CompliantSDS", "{'rock': 'user_dir'}", "refuse", ("user_dir",)),
            ("a ghost component", "CompliantSDS", "{'ghost': 'BitRock.fmu'}", "refuse", ("ghost",)),
            ("a mapping to a ghost", "CompliantSDS", "{'rock': ('BitRock.fmu', {'flange.v': 'nope'})}", "refuse",
             ("nope",)),
            ("a mapping that is a string", "CompliantSDS", "{'rock': ('BitRock.fmu', 'flange.v=v')}", "refuse",
             ("rock", "mapping", "names")),
            ("a mapping of int keys", "CompliantSDS", "{'rock': ('BitRock.fmu', {1: 2})}", "refuse", ("1",)),
            ("an output mapped to an input", "CompliantSDS", "{'rock': ('BitRock.fmu', {'flange.v': 'flange.f'})}",
             "refuse", ("flange.v", "flange.f")),
            ("a tuple of three", "CompliantSDS", "{'rock': ('BitRock.fmu', {}, 1)}", "refuse", ("rock",)),
            ("the top drive in place of the rock", "CompliantSDS", "{'rock': 'TopDrive.fmu'}", "refuse",
             ("rock", "TopDrive")),
            ("the same FMU", "CompliantSDS", "{'rock': 'BitRock.fmu'}", "ok", ()),
            ("on the exported SSP", "base.ssp", "{'rock': 'BitRock.fmu'}", "either", ("rock", "replace")),
            ("a ghost on the exported SSP", "base.ssp", "{'ghost': 'BitRock.fmu'}", "refuse", ("ghost", "replace"))):
        code = cosim.format(system, replace)
        cases.append(Case("ssp", f"replace= {name}", api(code), expect, names, setup=fixtures, timeout=60,
                          shown=f"api: {code}"))
    for name, code, expect, names in (
            ("API ssp zeta nan", "pc.cosimulate('base.ssp', stop_time=0.2, parameters={'pvard.zeta': nan})", "refuse",
             ("zeta",)),
            ("API ssp ghost parameter", "pc.cosimulate('base.ssp', stop_time=0.2, parameters={'ghost.x': 1})", "refuse",
             ("ghost",)),
            ("API ssp ghost output", "pc.cosimulate('base.ssp', stop_time=0.2, output=['ghost.y'])", "refuse",
             ("ghost",)),
            ("API ssp zeta 0.3", "pc.cosimulate('base.ssp', stop_time=0.2, parameters={'pvard.zeta': 0.3})", "ok", ())):
        cases.append(Case("ssp", name, api(code), expect, names, setup=fixtures, timeout=60, shown=f"api: {code}"))
    return cases


# ---------------------------------------------------------------------------------------------
# Surface: signals
# ---------------------------------------------------------------------------------------------

def well_formed(name):
    """What a stopped command left at ``name`` is whole: no torn or short line (nothing, or an empty
    store of no finished point, is whole too)."""
    def check(work, run):
        path = work / name
        return first(read_csv(path)[2]) if path.is_file() and path.stat().st_size else None
    return check


SIGNALLED = {
    "simulate": (["simulate", "CompliantSDS", "--stop-time", "30", "--no-plot", "--out", "out.csv"], None,
                 well_formed("out.csv")),
    "map": (["map", "CompliantSDS", "--points", "4", "--out", "out"], None, None),
    "response": (["response", "CompliantSDS", "--rpm", "100", "600", "--out", "out"], None, None),
    "sweep": (["sweep", "big.toml", "--out", "out"], copy_fixtures("big.toml"), well_formed("out/big.csv")),
}
DELAYS = (0.05, 0.2, 0.5, 1.0, 2.0, 3.5)
WARM = ("pandas", "scipy.integrate", "scipy.linalg", "fmpy", "pvard_cosim.master", "pvard_cosim.orbits",
        "pvard_cosim.sweep", "pvard_cosim.execution.workers")
TWICE = (("SIGINT twice", ((signal.SIGINT, True), (signal.SIGINT, True)), 0.1),
         ("SIGINT then SIGTERM", ((signal.SIGINT, True), (signal.SIGTERM, False)), 0.3),
         ("SIGTERM then SIGINT", ((signal.SIGTERM, False), (signal.SIGINT, True)), 0.05))


def signal_case(verb, name, signals):
    args, setup, check = SIGNALLED[verb]
    return Case("signals", f"{verb}: {name}", cli(*args), "stop", setup=setup, check=check, signals=signals,
                timeout=signals[-1][0] + 15)


def signal_cases():
    cases = []
    for verb in SIGNALLED:
        for delay in DELAYS:
            cases.append(signal_case(verb, f"SIGINT to the group at {delay:g} s", ((delay, signal.SIGINT, True),)))
            cases.append(signal_case(verb, f"SIGTERM to the process at {delay:g} s", ((delay, signal.SIGTERM, False),)))
        cases.append(signal_case(verb, "SIGINT to the process at 1 s", ((1.0, signal.SIGINT, False),)))
        cases.append(signal_case(verb, "SIGTERM to the group at 1 s", ((1.0, signal.SIGTERM, True),)))
        for name, pair, gap in TWICE:
            (first_signal, first_group), (second_signal, second_group) = pair
            cases.append(signal_case(verb, f"{name} at 1.5 s, {gap:g} s apart",
                                     ((1.5, first_signal, first_group), (1.5 + gap, second_signal, second_group))))
    for code, name in (("pc.cosimulate('CompliantSDS', stop_time=30)", "cosimulate"),
                       ("pc.sweep.run('CompliantSDS', {'zeta': [0.05, 0.15], 'rpm': list(range(10, 600, 15))}, "
                        "progress=False)", "sweep.run"),
                       ("pc.frequency_response('CompliantSDS', rpm=(100, 600))", "frequency_response")):
        for delay in (0.2, 1.0, 2.0):
            cases.append(Case("signals", f"API {name}: SIGINT {delay:g} s into the run", api(code, WARM), "stop",
                              signals=((delay, signal.SIGINT, False),), after_ready=True, timeout=delay + 30,
                              shown=f"api: {code}"))
    return cases


# ---------------------------------------------------------------------------------------------
# Surface: physics
# ---------------------------------------------------------------------------------------------

def physics_cases():
    cases = []
    base = ["simulate", "CompliantSDS", "--no-plot", "--out", "out.csv"]
    for settings, stop, expect in (
            ({"rpm": 20000, "lobes": 12}, "0.1", "either"), ({"plates": 1000}, "0.2", "refuse"),
            ({"plates": 5}, "0.2", "either"), ({"plates": 6}, "0.2", "either"), ({"I": 1000000}, "0.2", "either"), ({"I": 2147483647}, "0.2", "either"),
            ({"J": 1000000}, "0.2", "either"), ({"I": 1, "J": 1}, "0.2", "either"), ({"zeta": 0}, "0.2", "either"),
            ({"zeta": 100}, "0.2", "either"), ({"zeta": 1e308}, "0.2", "refuse"), ({"zeta": 1e-300}, "0.2", "either"),
            ({"amplitude": 1e-300}, "0.2", "either"), ({"amplitude": 0.01}, "0.2", "either"),
            ({"amplitude": 1}, "0.2", "either"), ({"amplitude": 1e308}, "0.2", "either"),
            ({"drill.formation.c": 1e308}, "0.2", "either"), ({"drill.formation.c": 0}, "0.2", "either"),
            ({"drill.bit.m": 1e-300}, "0.2", "either"), ({"drill.bit.m": 0}, "0.2", "either"),
            ({"top.s_start": 1000}, "0.2", "either"), ({"top.s_start": 1e-3}, "0.2", "either"),
            ({"ramp": 0}, "0.2", "either"), ({"ramp": 1000}, "0.2", "either"), ({"rpm": 0}, "0.2", "ok"),
            ({"rpm": 1e-300}, "0.2", "either"), ({"mu_e": 1, "mu_s": 1, "friction_law": 1}, "0.2", "either"),
            ({"contact": 1}, "0.2", "either"), ({"pvard.rubber.rubbers": 1000000}, "0.2", "either"),
            ({"pvard.stack.solid_stiffness": 1e308}, "0.2", "either")):
        args = [x for n, v in settings.items() for x in ("--set", f"{n}={v:g}" if isinstance(v, float) else f"{n}={v}")]
        cases.append(Case("physics", f"simulate {' '.join(args[1::2])}", cli(*base, "--stop-time", stop, *args), expect,
                          words(*settings, *(f"{v:g}" for v in settings.values())), check=series_at("out.csv"),
                          timeout=90))
    cases.append(Case("physics", "simulate amplitude=0 stays at rest",
                      cli(*base, "--stop-time", "0.2", "--set", "amplitude=0"), "ok", check=still_at_rest("out.csv")))
    for args, names in ((["--step", "1e-3"], ("step",)), (["--step", "1e-4"], ("step",))):
        cases.append(Case("physics", f"simulate 20000 rpm x 12 lobes {' '.join(args)}",
                          cli(*base, "--stop-time", "0.1", "--set", "rpm=20000", "--set", "lobes=12", *args), "refuse",
                          names))
    for stop in ("1e6", "1e300"):
        cases.append(Case("physics", f"simulate --stop-time {stop}", cli(*base, "--stop-time", stop), "refuse",
                          ("stop_time", "rows")))
    lds = ["simulate", "CompliantLDS", "--no-plot", "--out", "out.csv", "--stop-time", "0.2"]
    for settings, expect in (({"wob": 0}, "either"), ({"wob": 1e-300}, "either"), ({"wob": 100000}, "either"),
                             ({"wob": 100001}, "refuse"), ({"spring": 1, "wob": 100000}, "refuse"),
                             ({"spring": 4, "I": 1000}, "either")):
        args = [x for n, v in settings.items() for x in ("--set", f"{n}={v:g}")]
        cases.append(Case("physics", f"simulate LDS {' '.join(args[1::2])}", cli(*lds, *args), expect,
                          words(*settings), check=series_at("out.csv"), timeout=90))
    for settings in ({"zeta": 0}, {"amplitude": 0.01}):
        args = [x for n, v in settings.items() for x in ("--set", f"{n}={v:g}")]
        cases.append(Case("physics", f"simulate --reference {' '.join(args[1::2])}",
                          cli(*base, "--stop-time", "0.2", "--reference", *args), "either", words(*settings),
                          check=series_at("out.csv"), timeout=90))
    for code, expect, names in (
            ("pc.sweep.run('CompliantSDS', {'rpm': [20000], 'lobes': [12]}, engine='fmu', progress=False)", "either",
             ("rpm", "lobes")),
            ("pc.sweep.run('CompliantSDS', {'zeta': [0, 100]}, engine='fmu', progress=False)", "either", ("zeta",)),
            ("pc.sweep.run('CompliantSDS', {'I': [1000000]}, progress=False)", "either", ("I",)),
            ("pc.sweep.run('CompliantSDS', {'plates': [6]}, progress=False)", "either", ("plates",)),
            ("pc.sweep.run('CompliantSDS', {'amplitude': [0.01, 0.1]}, progress=False)", "either", ("amplitude",)),
            ("pc.sweep.run('CompliantSDS', {'rpm': [0, 1e-300]}, progress=False)", "either", ("rpm",)),
            ("pc.sweep.run('RigidSDS', {'rpm': [100, 20000]}, progress=False)", "either", ("rpm",)),
            ("pc.sweep.run('CompliantLDS', {'wob': [0, 100000]}, progress=False)", "either", ("wob",)),
            ("pc.simulate_system_fmu('CompliantLDS', stop_time=0.2, parameters={'wob': 1e-300})", "either", ("wob",)),
            ("pc.simulate_system_fmu('CompliantSDS', stop_time=0.1, parameters={'rpm': 20000, 'lobes': 12})", "either",
             ("rpm",)),
            ("pc.cosimulate('CompliantSDS', stop_time=2, parameters={'rpm': 20000, 'lobes': 12})", "either", ("rpm",)),
            ("pc.cosimulate('RigidSDS', stop_time=0.2, parameters={'plates': 100000})", "either", ("plates",)),
            ("pc.modes.modes('CompliantSDS', {'I': 1000000})", "either", ("I",)),
            ("pc.modes.modes('CompliantSDS', {'zeta': 0})", "either", ("zeta",)),
            ("pc.modes.modes('CompliantSDS', {'zeta': 100})", "either", ("zeta",)),
            ("pc.modes.modes('CompliantLDS', {'wob': 0})", "either", ("wob",)),
            ("pc.frequency_response('CompliantSDS', rpm=(250, 300), parameters={'zeta': 0}, max_points=10)", "either",
             ("zeta",)),
            ("pc.reference.solve('CompliantSDS', stop_time=0.2, parameters={'amplitude': 0.01})", "either",
             ("amplitude",))):
        cases.append(Case("physics", f"API {code[3:70]}", api(code), expect, names, timeout=120, shown=f"api: {code}"))
    at_rest = ("table = pc.sweep.run('CompliantSDS', {'amplitude': [0]}, progress=False)\n"
               "result = table\n"
               "problems += [f'amplitude 0 gives x_top_amplitude {a:g}' for a in table['x_top_amplitude'] if a > 1e-9]")
    cases.append(Case("physics", "API sweep at amplitude 0 stays at rest", api(at_rest), "ok", timeout=90,
                      shown="api: sweep.run('CompliantSDS', {'amplitude': [0]}) has x_top_amplitude ~ 0"))
    for case in cases:  # a value the check lets through may still end the run: in one line, saying so
        if case.expect == "either":
            case.names = tuple(case.names) + RUN_FAILED
    return cases


# ---------------------------------------------------------------------------------------------
# The campaign
# ---------------------------------------------------------------------------------------------

GENERATORS = {"cli": cli_cases, "toml": toml_cases, "api": api_cases, "stores": store_cases, "fmu_c_api": fmu_cases,
              "ssp": ssp_cases, "signals": signal_cases, "physics": physics_cases}


def all_cases(surfaces):
    return [case for surface in surfaces for case in GENERATORS[surface]()]


def output_excerpt(run, lines=5):
    if run.report and run.report.get("outcome") == "raised":
        shown = [f"{run.report['type']}: {run.report['message']}"] + run.report.get("trace", [])[-3:]
    elif run.report and run.report.get("outcome") == "fmu":
        shown = run.report.get("log", [])
    else:
        shown = message_lines(run.stderr)[:lines] + [line for line in run.stdout.splitlines() if line.strip()][:2]
    return [line[:220] for line in shown[:lines]]


def print_table(results, wall):
    print(f"\n{'surface':<11} {'cases':>6} {'OK':>6} {'DEFECT':>7}")
    totals = [0, 0, 0]
    for surface in SURFACES:
        rows = [r for r in results if r[0].surface == surface]
        if not rows:
            continue
        defects = sum(1 for r in rows if r[2])
        print(f"{surface:<11} {len(rows):>6} {len(rows) - defects:>6} {defects:>7}")
        totals = [totals[0] + len(rows), totals[1] + len(rows) - defects, totals[2] + defects]
    print(f"{'total':<11} {totals[0]:>6} {totals[1]:>6} {totals[2]:>7}   ({wall:.0f} s)")
    early = sum(1 for case, run, _ in results if case.signals and run.signalled and before_the_command(case, run))
    if early:
        print(f"({early} signal case(s) OK because the signal met CPython's start-up, before the package's code)")
    defects = [r for r in results if r[2]]
    if defects:
        print("\nDEFECTS")
    for case, run, problems in defects:
        print(f"\n[{case.surface}] {case.name}")
        print(f"  command: {case.command()[:400]}")
        print(f"  why:     {'; '.join(problems)[:600]}")
        print(f"  exit {run.code}, {run.seconds:.1f} s; output:")
        for line in output_excerpt(run):
            print(f"    | {line}")


def package_fmus_digest():
    return {p.name: hashlib.sha1(p.read_bytes()).hexdigest() for p in sorted(PACKAGE_FMUS.iterdir()) if p.is_file()}


def campaign(surfaces, scratch):
    global FIXTURES
    FIXTURES = scratch / "fixtures"
    cases = all_cases(surfaces)
    started = time.monotonic()
    print(f"hostile_campaign: {len(cases)} cases, scratch in {scratch}; building the fixtures", file=sys.stderr)
    before = package_fmus_digest()
    build_fixtures(FIXTURES)
    results, lock = [], threading.Lock()

    def one(indexed):
        index, case = indexed
        run, problems = run_case(case, scratch / "cases" / case.surface / f"{index:03d}")
        with lock:
            results.append((case, run, problems))
            if len(results) % 25 == 0 or len(results) == len(cases):
                defects = sum(1 for r in results if r[2])
                print(f"hostile_campaign: {len(results)}/{len(cases)} done, {defects} defect(s), "
                      f"{time.monotonic() - started:.0f} s", file=sys.stderr)
        return index

    with ThreadPoolExecutor(max_workers=WORKERS) as pool:
        list(pool.map(one, enumerate(cases)))
    order = {id(case): i for i, case in enumerate(cases)}
    results.sort(key=lambda r: order[id(r[0])])
    print_table(results, time.monotonic() - started)
    if package_fmus_digest() != before:  # no case writes there; others editing the package may
        print("\nnote: pvard_cosim/fmus/ changed during the campaign (no case writes there: rebuilt by someone else?)")
    return 1 if any(r[2] for r in results) else 0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--surface", choices=SURFACES, action="append", help="run only this surface (repeat for more)")
    parser.add_argument("--list", action="store_true", help="list the cases and exit")
    parser.add_argument("--out", help="folder for scratch files (kept; default: a temporary folder, removed after)")
    parser.add_argument("--run-api", help=argparse.SUPPRESS)
    parser.add_argument("--run-fmu", help=argparse.SUPPRESS)
    parser.add_argument("--warm", default="", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.run_api is not None:
        run_api(args.run_api, args.warm)
        return 0
    if args.run_fmu is not None:
        run_fmu(args.run_fmu)
        return 0
    surfaces = args.surface or list(SURFACES)
    if args.list:
        for case in all_cases(surfaces):
            print(f"{case.surface:<10} {case.expect:<7} {case.name:<60} {case.command()[:160]}")
        return 0
    scratch = Path(args.out).resolve() if args.out else Path(tempfile.mkdtemp(prefix="hostile_campaign_"))
    if args.out:
        scratch.mkdir(parents=True, exist_ok=True)
        if any(scratch.iterdir()):
            parser.error(f"--out {args.out}: give an empty or new folder")
    try:
        return campaign(surfaces, scratch)
    finally:
        if not args.out:
            shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
