"""The ``pvard-cosim`` command: one verb per job, mirroring the Python API. The grammar is in
:mod:`.parser`, one thin function per verb in :mod:`.verbs`, what is written and printed in
:mod:`.output`; here the one way every verb ends: 0, a user error in one line (exit 2), or a
Ctrl-C that keeps what was done (exit 130)."""

import signal
import sys
import warnings

from ..errors import PvardError
from .output import MADE, unmake
from .parser import build_parser


def _stopped(number, frame):
    """The first Ctrl-C or SIGTERM (a scheduler's or a user's kill) stops the verb: what it has
    computed is then written and its folders removed, and a second one, which would cut that
    short (a CSV of a header and no rows), is ignored until the command ends (kill -9 still works)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise KeyboardInterrupt("terminated" if number == signal.SIGTERM else "interrupted")


def main(argv=None):
    """Run one verb: 0 on success; a user error (bad value, file, configuration) or a run that
    failed is one line on stderr and exit code 2; Ctrl-C keeps what was done, says where, 130."""
    MADE.clear()
    # (a signal the caller ignores, as a job started in the background ignores Ctrl-C, stays ignored)
    before = {number: signal.signal(number, _stopped) for number in (signal.SIGINT, signal.SIGTERM)
              if signal.getsignal(number) is not signal.SIG_IGN}
    shown, warnings.formatwarning = warnings.formatwarning, _warning
    try:
        return _main(argv)
    finally:  # a caller in the same process (a test) gets its own handlers back
        warnings.formatwarning = shown
        for number, handler in before.items():
            signal.signal(number, handler)


def _warning(message, category, filename, lineno, line=None):
    """A warning as a user reads it: one line, without the source line that raised it (the
    format, not the display, is replaced: a caller recording warnings still gets them)."""
    return f"pvard-cosim: warning: {message}\n"


def _main(argv):
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as parsed:  # --help, or a bad argument (one line already printed)
        return parsed.code
    except KeyboardInterrupt:  # while the verbs' modules load
        print("pvard-cosim: interrupted while starting; nothing was run", file=sys.stderr)
        return 130
    try:
        from .verbs import VERBS

        VERBS[args.verb](args)
    except (PvardError, ValueError, RuntimeError, OSError) as error:
        print(f"pvard-cosim {args.verb}: error: {error}", file=sys.stderr)
        unmake()
        return 2
    except KeyboardInterrupt as stopped:
        print(f"pvard-cosim {args.verb}: {str(stopped) or 'interrupted'}", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
