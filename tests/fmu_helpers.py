"""The committed FMUs, an fmpy instance of one whose log messages are kept, and the sanitizers' build flags."""

import os
import subprocess
from ctypes import byref

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.logging import addLoggerProxy

from pvard_cosim.catalog import FMUS

SYSTEM_FMUS = ["RigidSDS", "CompliantSDS", "CompliantLDS"]
COMPONENT_FMUS = ["TopDrive", "PVARDTool", "DrillString", "BitRock"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer", "-g", "-O1"]


def fmu_path(name):
    return FMUS / f"{name}.fmu"


class Instance:
    """One fmpy instance (CS or ME) of a committed FMU (or of the FMU at ``path``, named ``name``),
    with its log messages in ``messages``; ``unzipped``: the folder it was extracted into."""

    def __init__(self, name, kind, directory, path=None, unzipped=None):
        path = path or fmu_path(name)
        self.description = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}
        self.type = {v.name: v.type for v in self.description.modelVariables}
        self.messages = []
        self.unzipped = unzipped = unzipped or extract(path, unzipdir=str(directory))
        cls = FMU2Slave if kind == "CoSimulation" else FMU2Model
        self.fmu = cls(guid=self.description.guid, unzipDirectory=unzipped, modelIdentifier=name,
                       instanceName=name)
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks.freeMemory = defaultCallbacks.freeMemory
        addLoggerProxy(byref(self.callbacks))  # formats the variadic message in C
        try:
            self.fmu.instantiate(callbacks=self.callbacks)
        except Exception:  # fmpy's bare one: the FMU said why in its log
            raise RuntimeError(f"Failed to instantiate {name}: {' | '.join(self.messages)}") from None

    def _log(self, component, instance, status, category, message):
        self.messages.append(message.decode())

    def set(self, **values):
        for name, value in values.items():
            if self.type[name] == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])

    def get(self, *names):
        return [self.fmu.getReal([self.vr[n]])[0] if self.type[n] == "Real" else self.fmu.getInteger([self.vr[n]])[0]
                for n in names]

    def initialize(self, **values):
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**values)
        self.fmu.exitInitializationMode()


def libasan():
    found = subprocess.run(["gcc", "-print-file-name=libasan.so"], capture_output=True, text=True).stdout.strip()
    return found if os.path.isabs(found) and os.path.exists(found) else None
