"""Validation: every system x master x step against the reference ODE, as a report.

Metrics per run, on the reference's output grid: max and RMS error of x_top, delta_stack and
F_bit, relative to the reference's range of that output; the error of the amplitude over the
last second (half the range of x_top there); the observed convergence order between steps;
and the cost (macro steps, rejected steps, fmi2DoStep calls, wall time).
"""

import math
import re
import time as clock
import warnings
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd

from . import reference
from .master import MASTERS, Diverged, cosimulate
from .support.files import write_frame, write_text

STEPS = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 4e-3)
OUTPUTS = ("x_top", "delta_stack", "F_bit")
ACCURATE = 0.1  # amplitude error a run is reported "ok" within; beyond, the report marks it


@dataclass(frozen=True)
class Case:
    name: str
    system: str
    parameters: dict = field(default_factory=dict)
    stop_time: float = 3.0
    target: float = None      # allowed amplitude error (relative) ...
    target_step: float = None  # ... at this step
    target_masters: tuple = ()
    why: str = ""  # what makes the case hard, for the report
    # started on a periodic orbit at the case's rpm: "orbit" (where runs from the linearised one
    # settle), or where two stable orbits coexist, "lower" or "upper" (shooting, pvard_cosim.orbits)
    start_on: str = None

    def run_parameters(self):
        """The parameters of a run: the case's, and the orbit's start state where it starts on one."""
        return {**self.parameters, **_orbit_start(self.system, tuple(sorted(self.parameters.items())), self.start_on)}


@lru_cache(maxsize=None)
def _orbit_start(system, parameters, start_on):
    """The start state (and ramp = 0) of the orbit ``start_on`` at the parameters' rpm."""
    if start_on is None:
        return {}
    from .orbits import frequency_response, period_map
    from .orbits.response import amplitude as orbit_amplitude, land, stable_orbits
    from .orbits.shooting import linear_start

    parameters = dict(parameters)
    rpm = parameters.pop("rpm")
    pmap = period_map(system, parameters)
    if start_on == "orbit":
        orbit = land(pmap, rpm, linear_start(system, parameters, rpm))
    else:
        found = stable_orbits(frequency_response(system, rpm=(0.95 * rpm, 1.05 * rpm), parameters=parameters), rpm)
        if len(found) < 2:
            raise ValueError(f"{system} at {rpm:g} rpm with {parameters}: {len(found)} stable orbit(s), not two")
        orbit = (min if start_on == "lower" else max)(found, key=orbit_amplitude)
    return {**dict(zip(pmap.names, map(float, orbit.state))), "ramp": 0.0}


# Figures 33 (its lightest curve) and 34 (its largest) at the inferred operating point (no plates)
FIGURE_33 = {"plates": 0, "zeta": 0.05, "amplitude": 0.5e-3}
FIGURE_34 = {"plates": 0, "zeta": 0.15, "amplitude": 1.4e-3}
LIFT_OFF = ("The stack lifts off and lands every revolution: the rubbers' force drops to zero at lift-off and "
            "jumps by b v at the landing (b = 263 N s/m at zeta = 0.15, v the closing speed), a jump in the "
            "PVARDTool FMU's output between the TopDrive and DrillString FMUs; the reference integrates it as a "
            "hybrid system, switching the rubbers at each located crossing. Started on the periodic orbit "
            "(shooting on the system FMU).")


# The first cases run where they were chosen, 2 plates at 200 rpm (the FMUs' defaults before they
# became the operating point): the stack is pressed at 0.5 mm and goes flat at 2 mm.
CHOSEN_AT = {"plates": 2, "rpm": 200.0}

CASES = (
    Case("compliant", "CompliantSDS", CHOSEN_AT, 3.0, 0.01, 1e-3, ("ijcsa",)),
    # the study's flat-stack case: the stack reaches flat at the crests of the response
    Case("flat stack", "CompliantSDS", {**CHOSEN_AT, "amplitude": 2e-3}, 3.0, 0.02, 1e-3, ("ijcsa",),
         "At the crests the stack goes flat and its stiffness jumps from ~6e4 N/m to the string's 1.5e8 N/m "
         "between the top mass (TopDrive FMU) and the 10 kg lower body (DrillString FMU): a 4000 rad/s mode "
         "across an FMU boundary, which an explicit exchange cannot follow unless H is far below 1/4000 s. "
         "Jacobi and Gauss-Seidel then make up energy at the contact and are refused (Diverged) or wrong; the "
         "interface-Jacobian master solves the exchange with Newton's method (its ramps are A-stable), "
         "re-measures the interface Jacobian when the stack stiffens and halves the steps that do not converge."),
    Case("rigid", "RigidSDS", CHOSEN_AT, 1.0, 0.01, 1e-3, ("ijcsa",),
         "Without the p-VARD the 115 kg top mass (TopDrive FMU) sits directly on the 1.5e8 N/m string "
         "(RigidDrillString FMU): omega = 1060 rad/s across the boundary, rung by the impulsive start and damped "
         "at zeta = 0.0004. The explicit masters need H well below 1e-4 s; the interface-Jacobian master stays "
         "stable at any step and meets 1 % at 1 ms."),
    Case("LDS", "CompliantLDS", {"rpm": 200.0}, 3.0, 0.01, 1e-3, ("ijcsa",)),
    Case("lift-off (Figure 33)", "CompliantSDS", {**FIGURE_33, "rpm": 290.0}, 2.0, 0.01, 1e-3, ("ijcsa",),
         LIFT_OFF, "orbit"),
    Case("lift-off (Figure 34)", "CompliantSDS", {**FIGURE_34, "rpm": 280.0}, 2.0, 0.01, 1e-3, ("ijcsa",),
         LIFT_OFF, "orbit"),
    # inside Figure 34's bistable band (folds at 260.8 and 273.3 rpm): each stable orbit, started on
    Case("bistable, lower orbit", "CompliantSDS", {**FIGURE_34, "rpm": 266.0}, 2.0, 0.01, 1e-3, ("ijcsa",),
         "Two stable orbits coexist at 266 rpm (docs/orbits.md); this is the lower one (7.1 mm, the stack "
         "stays pressed): a run started on it stays on it.", "lower"),
    Case("bistable, upper orbit", "CompliantSDS", {**FIGURE_34, "rpm": 266.0}, 2.0, 0.01, 1e-3, ("ijcsa",),
         "The upper of the two stable orbits at 266 rpm (13.1 mm: the stack lifts off by 4 mm every revolution). "
         + LIFT_OFF.split(": ", 1)[1], "upper"),
)


def amplitude(frame, since):
    late = frame["time"] >= since
    return float(np.ptp(frame.loc[late, "x_top"])) / 2


def compare(run, ref, window):
    row = {}
    for output in OUTPUTS:
        if output not in ref:
            continue
        span = float(np.ptp(ref[output])) or 1.0
        error = np.interp(ref["time"], run["time"], run[output]) - ref[output]
        row[f"{output}_max"] = float(np.max(np.abs(error))) / span
        row[f"{output}_rms"] = float(np.sqrt(np.mean(error**2))) / span
    since = ref["time"].iloc[-1] - window
    row["amplitude_error"] = abs(amplitude(run, since) - amplitude(ref, since)) / amplitude(ref, since)
    return row


def run_case(case, steps=STEPS, masters=tuple(MASTERS), progress=print):
    started = clock.perf_counter()
    parameters = case.run_parameters()
    ref = reference.solve(case.system, stop_time=case.stop_time, parameters=parameters)
    progress(f"{case.name}: reference in {clock.perf_counter() - started:.1f} s")
    rows = []
    for master in masters:
        for step in steps:
            row = {"case": case.name, "system": case.system, "master": master, "step": step}
            try:
                with warnings.catch_warnings():  # the report shows the energy residual itself
                    warnings.simplefilter("ignore")
                    run = cosimulate(case.system, master=master, step=step, stop_time=case.stop_time,
                                     parameters=parameters)
                row.update(compare(run, ref, window=min(1.0, case.stop_time / 3)))
                counters = run.attrs["master"]
                row.update({k: counters[k] for k in ("steps", "rejected", "energy_error", "wall_time")})
                row["do_steps"] = sum(counters["do_steps"].values())
                row["status"] = "ok"
            except Diverged as error:
                row["status"] = f"diverged: {error}"
            except ValueError as error:  # a step the excitation or the run's length refuses
                row["status"] = f"refused: {error}"
            progress(f"  {master:12s} H = {step:g} s: {row.get('amplitude_error', math.nan):.2e} ({verdict(row)[:60]})")
            rows.append(row)
    # every column, also where no run got far enough to fill one (every step refused)
    table = pd.DataFrame(rows).reindex(columns=["case", "system", "master", "step", "status", "amplitude_error",
                                                *[f"{o}_{e}" for o in OUTPUTS for e in ("max", "rms")], "steps",
                                                "rejected", "energy_error", "wall_time", "do_steps"])
    table["order"] = _orders(table)
    return table


def verdict(row):
    """What a run's row says: its status, and whether its amplitude is within ACCURATE."""
    if row["status"] != "ok":
        return row["status"]
    return "ok" if row["amplitude_error"] <= ACCURATE else f"ran, amplitude off by {row['amplitude_error']:.0%}"


def _orders(table):
    """Observed order between successive steps of each master: log(e2/e1)/log(h2/h1) of the x_top max error."""
    if "x_top_max" not in table:  # no run ran
        return pd.Series(np.nan, index=table.index)
    before = table.groupby("master")[["x_top_max", "step"]].shift(1)
    return np.log(table["x_top_max"] / before["x_top_max"]) / np.log(table["step"] / before["step"])


def report(tables, out):
    """validation.md, validation.csv and one error-vs-step plot per case, in ``out``."""
    from . import plots

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = pd.concat(tables, ignore_index=True)
    write_frame(out / "validation.csv", table)
    lines = ["# Co-simulation against the reference ODE", "",
             "Errors are relative to the reference's range of each output; `amplitude` is the error of "
             "half the range of x_top over the last second; `order` the observed convergence order of the "
             "x_top error between successive steps; `energy` the coupling's energy residual over the energy it "
             "carried (an accurate coupling stays within 1e-3; beyond 0.5 the run is refused as Diverged).", ""]
    for case in CASES:
        part = table[table["case"] == case.name]
        if part.empty:
            continue
        started = {None: "", "orbit": ", started on its periodic orbit"}.get(
            case.start_on, f", started on its {case.start_on} periodic orbit")
        lines += [f"## {case.name} ({case.system}, {case.parameters or 'defaults'}{started}, {case.stop_time:g} s)", "",
                  "| master | step [s] | x_top max | delta_stack max | F_bit max | amplitude | order | energy | steps | rejected | wall [s] | status |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for _, r in part.iterrows():
            cells = [r["master"], f"{r['step']:g}"] + [_number(r.get(k)) for k in
                     ("x_top_max", "delta_stack_max", "F_bit_max", "amplitude_error", "order", "energy_error")]
            cells += [_count(r.get("steps")), _count(r.get("rejected")), _number(r.get("wall_time"), ".2f"),
                      "ok" if verdict(r) == "ok" else "**" + verdict(r) + "**"]
            lines.append("| " + " | ".join(cells) + " |")
        failing = sorted(set(part.loc[(part["status"] != "ok") | (part["amplitude_error"] > ACCURATE), "master"]))
        lines += ["", _target_line(case, part), ""]
        if failing:
            lines += [f"Fails here at some step (diverged, or amplitude off by more than 10 %): {', '.join(failing)}.", ""]
        if case.why:
            lines += [case.why, ""]
        plots.validation_errors(part, out / f"validation_{_file_name(case.name)}.png", case.name)
    write_text(out / "validation.md", "\n".join(lines) + "\n")
    return out / "validation.md"


def _file_name(name):
    """A case's name as a file name any link and shell take: letters, digits and underscores."""
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_")


def _target_line(case, part):
    at = part[(part["step"] == case.target_step) & part["master"].isin(case.target_masters) & (part["status"] == "ok")]
    if at.empty:
        return f"Target (amplitude within {case.target:.0%} at H = {case.target_step:g} s): not run."
    best = at.loc[at["amplitude_error"].idxmin()]
    met = best["amplitude_error"] <= case.target
    return (f"Target: amplitude within {case.target:.0%} at H = {case.target_step:g} s with "
            f"{' or '.join(case.target_masters)}: **{'met' if met else 'NOT met'}** "
            f"({best['master']}: {best['amplitude_error']:.2%}).")


def _number(value, spec=".2e"):
    return "" if value is None or (isinstance(value, float) and math.isnan(value)) else format(value, spec)


def _count(value):
    return "" if value is None or (isinstance(value, float) and math.isnan(value)) else str(int(value))
