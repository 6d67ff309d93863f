"""Component FMUs for a master: extracted and instantiated once per process (fmpy), reset between
runs, each with its own log (the compiled logger writes every instance's messages into that
instance's :class:`~pvard_cosim.master.stepper.Log`)."""

import atexit
import ctypes
import os
import shutil
import tempfile
from functools import lru_cache
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions

from ..errors import PvardError
from ..support.archives import check_members
from . import stepper

FMI2_WARNING = 1
UNPACKED = []  # the folders this process extracted FMUs into
# Every folder a process unpacks into is named by it, pvard-<kind>-<pid>-<random>: what a process
# killed outright (kill -9, a worker that died) left behind is known by name and removed by the
# next process that looks (remove_orphans).
PREFIX = "pvard-"


def is_source(description):
    """Whether no output of the FMU ``description`` depends on an input, directly or through a
    state (a source: what its bonds carry is energy put into the system). An output that declares
    no dependencies depends on every input (FMI 2.0, 5.2.8)."""
    if not any(v.causality == "input" for v in description.modelVariables):
        return True
    return not description.derivatives and all(
        u.dependencies is not None and all(v.causality != "input" for v in u.dependencies) for u in description.outputs)


def unpack_folder(kind):
    """A new temporary folder for this process to unpack an FMU or an SSP (``kind``) into."""
    folder = tempfile.mkdtemp(prefix=f"{PREFIX}{kind}-{os.getpid()}-")
    UNPACKED.append(folder)
    return folder


def remove_unpacked():
    """Remove the extracted FMUs: at exit, and in each sweep worker (which skips atexit)."""
    while UNPACKED:
        shutil.rmtree(UNPACKED.pop(), ignore_errors=True)


def remove_orphans():
    """Remove the unpacked folders of processes that are gone (a killed sweep, a dead worker)."""
    for folder in Path(tempfile.gettempdir()).glob(f"{PREFIX}*-*-*"):
        owner = folder.name[len(PREFIX):].split("-")[1]
        if owner.isdigit() and not _alive(int(owner)):
            shutil.rmtree(folder, ignore_errors=True)


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive, and not ours to clean
        return True
    try:  # a zombie (a killed worker its new parent has not reaped) answers, but is gone
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except (OSError, IndexError):  # no /proc (macOS, Windows): it answered, so it is there
        return True


def _at_exit():
    remove_unpacked()
    remove_orphans()  # the pool's workers are joined by now: what they could not remove goes too


atexit.register(_at_exit)


class FMUError(PvardError, RuntimeError):
    """An fmi2 call failed; the message carries the FMU's own log."""


class Slave:
    """One Co-Simulation instance, called through the raw fmi2 functions of its library."""

    def __init__(self, path):
        self.path = str(path)
        self.description = read_model_description(self.path)
        self.name = self.description.modelName
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.directory = extract(check_members(self.path), unzipdir=unpack_folder("fmu"))
        self.log = stepper.Log()
        if self.description.coSimulation is None:
            raise FMUError(f"{self.path}: the FMU has no Co-Simulation interface; the masters step Co-Simulation FMUs")
        try:  # fmpy raises a bare Exception: no binary for this platform, a library that will not load, a bad GUID
            self.fmu = FMU2Slave(guid=self.description.guid, unzipDirectory=self.directory,
                                 modelIdentifier=self.description.coSimulation.modelIdentifier,
                                 instanceName=self.name, fmiCallLogger=None)
            self.callbacks = fmi2CallbackFunctions(logger=stepper.LOGGER,
                                                   allocateMemory=defaultCallbacks.allocateMemory,
                                                   freeMemory=defaultCallbacks.freeMemory,
                                                   componentEnvironment=ctypes.addressof(self.log))
            # another tool's FMU may say why it fails only with logging on; ours always logs its
            # errors, and logging on would make it log every event of a run too
            ours = (self.description.generationTool or "").startswith("pvard-cosim")
            self.fmu.instantiate(callbacks=self.callbacks, loggingOn=not ours)
        except Exception as error:
            said = f"; its log: {self.message()}" if self.log.count else ""
            raise FMUError(f"{self.path}: cannot be instantiated on this machine ({error}){said}") from None
        self.component = self.fmu.component
        self.functions = stepper.functions_of(self.fmu)
        self.fresh = True

    def vr(self, name):
        try:
            return self.variables[name].valueReference
        except KeyError:
            raise KeyError(f"{self.name} has no variable {name!r}") from None

    def message(self, since=0):
        """The instance's log since its ``since``-th message: its last few lines, one after the
        other (an FMU often says the cause a line before its last word, as a container FMU's
        "Value reference 0 is not valid" before "fmi2DoStep failed")."""
        lines = self.log.lines(since)
        return " | ".join(lines) if lines else "no message"

    def call(self, function, *args, what=None):
        """Calls fmi2 ``function`` of this instance; a failure raises :class:`FMUError` with the
        FMU's own message."""
        count = self.log.count
        status = getattr(self.fmu.dll, function)(self.component, *args)
        if status > FMI2_WARNING:
            raise FMUError(f"{self.name}: {what or function} failed: {self.message(since=count)}")

    def start(self, parameters):
        """Reset (unless new), set the parameters, initialise at t = 0."""
        if not self.fresh:
            self.call("fmi2Reset")
        self.fresh, self.started = False, self.log.count  # what it logs in this run: from here
        self.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)
        self.call("fmi2EnterInitializationMode")
        for name, value in parameters.items():
            variable = self.variables[name]
            refs = (ctypes.c_uint * 1)(variable.valueReference)
            if variable.type == "Integer":
                self.call("fmi2SetInteger", refs, 1, (ctypes.c_int * 1)(int(round(value))), what=f"setting {name} = {value:g}")
            else:
                self.call("fmi2SetReal", refs, 1, (ctypes.c_double * 1)(value), what=f"setting {name} = {value:g}")
        self.call("fmi2ExitInitializationMode")


@lru_cache(maxsize=None)
def slave(path, key=0):
    """The process's instance of the FMU at ``path`` (``key`` tells apart several instances)."""
    return Slave(path)
