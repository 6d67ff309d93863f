"""The installed ``pvard-cosim`` command started in a subprocess, as a user's shell or a CI job starts it."""

import os
import signal
import subprocess
import sys


def command(folder, *argv):
    """The installed command, run from ``folder`` (not the checkout, whose package has no compiled
    loop), with Ctrl-C's default action: a job started in the background (nohup, a CI runner)
    inherits SIGINT ignored, and Python then installs no KeyboardInterrupt for it."""
    return subprocess.Popen([sys.executable, "-m", "pvard_cosim", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=folder,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def started(tmp, *argv):
    """The installed command in its own session (a signal to its group reaches its workers, as
    Ctrl-C's does), with its own temporary folder (what it unpacks, and what it leaves, is seen),
    and Ctrl-C's default action whatever the test run inherited (as :func:`command`)."""
    return subprocess.Popen([sys.executable, "-m", "pvard_cosim", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=tmp, env={**os.environ, "TMPDIR": str(tmp)}, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
