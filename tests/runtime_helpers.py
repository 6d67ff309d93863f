"""The hand-written fixture model (tests/runtime/fixture) built with the FMI 2.0 runtime
(pvard_cosim/fmu/runtime), and low-level fmpy instances of it whose log messages are kept.

The fixture: m1 = 10 kg at height x1 on a unilateral contact spring kc = n*k1 = 1e5 N/m (force
only while x1 < 0: a kink, event indicator x1), carrying m2 = 0.1 kg through k2 = 1e8 N/m and
d2 = 1e5 N.s/m (eigenvalues about -1e6 and -1e3 1/s), gravity g, an input force F on m1.
It starts at rest at h0 = 0.1 m and bounces: three contact phases in one second.
The fixture FMU itself is the session fixture ``fmu`` of conftest.py.
"""

import subprocess
from ctypes import c_double
from pathlib import Path

import numpy as np
import pytest
from fmpy import calloc, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2Error,
)

ROOT = Path(__file__).resolve().parents[1]
RUNTIME = ROOT / "pvard_cosim" / "fmu" / "runtime"
TESTS = ROOT / "tests" / "runtime"
FIXTURE = TESTS / "fixture"
MODEL_ID = "runtime_fixture"
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-fPIC", "-shared",
          "-fvisibility=hidden"]

# Start values of the fixture (model.c, modelDescription.xml)
M1, M2, K1, K2, D2, G, H0 = 10.0, 0.1, 1e5, 1e8, 1e5, 9.81, 0.1
RTOL = 1e-6  # the fixture's Co-Simulation tolerance
KC = K1  # n = 1 contact spring

STOP = 1.0   # s: three contact phases
DT = 1e-3    # s: communication step, 1000 times the stiff time constant 1/1e6 s
F_CONST = 20.0            # N: constant input of the CS / ME / reference comparison
F_RAMP = (20.0, 50.0)     # N, N/s: ramp input F = 20 + 50 t of the input-derivative test

# Global position error allowed against the reference: the local tolerance at the scale of
# the motion, rtol*h0. The contact force error follows as kc times it.
TOL_POSITION = RTOL * H0
TOL_FORCE = KC * TOL_POSITION
# fmpy gives CVODE atol = rtol*nominal = rtol (in m, m/s) and BDF's global error grows
# through the contact phases: rtol = 1e-9 misses TOL_POSITION, 1e-11 meets it 25x over.
ME_RTOL = 1e-11

VR = {name: i for i, name in enumerate(
    ["m1", "m2", "k1", "k2", "d2", "g", "h0", "rtol", "atol", "kc", "F", "x1", "v1", "x2", "v2",
     "der(x1)", "der(v1)", "der(x2)", "der(v2)", "position", "force", "Fs", "acceleration", "force.low", "force.high"])}
STATES = [VR[n] for n in ("x1", "v1", "x2", "v2")]
DERIVATIVES = [VR[n] for n in ("der(x1)", "der(v1)", "der(x2)", "der(v2)")]
OUTPUTS = [VR[n] for n in ("position", "force", "acceleration")]


def run(args, **kwargs):
    result = subprocess.run([str(a) for a in args], capture_output=True, text=True, **kwargs)
    assert result.returncode == 0, f"{' '.join(map(str, args))}\n{result.stdout}\n{result.stderr}"
    return result


def build_binary(model_dir, target):
    target.parent.mkdir(parents=True, exist_ok=True)
    run(["gcc", *CFLAGS, f"-I{RUNTIME}", f"-I{model_dir}", model_dir / "model.c",
         RUNTIME / "fmi2.c", RUNTIME / "rosenbrock.c", "-o", target, "-lm"])
    return target


class Log:
    """Collects the FMU's log messages as (status, category, message)."""

    def __init__(self):
        self.messages = []

    def __call__(self, env, name, status, category, message):
        self.messages.append((status, category.decode(), message.decode()))

    def errors(self):
        return [m for s, c, m in self.messages if s == fmi2Error and c == "logStatusError"]

    def category(self, name):
        return [m for s, c, m in self.messages if c == name]


def callbacks_for(log):
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


def instantiate(fmu, kind="cs", logging_on=False):
    """A low-level fmpy instance whose log messages land in instance.log."""
    log = Log()
    callbacks = callbacks_for(log)
    cls = FMU2Slave if kind == "cs" else FMU2Model
    guid = read_model_description(fmu[0]).guid
    instance = cls(guid=guid, unzipDirectory=str(fmu[1]), modelIdentifier=MODEL_ID,
                   instanceName=kind)
    instance.instantiate(callbacks=callbacks, loggingOn=logging_on)
    instance.log = log
    return instance


def initialized(fmu, kind="cs", logging_on=False, start=None):
    instance = instantiate(fmu, kind, logging_on)
    instance.setupExperiment(startTime=0.0)
    for name, value in (start or {}).items():
        instance.setReal([VR[name]], [value])
    instance.enterInitializationMode()
    instance.exitInitializationMode()
    return instance


def fails(call, *args):
    """Calls an FMI function that must return fmi2Error."""
    with pytest.raises(FMICallException) as error:
        call(*args)
    assert error.value.status == fmi2Error


def co_simulate(instance, t0, n):
    """n communication steps from t0; all Real values after each step."""
    values = []
    for k in range(n):
        instance.doStep(t0 + k * DT, DT)
        values.append(instance.getReal(list(range(len(VR)))))
    return np.array(values)


def set_states(me, x):
    me.setContinuousStates((c_double * 4)(*x), 4)
