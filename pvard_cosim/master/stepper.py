"""The compiled stepping loop (``stepper.c``) through ctypes: its structures and functions."""

import ctypes
import os
import sys
from pathlib import Path

from fmpy.fmi2 import fmi2CallbackLoggerTYPE

KINDS = {"jacobi": 0, "gauss-seidel": 1, "ijcsa": 2}
DONE, FULL, FMI_ERROR, DIVERGED, NO_CONVERGENCE, BAD_CALL = 0, 1, -1, -2, -3, -4
FUNCTIONS = ("fmi2DoStep", "fmi2GetReal", "fmi2SetReal", "fmi2SetRealInputDerivatives",
             "fmi2GetRealOutputDerivatives", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate")
COUNTERS = ("steps", "rejected", "passes", "jacobians")
ENERGIES = ("residual", "carried", "exchanged")  # recorded per bond, cumulative [J] (stepper.c)


class Log(ctypes.Structure):
    """One FMU instance's last ``LINES`` log messages (the instance's componentEnvironment):
    message k is in ``message[k % LINES]``, ``count`` of them so far."""

    LINES = 4
    _fields_ = [("message", (ctypes.c_char * 512) * LINES), ("count", ctypes.c_ulong)]

    def lines(self, since=0):
        """The messages logged since the ``since``-th (at most the last LINES), oldest first."""
        first = max(since, self.count - self.LINES)
        return [self.message[k % self.LINES].value.decode(errors="replace") for k in range(first, self.count)]


class Functions(ctypes.Structure):
    _fields_ = [(name, ctypes.c_void_p) for name in FUNCTIONS]


def _load():
    """The library built with the package; PVARD_STEPPER names another build of stepper.c (the
    sanitizer tests run one compiled with AddressSanitizer)."""
    suffix = {"win32": ".dll", "darwin": ".dylib"}.get(sys.platform, ".so")
    path = Path(os.environ.get("PVARD_STEPPER") or Path(__file__).with_name("_stepper" + suffix))
    if not path.exists():
        raise ImportError(f"{path.name}, the compiled stepping loop, is missing: install the package with "
                          "`pip install .` (it needs a C compiler)")
    lib = ctypes.CDLL(str(path))
    size, double, pointer = ctypes.c_size_t, ctypes.c_double, ctypes.c_void_p
    doubles, sizes, uints = (ctypes.POINTER(t) for t in (double, size, ctypes.c_uint))
    signatures = {
        "stepper_new": (pointer, [size, size, size, size, size]),
        "stepper_free": (None, [pointer]),
        "stepper_set_unit": (ctypes.c_int, [pointer, size, pointer, ctypes.POINTER(Functions), size, uints, size, uints,
                                            size, uints, ctypes.c_int, ctypes.c_int]),
        "stepper_set_link": (None, [pointer, size, size, double, double, ctypes.c_int]),
        "stepper_set_bond": (None, [pointer, size, size, size, ctypes.c_int]),
        "stepper_configure": (ctypes.c_int, [pointer, ctypes.c_int, double, ctypes.c_ulong, double, ctypes.c_int, sizes]),
        "stepper_start": (ctypes.c_int, [pointer]),
        "stepper_record_start": (None, [pointer, doubles, doubles]),
        "stepper_run": (ctypes.c_int, [pointer, double, double, size, doubles, doubles, sizes]),
        "stepper_message": (ctypes.c_char_p, [pointer]),
        "stepper_failure": (None, [pointer, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_long), doubles,
                                   doubles]),
        "stepper_counters": (None, [pointer, ctypes.POINTER(ctypes.c_ulong)]),
        "stepper_time": (double, [pointer]),
        "stepper_profile": (double, [pointer, ctypes.c_int]),
        "stepper_step": (double, [pointer]),
    }
    for name, (restype, argtypes) in signatures.items():
        function = getattr(lib, name)
        function.restype, function.argtypes = restype, argtypes
    return lib


LIBRARY = _load()
# The FMUs' logger: a C function, so that variadic messages are formatted where they are made.
LOGGER = fmi2CallbackLoggerTYPE(ctypes.cast(LIBRARY.stepper_logger, ctypes.c_void_p).value)


def functions_of(fmu):
    """The fmi2 functions of a loaded fmpy FMU, as the loop calls them (no Python in between)."""
    return Functions(*[ctypes.cast(getattr(fmu.dll, name), ctypes.c_void_p).value for name in FUNCTIONS])
