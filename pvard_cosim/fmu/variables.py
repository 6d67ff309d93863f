"""The FMU's variable table, from a causalised model: value references, causality, variability,
initial, start, unit, range. Knows nothing of drilling."""

import math
from dataclasses import dataclass

import sympy as sp

# Integrator tolerances of the Co-Simulation interface, exposed as parameters.
SOLVER_PARAMETERS = (
    ("rtol", 1e-6, 1e-14, "relative tolerance of the Co-Simulation integrator (RODAS4)"),
    ("atol", 1e-6, 1e-15, "absolute tolerance of the Co-Simulation integrator (RODAS4), times each state's nominal"),
)


# Every Real output's least and greatest value over each Co-Simulation step, kept by the runtime
# at each accepted integrator step: what a sample at the communication points misses (a bit
# force's spike at a landing lasts a fraction of a millisecond), appended after the model's
# variables so that theirs keep their value references.
EXTREMES = (("low", "least"), ("high", "greatest"))


@dataclass
class FmuVariable:
    name: str
    type: str            # "Real" | "Integer"
    causality: str       # parameter | calculatedParameter | input | output | local
    variability: str     # fixed | continuous
    initial: str = None  # exact | calculated | None (inputs)
    start: float = None
    unit: str = None
    min: float = None
    max: float = None
    min_open: bool = False
    description: str = ""
    symbol: object = None
    derivative_of: object = None  # the FmuVariable this is the derivative of
    tracks: object = None         # the output whose extreme over a step this is (EXTREMES)
    nominal: float = None
    vr: int = 0
    index: int = 0       # 1-based position in ModelVariables


def variable_table(model):
    """All variables of ``model`` (a CausalModel), in the order of modelDescription.xml."""
    flat = model.flat
    quantity = flat.quantities.__getitem__
    states = set(model.states)

    def base(symbol, causality, variability, initial, start=None):
        q = quantity(symbol)
        return FmuVariable(q.path, "Integer" if q.integer else "Real", causality, variability, initial,
                           start, q.unit, q.min, q.max, q.min_open, q.description, symbol)

    def numeric(value):
        value = sp.sympify(value)
        return float(value) if value.is_number else None

    table = []
    for symbol in model.parameters:
        table.append(base(symbol, "parameter", "fixed", "exact", numeric(quantity(symbol).start)))
    table += [FmuVariable(name, "Real", "parameter", "fixed", "exact", value, None, low, 1.0, False, text)
              for name, value, low, text in SOLVER_PARAMETERS]
    for symbol, _ in model.calculated:
        table.append(base(symbol, "calculatedParameter", "fixed", "calculated"))
    for symbol in model.inputs:
        variable = base(symbol, "input", "continuous", None, numeric(quantity(symbol).start) or 0.0)
        table.append(variable)
    for symbol in model.outputs:
        table.append(base(symbol, "output", "continuous", "calculated"))
    state_variables = {}
    for symbol in model.states:
        start = numeric(model.start[symbol])
        variable = base(symbol, "local", "continuous", "exact" if start is not None else "calculated", start)
        variable.nominal = nominal_value(model, symbol)
        state_variables[symbol] = variable
        table.append(variable)
    names = model.derived_names
    for state, derivative in zip(model.states, model.derivatives):
        q = quantity(state)
        table.append(FmuVariable(names[derivative], "Real", "local", "continuous", "calculated", None,
                                 _per_second(q.unit), description=f"derivative of {q.path}", symbol=derivative,
                                 derivative_of=state_variables[state]))
    placed = {v.symbol for v in table}
    for unknown, _ in model.assignments:
        if unknown not in placed and unknown not in states:
            table.append(base(unknown, "local", "continuous", "calculated"))

    for output in [v for v in table if v.causality == "output" and v.type == "Real"]:
        for end, word in EXTREMES:
            table.append(FmuVariable(f"{output.name}.{end}", "Real", "local", "continuous", "calculated", None,
                                     output.unit, description=f"the {word} {output.name} over the last communication "
                                     "step (at every integrator step, just past each located kink)", tracks=output))
    counters = {"Real": 0, "Integer": 0}
    for index, variable in enumerate(table, 1):
        variable.index = index
        variable.vr = counters[variable.type]
        counters[variable.type] += 1
    return table


def default_values(model, overrides=None):
    """Parameters (at their defaults, or ``overrides``: symbol -> value) and the explicit
    calculated parameters that follow from them; implicit ones are left out."""
    values = constants(model)
    values.update({s: sp.sympify(model.flat.quantities[s].start) for s in model.parameters})
    values.update({s: sp.sympify(v) for s, v in (overrides or {}).items()})
    for symbol, expression in model.calculated:
        if not isinstance(expression, tuple):
            values[symbol] = expression.xreplace(values)
    return values


def constants(model):
    """symbol -> value of the model's named constants."""
    return {s: sp.Float(q.start) for s, q in model.flat.quantities.items() if model.flat.kinds[s] == "constant"}


def nominal_value(model, state):
    """The state's declared nominal magnitude, evaluated at the default parameters."""
    declared = model.flat.quantities[state].nominal
    value = sp.sympify(declared).xreplace(default_values(model))
    if not value.is_number or not float(value) > 0:
        raise ValueError(f"nominal of {model.name_of(state)} = {declared} does not evaluate to a positive number")
    return float(value)


def _per_second(unit):
    return {"m": "m/s", "m/s": "m/s2", "N": "N/s"}.get(unit, None if unit in (None, "1") else f"{unit}/s")


def c_bound(value, default):
    return default if value is None or math.isinf(value) else repr(float(value))
