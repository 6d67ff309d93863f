"""A two-lobe rock as a PythonFMU Co-Simulation FMU, under names of its own: its surface moves
as amplitude * sin(2 w t), w the rotary speed, in full motion from t = 0 (our BitRock with
lobes = 2 and ramp = 0 is the same motion)."""

import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class TwoLobeRock(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.amplitude, self.rpm, self.v, self.f = 0.5e-3, 200.0, 0.0, 0.0
        for name in ("amplitude", "rpm"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("surface.v", causality=Fmi2Causality.output, getter=lambda: self.v))
        self.register_variable(Real("surface.f", causality=Fmi2Causality.input, getter=lambda: self.f,
                                    setter=lambda value: setattr(self, "f", value)))

    def exit_initialization_mode(self):
        self.v = self.velocity(0.0)

    def velocity(self, t):
        w = 2 * self.rpm * 2 * math.pi / 60
        return self.amplitude * w * math.cos(w * t)

    def do_step(self, current_time, step_size):
        self.v = self.velocity(current_time + step_size)
        return True
