"""A rock as a PythonFMU whose step fails after 50 ms, saying why a line before its last word, as
a container FMU says "Value reference 0 is not valid" before the step's failure."""

from pythonfmu import Fmi2Causality, Fmi2Slave, Real
from pythonfmu.enums import Fmi2Status


class FailingRock(Fmi2Slave):

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.v, self.f = 0.0, 0.0
        self.register_variable(Real("flange.v", causality=Fmi2Causality.output, getter=lambda: self.v))
        self.register_variable(Real("flange.f", causality=Fmi2Causality.input, getter=lambda: self.f,
                                    setter=lambda value: setattr(self, "f", value)))

    def do_step(self, current_time, step_size):
        if current_time > 0.05:
            self.log("Value reference 0 is not valid", Fmi2Status.error)
            self.log("the step is abandoned", Fmi2Status.error)
            return False
        return True
