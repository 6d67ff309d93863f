"""Co-simulation masters on fmpy for the component FMUs of a system.

    pvard_cosim.cosimulate("CompliantSDS", stop_time=5.0)
"""

import warnings

import numpy as np

from ..catalog import system_defaults
from ..errors import Interrupted
from ..parameters import check, check_flag, check_rows, check_run, check_time
from ..travel import warn_outside
from .algorithms import DEFAULT, MASTERS, Master, master_class
from .energy import ENERGY_TOLERANCE
from .excitation import period, step_for
from .loop import Diverged
from .plan import plan, system_plan
from .replace import replaced
from .ssp import SSPError, export_ssp, is_ssp, plan_of
from .ssp.physics import checked as checked_step
from .ssp import read as read_ssp


def cosimulate(system, *, master=DEFAULT, step=None, stop_time=None, parameters=None, tolerance=None,
               extrapolation=None, output_interval=None, until=None, every=None, as_frame=True, output=None,
               replace=None, on_rows=None):
    """Co-simulate ``system``'s component FMUs; a DataFrame with ``time``, the system outputs
    (``x_top``, ``delta_stack``, ``F_bit``, ...: the names and meaning of the system FMU), the
    least and greatest stack compression and bit force since the previous row
    (``delta_stack_low``/``_high``, ``F_bit_low``/``_high``: the FMUs' own, at every integrator
    step with its kinks located, which a sample misses at a landing) and, cumulative from
    t = 0 [J], ``energy_residual`` (the coupling's energy residual: zero for a perfect exchange),
    ``energy_exchanged`` (what the couplings carried) and ``energy_source`` (what the rock put in). The default master and step
    meet the validation targets (validation.md). The run is kept as ``result.attrs["master"]``
    (counters: steps, rejected, passes, jacobians, do_steps per FMU, wall_time). With
    ``until(columns) -> bool``, checked every ``every`` seconds of simulated time on the run so
    far as {name: NumPy array} (the result's columns: no DataFrame is built for a check), the run
    ends at the first check that returns true (or at ``stop_time``). A run that blows up, does not
    converge, or whose coupling creates energy no source explains raises :class:`Diverged`.
    ``as_frame=False``: the same columns as a NumPy structured array, as ``fmpy.simulate_fmu``
    returns its result (no attrs; pandas is not imported). ``on_rows(first, columns)`` is given
    the rows as they are computed, a stretch at a time (``first``: the index of its first row; a
    stretch may come again after a Ctrl-C), e.g. to write a long run as it goes.

    ``system`` may also be the path of an SSP archive or a SystemStructure.ssd (any tool's, SSP
    1.0 or 2.0): ``parameters`` are then ``component.variable`` names over the file's bindings,
    ``output`` the variables to record (default: every connector the file declares), and
    ``stop_time`` and ``step`` default to its DefaultExperiment and step annotation.

    ``replace={"rock": "my_rock.fmu"}`` couples a user's FMU in place of one of the system's
    components (``{"rock": ("my_rock.fmu", {"flange.v": "v_out"})}`` where its names differ):
    what it lacks of the interface is refused before the run; the system's parameter values it
    has no parameter for are not set, and a warning says which."""
    kind = master_class(master)
    check_flag("as_frame", as_frame)
    if on_rows is not None and not callable(on_rows):
        raise ValueError(f"on_rows = {on_rows!r} must be a function (first, columns), or None")
    if is_ssp(system):
        if replace:
            raise ValueError("replace swaps a component of one of our systems; in an SSP, name your FMU in the file")
        described = read_ssp(system)
        stop_time = described.stop_time if stop_time is None else stop_time
        if stop_time is None:
            raise ValueError(f"{system}: the file gives no stopTime: pass stop_time")
        check_run(stop_time, output_interval, step or described.step or kind.default_step)
        the_plan = plan_of(described, parameters, output)
        # the file's step is a default, as the master's: made fine enough for a rock of ours
        step = checked_step(the_plan, step, described.step or kind.default_step) or described.step
        return _run(kind, the_plan, step, tolerance, extrapolation, output_interval, stop_time, until, every, master,
                    as_frame, on_rows, described.notes)
    if output is not None:
        raise ValueError(f"output = {output!r}: a system's outputs are fixed ({system}); output names the variables "
                         "to record of an SSP")
    stop_time, output_interval, step = check_run(stop_time, output_interval, step)
    values = check(system, parameters)
    step = step_for(period({**system_defaults(system), **values}), step, kind.default_step)
    check_rows(stop_time, output_interval or step)
    the_plan, notes = replaced(plan(system, values), replace)
    if notes:
        warnings.warn("; ".join(notes), stacklevel=2)
    result = _run(kind, the_plan, step, tolerance, extrapolation, output_interval, stop_time, until, every, master,
                  as_frame, on_rows, notes)
    warn_outside(system, values, result)
    return result


def simulate_system_fmu(system, *, stop_time, parameters=None, output_interval=None, until=None, every=None,
                        as_frame=True):
    """The system FMU alone, stepped at ``output_interval`` by the same compiled loop as
    :func:`cosimulate` (its RODAS4 integrates across the steps): the physical floor of the
    co-simulation, same frame and checks. ``parameters``: the system FMU's names. The default
    interval is 1 ms, finer where the rock's excitation needs it (as :func:`cosimulate`'s step)."""
    check_flag("as_frame", as_frame)
    stop_time, output_interval, _ = check_run(stop_time, output_interval)
    values = check(system, parameters)
    output_interval = step_for(period({**system_defaults(system), **values}), output_interval, 1e-3,
                               "output_interval")
    check_rows(stop_time, output_interval)
    result = _run(master_class(DEFAULT), system_plan(system, values), output_interval, None, None, None, stop_time,
                  until, every, "system FMU", as_frame, None)
    warn_outside(system, values, result)
    return result


def _run(kind, the_plan, step, tolerance, extrapolation, output_interval, stop_time, until, every, name, as_frame,
         on_rows, notes=()):
    if until is not None:
        if not callable(until):
            raise ValueError(f"until = {until!r} must be a function of the run's columns, or None")
        check_time("every", every)
    runner = kind(the_plan, step, tolerance, extrapolation, output_interval)
    columns_of = _columns(the_plan, runner)
    # until reads a copy of the times: the runner's buffer goes on being written
    times, records = runner.run(stop_time, until and (lambda t, r: until(columns_of(t.copy(), r))), every,
                                on_rows and (lambda first, t, r: on_rows(first, columns_of(t, r))))
    result = (_frame if as_frame else _structured)(columns_of(times, records))
    if runner.interrupted:
        raise Interrupted(f"{the_plan.system}: interrupted at t = {times[-1]:g} s of {stop_time:g} s", result)
    share = runner.energies.share(records) if runner.coupled.bonds else 0.0
    attrs = result.attrs if as_frame else {}
    attrs["master"] = {"name": name, "step": runner.step, "tolerance": runner.tolerance,
                       "output_interval": runner.output_interval, "extrapolation": runner.extrapolation,
                       "energy_error": share, **runner.counters()}
    attrs["notes"] = list(notes) + ([] if runner.coupled.bonds or len(the_plan.components) < 2 else
                                    ["no connection pairs a velocity with a force: the energy check is skipped"
                                     if the_plan.links else "no connections: the energy check is skipped"])
    if share > ENERGY_TOLERANCE:
        warnings.warn(f"{the_plan.system}, {name} master at {runner.step:g} s: the coupling's energy residual is "
                      f"{share:.2g} of the energy it carried (an accurate coupling stays within {ENERGY_TOLERANCE:g}): "
                      "expect errors of several per cent; the default master meets the validation targets",
                      stacklevel=3)
    return result


def _columns(the_plan, runner):
    """A function of (times, records) -> {name: column} of the system outputs and the energies."""
    recorded = runner.coupled.recorded
    combinations = {name: (constant, [(recorded.index(source), c) for source, c in terms.items()])
                    for name, (constant, terms) in the_plan.outputs.items()}

    def columns_of(times, records):
        columns = {"time": times}
        for name, (constant, terms) in combinations.items():
            column = np.full(times.shape, float(constant))
            for index, coefficient in terms:
                column += coefficient * records[:, index]
            columns[name] = column
        if runner.coupled.bonds:
            columns.update(runner.energies.columns(records))
        return columns
    return columns_of


def _frame(columns):
    import pandas as pd  # here: a run that asks for no DataFrame does not pay pandas' import

    return pd.DataFrame(columns)


def _structured(columns):
    array = np.empty(len(columns["time"]), dtype=[(name, float) for name in columns])
    for name, column in columns.items():
        array[name] = column
    return array


__all__ = ["cosimulate", "simulate_system_fmu", "Diverged", "export_ssp", "read_ssp", "SSPError", "Master", "MASTERS", "plan"]
