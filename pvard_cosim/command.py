"""The ``pvard-cosim`` command's entry point. It imports nothing heavy itself, so that a Ctrl-C
or a SIGTERM while the package loads (numpy, fmpy: a large part of a short run's second) ends the
command as one during a run does: one line, exit code 130 (143 for SIGTERM), no traceback; and
one after the verb finished does not cut the interpreter's exit short."""

import atexit
import os
import signal
import sys

RECEIVED = []  # the signals that came while the package loaded


def _received(number, frame):
    RECEIVED.append(number)
    raise KeyboardInterrupt("terminated" if number == signal.SIGTERM else "interrupted")


def main(argv=None):
    for number in (signal.SIGINT, signal.SIGTERM):  # (one the caller ignores stays ignored)
        if signal.getsignal(number) is not signal.SIG_IGN:
            signal.signal(number, _received)
    try:
        from .cli import STOPPED, main as run, stop_code
    except BaseException:
        if not RECEIVED:
            raise
        # the signal, or what a library's import made of it (an ImportError, a RuntimeError)
        print(f"pvard-cosim: {'terminated' if RECEIVED[0] == signal.SIGTERM else 'interrupted'} while starting; "
              "nothing was run", file=sys.stderr)
        _exit(128 + RECEIVED[0])
    try:
        code = run(argv, last=True)
    except KeyboardInterrupt:  # in the instant between the verb's end and its handlers' removal
        print("pvard-cosim: stopped as it finished; what it wrote is complete", file=sys.stderr)
        code = stop_code()
    finally:  # the interpreter's exit puts back the default handlers (and a signal then kills it), not SIG_IGN
        for number in (signal.SIGINT, signal.SIGTERM):
            signal.signal(number, signal.SIG_IGN)
    if STOPPED:
        _exit(code)
    return code


def _exit(code):
    """End with ``code`` after a signal. A KeyboardInterrupt that passed through a module's import
    by PyRun_* leaves CPython's "unhandled" flag set, caught or not, and the interpreter then
    exits by SIGINT instead (rc -2, in 1 of 10 signals while the command starts): so the exit
    functions (the removal of what was unpacked) run here, and the process ends with its code."""
    atexit._run_exitfuncs()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
