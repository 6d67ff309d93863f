"""The engines a sweep and a frequency response run on, by name: what the command line's parser
offers, read without loading the engines themselves (a verb imports only what it runs)."""

SWEEP = ("cosimulation", "fmu", "reference")  # component FMUs co-simulated, the system FMU, the reference ODE
ORBITS = ("fmu", "reference")                 # the system FMU's period map, the reference ODE's
