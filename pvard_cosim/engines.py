"""The engines a run goes on, by name, and the one place that loads them: the component FMUs
co-simulated, the system FMU, or the independent reference ODE. The product's modules (sweep,
orbits, advisor) name an engine and never import the reference themselves
(tests/test_architecture.py); the reference runs only where a user or the validation asks for it
by name. The names are read without loading any engine (the command line's parser offers them)."""

SWEEP = ("cosimulation", "fmu", "reference")  # component FMUs co-simulated, the system FMU, the reference ODE
ORBITS = ("fmu", "reference")                 # the system FMU's period map, the reference ODE's


def simulate(engine, system, *, parameters, output_interval, master=None, replace=None, **options):
    """One run of ``system`` from ``parameters`` on ``engine`` (one of :data:`SWEEP`), sampled at
    ``output_interval`` (the co-simulation's communication step); ``options``: stop_time, until, every."""
    if engine == "reference":
        from .reference import solve

        return solve(system, parameters=parameters, output_interval=output_interval, **options)
    if engine == "fmu":
        from .master import simulate_system_fmu

        return simulate_system_fmu(system, parameters=parameters, output_interval=output_interval, **options)
    from . import cosimulate  # the package's name for it (a test may stand in for it there)

    return cosimulate(system, master=master, step=output_interval, parameters=parameters, replace=replace, **options)


def reference_revolution(system, model, period, x, rtol, samples):
    """The reference ODE's state one ``period`` after ``x`` (and the revolution at ``samples``
    points, or None): :func:`pvard_cosim.reference.revolution`, for the reference's period map."""
    from .reference import revolution

    return revolution(system, model, period, x, rtol, samples)
