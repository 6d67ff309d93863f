"""Eq. xii's two readings. The study sets each rubber's damping from a ratio zeta,
b = 2 zeta sqrt(k m), with "k and m ... equivalent stiffness and mass of the drill string model"
(L591), and leaves open which stiffness and which mass:

- ``stack`` (the FMUs' and the reference's law): the stiffness of the spring the rubbers sit
  beside, the stack's tangent at its static point, and the mass that vibrates on it, the top
  mass. zeta is then the damping ratio of the tool's own mode, as "damping ratio" means.
- ``string``: the whole drill-string model reduced to one degree of freedom: its springs in
  series (stack tangent, string AE/l, formation) and every moving mass (top, lower body, bit).

The rubbers' coefficient is all that differs, so a point of the second reading is run as the
first at the ratio that gives the same coefficient, :func:`equivalent_zeta`: exact, and no FMU
needs a second law. The stack is ~1800 times softer than the string and the top mass is 89-93 %
of the moving mass, so the readings differ by 3-6 % in damping on the SDS."""

import math

from .lumped import make

READINGS = ("stack", "string")


def reading_factor(system, parameters, reading):
    """sqrt(k m) of ``reading`` over that of the ``stack`` reading, at ``parameters``."""
    if reading not in READINGS:
        raise ValueError(f"reading = {reading!r} is not one of {', '.join(READINGS)}")
    if reading == "stack":
        return 1.0
    model = make(system, parameters)
    if not hasattr(model, "stack"):
        raise ValueError(f"{system} has no p-VARD tool: eq. xii's rubbers are not in it")
    k_stack = float(model.stack.tangent_stiffness(model.delta0, 0.0))
    k_series = 1.0 / (1.0 / k_stack + 1.0 / model.k_string + 1.0 / model.contact.k)
    moving = model.m_top + model.m_lower + model.m_bit
    return math.sqrt(k_series * moving / (k_stack * model.m_top))


def equivalent_zeta(system, parameters, reading):
    """The ratio that gives, in the ``stack`` reading the FMUs implement, the rubbers'
    coefficient ``reading`` gives at ``parameters["zeta"]``."""
    return float(parameters["zeta"]) * reading_factor(system, parameters, reading)
