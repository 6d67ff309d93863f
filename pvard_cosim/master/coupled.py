"""The coupled FMUs of a plan as one object a master drives: all coupled outputs y in one vector,
all coupled inputs u = L y in another, written with their time derivatives."""

import ctypes

import numpy as np

from .instances import slave


class Diverged(RuntimeError):
    """The co-simulation blew up (NaN or runaway values): no result is returned."""


# Coupled outputs beyond this many SI units (m/s, N) are a blow-up, not drilling.
RUNAWAY = 1e9


class Coupled:
    def __init__(self, plan):
        self.plan = plan
        self.children = list(plan.components)
        self.slaves = {c: slave(str(plan.components[c])) for c in self.children}
        self.links = plan.links
        outputs = {c: sorted({l.output for l in self.links if l.source == c}) for c in self.children}
        inputs = {c: [l.input for l in self.links if l.target == c] for c in self.children}
        self.output_names = [(c, n) for c in self.children for n in outputs[c]]
        self.input_names = [(c, n) for c in self.children for n in inputs[c]]
        index = {name: k for k, name in enumerate(self.output_names)}
        self.y_slices, self.u_slices, start_y, start_u = {}, {}, 0, 0
        for c in self.children:
            self.y_slices[c] = slice(start_y, start_y + len(outputs[c]))
            self.u_slices[c] = slice(start_u, start_u + len(inputs[c]))
            start_y, start_u = start_y + len(outputs[c]), start_u + len(inputs[c])
        self.L = np.zeros((len(self.input_names), len(self.output_names)))
        for k, (c, n) in enumerate(self.input_names):
            link = next(l for l in self.links if l.target == c and l.input == n)
            self.L[k, index[(link.source, link.output)]] = link.sign
        self.read = {c: self.slaves[c].reals(outputs[c]) for c in self.children}
        self.write = {c: self.slaves[c].writer(inputs[c]) for c in self.children}
        self.read_derivatives = {c: self._derivative_reader(c, outputs[c]) for c in self.children}
        recorded = sorted({source for _, sources in plan.outputs.values() for source in sources.values()})
        self.recorded = recorded
        self.read_recorded = {c: self.slaves[c].reals([n for cc, n in recorded if cc == c])
                              for c in {cc for cc, _ in recorded}}
        self.states = {c: None for c in self.children}
        # which children feed which: for the Gauss-Seidel order
        self.feeds = {c: {l.target for l in self.links if l.source == c} for c in self.children}

    def _derivative_reader(self, child, names):
        s = self.slaves[child]
        n = len(names)
        refs = (ctypes.c_uint * max(n, 1))(*[s.vr(x) for x in names])
        orders = (ctypes.c_int * max(n, 1))(*([1] * n))
        values = np.zeros(n)
        pointer = values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        call = s.fmu.fmi2GetRealOutputDerivatives

        def read():
            if n:
                s.check(call(s.component, refs, n, orders, pointer), "fmi2GetRealOutputDerivatives")
            return values
        return read

    # --- life cycle -------------------------------------------------------------------------------
    def start(self):
        for c in self.children:
            self.slaves[c].start(self.plan.parameters[c])
        # consistent start: exchange until the direct feed-through settles (a chain needs a few)
        y = self.outputs()
        for _ in range(len(self.children) + 1):
            self.set_inputs(self.L @ y, np.zeros(len(self.input_names)))
            y_next = self.outputs()
            if np.array_equal(y_next, y):
                break
            y = y_next
        return y

    def outputs(self, children=None):
        y = np.empty(len(self.output_names))
        for c in children or self.children:
            y[self.y_slices[c]] = self.read[c]()
        return y

    def output_derivatives(self):
        dy = np.empty(len(self.output_names))
        for c in self.children:
            dy[self.y_slices[c]] = self.read_derivatives[c]()
        return dy

    def set_inputs(self, u, du, children=None):
        for c in children or self.children:
            part = self.u_slices[c]
            if part.stop > part.start:
                self.write[c](u[part], du[part])

    def step(self, child, t, h):
        self.slaves[child].do_step(t, h)
        y = self.read[child]()
        if not np.all(np.isfinite(y)) or np.any(np.abs(y) > RUNAWAY):
            k = int(np.argmax(~np.isfinite(y) | (np.abs(y) > RUNAWAY)))
            name = self.output_names[self.y_slices[child].start + k]
            bond = next(l.bond for l in self.links if (l.source, l.output) == name)
            raise Diverged(f"co-simulation diverged at t = {t + h:.6g} s on the interface {bond}: "
                           f"{name[0]}.{name[1]} = {y[k]:g}")
        return y

    def save(self):
        for c in self.children:
            self.states[c] = self.slaves[c].get_state(self.states[c])

    def restore(self):
        for c in self.children:
            self.slaves[c].set_state(self.states[c])

    def record(self):
        values = {}
        for c, reader in self.read_recorded.items():
            names = [n for cc, n in self.recorded if cc == c]
            values.update({(c, n): v for n, v in zip(names, reader())})
        return [values[key] for key in self.recorded]

