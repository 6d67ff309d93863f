"""Co-simulation masters. Each is a subclass of :class:`Master`; its docstring is the contract.
The stepping itself runs compiled (``stepper.c``); a master says which scheme and settings."""

import math
import numbers
import time as clock

import numpy as np

from .loop import Coupled, Diverged
from .energy import Energies

# Rows a run's buffers start with at most (they double when full).
CHUNK = 4096
# The energy balance is judged over stretches of at least this many recorded rows (a few steps
# of a start-up are too short to tell a coupling error from the transient).
ENERGY_WINDOW = 200
SLICE = 0.5  # s of simulated time per call of the compiled loop: Ctrl-C is seen between calls


class Master:
    """Advance the coupled component FMUs of a plan from t = 0 to ``stop_time``.

    A master sets ``kind`` (the compiled scheme) and its defaults: ``default_step`` [s] and
    ``default_tolerance``. A row is recorded at every multiple of ``output_interval`` (a whole
    number of steps; the default: every step), with the energy each bond carried and its
    residual (what the two FMUs of a connection received together: ECCO's power residual).
    Counters kept: ``steps`` (accepted macro steps), ``rejected`` (macro steps rolled back and
    retried smaller), ``passes`` (passes of the FMUs over a step), ``jacobians`` (interface
    Jacobians measured), ``do_steps`` (fmi2DoStep calls per FMU), ``wall_time`` [s]. A blow-up,
    a step that does not converge, or a stretch whose coupling made up more than half of the
    energy it carried raises :class:`~pvard_cosim.master.loop.Diverged`, naming the time, the
    interface and the residual.
    """

    name = kind = None
    default_step = 1e-3
    default_tolerance = None
    extrapolation = "hold"  # for the explicit schemes: "hold", or "derivative" (output derivatives)

    def __init__(self, plan, step=None, tolerance=None, extrapolation=None, output_interval=None):
        step = self.default_step if step is None else step
        if not (_real(step) and step > 0):
            raise ValueError(f"step = {step!r} must be a finite time > 0 s")
        output_interval = step if output_interval is None else output_interval
        steps_per_output = round(output_interval / step) if math.isfinite(output_interval) else 0
        if steps_per_output < 1 or abs(steps_per_output * step - output_interval) > 1e-9 * output_interval:
            raise ValueError(f"output_interval = {output_interval} s must be a whole multiple of the step, {step} s")
        if extrapolation not in (None, "hold", "derivative"):
            raise ValueError(f"extrapolation = {extrapolation!r} must be 'hold' or 'derivative'")
        if extrapolation is not None and self.kind == "ijcsa":
            raise ValueError(f"extrapolation = {extrapolation!r} is the explicit masters' (jacobi, gauss-seidel); "
                             "ijcsa ramps its inputs to the values its Newton iteration solves for")
        if tolerance is not None and self.default_tolerance is None:
            raise ValueError(f"tolerance = {tolerance!r}: the {self.name} master has no error control; the tolerance "
                             "is ijcsa's")
        tolerance = self.default_tolerance if tolerance is None else tolerance
        if tolerance is not None and not (_real(tolerance) and 0 < tolerance < 1):
            raise ValueError(f"tolerance = {tolerance!r} must be a number in (0, 1)")
        self.step, self.tolerance, self.output_interval = step, tolerance, output_interval
        self.extrapolation = extrapolation or self.extrapolation
        self.coupled = Coupled(plan)
        self.coupled.configure(self.kind, step, steps_per_output, tolerance or 0.0, self.extrapolation == "derivative",
                               self.gauss_seidel_order())
        self.energies = Energies(self.coupled)
        self.wall_time = 0.0

    def run(self, stop_time, until=None, every=None, on_rows=None):
        """Times and recorded rows from 0 to ``stop_time``, or to the first check (every
        ``every`` seconds of simulated time) at which ``until(times, rows)`` is true. Each
        row holds the recorded values, then the energies of each bond (:mod:`.energy`); every
        stretch between two returns of the loop is checked against them. ``on_rows(first,
        times, rows)`` is given each stretch as it is recorded, ``first`` the index of its first
        row (after a Ctrl-C the last stretch may come again, from where it was sent before)."""
        if not (math.isfinite(stop_time) and stop_time > 0):
            raise ValueError(f"stop_time = {stop_time} must be a finite time > 0 s")
        started = clock.perf_counter()
        c = self.coupled
        capacity = min(int(stop_time / self.output_interval) + 2, CHUNK)
        times, rows = np.empty(capacity), np.empty((capacity, c.width))
        c.start(times, rows)
        filled, judged, sent = 1, 0, 0  # rows recorded; the first not yet judged by its energy; not yet sent
        check = every if until else stop_time
        self.interrupted = False
        while True:
            # the loop returns every SLICE of simulated time, so that Ctrl-C is seen; it may land
            # anywhere in this body (Python runs the handler between two bytecodes), and wherever
            # it lands the rows recorded so far are kept
            try:
                filled = c.run(min(check, stop_time, c.time + SLICE), stop_time, times, rows, filled)
                if filled < 0:  # the buffers are full: twice the room, and on
                    filled = -1 - filled
                    times, rows = np.resize(times, 2 * len(times)), np.resize(rows, (2 * len(rows), c.width))
                    continue
                if filled - judged > ENERGY_WINDOW:
                    self.energies.check(times[judged:filled], rows[judged:filled])
                    judged = filled - 1
                if on_rows:
                    on_rows(sent, times[sent:filled], rows[sent:filled])
                    sent = filled
                t = c.time
                if t >= stop_time * (1 - 1e-12) or (until and t >= check and until(times[:filled], rows[:filled])):
                    break
                if until and t >= check:
                    check += every
            except KeyboardInterrupt:
                self.interrupted = True
                break
        if filled < 0:  # interrupted before the full buffers were grown: their rows are all recorded
            filled = -1 - filled
        if on_rows and self.interrupted:
            on_rows(sent, times[sent:filled], rows[sent:filled])
        if filled - judged > 2 and filled > ENERGY_WINDOW:  # the last stretch, at full length
            self.energies.check(times[filled - 1 - ENERGY_WINDOW:filled], rows[filled - 1 - ENERGY_WINDOW:filled])
        self.wall_time = clock.perf_counter() - started
        return times[:filled].copy(), rows[:filled].copy()

    def counters(self):
        return {**self.coupled.counters(), "wall_time": self.wall_time}

    def gauss_seidel_order(self):
        """Sources first, then greedily the FMU with most inputs already stepped."""
        c = self.coupled
        sources = {child: {l.source for l in c.links if l.target == child} for child in c.children}
        order = []
        while len(order) < len(c.children):
            rest = [x for x in c.children if x not in order]
            order.append(max(rest, key=lambda x: (len(sources[x] & set(order)) - len(sources[x] - set(order)),
                                                  -c.children.index(x))))
        return order


class Jacobi(Master):
    """All FMUs step in parallel on the inputs at t (held, or extrapolated with the output
    derivatives at t): libcosim's fixed-step scheme. First order; no error control."""

    name, kind = "jacobi", "jacobi"


class GaussSeidel(Master):
    """FMUs step one after another (order from the coupling graph, sources first); each one
    takes the inputs that earlier FMUs already computed at t + h, held over the step, and the
    others at t: the semi-implicit (symplectic) Euler of the coupling, which keeps an
    oscillation's energy over a period. (Ramping to the new values instead, against the others
    held at t, gained or lost amplitude every period: 6.7 % and 16 % off at 1 ms where this is
    within 0.65 % and 0.33 %.) First order; no error control."""

    name, kind = "gauss-seidel", "gauss-seidel"


class InterfaceJacobian(Master):
    """IJCSA (Sicklinger et al. 2014): each FMU's inputs are ramps over the step towards end
    values that solve the coupling U = L Y(U) by Newton's method, started from the parabola
    through the last three points, with the step sensitivities dY/dU measured by finite
    differences (rollback) only when the iteration stops contracting. Sources step once.
    ``tolerance``: the interface values at t + h agree to this fraction of the largest
    magnitude of their quantity (velocity, force) so far. Ramps make the coupling A-stable (the
    trapezoidal rule's stability): stiff modes across a boundary (the flat stack, the rigid
    string) stay bounded at any step. A step whose iteration does not converge, or that an FMU
    refuses, is rolled back and halved; the step grows back by doubling up to ``step``."""

    name, kind = "ijcsa", "ijcsa"
    default_step = 1e-3
    default_tolerance = 1e-5


def _real(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


MASTERS = {m.name: m for m in (InterfaceJacobian, Jacobi, GaussSeidel)}
DEFAULT = InterfaceJacobian.name
# names of earlier releases, refused with what replaced them
REPLACED = {"iterative": DEFAULT, "adaptive": DEFAULT}


def master_class(name):
    if name in REPLACED:
        raise ValueError(f"master {name!r} was replaced by {REPLACED[name]!r} (one Newton correction per step, "
                         "compiled); choose one of " + ", ".join(MASTERS))
    if name not in MASTERS:
        raise ValueError(f"master {name!r} is not one of {', '.join(MASTERS)}")
    return MASTERS[name]


__all__ = ["Master", "MASTERS", "DEFAULT", "Diverged", "master_class"]
