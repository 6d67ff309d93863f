"""Component FMUs for a master: extracted and instantiated once per process, reset between runs,
called through fmpy's raw fmi2 function pointers with pre-allocated ctypes arrays."""

import atexit
import ctypes
import shutil
import tempfile
from functools import lru_cache

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.logging import addLoggerProxy

from ..archives import check_members

FMI2_OK, FMI2_WARNING = 0, 1


class FMUError(RuntimeError):
    """An fmi2 call failed; the message carries the FMU's own log."""


class Slave:
    """One Co-Simulation instance with the value references a master reads and writes."""

    def __init__(self, path):
        self.path = str(path)
        self.description = read_model_description(self.path)
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.directory = extract(check_members(self.path), unzipdir=tempfile.mkdtemp(prefix="pvard-fmu-"))
        atexit.register(shutil.rmtree, self.directory, ignore_errors=True)
        self.log = []
        self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self.directory,
                             modelIdentifier=self.description.coSimulation.modelIdentifier,
                             instanceName=self.description.modelName, fmiCallLogger=None)
        self._logger = fmi2CallbackLoggerTYPE(lambda c, name, status, category, message: self.log.append(message.decode()))
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks.freeMemory = defaultCallbacks.freeMemory
        addLoggerProxy(ctypes.byref(self.callbacks))
        self.fmu.instantiate(callbacks=self.callbacks)
        self.component = self.fmu.component
        self.fresh = True

    def vr(self, name):
        try:
            return self.variables[name].valueReference
        except KeyError:
            raise KeyError(f"{self.description.modelName} has no variable {name!r}") from None

    def check(self, status, what):
        if status > FMI2_WARNING:
            message = self.log[-1] if self.log else "no message"
            raise FMUError(f"{self.description.modelName}: {what} failed: {message}")

    def start(self, parameters):
        """Reset (unless new), set the parameters, initialise at t = 0."""
        if not self.fresh:
            self.check(self.fmu.fmi2Reset(self.component), "fmi2Reset")
        self.fresh = False
        self.log.clear()
        self.check(self.fmu.fmi2SetupExperiment(self.component, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment")
        self.check(self.fmu.fmi2EnterInitializationMode(self.component), "fmi2EnterInitializationMode")
        for name, value in parameters.items():
            variable = self.variables[name]
            refs = (ctypes.c_uint * 1)(variable.valueReference)
            if variable.type == "Integer":
                status = self.fmu.fmi2SetInteger(self.component, refs, 1, (ctypes.c_int * 1)(int(round(value))))
            else:
                status = self.fmu.fmi2SetReal(self.component, refs, 1, (ctypes.c_double * 1)(value))
            self.check(status, f"setting {name} = {value:g}")
        self.check(self.fmu.fmi2ExitInitializationMode(self.component), "fmi2ExitInitializationMode")

    def reals(self, names):
        """A reader of these Real variables into a numpy array (no allocation per call)."""
        refs = (ctypes.c_uint * len(names))(*[self.vr(n) for n in names])
        values = np.zeros(len(names))
        pointer = values.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        get = self.fmu.fmi2GetReal

        def read():
            self.check(get(self.component, refs, len(names), pointer), "fmi2GetReal")
            return values
        return read

    def writer(self, names):
        """A writer of values (and their time derivatives) to these Real inputs."""
        n = len(names)
        refs = (ctypes.c_uint * n)(*[self.vr(x) for x in names])
        orders = (ctypes.c_int * n)(*([1] * n))
        set_real, set_derivatives = self.fmu.fmi2SetReal, self.fmu.fmi2SetRealInputDerivatives

        def write(values, derivatives=None):
            buffer = np.ascontiguousarray(values, dtype=float)
            self.check(set_real(self.component, refs, n, buffer.ctypes.data_as(ctypes.POINTER(ctypes.c_double))),
                       "fmi2SetReal")
            if derivatives is not None:
                slopes = np.ascontiguousarray(derivatives, dtype=float)
                self.check(set_derivatives(self.component, refs, n, orders,
                                           slopes.ctypes.data_as(ctypes.POINTER(ctypes.c_double))),
                           "fmi2SetRealInputDerivatives")
        return write

    def do_step(self, t, h):
        self.check(self.fmu.fmi2DoStep(self.component, t, h, 1), f"fmi2DoStep at t = {t:.9g} s")

    def get_state(self, state=None):
        state = state if state is not None else ctypes.c_void_p()
        self.check(self.fmu.fmi2GetFMUstate(self.component, ctypes.byref(state)), "fmi2GetFMUstate")
        return state

    def set_state(self, state):
        self.check(self.fmu.fmi2SetFMUstate(self.component, state), "fmi2SetFMUstate")


@lru_cache(maxsize=None)
def slave(path, key=0):
    """The process's instance of the FMU at ``path`` (``key`` tells apart several instances)."""
    return Slave(path)

