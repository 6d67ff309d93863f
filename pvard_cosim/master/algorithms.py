"""Co-simulation masters. Each is a subclass of :class:`Master`; its docstring is the contract."""

import time as clock

import numpy as np

from .coupled import Coupled, Diverged


class Master:
    """Advance the coupled component FMUs of a plan from t = 0 to ``stop_time``.

    A master implements ``advance(t, h) -> (taken, proposal)``: it moves every FMU from t to
    t + taken (taken <= h; the base class never asks beyond ``stop_time``) and proposes the next
    step. Between FMUs, inputs are set with their time derivative so that a receiving FMU
    interpolates (from outputs already at t + h) or extrapolates (from the output derivatives at
    t) across the step. On return, all FMUs are at t + taken with consistent inputs.
    Counters kept: ``steps`` (accepted macro steps), ``rejected`` (macro steps retried after a
    rollback), ``do_steps`` (fmi2DoStep calls over all FMUs), ``wall_time`` [s].
    A blow-up raises :class:`~pvard_cosim.master.coupled.Diverged` naming the time and interface.
    """

    name = None
    # "hold": inputs constant over a step; "derivative": extrapolated with the output
    # derivatives at t (second order, but it feeds the string's fast ringing back: at 1 ms it
    # makes Jacobi and Gauss-Seidel unstable on the compliant SDS).
    extrapolation = "hold"

    def __init__(self, plan, step, tolerance=None, extrapolation=None):
        if not step > 0:
            raise ValueError(f"step = {step} must be > 0 s")
        if extrapolation not in (None, "hold", "derivative"):
            raise ValueError(f"extrapolation = {extrapolation!r} must be 'hold' or 'derivative'")
        self.coupled = Coupled(plan)
        self.step, self.tolerance = step, tolerance
        self.extrapolation = extrapolation or self.extrapolation
        self.steps = self.rejected = self.do_steps = 0
        self.wall_time = 0.0

    def run(self, stop_time, until=None, every=None):
        """Times and recorded outputs from 0 to ``stop_time``, or to the first check (every
        ``every`` seconds of simulated time) at which ``until(times, records)`` is true."""
        if not stop_time > 0:
            raise ValueError(f"stop_time = {stop_time} must be > 0 s")
        started = clock.perf_counter()
        c = self.coupled
        self.y = c.start()
        times, records = [0.0], [c.record()]
        t, h = 0.0, self.step
        check = every if until else np.inf
        while t < stop_time * (1 - 1e-12):
            taken, h = self.advance(t, min(h, stop_time - t))
            t += taken
            self.steps += 1
            times.append(t)
            records.append(c.record())
            if t >= check:
                if until(np.array(times), np.array(records)):
                    break
                check += every
        self.wall_time = clock.perf_counter() - started
        return np.array(times), np.array(records)

    # --- building blocks -------------------------------------------------------------------------
    def extrapolating_inputs(self):
        """Inputs at t and their slopes (zero, or from the output derivatives at t)."""
        c = self.coupled
        if self.extrapolation == "hold":
            return c.L @ self.y, np.zeros(len(c.input_names))
        return c.L @ self.y, c.L @ c.output_derivatives()

    def sweep(self, t, h, order, y_end=None):
        """Step every FMU of ``order`` once; each takes inputs that interpolate towards outputs
        already known at t + h (stepped earlier in this sweep, or ``y_end``) and extrapolates
        the others. Returns the outputs at t + h."""
        c = self.coupled
        u0, du = self.extrapolating_inputs()
        known = np.zeros(len(c.output_names), dtype=bool) if y_end is None else np.ones(len(c.output_names), dtype=bool)
        y_new = np.array(self.y if y_end is None else y_end, dtype=float)
        for child in order:
            interpolated = (c.L @ y_new - u0) / h
            uses_known = np.abs(c.L) @ known > 0
            c.set_inputs(u0, np.where(uses_known, interpolated, du), [child])
            y_new[c.y_slices[child]] = c.step(child, t, h)
            known[c.y_slices[child]] = True
            self.do_steps += 1
        return y_new

    def finish(self, y_new):
        """Accept outputs at the end of the step: hand them to every FMU as its inputs."""
        c = self.coupled
        self.y = y_new
        c.set_inputs(c.L @ y_new, np.zeros(len(c.input_names)))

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
    """All FMUs step in parallel from the outputs at t, extrapolated with their derivatives."""

    name = "jacobi"

    def advance(self, t, h):
        c = self.coupled
        u0, du = self.extrapolating_inputs()
        c.set_inputs(u0, du)
        y_new = np.array(self.y)
        for child in c.children:
            y_new[c.y_slices[child]] = c.step(child, t, h)
            self.do_steps += 1
        self.finish(y_new)
        return h, h


class GaussSeidel(Master):
    """FMUs step one after another (order from the coupling graph, sources first); each one
    interpolates the inputs that earlier FMUs already computed at t + h."""

    name = "gauss-seidel"

    def advance(self, t, h):
        if not hasattr(self, "order"):
            self.order = self.gauss_seidel_order()
        self.finish(self.sweep(t, h, self.order))
        return h, h


class Iterative(GaussSeidel):
    """Gauss-Seidel sweeps repeated from the saved FMU states (rollback) until the coupled
    outputs at t + h stop changing: |change| <= tolerance * (|y| + floor), default 1e-6. A step
    whose iteration has not converged after ``max_iterations`` sweeps (the fixed point diverges
    when the coupling is stiff over h, e.g. a flat stack) is rolled back and retried at half
    the step; the step grows back by doubling up to ``step``."""

    name = "iterative"
    max_iterations = 30
    floor = 1e-6
    min_step = 1e-9

    def advance(self, t, h):
        if not hasattr(self, "order"):
            self.order = self.gauss_seidel_order()
        tolerance = self.tolerance or 1e-6
        c = self.coupled
        c.save()
        while True:
            y_new = self.sweep(t, h, self.order)
            for _ in range(self.max_iterations):
                c.restore()
                self.rejected += 1
                y_next = self.sweep(t, h, self.order, y_end=y_new)
                change = np.max(np.abs(y_next - y_new) / (np.abs(y_next) + self.floor))
                y_new = y_next
                if change <= tolerance:
                    self.finish(y_new)
                    return h, min(self.step, 2 * h)
            if h / 2 < self.min_step:
                raise Diverged(f"iterative master: no fixed point down to a step of {h:g} s at t = {t:.6g} s")
            c.restore()
            h /= 2


class Adaptive(GaussSeidel):
    """Gauss-Seidel with step doubling: each step is taken whole and as two halves from the
    saved states; their difference estimates the coupling error. A step whose error exceeds
    ``tolerance`` (relative, per coupled output, default 1e-3) is rolled back and retried
    smaller; an accepted one keeps the two-halves result and proposes the next size.
    ``step`` is the first and largest step."""

    name = "adaptive"
    extrapolation = "derivative"  # the error control rejects the steps where it would not do
    floor = 1e-6
    min_step = 1e-9

    def advance(self, t, h):
        if not hasattr(self, "order"):
            self.order = self.gauss_seidel_order()
            self.scale = np.abs(self.y) + self.floor
        tolerance = self.tolerance or 1e-3
        c = self.coupled
        while True:
            c.save()
            y_start = self.y
            whole = self.sweep(t, h, self.order)
            c.restore()
            self.y = y_start
            half = self.sweep(t, h / 2, self.order)
            self.finish(half)
            halves = self.sweep(t + h / 2, h / 2, self.order)
            self.scale = np.maximum(self.scale, np.abs(halves) + self.floor)
            error = np.max(np.abs(halves - whole) / self.scale) / tolerance
            factor = min(2.0, max(0.2, 0.9 / max(error, 1e-12) ** 0.5))
            if error <= 1.0:
                self.finish(halves)
                return h, min(self.step, h * factor)
            if h * factor < self.min_step:
                raise Diverged(f"adaptive master: step below {self.min_step:g} s at t = {t:.6g} s")
            c.restore()
            self.y = y_start
            c.set_inputs(c.L @ y_start, np.zeros(len(c.input_names)))
            self.rejected += 1
            h *= factor


MASTERS = {m.name: m for m in (Jacobi, GaussSeidel, Iterative, Adaptive)}
