"""y = k1 u1 + k2 u2: a PythonFMU Co-Simulation FMU for the SSP tests."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Add(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k1, self.k2, self.u1, self.u2 = 1.0, 1.0, 0.0, 0.0
        for name in ("k1", "k2"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        for name in ("u1", "u2"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output,
                                    getter=lambda: self.k1 * self.u1 + self.k2 * self.u2))

    def do_step(self, current_time, step_size):
        return True
