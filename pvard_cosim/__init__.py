"""pvard-cosim: p-VARD drill-string models as acausal Python blocks, exported as FMI 2.0 FMUs."""

__version__ = "0.1.0"
