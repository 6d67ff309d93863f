"""y = k u: a PythonFMU Co-Simulation FMU (another toolchain's FMU for the SSP tests). Like
every PythonFMU it declares no dependencies of its output: FMI 2.0 then reads y as depending
on u directly."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Gain(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.u = 1.0, 0.0
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, getter=lambda: self.k * self.u))

    def do_step(self, current_time, step_size):
        return True
