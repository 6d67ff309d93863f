"""Tests of every FMU's C (fmu/ codegen and runtime) by random FMI call sequences, bad values and states."""

# Random FMI call sequences against every FMU, built from the current sources: calls in any
# order, invalid value references, bad values (NaN, +-inf, +-1e308, 0, negative, huge integers),
# corrupted serialized FMU states and odd step sizes, Co-Simulation and Model Exchange.
#
# Each FMU runs in a subprocess with a timeout: a crash shows as a negative return code, a hang
# as the timeout. No call may return fmi2OK or fmi2Warning with a value that is not finite, and
# no corrupted FMU state may be accepted. Deterministic: fixed seeds, a fixed number of calls.

import json
import math
import multiprocessing
import os
import random
import subprocess
import sys
from collections import Counter, deque
from concurrent.futures import ProcessPoolExecutor
from ctypes import byref, c_double

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Model, FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                       fmi2Discard, fmi2Error, fmi2FMUstate)
from fmpy.logging import addLoggerProxy

if __name__ == "__main__":  # the driver subprocess needs fmpy only
    ALL = {}
else:
    from pvard_cosim.fmu.build import build
    from pvard_cosim.models.fmus import ALL
    from fmu_helpers import SANITIZE, libasan

pytestmark = pytest.mark.slow  # the whole file

SEEDS = range(16)
ACTIONS = 250  # per seed and interface type; a few FMI calls each
TIMEOUT = 60  # s per FMU

BAD_REALS = [math.nan, math.inf, -math.inf, 1e308, -1e308, 0.0, -1.0, 5e-324, 1e10]
BAD_INTEGERS = [0, -1, 2**31 - 1, -2**31, 1000]
STEP_SIZES = [1e-3, 1e-3, 1e-2, 1e-5, 0.5, 5e-324, 0.0, -1e-3, math.nan, math.inf, 1e308]
CATEGORIES = ["logEvents", "logStatusError", "logStatistics", "logAll", "logNothing"]
SERIALIZED = []  # states of earlier runs in this process, either interface type


class Fuzzer:
    """One FMU instance driven by random calls; ``violations`` collects what must not happen."""

    def __init__(self, path, kind, seed):
        self.md = read_model_description(path)
        self.kind, self.seed, self.rng = kind, seed, random.Random(f"{seed}-{kind}")
        cls = FMU2Slave if kind == "cs" else FMU2Model
        self.fmu = cls(guid=self.md.guid, unzipDirectory=extract(path), modelIdentifier=self.md.coSimulation.modelIdentifier,
                       instanceName="fuzz")
        self.log = deque(maxlen=2)  # the last messages, for the report of a violation
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger = fmi2CallbackLoggerTYPE(lambda *args: self.log.append(args[-1].decode()))
        self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks.freeMemory = defaultCallbacks.freeMemory
        addLoggerProxy(byref(self.callbacks))
        variables = self.md.modelVariables
        self.reals = [v.valueReference for v in variables if v.type == "Real"]
        self.integers = [v.valueReference for v in variables if v.type == "Integer"]
        settable = [v for v in variables if v.causality in ("parameter", "input")]
        self.settable = {kind: [v.valueReference for v in settable if v.type == kind] for kind in ("Real", "Integer")}
        self.start = {(v.type, v.valueReference): float(v.start) for v in variables if v.start is not None}
        self.inputs = [v.valueReference for v in variables if v.causality == "input"]
        self.outputs = [v.valueReference for v in variables if v.causality == "output"]
        self.states = [d.variable.derivative.valueReference for d in self.md.derivatives]
        self.derivatives = [d.variable.valueReference for d in self.md.derivatives]
        self.nz = self.md.numberOfEventIndicators
        self.component, self.fmu_states, self.time = None, [], 0.0
        self.violations, self.ok, self.refused, self.calls = [], Counter(), False, 0

    def call(self, name, thunk):
        """One FMI call: True on fmi2OK/fmi2Warning, whose returned values must be finite."""
        self.refused, self.calls = False, self.calls + 1
        try:
            values = thunk()
        except FMICallException as error:
            if error.status not in (fmi2Discard, fmi2Error):
                self.violation(f"{name} returned status {error.status}")
            self.refused = True
            return False
        self.ok[name] += 1
        if isinstance(values, (list, tuple)) and any(not math.isfinite(v) for v in values):
            self.violation(f"{name} returned fmi2OK with {list(values)}")
        return True

    def violation(self, text):
        self.violations.append(f"{self.kind} seed {self.seed}: {text}; last log: {list(self.log)}")

    # -- values -------------------------------------------------------------------------------

    def vrs(self, pool, invalid_from, invalid=0.15):
        """One to three of pool, sometimes with an unknown value reference."""
        chosen = self.rng.sample(pool, min(len(pool), self.rng.randint(1, 3))) if pool else []
        if not chosen or self.rng.random() < invalid:
            chosen.append(self.rng.choice([invalid_from, invalid_from + 7, 2**32 - 1]))
        return chosen

    def real(self, vr=None, bad=0.3):
        if self.rng.random() < bad:
            return self.rng.choice(BAD_REALS)
        start = self.start.get(("Real", vr), 0.0)
        return start * self.rng.uniform(0.5, 2.0) if start else self.rng.uniform(-1.0, 1.0)

    def integer(self, vr, bad=0.3):
        if self.rng.random() < bad:
            return self.rng.choice(BAD_INTEGERS)
        return int(self.start.get(("Integer", vr), 1)) + self.rng.choice([-1, 0, 0, 1])

    def array(self, n, values=()):
        """A C array of n values and a spare one: a call with the count n + 1 stays inside."""
        return (c_double * (n + 1))(*values)

    def count(self, n):
        return n if self.rng.random() < 0.9 else self.rng.choice([0, n + 1, max(n - 1, 0)])

    # -- common actions -----------------------------------------------------------------------

    def instantiate(self):
        self.free_instance()
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=self.rng.random() < 0.1)
        self.component, self.time = self.fmu.component, 0.0

    def free_instance(self):
        if self.component is None:
            return
        for state in self.fmu_states:
            self.call("fmi2FreeFMUstate", lambda: self.fmu.freeFMUstate(state))
        self.fmu.fmi2FreeInstance(self.component)  # not fmpy's freeInstance: it unloads the library
        self.component, self.fmu_states = None, []

    def setup_experiment(self, good=False):
        choice = self.rng.choice
        tolerance = None if good else choice([None, None, 1e-6, math.nan, -1.0, 0.0, math.inf])
        start = 0.0 if good else choice([0.0, 0.0, 1.0, -5.0, math.nan, math.inf, -1e308])
        stop = None if good else choice([None, None, start + 10.0, start - 1.0, math.nan, math.inf])
        if self.call("fmi2SetupExperiment", lambda: self.fmu.setupExperiment(tolerance, start, stop)):
            self.time = start

    def enter_initialization_mode(self):
        self.call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)

    def exit_initialization_mode(self):
        self.call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def restart(self):
        """Reset, setupExperiment, a few parameters, initialization and, in Model Exchange,
        continuous-time mode: from any state (the error state too) to the later ones."""
        self.reset()
        self.setup_experiment(good=self.rng.random() < 0.8)
        for _ in range(self.rng.randint(0, 2)):
            self.set_real(bad=0.1) if self.rng.random() < 0.7 else self.set_integer(bad=0.1)
        self.enter_initialization_mode()
        self.exit_initialization_mode()
        if self.kind == "me" and self.rng.random() < 0.7:
            self.new_discrete_states()
            self.enter_continuous_time_mode()

    def terminate(self):
        self.call("fmi2Terminate", self.fmu.terminate)

    def reset(self):
        if self.call("fmi2Reset", self.fmu.reset):
            self.time = 0.0

    def set_debug_logging(self):
        categories = self.rng.sample(CATEGORIES, self.rng.randint(0, 2))
        self.call("fmi2SetDebugLogging", lambda: self.fmu.setDebugLogging(self.rng.random() < 0.5, categories))

    def set_real(self, bad=0.3):
        pool = self.settable["Real"] if self.rng.random() > bad else self.reals
        vr = self.vrs(pool, len(self.reals), bad / 2)
        self.call("fmi2SetReal", lambda: self.fmu.setReal(vr, [self.real(r, bad) for r in vr]))

    def get_real(self):
        vr = self.reals if self.rng.random() < 0.3 else self.vrs(self.reals, len(self.reals))
        self.call("fmi2GetReal", lambda: self.fmu.getReal(vr))

    def set_integer(self, bad=0.3):
        pool = self.settable["Integer"] if self.rng.random() > bad else self.integers
        vr = self.vrs(pool, len(self.integers), bad / 2)
        self.call("fmi2SetInteger", lambda: self.fmu.setInteger(vr, [self.integer(r, bad) for r in vr]))

    def get_integer(self):
        vr = self.vrs(self.integers, len(self.integers))
        self.call("fmi2GetInteger", lambda: self.fmu.getInteger(vr))

    def get_fmu_state(self):
        state = fmi2FMUstate()
        if self.call("fmi2GetFMUstate", lambda: self.fmu.fmi2GetFMUstate(self.component, byref(state))):
            self.fmu_states.append(state)

    def set_fmu_state(self):
        if self.fmu_states:
            state = self.rng.choice(self.fmu_states)
            self.call("fmi2SetFMUstate", lambda: self.fmu.setFMUstate(state))

    def free_fmu_state(self):
        if self.fmu_states:
            state = self.fmu_states.pop(self.rng.randrange(len(self.fmu_states)))
            self.call("fmi2FreeFMUstate", lambda: self.fmu.freeFMUstate(state))

    def serialize(self):
        if self.fmu_states:
            state = self.rng.choice(self.fmu_states)
            self.call("fmi2SerializeFMUstate", lambda: SERIALIZED.append(self.fmu.serializeFMUstate(state)))
            del SERIALIZED[:-20]

    def deserialize(self):
        """A stored state, intact or corrupted; a corrupted one must be refused."""
        if not SERIALIZED:
            return
        data, corrupted = bytearray(self.rng.choice(SERIALIZED)), self.rng.random() < 0.6
        if corrupted:
            how = self.rng.choice(["bytes", "bytes", "truncate", "extend"])
            if how == "bytes":  # 1 to 40 bytes anywhere, each changed
                for i in self.rng.sample(range(len(data)), self.rng.randint(1, 40)):
                    data[i] ^= self.rng.randint(1, 255)
            elif how == "truncate":
                data = data[:self.rng.randrange(len(data))]
            else:
                data += bytes(self.rng.randint(1, 16))
        reused = self.rng.choice(self.fmu_states) if self.fmu_states and self.rng.random() < 0.3 else None
        states = []
        if self.call("fmi2DeSerializeFMUstate", lambda: states.append(self.fmu.deSerializeFMUstate(bytes(data), reused))):
            if corrupted:
                self.violation("a corrupted FMU state was accepted")
            if reused is None:
                self.fmu_states += states
            if self.rng.random() < 0.5:
                self.call("fmi2SetFMUstate", lambda: self.fmu.setFMUstate(states[0]))

    def directional_derivative(self):
        unknowns = self.vrs(self.derivatives + self.outputs, len(self.reals))
        knowns = self.vrs(self.states + self.inputs, len(self.reals))
        seeds = [self.real() if self.rng.random() < 0.3 else 1.0 for _ in knowns]
        self.call("fmi2GetDirectionalDerivative", lambda: self.fmu.getDirectionalDerivative(unknowns, knowns, seeds))

    # -- Co-Simulation ------------------------------------------------------------------------

    def do_step(self):
        t = self.time if self.rng.random() < 0.85 else self.rng.choice([math.nan, self.time + 1.0, -math.inf])
        h = self.rng.choice(STEP_SIZES)
        if self.call("fmi2DoStep", lambda: self.fmu.doStep(t, h)):
            self.time = t + h

    def simulate(self):
        """A few ordinary communication steps, as a master makes them."""
        for _ in range(self.rng.randint(1, 20)):
            if self.inputs and self.rng.random() < 0.3:
                self.call("fmi2SetReal", lambda: self.fmu.setReal(self.inputs[:1], [self.real(self.inputs[0], 0.05)]))
            t = self.time
            if not self.call("fmi2DoStep", lambda: self.fmu.doStep(t, 1e-3)):
                return
            self.time = t + 1e-3
            self.call("fmi2GetReal", lambda: self.fmu.getReal(self.outputs))

    def set_input_derivatives(self):
        vr = self.vrs(self.inputs, len(self.reals))
        order = [self.rng.choice([1, 1, 1, 2, 0]) for _ in vr]
        self.call("fmi2SetRealInputDerivatives", lambda: self.fmu.setRealInputDerivatives(vr, order, [self.real() for _ in vr]))

    def get_output_derivatives(self):
        vr = self.vrs(self.outputs, len(self.reals))
        order = [self.rng.choice([1, 1, 1, 2]) for _ in vr]
        self.call("fmi2GetRealOutputDerivatives", lambda: self.fmu.getRealOutputDerivatives(vr, order))

    def get_status(self):
        kind = self.rng.choice([0, 1, 2, 3, 99])
        self.call("fmi2GetRealStatus", lambda: [self.fmu.getRealStatus(kind)])
        self.call("fmi2GetBooleanStatus", lambda: self.fmu.getBooleanStatus(kind))
        self.call("fmi2GetStatus", lambda: self.fmu.getStatus(kind))

    # -- Model Exchange -----------------------------------------------------------------------

    def set_time(self):
        t = self.time + 1e-3 if self.rng.random() < 0.7 else self.rng.choice([math.nan, math.inf, -1.0, 1e308])
        if self.call("fmi2SetTime", lambda: self.fmu.setTime(t)):
            self.time = t

    def enter_event_mode(self):
        self.call("fmi2EnterEventMode", self.fmu.enterEventMode)

    def new_discrete_states(self):
        self.call("fmi2NewDiscreteStates", lambda: [self.fmu.newDiscreteStates()[-1]])

    def enter_continuous_time_mode(self):
        self.call("fmi2EnterContinuousTimeMode", self.fmu.enterContinuousTimeMode)

    def completed_integrator_step(self):
        self.call("fmi2CompletedIntegratorStep", self.fmu.completedIntegratorStep)

    def set_continuous_states(self):
        nx = len(self.states)
        x = self.array(nx, [self.real(vr) if self.rng.random() < 0.2 else self.start.get(("Real", vr), 0.0)
                            for vr in self.states])
        self.call("fmi2SetContinuousStates", lambda: self.fmu.setContinuousStates(x, self.count(nx)))

    def me_getter(self, name, n, count=None):
        """Calls e.g. fmu.getDerivatives(array, count); the values, or None when refused."""
        values, count = self.array(n), self.count(n) if count is None else count

        def get():
            getattr(self.fmu, name)(values, count)
            return list(values)[:count]
        return values if self.call(f"fmi2{name[0].upper()}{name[1:]}", get) else None

    def get_continuous_states(self):
        self.me_getter("getContinuousStates", len(self.states))

    def get_derivatives(self):
        self.me_getter("getDerivatives", len(self.states))

    def get_event_indicators(self):
        self.me_getter("getEventIndicators", self.nz)

    def get_nominals(self):
        self.me_getter("getNominalsOfContinuousStates", len(self.states))

    def euler_steps(self):
        """A few explicit Euler steps, with the calls an importer's integrator makes."""
        nx, h = len(self.states), self.rng.choice([1e-7, 1e-6, 1e-4])
        for _ in range(self.rng.randint(1, 20)):
            x = self.me_getter("getContinuousStates", nx, nx)
            dx = self.me_getter("getDerivatives", nx, nx) if x is not None else None
            if dx is None:
                return
            self.set_time_to(self.time + h)
            new = self.array(nx, [x[k] + h * dx[k] for k in range(nx)])
            self.call("fmi2SetContinuousStates", lambda: self.fmu.setContinuousStates(new, nx))
            self.me_getter("getEventIndicators", self.nz, self.nz)
            self.completed_integrator_step()

    def set_time_to(self, t):
        if self.call("fmi2SetTime", lambda: self.fmu.setTime(t)):
            self.time = t

    COMMON = [instantiate, free_instance, setup_experiment, enter_initialization_mode, exit_initialization_mode,
              restart, restart, terminate, reset, set_debug_logging, set_real, set_real, get_real, get_real,
              set_integer, get_integer, get_fmu_state, set_fmu_state, free_fmu_state, serialize, deserialize,
              deserialize, directional_derivative]
    CS = [do_step, do_step, do_step, simulate, simulate, simulate, set_input_derivatives, get_output_derivatives,
          get_output_derivatives, get_status]
    ME = [set_time, enter_event_mode, new_discrete_states, enter_continuous_time_mode, completed_integrator_step,
          set_continuous_states, get_continuous_states, get_derivatives, get_derivatives, get_event_indicators,
          get_event_indicators, get_nominals, euler_steps, euler_steps, euler_steps]

    def run(self, actions):
        """``actions`` random actions; after a refused call, half the time a restart."""
        choices = self.COMMON + (self.CS if self.kind == "cs" else self.ME)
        for _ in range(actions):
            if self.component is None:
                self.instantiate()
            elif self.refused and self.rng.random() < 0.5:
                self.restart()
            else:
                self.rng.choice(choices)(self)
        self.free_instance()


def fuzz(path, seeds, actions):
    """Every seed in both interface types; a JSON summary on stdout."""
    violations, ok, calls = [], Counter(), 0
    for seed in seeds:
        for kind in ("cs", "me"):
            fuzzer = Fuzzer(path, kind, seed)
            fuzzer.run(actions)
            violations += fuzzer.violations
            calls += fuzzer.calls
            ok.update({f"{kind} {name}": n for name, n in fuzzer.ok.items()})
    print(json.dumps({"violations": violations, "ok": ok, "calls": calls}))


def build_one(name, out):
    return str(build(ALL[name], out, cross=False))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Every FMU built from the current sources (not the committed fmus/), in parallel."""
    out = tmp_path_factory.mktemp("fuzz")
    with ProcessPoolExecutor(mp_context=multiprocessing.get_context("fork")) as pool:
        return dict(zip(ALL, pool.map(build_one, ALL, [out] * len(ALL))))


def run_fuzz(path, env=None):
    """The driver in a subprocess: (its JSON summary, its stderr)."""
    done = subprocess.run([sys.executable, __file__, str(path), str(ACTIONS), *map(str, SEEDS)],
                          capture_output=True, text=True, timeout=TIMEOUT, env=env)
    assert done.returncode == 0, f"return code {done.returncode}\n{done.stderr[-3000:]}"
    return json.loads(done.stdout.splitlines()[-1]), done.stderr


@pytest.mark.parametrize("name", list(ALL))
def test_random_call_sequences_neither_crash_nor_hang_nor_return_non_finite_values(built, name):
    result, _ = run_fuzz(built[name])
    assert result["violations"] == []
    ok = Counter(result["ok"])
    # The sequences get past initialization: steps, states and derivatives are reached.
    assert ok["cs fmi2DoStep"] > 0 and ok["cs fmi2GetReal"] > 0 and ok["cs fmi2DeSerializeFMUstate"] > 0
    assert ok["me fmi2GetDerivatives"] > 0 and ok["me fmi2SetContinuousStates"] > 0


# The runtime is the same C in every FMU: one system under the sanitizers is enough.
def test_random_call_sequences_are_sanitizer_clean(tmp_path):
    if libasan() is None:
        pytest.skip("gcc's libasan is not installed")
    path = build(ALL["CompliantSDS"], tmp_path, cross=False, extra_cflags=SANITIZE)
    env = {**os.environ, "LD_PRELOAD": libasan(), "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0",
           "UBSAN_OPTIONS": "print_stacktrace=1"}
    result, report = run_fuzz(path, env)
    assert "AddressSanitizer" not in report and "runtime error" not in report, report[-3000:]
    assert result["violations"] == []


if __name__ == "__main__":
    fuzz(sys.argv[1], [int(s) for s in sys.argv[3:]], int(sys.argv[2]))
