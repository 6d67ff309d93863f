"""pvard-cosim: p-VARD drill-string models as acausal Python blocks, exported as FMI 2.0 FMUs."""

__version__ = "0.1.0"


def cosimulate(system, **options):
    """See :func:`pvard_cosim.master.cosimulate` (imported lazily: it loads fmpy)."""
    from .master import cosimulate as run

    return run(system, **options)
