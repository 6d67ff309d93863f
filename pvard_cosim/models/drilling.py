"""The drilling components of the study (chapter 4), in the equation-block language.

Sign conventions are those of :mod:`.translational`: +s down the string; a compliant element's
tension ``f`` is negative when it is compressed. Every element starts at static equilibrium:
bodies at s = 0, v = 0; compliances deflected by the static load they carry.
"""

from types import SimpleNamespace

import sympy as sp

from pvard_cosim.blocks import Component, time
from pvard_cosim.physics import (LDS_SPRINGS, DrillString as StringData, FrictionGeometry, SpringStack,
                                 formation_stiffness, friction_direction, stack_load)
from pvard_cosim.physics import excitation
from pvard_cosim.physics.stack import stack_length
from pvard_cosim.physics.rig import (FORMATION_DAMPING_RATIO, LDS_STACK_SPACE, LDS_TOP_MASS, LOWER_BODY_MASS, MAX_LOBES,
                                     MAX_RPM, MAX_ZETA, OPERATING_PLATES, OPERATING_RPM, RAMP, SDS_RUBBERS, WOB_INTERCEPT,
                                     WOB_PER_PLATE, damping_coefficient, top_mass, weight_on_bit)
from pvard_cosim.physics.friction import ENERGY, STUDY
from pvard_cosim.physics.rubber import lab_damping_coefficient
from pvard_cosim.physics.backend import SYMPY
from pvard_cosim.physics.units import G

from .translational import Damper, Mass, PartialCompliant, PartialTwoFlanges, SpringDamper

SDS_WEIGHT = weight_on_bit(OPERATING_PLATES)  # N, at the operating point's plates
SDS_TOP_MASS = top_mass(OPERATING_PLATES)  # kg


class TopDrive(Mass):
    """The SDS weight-on-bit mass: plates, rack and pinion, drill motor and swivel (4.2.1).

    Parameters: plates [1] suspended plates; weight [N] = 0.8313 + 0.1487 plates kN; m = weight/g
    States: s [m], v [m/s]
    Connectors: flange_b (to the string below)
    """

    def __init__(self, name, plates=OPERATING_PLATES):
        Component.__init__(self, name)
        plates = self.parameter("plates", plates, min=0, integer=True, description="suspended WOB plates")
        self.weight = self.parameter("weight", WOB_INTERCEPT + WOB_PER_PLATE * plates, "N", description="static WOB")
        self.build(self.weight / G, ("flange_b",))


class PneumaticTopDrive(Mass):
    """The LDS top drive: a mass pushed by pneumatic cylinders that set the static WOB (6.1).

    The cylinders' force is wob - m g, so that wob reaches the string whatever the mass.
    Parameters: wob [N] 0 ... 100 kN, m [kg]
    Connectors: flange_b
    """

    def __init__(self, name, wob=10e3, m=LDS_TOP_MASS):
        Component.__init__(self, name)
        self.weight = self.parameter("wob", wob, "N", min=0.0, max=100e3, description="static weight on bit")
        m = self.parameter("m_top", m, "kg", min=0.0, min_open=True, description="moving mass of the top drive")
        self.build(m, ("flange_b",), force=self.weight - m * G)


def stack_law(delta, direction, disc, geometry, I, J, mu_e, mu_s, solid_stiffness, law):
    return stack_load(delta, direction, disc, geometry, I, J, mu_e, mu_s, solid_stiffness, law, xp=SYMPY)


class BellevilleStack(PartialCompliant):
    """I x J Belleville discs: the physics library's stack law, unilateral, stiff when flat, with
    edge and surface friction. ``delta`` is the compression (-s_rel); the friction sign follows the
    compression rate through :func:`~pvard_cosim.physics.friction_direction` (a tanh).

    Parameters: I, J [1]; mu_e, mu_s [1]; friction_law [1] 0 energy-consistent, 1 the study's
    eq. xxv; solid_stiffness [N/m]; static_load [N]
    Calculated: delta0 [m] static compression (solves P(delta0) = static_load), k_static [N/m]
    States: s_rel [m]
    """

    def __init__(self, name, disc, I=1, J=1, mu_e=0.0, mu_s=0.0, solid_stiffness=None, static_load=0.0,
                 friction_law=ENERGY):
        super().__init__(name)
        I = self.parameter("I", I, min=1, integer=True, description="discs in series")
        J = self.parameter("J", J, min=1, integer=True, description="discs in parallel")
        mu_e = self.parameter("mu_e", mu_e, min=0.0, max=1.0, description="edge friction coefficient")
        mu_s = self.parameter("mu_s", mu_s, min=0.0, max=1.0, description="surface friction coefficient")
        friction_law = friction_law_parameter(self, friction_law)
        k_solid = self.parameter("solid_stiffness", solid_stiffness or StringData.sds().stiffness, "N/m",
                                 min=0.0, min_open=True, description="stiffness of the flat stack")
        load = self.parameter("static_load", static_load, "N", min=0.0, description="compression at rest")
        disc, geometry = named_disc(self, disc)
        law = lambda d, direction: stack_law(d, direction, disc, geometry, I, J, mu_e, mu_s, k_solid, friction_law)
        x = sp.Dummy("x", real=True)
        initial_stiffness = J / I * (disc.load_factor * (disc.free_height**2 * disc.thickness * disc.inv_M
                                                          + disc.thickness**3 * disc.inv_N))
        self.delta0 = self.implicit_parameter("delta0", lambda d: law(d, 0) - load, guess=load / initial_stiffness,
                                              unit="m", description="static compression")
        self.k_static = self.parameter("k_static", sp.diff(law(x, 0), x).subs(x, self.delta0), "N/m",
                                       description="tangent stiffness at the static compression")
        self.set_start(self.s_rel, -self.delta0 + self.s_rel_offset, nominal=I * disc.free_height / 2)
        self.delta = self.variable("delta", "m", description="compression")
        self.equation(self.delta, -self.s_rel)
        self.equation(self.f, -law(self.delta, friction_direction(-self.v_rel, SYMPY)))


def friction_law_parameter(component, value):
    return component.parameter("friction_law", value, min=ENERGY, max=STUDY, integer=True,
                               description="0: energy-consistent stack friction, 1: the study's eq. xxv as written")


# What each constant of a disc is, for the generated code (physics.disc, physics.friction)
DISC_CONSTANTS = {
    "free_height": ("h = H - t, the deflection at which the disc is flat", "m"),
    "thickness": ("t, the disc thickness", "m"),
    "load_factor": ("E / ((1 - nu^2) r2^2), the prefactor of Almen-Laszlo's eq. i", "N/m4"),
    "inv_M": ("1/M, the Almen-Laszlo factor of the cone term (eq. ii)", "1"),
    "inv_N": ("1/N, the Almen-Laszlo factor of the bending term (eq. iii)", "1"),
}
GEOMETRY_CONSTANTS = {
    "phi": ("spring angle phi at rest (eq. xvi)", "rad"),
    "theta": ("neutral-line angle theta (eq. xix)", "rad"),
    "travel": ("H - t cos(phi), the deflection over which the discs slide", "m"),
    "edge_slip": ("edge slip u_e when flat (eq. xviii)", "m"),
    "surface_slip": ("surface slip u_s when flat (eq. xx)", "m"),
}


def named_disc(component, disc):
    """(disc, friction geometry) as the stack's equations use them: a catalogue disc's numbers
    become named constants of ``component`` (``disc_h``, ``disc_phi``, ...); a disc selected by a
    parameter (:func:`selectable_disc`) is passed through."""
    if hasattr(disc, "geometry"):
        return disc, disc.geometry
    geometry = FrictionGeometry.of(disc)
    short = {"free_height": "h", "thickness": "t"}
    fields = {f: component.constant(f"disc_{short.get(f, f)}", getattr(disc, f), unit, text)
              for f, (text, unit) in DISC_CONSTANTS.items()}
    angles = {f: component.constant(f"disc_{f}", getattr(geometry, f), unit, text)
              for f, (text, unit) in GEOMETRY_CONSTANTS.items()}
    return SimpleNamespace(**fields), FrictionGeometry(**angles)


DISC_FIELDS = ("free_height", "thickness", "load_factor", "inv_M", "inv_N")
GEOMETRY_FIELDS = ("phi", "theta", "travel", "edge_slip", "surface_slip")


def pick(number, values):
    """The value of ``values`` that the integer parameter ``number`` (1, 2, ...) chooses."""
    return sp.Piecewise(*[(v, sp.Eq(number, k)) for k, v in enumerate(values[:-1], 1)], (values[-1], True))


def selectable_disc(number, discs):
    """A disc whose constants are chosen by the integer parameter ``number`` (1, 2, ...)."""
    geometries = [FrictionGeometry.of(d) for d in discs]
    fields = {f: pick(number, [getattr(d, f) for d in discs]) for f in DISC_FIELDS}
    geometry = FrictionGeometry(**{f: pick(number, [getattr(g, f) for g in geometries]) for f in GEOMETRY_FIELDS})
    return SimpleNamespace(geometry=geometry, **fields)


class RubberDamper(Damper):
    """Lab-scale neoprene rubbers as ideal dampers (eq. xii): d = 2 zeta sqrt(k m)/n. The rings
    sit between the tool's plates: with ``engaged`` (an expression, true while the plates are
    pressed together) they push, and carry nothing once the plates part (the stack lifts off).

    Parameters: zeta [1]; rubbers [1] n in series; stiffness [N/m], mass [kg]: the equivalent
    stiffness and mass of eq. xii (the stack's tangent stiffness at rest and the top mass)
    """

    def __init__(self, name, zeta=0.15, stiffness=1e5, mass=100.0, rubbers=3, engaged=True):
        PartialTwoFlanges.__init__(self, name)
        zeta = self.parameter("zeta", zeta, min=0.0, max=MAX_ZETA, description="damping ratio of one rubber")
        n = self.parameter("rubbers", rubbers, min=1, integer=True, description="rubbers in series")
        k = self.parameter("stiffness", stiffness, "N/m", min=0.0, min_open=True, description="equivalent stiffness")
        m = self.parameter("mass", mass, "kg", min=0.0, min_open=True, description="equivalent mass")
        d = self.parameter("d", lab_damping_coefficient(zeta, k, m, n, xp=SYMPY), "N.s/m", description="damping")
        self.equation(self.f, d * self.v_rel if engaged is True else sp.Piecewise((d * self.v_rel, engaged), (0.0, True)))


class PVARDTool(Component):
    """The p-VARD tool: a Belleville stack in parallel with a rubber damper (4.2.3).

    Parameters: I, J, zeta, mu_e, mu_s, friction_law; static_load [N] the WOB it carries at rest;
    sprung_mass [kg] the top mass (the "equivalent mass" of the rubber law); with disc=None,
    spring [1] the Table 6 spring (the LDS tool); s_rel_offset [m] the start off equilibrium
    Outputs: delta [m] stack compression
    Connectors: flange_a (top), flange_b (bottom)
    """

    def __init__(self, name, disc, I=20, J=1, zeta=0.15, mu_e=0.0, mu_s=0.0, static_load=SDS_WEIGHT,
                 sprung_mass=115.1, rubbers=SDS_RUBBERS, spring=3, friction_law=ENERGY):
        super().__init__(name)
        lds = disc is None
        if lds:  # the LDS tool: a Table 6 spring chosen by number
            number = self.parameter("spring", spring, min=1, max=4, integer=True, description="Table 6 spring number")
            disc = selectable_disc(number, LDS_SPRINGS)
        I = self.parameter("I", I, min=1, integer=True, description="discs in series")
        J = self.parameter("J", J, min=1, integer=True, description="discs in parallel")
        if lds:
            length = stack_length(disc, I, J)
            self.require(length <= LDS_STACK_SPACE, "the stack of I = %g x J = %g springs is %g m long; the LDS tool "
                         f"holds {LDS_STACK_SPACE:g} m (5 in)", I, J, length)
        zeta = self.parameter("zeta", zeta, min=0.0, max=MAX_ZETA, description="rubber damping ratio")
        mu_e = self.parameter("mu_e", mu_e, min=0.0, max=1.0, description="edge friction coefficient")
        mu_s = self.parameter("mu_s", mu_s, min=0.0, max=1.0, description="surface friction coefficient")
        friction_law = friction_law_parameter(self, friction_law)
        load = self.parameter("static_load", static_load, "N", min=0.0, description="WOB carried at rest")
        # what J discs in parallel carry before they are flat (frictionless; I in series carry the same):
        # checked by the FMU itself, so that any importer gets the refusal, not a stack flat at rest
        per_disc = [SpringStack(d, 1, 1).capacity for d in (LDS_SPRINGS if lds else [disc])]
        capacity = J * (pick(number, per_disc) if lds else per_disc[0])
        self.require(load <= capacity, "static_load = %g N is more than the stack carries before it is flat, %g N "
                     "(J = %g discs in parallel); allowed range [0, %g] N", load, capacity, J, capacity)
        mass = self.parameter("sprung_mass", sprung_mass, "kg", min=0.0, min_open=True, description="top mass")
        self.s_rel_offset = self.parameter("s_rel_offset", 0.0, "m",
                                           description="elongation at t = 0 beyond the static one (flange_b.s - flange_a.s)")
        self.flange_a, self.flange_b = self.flange("flange_a"), self.flange("flange_b")
        stack = self.add(BellevilleStack("stack", disc, I, J, mu_e, mu_s, static_load=load, friction_law=friction_law))
        self.bind(stack.s_rel_offset, self.s_rel_offset)
        # the rings lie loose between the plates the discs press: they push only while the stack is compressed
        rubber = self.add(RubberDamper("rubber", zeta, stack.k_static, mass, rubbers, engaged=stack.delta > 0))
        for part in (stack, rubber):
            self.connect(self.flange_a, part.flange_a)
            self.connect(part.flange_b, self.flange_b)
        self.delta = self.output("delta", stack.delta, "m", description="stack compression")


BILATERAL, UNILATERAL = 0, 1  # the bit-rock contact: the study's spring, or one that cannot pull


def contact_parameter(component, value):
    return component.parameter("contact", value, min=BILATERAL, max=UNILATERAL, integer=True,
                               description="0: bilateral bit-rock spring (the study), 1: the bit can leave the rock")


class Formation(SpringDamper):
    """The rock under the bit: a stiff spring with parasitic damping, compressed by the WOB.
    ``contact`` = 1: a unilateral contact, the bit leaves the rock when the force would pull
    (bit bounce); 0: the study's bilateral spring, which pulls the bit back.

    Outputs: F_bit [N] bit-rock force, compression positive
    """

    def __init__(self, name, c, d, static_load, contact=BILATERAL):
        self.contact = contact
        super().__init__(name, c, d, static_load)
        self.F_bit = self.variable("F_bit", "N", description="bit-rock force, compression positive")
        self.equation(self.F_bit, -self.f)

    def tension(self, linear):
        contact = contact_parameter(self, self.contact)
        pressing = sp.Piecewise((linear, linear < 0), (0.0, True))
        return sp.Piecewise((pressing, sp.Eq(contact, UNILATERAL)), (linear, True))



class DrillString(Component):
    """p-VARD lower body, drill string, bit and formation (4.2.2, 4.2.4), top to bottom.

    The string is k = AE/l with its damping ratio (0.01) referred to the mode it damps: the body
    that vibrates on it, the lower body here, the top mass of the rigid string (``modal_mass``,
    which the system binds); the formation is the flat-punch stiffness of
    :func:`formation_stiffness` with parasitic damping ratio 0.01 on the bit mass.
    Parameters: static_load [N] the WOB arriving from above at rest; modal_mass [kg]; contact [1]
    Outputs: F_bit [N]
    Connectors: flange_a (top), flange_b (the rock)
    """

    def __init__(self, name, static_load=SDS_WEIGHT, lower_body_mass=LOWER_BODY_MASS, string=None, k_formation=None,
                 zeta_formation=FORMATION_DAMPING_RATIO, contact=BILATERAL, modal_mass=SDS_TOP_MASS):
        super().__init__(name)
        string = string or StringData.sds()
        load = self.parameter("static_load", static_load, "N", min=0.0, description="WOB from above at rest")
        self.flange_a, self.flange_b = self.flange("flange_a"), self.flange("flange_b")
        top = self.flange_a
        if lower_body_mass is not None:
            lower = self.add(Mass("lower", lower_body_mass))
            self.connect(self.flange_a, lower.flange_a)
            load = load + lower.m * G
            top = lower.flange_b
            modal_mass = lower.m
        modal = self.parameter("modal_mass", modal_mass, "kg", min=0.0, min_open=True,
                               description="the body vibrating on the string, its damping ratio's reference")
        pipe = self.add(SpringDamper("string", string.stiffness, 0.0, load))
        bit = self.add(Mass("bit", string.lumped_mass))
        rock = self.add(Formation("formation", k_formation or formation_stiffness(), 0.0, load + bit.m * G, contact))
        # each damping follows its spring's stiffness and the mass it damps, whatever they are set to
        self.bind(pipe.d, damping_coefficient(string.zeta, pipe.c, modal, SYMPY))
        self.bind(rock.d, damping_coefficient(zeta_formation, rock.c, bit.m, SYMPY))
        # a start off equilibrium: elongations follow the bodies' starts (the rock is at 0 at t = 0);
        # without the lower body the string's top is another FMU's body, bound by the system
        if lower_body_mass is not None:
            self.bind(pipe.s_rel_offset, bit.s_start - lower.s_start)
        self.bind(rock.s_rel_offset, -bit.s_start)
        self.connect(top, pipe.flange_a)
        self.connect(pipe.flange_b, bit.flange_a)
        self.connect(bit.flange_b, rock.flange_a)
        self.connect(rock.flange_b, self.flange_b)
        self.F_bit = self.output("F_bit", rock.F_bit, "N", description="bit-rock force, compression positive")


class BitRock(Component):
    """Bit-rock interaction as a displacement source (4.2.4): s = a r(t) sin(2 pi rpm/60 t), down,
    started smoothly: r rises from 0 to 1 over the first ``ramp`` revolutions as the smoothstep
    3 tau^2 - 2 tau^3 (tau the revolutions turned over ``ramp``), so that the rock's displacement
    and velocity both start at zero. The study's impulsive start (velocity a omega at t = 0) is
    ramp = 0; it rings the ~13 kHz bit-formation mode, which an ME integrator then has to resolve.

    The rock moves ``lobes`` times per revolution: once in the study; the bit-rock frequency
    "corresponds to the type of bit used" (a two-cutter PDC, a tricone excite more often).

    Parameters: amplitude [m], rpm [1/min], ramp [revolutions], lobes [1]
    Outputs: s [m], flange.v [m/s]
    """

    def __init__(self, name, amplitude=0.5e-3, rpm=OPERATING_RPM, ramp=RAMP, lobes=1):
        super().__init__(name)
        a = self.parameter("amplitude", amplitude, "m", min=0.0, description="rock displacement amplitude")
        rpm = self.parameter("rpm", rpm, "rpm", min=0.0, max=MAX_RPM, description="rotary speed")
        ramp = ramp_parameter(self, ramp)
        lobes = lobes_parameter(self, lobes)
        omega = excitation.omega(rpm, lobes, pi=sp.pi)
        turned = time * excitation.revolutions_per_second(rpm)
        tau = turned / ramp  # evaluated only while turned < ramp, so ramp > 0 there
        r = sp.Piecewise((1, turned >= ramp), (tau**2 * (3 - 2 * tau), True))
        dr = sp.Piecewise((0, turned >= ramp), (6 * tau * (1 - tau) * excitation.revolutions_per_second(rpm) / ramp, True))
        self.flange = self.flange("flange")
        self.s = self.output("s", a * r * sp.sin(omega * time), "m", description="rock displacement, down")
        self.equation(self.flange.v, a * (dr * sp.sin(omega * time) + r * omega * sp.cos(omega * time)))


def lobes_parameter(component, value):
    return component.parameter("lobes", value, min=1, max=MAX_LOBES, integer=True,
                               description="rock excitations per revolution (1: the study; the bit's cutters)")


def ramp_parameter(component, value):
    return component.parameter("ramp", value, "1", min=0.0, max=1000.0,
                               description="revolutions over which the rock's motion rises from rest (0: impulsive)")
