"""The coupled FMUs of a plan in the compiled stepping loop: which outputs feed which inputs (with
the sign of the flows), which links form a power bond, what is recorded, and every failure of
the loop turned into an exception that names the FMU, the interface and the time."""

import ctypes

from ..errors import PvardError
from . import stepper
from .instances import FMUError, is_source, slave


class Diverged(PvardError, RuntimeError):
    """The co-simulation blew up, or did not converge: no result is returned."""


def _array(kind, values):
    values = list(values)
    return (kind * max(len(values), 1))(*values)


class Coupled:
    """Every child FMU of a plan, coupled through one compiled :mod:`stepper`.

    Coupled outputs are numbered child by child; ``links`` feed each input from one output; a
    bond is the velocity link and the force link of one connection (its power must balance)."""

    def __init__(self, plan):
        self.plan = plan
        self.children = list(plan.components)
        self.slaves = {c: slave(str(plan.components[c]), c) for c in self.children}  # an FMU used twice: two instances
        self.links = plan.links
        outputs = {c: sorted({l.output for l in self.links if l.source == c}) for c in self.children}
        inputs = {c: [l.input for l in self.links if l.target == c] for c in self.children}
        self.output_names = [(c, n) for c in self.children for n in outputs[c]]
        self.input_names = [(c, n) for c in self.children for n in inputs[c]]
        self.recorded = sorted({source for _, terms in plan.outputs.values() for source in terms})
        recorded = {c: [n for cc, n in self.recorded if cc == c] for c in self.children}
        self.recorded = [(c, n) for c in self.children for n in recorded[c]]  # in the loop's order
        self.bonds = sorted({l.bond for l in self.links if l.bond})
        # a source steps once (its outputs ignore its inputs: the FMU says so); the energy source
        # is a role in the system (the plan's, kept by a replacement), else the FMUs' sources
        self.sources = {c for c in self.children if is_source(self.slaves[c].description)}
        self.energy_sources = self.sources if plan.sources is None else plan.sources
        self.source_bonds = {l.bond for l in self.links if l.source in self.energy_sources}
        self._keep = []  # ctypes arrays the loop points into
        self.handle = stepper.LIBRARY.stepper_new(len(self.children), len(self.output_names), len(self.recorded),
                                                  len(self.input_names), len(self.bonds))
        if not self.handle:
            raise MemoryError("the stepping loop could not be allocated")
        for k, c in enumerate(self.children):
            s = self.slaves[c]
            vrs = [_array(ctypes.c_uint, (s.vr(n) for n in names)) for names in (outputs[c], recorded[c], inputs[c])]
            self._keep += vrs
            self._check(stepper.LIBRARY.stepper_set_unit(self.handle, k, s.component, ctypes.byref(s.functions),
                                                         len(outputs[c]), vrs[0], len(recorded[c]), vrs[1],
                                                         len(inputs[c]), vrs[2], int(c in self.sources),
                                                         int(bool(s.description.coSimulation.canInterpolateInputs))))
        index = {name: k for k, name in enumerate(self.output_names)}
        quantities = {}
        for k, (c, n) in enumerate(self.input_names):
            link = next(l for l in self.links if l.target == c and l.input == n)
            stepper.LIBRARY.stepper_set_link(self.handle, k, index[(link.source, link.output)], link.sign, link.offset,
                                             quantities.setdefault(link.quantity, len(quantities)))
        for k, bond in enumerate(self.bonds):
            pair = sorted((l for l in self.links if l.bond == bond), key=lambda l: l.quantity != "velocity")
            velocity, force = (self.input_names.index((l.target, l.input)) for l in pair)
            side = next((side for side, l in enumerate(pair, 1) if l.source in self.energy_sources), 0)
            stepper.LIBRARY.stepper_set_bond(self.handle, k, velocity, force, side)
        self.width = len(self.recorded) + len(stepper.ENERGIES) * len(self.bonds)

    def __del__(self):
        if getattr(self, "handle", None):
            stepper.LIBRARY.stepper_free(self.handle)

    def configure(self, kind, step, steps_per_output, tolerance, extrapolate, order):
        if kind == "ijcsa":  # it iterates a step from the FMUs' saved states; sources step once
            for c in self.children:
                cs = self.slaves[c].description.coSimulation
                if c not in self.sources and not cs.canGetAndSetFMUstate:
                    raise FMUError(f"{c} ({self.plan.components[c].name}) cannot get and set its state, which the "
                                   "ijcsa master needs to iterate a step on the FMUs whose outputs depend on their "
                                   "inputs (its modelDescription declares no such independence); run it with "
                                   "master='jacobi' or 'gauss-seidel'")
        if extrapolate:
            for c in self.children:
                if not (self.slaves[c].description.coSimulation.maxOutputDerivativeOrder or 0) >= 1:
                    raise FMUError(f"{c} ({self.plan.components[c].name}) gives no output derivatives: "
                                   "extrapolation='derivative' needs them; use 'hold'")
        positions = _array(ctypes.c_size_t, (self.children.index(c) for c in order))
        self._check(stepper.LIBRARY.stepper_configure(self.handle, stepper.KINDS[kind], step, steps_per_output,
                                                      tolerance, int(extrapolate), positions))

    def start(self, times, rows):
        """Every FMU initialised with its parameters, the inputs consistent: the first record,
        into row 0 of the buffers."""
        for c in self.children:
            self.slaves[c].start(self.plan.parameters[c])
        self._check(stepper.LIBRARY.stepper_start(self.handle))
        stepper.LIBRARY.stepper_record_start(self.handle, _pointer(times), _pointer(rows))

    def run(self, until, stop_time, times, rows, filled):
        """Steps until t >= ``until`` (never past ``stop_time``), recording into ``times`` and
        ``rows`` from row ``filled`` on; returns the rows filled, or -1 - that count when the
        buffers ran full before ``until``."""
        count = ctypes.c_size_t(0)
        capacity = len(times) - filled
        status = stepper.LIBRARY.stepper_run(self.handle, until, stop_time, capacity, _pointer(times[filled:]),
                                             _pointer(rows[filled:]), ctypes.byref(count))
        if status == stepper.FULL:
            return -1 - (filled + count.value)
        self._check(status)
        return filled + count.value

    @property
    def time(self):
        return stepper.LIBRARY.stepper_time(self.handle)

    def counters(self):
        values = (ctypes.c_ulong * (len(stepper.COUNTERS) + len(self.children)))()
        stepper.LIBRARY.stepper_counters(self.handle, values)
        counts = dict(zip(stepper.COUNTERS, values))
        counts["do_steps"] = dict(zip(self.children, values[len(stepper.COUNTERS):]))
        return counts

    def interface_of(self, output):
        link = next(l for l in self.links if (l.source, l.output) == output)
        return link.bond or link.name

    def _check(self, status):
        if status == stepper.DONE:
            return
        message = stepper.LIBRARY.stepper_message(self.handle).decode()
        unit, index, time, value = ctypes.c_int(), ctypes.c_long(), ctypes.c_double(), ctypes.c_double()
        stepper.LIBRARY.stepper_failure(self.handle, ctypes.byref(unit), ctypes.byref(index), ctypes.byref(time),
                                        ctypes.byref(value))
        child = self.children[unit.value] if unit.value >= 0 else None
        if status == stepper.DIVERGED:
            c, n = self.output_names[index.value]
            raise Diverged(f"co-simulation diverged at t = {time.value:.6g} s on the interface {self.interface_of((c, n))}: "
                           f"{c}.{n} = {value.value:g}")
        if status == stepper.NO_CONVERGENCE:
            said = f" ({child}: {self.slaves[child].message(self.slaves[child].started)})" \
                if child and "failed" in message else ""
            raise Diverged(f"co-simulation failed: {message}{said}")
        if status == stepper.FMI_ERROR:
            raise FMUError(f"{child} ({self.slaves[child].name}): {message}: "
                           f"{self.slaves[child].message(self.slaves[child].started)}")
        raise RuntimeError(f"stepping loop: {message}")


def _pointer(array):
    return array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
