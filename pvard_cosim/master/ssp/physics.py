"""The built-in systems' physics checks, applied to the components of an SSP that are ours (an
FMU of the catalogue, known by its GUID, which an export's copies keep): the rock's excitation
sets the step (the sampling rule: 20000 rpm x 12 lobes at 1 ms aliases into metres per second
of motion), and the weight the top drive puts on the string must be the load the tool and the
string were set to carry (``top.plates = 1000`` over an export's ``static_load`` would drop the
top drive through a stack set for another; with the loads set to it, the tool refuses, itself,
a load it cannot carry). Every component, ours or not, is held to its FMU's declared ranges as
the file is read (:mod:`.reader`)."""

from functools import lru_cache

from ...catalog import FMUS, model_description
from ...physics.rig import weight_on_bit
from ..excitation import period, step_for
from .elements import SSPError

# Relative difference between the top's weight and a static load that is rounding, not a mismatch
# (the systems' bindings sum the weight's terms in another order).
ROUNDING = 1e-9


@lru_cache(maxsize=None)
def _catalogue():
    return {model_description(path).guid: path.stem for path in FMUS.glob("*.fmu")}


def ours(plan):
    """{child: the name of our FMU it is} for the plan's components that are ours."""
    known = _catalogue()
    return {child: known[model_description(path).guid] for child, path in plan.components.items()
            if model_description(path).guid in known}


def value(plan, child, name):
    """A parameter's value in the run: the file's or the caller's, else the FMU's start value."""
    if name in plan.parameters[child]:
        return plan.parameters[child][name]
    variable = plan.variables[child][name]
    return int(variable.start) if variable.type == "Integer" else float(variable.start)


def checked(plan, step, default):
    """The run's step under the sampling rule of every rock of ours (``step`` refused below
    FEWEST samples per period of its excitation, or ``default`` made fine enough), after the
    weights are checked."""
    roles = ours(plan)
    tops = [c for c, name in roles.items() if name == "TopDrive"]
    if len(tops) == 1:
        top = tops[0]
        weight = weight_on_bit(value(plan, top, "plates"))
        for child in roles:
            if "static_load" in plan.variables[child] and child != top:
                load = value(plan, child, "static_load")
                if abs(load - weight) > ROUNDING * weight:
                    raise SSPError(f"{top}.plates = {value(plan, top, 'plates')} puts {weight:.6g} N on the string, but "
                                   f"{child}.static_load = {load:.6g} N: the tool and the string would start off their "
                                   f"rest and the top drive fall through them; set {child}.static_load = {weight:.6g} "
                                   "(as the built-in systems bind it to the plates)")
    for child, name in roles.items():
        if name == "BitRock":
            excitation = {"rpm": value(plan, child, "rpm"), "lobes": value(plan, child, "lobes")}
            step = step_for(period(excitation), step, default)
    return step
