"""The study's drilling systems written directly as Newton's second law, numpy only: the lumped
model that the product uses for its checks, start states, linearisation and bounds, and that the
reference ODE (:mod:`pvard_cosim.reference`) integrates.

Independent of the equation blocks and the FMUs: the state is the position (from static
equilibrium, +down) and velocity of each body; every element's deflection is its static
deflection plus the difference of the positions at its ends. Only the constitutive laws of
:mod:`pvard_cosim.physics` are shared. Built from values already checked
(:mod:`pvard_cosim.parameters`): it calls no checker, and imports nothing above physics.
"""

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..physics import (SPRINGS, DrillString, SpringStack, formation_stiffness, friction_direction, lab_damping,
                       spring, weight_on_bit)
from ..catalog import BySystem, bodies, top_level_defaults
from ..physics import excitation
from ..physics.checks import check_count, check_range
from ..physics.rig import (FORMATION_DAMPING_RATIO, LDS_RUBBERS, LDS_STACK_SPACE, LDS_STROKE_LIMIT, LDS_TOP_MASS,
                           LOWER_BODY_MASS, SDS_RUBBERS, damping_coefficient)
from ..physics.backend import SCALAR
from ..physics.stack import FRICTION_RATE, stack_length
from ..physics.units import G, INCH

# Each system's own parameters with their defaults, and its bodies by their path in the system FMU
# in the order of the state vector (positions, then velocities; "<body>.s_start" and
# "<body>.v_start" start a run off equilibrium): as the FMUs declare them (catalog.py).
DEFAULTS = BySystem(top_level_defaults)
BODIES = BySystem(bodies)


def start_names(system):
    return [f"{body}.{kind}_start" for kind in ("s", "v") for body in BODIES[system]]


def parameters_of(system, values):
    """The defaults of ``system`` updated by ``values`` (checked by the caller); component paths
    other than the start state are the FMUs' alone and refused here."""
    values = values or {}
    unknown = sorted(set(values) - set(DEFAULTS[system]) - set(start_names(system)))
    if unknown:
        raise ValueError(f"the reference {system} models no parameter {', '.join(unknown)}; it has "
                         f"{', '.join(DEFAULTS[system])} (and the start state {', '.join(start_names(system))})")
    return {**DEFAULTS[system], **values}


MIN_RAMP = 1e-6  # revolutions


@dataclass
class Rock:
    """a r(t) sin(omega t), omega = lobes x the rotary speed [rad/s]: r the smoothstep
    3 tau^2 - 2 tau^3 over the first ``ramp`` revolutions (tau the revolutions turned over ramp),
    1 after them and for ramp = 0."""

    amplitude: float
    omega: float
    ramp: float = 0.0
    lobes: int = 1

    def __post_init__(self):
        # the smoothstep's rate goes as 1 / ramp^2: a ramp of 1e-300 revolutions makes it 0 / 0
        # (NaN in the rock FMU's start); a ramp shorter than a microrevolution is no ramp
        if 0 < self.ramp < MIN_RAMP:
            raise ValueError(f"ramp = {self.ramp:g} revolutions: a ramp is 0 (none) or at least {MIN_RAMP:g}")

    def motion(self, t):
        sine, cosine = math.sin(self.omega * t), self.omega * math.cos(self.omega * t)
        revolutions_per_second = self.omega / (2 * math.pi) / self.lobes
        turned = revolutions_per_second * t
        if turned >= self.ramp:
            return self.amplitude * sine, self.amplitude * cosine
        tau = turned / self.ramp
        rise = 6 * tau * (1 - tau) * revolutions_per_second / self.ramp
        r = tau * tau * (3 - 2 * tau)
        return self.amplitude * r * sine, self.amplitude * (rise * sine + r * cosine)


@dataclass(frozen=True)
class Kink:
    """Where a law changes: ``function(t, y)`` > 0 on one side, < 0 on the other; ``resolution``
    is a change of it below the round-off of what it measures (in its unit)."""

    name: str
    function: Callable
    resolution: float


class Hybrid:
    """A model whose state space its ``kinks`` split: the integrator tells it which side of each
    the state is on (:meth:`switch`), and a law that jumps there follows that side, not the
    sign of the state (which a located crossing leaves a round-off either way)."""

    kinks = ()
    sides = None  # outside an integration: by the sign of each kink's function

    def sides_at(self, t, y):
        return [kink.function(t, y) > 0 for kink in self.kinks]

    def switch(self, sides):
        self.sides = list(sides)

    def side(self, k, t, y):
        return self.sides[k] if self.sides is not None else self.kinks[k].function(t, y) > 0


def start_of(p, bodies):
    """The state at t = 0 from the start parameters (zero: the static equilibrium)."""
    return np.array([float(p.get(f"{body}.{kind}_start", 0.0)) for kind in ("s", "v") for body in bodies])


class Contact:
    """The bit on the formation: a stiff spring with parasitic damping, pressed by
    ``static_load`` at rest; bilateral (``contact`` = 0, the study) or unilateral (1: it cannot
    pull the bit, which then leaves the rock)."""

    def __init__(self, p, static_load, bit_mass, rock):
        contact = check_count("contact", p["contact"], low=0)
        if contact > 1:
            raise ValueError(f"contact = {contact} is outside the allowed range [0, 1]")
        self.unilateral, self.rock = contact == 1, rock
        self.k = formation_stiffness()
        self.d = damping_coefficient(FORMATION_DAMPING_RATIO, self.k, bit_mass)
        self.rest = static_load / self.k

    def linear(self, t, x_bit, v_bit):
        """The spring-damper's force, compression positive, as if it could pull."""
        s_rock, v_rock = self.rock.motion(t)
        return self.k * (self.rest + x_bit - s_rock) + self.d * (v_bit - v_rock)

    def force(self, t, x_bit, v_bit):
        force = self.linear(t, x_bit, v_bit)
        return max(force, 0.0) if self.unilateral else force

    def engaged(self, t, x_bit, v_bit):
        """1 while the bit presses on the rock (always, for the bilateral spring), else 0."""
        return 1.0 if not self.unilateral or self.linear(t, x_bit, v_bit) > 0 else 0.0


def rock_of(p):
    amplitude, lobes = check_range("amplitude", p["amplitude"], 0.0), check_count("lobes", p["lobes"])
    omega = excitation.omega(check_range("rpm", p["rpm"], 0.0), lobes)
    return Rock(amplitude, omega, check_range("ramp", p["ramp"], 0.0), lobes)


class Rigid(Hybrid):
    """Top mass on the drill string, the bit (its one-third mass) on the formation (Figure 28).
    State: x_top, x_bit, v_top, v_bit."""

    bodies = BODIES["RigidSDS"]

    def __init__(self, p):
        self.start = start_of(p, self.bodies)
        self.rock = rock_of(p)
        self.weight = weight_on_bit(p["plates"])
        self.m_top, string = self.weight / G, DrillString.sds()
        self.m_bit, self.k_string, self.d_string = string.lumped_mass, string.stiffness, string.damping_on(self.m_top)
        self.contact = Contact(p, self.weight + self.m_bit * G, self.m_bit, self.rock)
        self.string0 = self.weight / self.k_string
        if self.contact.unilateral:
            self.kinks = (Kink("bit leaves the rock", lambda t, y: self.contact.linear(t, y[1], y[3]),
                               1e-12 * self.contact.rest * self.contact.k),)

    def forces(self, t, y):
        x_top, x_bit, v_top, v_bit = y
        string = self.k_string * (self.string0 + x_top - x_bit) + self.d_string * (v_top - v_bit)
        return string, self.contact.force(t, x_bit, v_bit)

    def rhs(self, t, y):
        string, bit = self.forces(t, y)
        return np.array([y[2], y[3], G - string / self.m_top, G + (string - bit) / self.m_bit])

    def jacobian(self, t, y, sliding=True):
        engaged = self.contact.engaged(t, y[1], y[3])
        k, d, mt, mb = self.k_string, self.d_string, self.m_top, self.m_bit
        kr, dr = engaged * self.contact.k, engaged * self.contact.d
        return np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                         [-k / mt, k / mt, -d / mt, d / mt],
                         [k / mb, -(k + kr) / mb, d / mb, -(d + dr) / mb]])

    def outputs(self, t, y):
        return {"x_top": y[0], "F_bit": self.forces(t, y)[1], "v_top": y[2]}

    def rock_input(self):
        """d rhs / d s_rock and d rhs / d v_rock at rest: the rock acts on the bit through the formation."""
        return (np.array([0, 0, 0, self.contact.k / self.m_bit]), np.array([0, 0, 0, self.contact.d / self.m_bit]))

    @property
    def nominal(self):
        return np.array([1e-3, 1e-3, 0.1, 0.1])


class Compliant(Hybrid):
    """Top mass - p-VARD (stack with rubber damper) - lower body - drill string - bit -
    formation (Figure 29). State: x_top, x_lower, x_bit, v_top, v_lower, v_bit. Kinks: the
    stack lifts off (the rubbers' force drops to zero there), goes flat, the bit leaves the rock."""

    bodies = BODIES["CompliantSDS"]

    def __init__(self, p, disc, top_load, top_mass, rubbers):
        self.start = start_of(p, self.bodies)
        self.rock = rock_of(p)
        self.stack = SpringStack(disc, p["I"], p["J"], p["mu_e"], p["mu_s"],
                                 friction_law=check_count("friction_law", p["friction_law"], low=0))
        self.top_load, self.m_top, self.m_lower = top_load, top_mass, LOWER_BODY_MASS
        self.delta0 = float(self.stack.static_deflection(top_load))
        stiffness = float(self.stack.tangent_stiffness(self.delta0, 0.0))
        self.b = lab_damping(p["zeta"], stiffness, top_mass, rubbers)  # eq. xii at the static point
        string = DrillString.sds()
        self.m_bit, self.k_string, self.d_string = string.lumped_mass, string.stiffness, string.damping_on(self.m_lower)
        self.contact = Contact(p, top_load + (self.m_lower + self.m_bit) * G, self.m_bit, self.rock)
        self.string0 = (top_load + self.m_lower * G) / self.k_string
        resolution = 1e-12 * self.stack.stroke
        kinks = [Kink("stack lifts off", lambda t, y: self.delta0 + y[0] - y[1], resolution),
                 Kink("stack flat", lambda t, y: self.delta0 + y[0] - y[1] - self.stack.stroke, resolution)]
        if self.contact.unilateral:
            kinks.append(Kink("bit leaves the rock", lambda t, y: self.contact.linear(t, y[2], y[5]),
                              1e-12 * self.contact.rest * self.contact.k))
        self.kinks = tuple(kinks)

    def pressed(self, t, y):
        """Whether the tool's plates press on the stack, so that the rubbers between them push."""
        return self.side(0, t, y)

    def forces(self, t, y):
        """The tool's load (the stack, and the rubbers while the plates are pressed together),
        the string's and the bit's, compression positive."""
        x_top, x_lower, x_bit, v_top, v_lower, v_bit = y
        delta, rate = self.delta0 + x_top - x_lower, v_top - v_lower
        tool = self.stack.law(delta, friction_direction(rate, SCALAR)) + (self.b * rate if self.pressed(t, y) else 0.0)
        string = self.k_string * (self.string0 + x_lower - x_bit) + self.d_string * (v_lower - v_bit)
        return tool, string, self.contact.force(t, x_bit, v_bit)

    def rhs(self, t, y):
        tool, string, bit = self.forces(t, y)
        push = self.top_load - self.m_top * G  # the LDS cylinders; 0 on the SDS
        return np.array([y[3], y[4], y[5],
                         G + (push - tool) / self.m_top,
                         G + (tool - string) / self.m_lower,
                         G + (string - bit) / self.m_bit])

    def jacobian(self, t, y, sliding=True):
        """d rhs / d y. ``sliding=False`` leaves out the friction sign's regularisation, a steep
        viscous term at zero rate that is a numerical device, not damping: the linearisation
        the modes are taken from (friction is a hysteresis, whose damping depends on amplitude)."""
        delta, rate = self.delta0 + y[0] - y[1], y[3] - y[4]
        direction = friction_direction(rate)
        k = float(self.stack.tangent_stiffness(delta, direction))
        friction = float(self.stack.load(delta, 1.0) - self.stack.load(delta, 0.0))  # the load's slope in direction
        d = (self.b if self.pressed(t, y) else 0.0) + (friction * (1 - direction**2) / FRICTION_RATE if sliding else 0.0)
        engaged = self.contact.engaged(t, y[2], y[5])
        ks, ds, kr, dr = self.k_string, self.d_string, engaged * self.contact.k, engaged * self.contact.d
        mt, ml, mb = self.m_top, self.m_lower, self.m_bit
        jac = np.zeros((6, 6))
        jac[0:3, 3:6] = np.eye(3)
        jac[3, :] = [-k / mt, k / mt, 0, -d / mt, d / mt, 0]
        jac[4, :] = [k / ml, -(k + ks) / ml, ks / ml, d / ml, -(d + ds) / ml, ds / ml]
        jac[5, :] = [0, ks / mb, -(ks + kr) / mb, 0, ds / mb, -(ds + dr) / mb]
        return jac

    def outputs(self, t, y):
        tool, string, bit = self.forces(t, y)
        delta = self.delta0 + y[0] - y[1]
        return {"x_top": y[0], "delta_stack": delta, "F_bit": bit, "v_top": y[3]}

    def rock_input(self):
        """d rhs / d s_rock and d rhs / d v_rock: the rock acts on the bit through the formation."""
        return (np.array([0, 0, 0, 0, 0, self.contact.k / self.m_bit]),
                np.array([0, 0, 0, 0, 0, self.contact.d / self.m_bit]))

    @property
    def nominal(self):
        return np.array([1e-3, 1e-3, 1e-3, 0.1, 0.1, 0.1])


class LDS(Compliant):
    def outputs(self, t, y):
        values = super().outputs(t, y)
        values["stroke_used"] = values["delta_stack"] / LDS_STROKE_LIMIT
        return values


def make(system, parameters=None):
    """The equations of ``system`` with ``parameters`` (the FMU's top-level names, values checked
    by :func:`pvard_cosim.parameters.check_values`); a limit of the physics that they break is
    refused with the setting that breaks it."""
    p = parameters_of(system, parameters)
    try:
        return _build(system, p)
    except ValueError as error:
        setting = ", ".join(f"{n} = {v:g}" for n, v in (parameters or {}).items() if "." not in n)
        raise ValueError(f"{system}{' with ' + setting if setting else ''}: {error}") from None


def _build(system, p):
    if system == "RigidSDS":
        return Rigid(p)
    if system == "CompliantSDS":
        weight, disc = weight_on_bit(p["plates"]), spring("9712K86")
        length = stack_length(disc, check_count("I", p["I"]), check_count("J", p["J"]))
        if length > DrillString.sds().length:  # the SDS tool's own space is not given; its string is
            raise ValueError(f"a stack of I = {p['I']:.0f} x J = {p['J']:.0f} discs is {length:.3g} m long, longer than "
                             f"the whole SDS drill string ({DrillString.sds().length / INCH:g} in, Table 2): no SDS "
                             "tool holds it (the study's has I = 20)")
        return Compliant(p, disc, weight, weight / G, SDS_RUBBERS)
    number = check_count("spring", p["spring"])
    if number > 4:
        raise ValueError(f"spring = {number} is outside the allowed range [1, 4] (Table 6)")
    wob = check_range("wob", p["wob"], 0.0, 100e3)
    disc = SPRINGS[f"LDS-{number}"]
    length = stack_length(disc, check_count("I", p["I"]), check_count("J", p["J"]))
    if length > LDS_STACK_SPACE:
        raise ValueError(f"a stack of I = {p['I']} x J = {p['J']} Table 6 springs #{number} is {length / INCH:.2f} in long; "
                         f"the LDS tool holds {LDS_STACK_SPACE / INCH:g} in (I (h + J t) <= 5 in)")
    return LDS(p, disc, wob, LDS_TOP_MASS, LDS_RUBBERS)
