"""The study's drilling systems, assembled from the components (Figures 28 and 29).

Top-level names are the product's interface (README, CLI, FMUs): parameters I, J, plates (SDS)
or wob (LDS), zeta, amplitude, rpm, ramp, lobes, mu_e, mu_s, friction_law, contact; outputs x_top,
delta_stack, F_bit.
"""

from types import SimpleNamespace

from pvard_cosim.blocks import Component
from pvard_cosim.physics import spring
from pvard_cosim.physics.rig import (LDS_RUBBERS, LDS_STROKE_LIMIT, LDS_TOP_MASS, MAX_RPM, MAX_ZETA, OPERATING_PLATES,
                                     OPERATING_RPM, RAMP)

from pvard_cosim.physics.friction import ENERGY

from .drilling import (BILATERAL, BitRock, DrillString, PneumaticTopDrive, PVARDTool, TopDrive, contact_parameter,
                       friction_law_parameter, lobes_parameter, ramp_parameter)

SDS_SPRING = spring("9712K86")


class RigidSDS(Component):
    """The SDS without the p-VARD tool (Figure 28): top mass, drill string, bit, formation, rock."""

    def __init__(self, name="RigidSDS"):
        super().__init__(name)
        plates = self.parameter("plates", OPERATING_PLATES, min=0, integer=True, description="suspended WOB plates")
        excitation = rock_parameters(self)
        contact = contact_parameter(self, BILATERAL)
        top = self.add(TopDrive("top", plates))
        drill = self.add(DrillString("drill", top.weight, lower_body_mass=None, contact=contact, modal_mass=top.m))
        rock = self.add(BitRock("rock", *excitation))
        self.connect(top.flange_b, drill.flange_a)
        self.connect(drill.flange_b, rock.flange)
        self.bind(drill.string.s_rel_offset, drill.bit.s_start - top.s_start)
        self.output("x_top", top.s, "m", description="top-mass displacement from its static equilibrium, down")
        self.output("F_bit", drill.F_bit, "N", description="bit-rock force, compression positive")


class CompliantSDS(Component):
    """The SDS with the p-VARD tool (Figure 29): top mass, p-VARD (9712K86 stack with three lab
    rubbers), lower body, drill string, bit, formation, rock."""

    def __init__(self, name="CompliantSDS"):
        super().__init__(name)
        I = self.parameter("I", 20, min=1, integer=True, description="discs in series")
        J = self.parameter("J", 1, min=1, integer=True, description="discs in parallel")
        plates = self.parameter("plates", OPERATING_PLATES, min=0, integer=True, description="suspended WOB plates")
        p = compliant_parameters(self)
        top = self.add(TopDrive("top", plates))
        pvard = self.add(PVARDTool("pvard", SDS_SPRING, I, J, p.zeta, p.mu_e, p.mu_s, top.weight, top.m,
                                   friction_law=p.law))
        assemble_compliant(self, top, pvard, p)


class CompliantLDS(Component):
    """The LDS with its p-VARD tool (chapter 6): pneumatic WOB, Table 6 spring by number, eight
    neoprene rubbers in series; the SDS string and formation stand in for the LDS's, which the
    study does not give. ``stroke_used`` is the stack compression over the tool's 32 mm travel.
    Default: spring #3, I = 20, J = 2 (4.84 in of the 5 in stack space), 10 kN: half its stroke."""

    def __init__(self, name="CompliantLDS"):
        super().__init__(name)
        number = self.parameter("spring", 3, min=1, max=4, integer=True, description="Table 6 spring number")
        I = self.parameter("I", 20, min=1, integer=True, description="discs in series")
        J = self.parameter("J", 2, min=1, integer=True, description="discs in parallel")
        wob = self.parameter("wob", 10e3, "N", min=0.0, max=100e3, description="static weight on bit")
        p = compliant_parameters(self)
        top = self.add(PneumaticTopDrive("top", wob, LDS_TOP_MASS))
        pvard = self.add(PVARDTool("pvard", None, I, J, p.zeta, p.mu_e, p.mu_s, top.weight, top.m, rubbers=LDS_RUBBERS,
                                   spring=number, friction_law=p.law))
        delta = assemble_compliant(self, top, pvard, p)
        self.output("stroke_used", delta / LDS_STROKE_LIMIT, description="stack compression / 32 mm tool travel")


def rock_parameters(system):
    """The rock's parameters of a system, in the order every system declares them: amplitude,
    rpm, ramp, lobes (as :class:`BitRock` takes them)."""
    amplitude = system.parameter("amplitude", 0.5e-3, "m", min=0.0, description="rock displacement amplitude")
    rpm = system.parameter("rpm", OPERATING_RPM, "rpm", min=0.0, max=MAX_RPM, description="rotary speed")
    return amplitude, rpm, ramp_parameter(system, RAMP), lobes_parameter(system, 1)


def compliant_parameters(system):
    """The parameters a system with the p-VARD tool declares after its stack and its weight on
    bit, in this order (the FMUs' value references follow it): zeta, the rock's, the stack's
    friction (mu_e, mu_s, the law) and the bit's contact."""
    zeta = system.parameter("zeta", 0.15, min=0.0, max=MAX_ZETA, description="rubber damping ratio")
    rock = rock_parameters(system)
    mu_e = system.parameter("mu_e", 0.0, min=0.0, max=1.0, description="edge friction coefficient")
    mu_s = system.parameter("mu_s", 0.0, min=0.0, max=1.0, description="surface friction coefficient")
    return SimpleNamespace(zeta=zeta, rock=rock, mu_e=mu_e, mu_s=mu_s, law=friction_law_parameter(system, ENERGY),
                           contact=contact_parameter(system, BILATERAL))


def assemble_compliant(system, top, pvard, p):
    """Top drive - p-VARD - drill string (lower body, string, bit, formation) - rock, with the
    :func:`compliant_parameters` ``p``; returns the stack compression."""
    drill = system.add(DrillString("drill", top.weight, contact=p.contact))
    rock = system.add(BitRock("rock", *p.rock))
    system.connect(top.flange_b, pvard.flange_a)
    system.connect(pvard.flange_b, drill.flange_a)
    system.connect(drill.flange_b, rock.flange)
    system.bind(pvard.s_rel_offset, drill.lower.s_start - top.s_start)
    system.output("x_top", top.s, "m", description="top-mass displacement from its static equilibrium, down")
    delta = system.output("delta_stack", pvard.delta, "m", description="stack compression, positive compressed")
    system.output("F_bit", drill.F_bit, "N", description="bit-rock force, compression positive")
    return delta

