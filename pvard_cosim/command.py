"""The ``pvard-cosim`` command's entry point. It imports nothing heavy itself, so that a Ctrl-C
or a SIGTERM while the package loads (numpy, fmpy: a large part of a short run's second) ends the
command as one during a run does: one line, exit code 130 (143 for SIGTERM), no traceback; and
one after the verb finished says so instead of cutting the interpreter's exit short."""

import os
import signal
import sys


def _terminated(number, frame):
    raise KeyboardInterrupt("terminated")


def main(argv=None):
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:  # as Ctrl-C already is: a KeyboardInterrupt
        signal.signal(signal.SIGTERM, _terminated)
    try:
        from .cli import main as run, stop_code
    except KeyboardInterrupt as stopped:
        print(f"pvard-cosim: {stopped or 'interrupted'} while starting; nothing was run", file=sys.stderr)
        sys.stderr.flush()
        # a KeyboardInterrupt that passed through a module's import by PyRun_* leaves CPython's
        # "unhandled" flag set, caught or not, and the interpreter then exits by SIGINT (rc -2,
        # once in 30 starts): nothing ran, nothing is left to close
        os._exit(143 if str(stopped) == "terminated" else 130)
    try:
        return run(argv, last=True)
    except KeyboardInterrupt:  # in the instant between the verb's end and its handlers' removal
        print("pvard-cosim: stopped as it finished; what it wrote is complete", file=sys.stderr)
        return stop_code()
