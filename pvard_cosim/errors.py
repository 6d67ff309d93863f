"""The errors and warnings the package raises on purpose: every typed error sits under
:class:`PvardError` and keeps the built-in base it always had (a caller's ``except ValueError``
still catches a :class:`~pvard_cosim.master.ssp.SSPError`); every warning under
:class:`PvardWarning`. The typed errors are defined beside the unit that raises them.

:class:`Interrupted` is not an error: it is the KeyboardInterrupt of a long run, carrying what
the run finished (under ``Exception`` it would be caught by every ``except Exception`` that keeps
a sweep going past one failed point)."""


class PvardError(Exception):
    """Base of the package's typed errors."""


class PvardWarning(UserWarning):
    """Base of the package's warnings."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during a long run: raised instead of a bare KeyboardInterrupt by runs and sweeps;
    ``result`` is the DataFrame of what was done before (rows recorded up to the interrupt, or
    finished points)."""

    def __init__(self, message, result):
        super().__init__(message)
        self.result = result

    def __str__(self):
        return self.args[0]
