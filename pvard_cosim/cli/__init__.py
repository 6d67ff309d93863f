"""The ``pvard-cosim`` command: one verb per job, mirroring the Python API. The grammar is in
:mod:`.parser`, one thin function per verb in :mod:`.verbs`, what is written and printed in
:mod:`.output`; here the one way every verb ends: 0, a user error in one line (exit 2), or a
Ctrl-C or SIGTERM that keeps what was done (exit 130 or 143)."""

import signal
import sys
import time
import warnings

from ..errors import PvardError
from .output import MADE, unmake
from .parser import build_parser


def _stopped(number, frame):
    """A Ctrl-C or SIGTERM (a scheduler's or a user's kill) stops the verb: what it has computed
    is then written and its folders removed. Another within GRACE seconds, which would cut that
    short, is ignored; a later one stops it again (the first may have been lost: raised inside a
    library's import, whose callback ignores what it raises)."""
    now = time.monotonic()
    if STOPPED and now - STOPPED[-1][1] < GRACE:
        return
    STOPPED.append((number, now))
    raise KeyboardInterrupt("terminated" if number == signal.SIGTERM else "interrupted")


def _finished(number, frame):
    """A signal after the verb's work is done (its output complete): said, not a cut-short exit."""
    print(f"pvard-cosim: {signal.Signals(number).name} after the command finished; what it wrote is complete",
          file=sys.stderr)


STOPPED = []  # (signal, when) of each that stopped the verb
GRACE = 5.0   # s after a signal in which another one is ignored


def main(argv=None, last=False):
    """Run one verb: 0 on success; a user error (bad value, file, configuration) or a run that
    failed is one line on stderr and exit code 2; Ctrl-C keeps what was done, says where, 130
    (SIGTERM: 143). ``last``: the process ends after this (the command), so a signal from here
    on is only said; otherwise (a caller in the same process) its own handlers come back."""
    MADE.clear()
    STOPPED.clear()
    # (a signal the caller ignores, as a job started in the background ignores Ctrl-C, stays ignored)
    before = {number: signal.signal(number, _stopped) for number in (signal.SIGINT, signal.SIGTERM)
              if signal.getsignal(number) is not signal.SIG_IGN}
    shown, warnings.formatwarning = warnings.formatwarning, _warning
    try:
        return _main(argv)
    finally:
        warnings.formatwarning = shown
        for number, handler in before.items():
            signal.signal(number, _finished if last else handler)


def _warning(message, category, filename, lineno, line=None):
    """A warning as a user reads it: one line, without the source line that raised it (the
    format, not the display, is replaced: a caller recording warnings still gets them)."""
    return f"pvard-cosim: warning: {message}\n"


def _main(argv):
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as parsed:  # --help, or a bad argument (one line already printed)
        return parsed.code
    except KeyboardInterrupt as stopped:  # while the verbs' modules load
        print(f"pvard-cosim: {str(stopped) or 'interrupted'} while starting; nothing was run", file=sys.stderr)
        return stop_code()
    try:
        from .verbs import VERBS

        VERBS[args.verb](args)
    except KeyboardInterrupt as stopped:
        by = "SIGTERM: " if STOPPED and STOPPED[0][0] == signal.SIGTERM else ""
        print(f"pvard-cosim {args.verb}: {by}{str(stopped) or 'interrupted'}", file=sys.stderr)
        return stop_code()
    except Exception as error:
        if STOPPED:  # the signal raised inside a library, which turned it into an error of its own
            print(f"pvard-cosim {args.verb}: {signal.Signals(STOPPED[0][0]).name}: stopped", file=sys.stderr)
            return stop_code()
        if not isinstance(error, (PvardError, ValueError, RuntimeError, OSError)):
            raise
        print(f"pvard-cosim {args.verb}: error: {error}", file=sys.stderr)
        unmake()
        return 2
    return 0


def stop_code():
    """The exit code of a command a signal stopped: 128 + its number (130 for Ctrl-C)."""
    return 128 + (STOPPED[0][0] if STOPPED else signal.SIGINT)


if __name__ == "__main__":
    sys.exit(main())
