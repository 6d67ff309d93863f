"""The ``pvard-cosim`` command's entry point. It imports nothing heavy itself, so that a Ctrl-C
while the package loads (numpy, fmpy: a large part of a short run's second) ends the command as
one during a run does: one line, exit code 130, no traceback."""

import sys


def main(argv=None):
    try:
        from .cli import main as run
    except KeyboardInterrupt:
        print("pvard-cosim: interrupted while starting; nothing was run", file=sys.stderr)
        return 130
    return run(argv)
