"""The rig around the p-VARD tool: weight on bit (chapter 4.2.1), the lumped drill string
(eq. viii-ix) and the formation the bit presses on (chapter 4.2.4)."""

import math
from dataclasses import dataclass

from .backend import NUMPY
from .checks import check_count, check_positive, check_range
from .units import G, INCH, KN

LOWER_BODY_MASS = 10.0  # kg: the p-VARD lower body of the compliant SDS (Table 2)
SDS_RUBBERS = 3         # lab rubbers in series in the SDS tool (Table 2)
LDS_RUBBERS = round(2.0 / 0.25)  # 2 in of 0.25 in neoprene rings in series (6.2.5)
LDS_STROKE_LIMIT = 32e-3  # m: the axial travel the LDS tool's key slots allow (6.2.2)
LDS_STACK_SPACE = 5.0 * INCH  # m: the length the LDS tool gives its spring stack (chapter 6)
# The study gives no moving mass for the LDS top drive; its cylinders set the WOB whatever the
# mass, which enters only the dynamics and the rubber law. Assumed: 200 kg.
LDS_TOP_MASS = 200.0
FORMATION_DAMPING_RATIO = 0.01  # parasitic damping of the formation spring, on the bit mass

# The fastest rotary speed a model accepts: twice the rigid SDS string's axial resonance
# (about 10 100 rpm), the highest excitation any of the study's systems responds to; beyond it the
# one-mode string says nothing and a sweep point costs hours (it samples every revolution).
MAX_RPM = 20000.0
# Revolutions over which the rock's motion rises from rest (BitRock): one is enough to start the
# bit-formation mode (~13 kHz) without a ring at every speed the models accept.
RAMP = 1.0
# The largest rubber damping ratio a model accepts: the study's rubbers run 0.05-1 (critical); a
# hundred times critical is no rubber, and beyond ~1e150 the damping coefficient is not finite.
MAX_ZETA = 100.0
MAX_LOBES = 12  # rock excitations per revolution a model accepts (1 in the study; a bit's cutters)

SDS_SPEEDS = (300.0, 600.0)  # the SDS "only has two rotary speeds" (start of chapter 6)

# The SDS operating point every entry starts from (the FMUs' defaults, the CLI, the API, the
# report): the study's Figures 33-35 stack (I = 20, J = 1) loaded by no suspended plate, as the
# study's claims imply (the main job's readings stage ranks plates 0-4 by the claims each
# reproduces: docs/study.md), at the lower of the SDS's two speeds. The LDS, which runs any speed,
# starts at the same speed.
OPERATING_PLATES = 0
OPERATING_RPM = SDS_SPEEDS[0]

WOB_INTERCEPT = 0.8313 * KN  # mechanism, drill motor and swivel [N] (chapter 4.2.1)
WOB_PER_PLATE = 0.1487 * KN  # one suspended plate [N]


def weight_on_bit(plates):
    """Static WOB [N] of the SDS with ``plates`` suspended plates: W = 0.8313 + 0.1487 n kN."""
    return WOB_INTERCEPT + WOB_PER_PLATE * check_count("plates", plates, low=0)


def top_mass(plates):
    """The mass whose weight is the WOB: W/g [kg]."""
    return weight_on_bit(plates) / G


@dataclass(frozen=True)
class DrillString:
    """A steel pipe as one stiff spring with damping and a one-third lumped mass (eq. viii-ix).

    ``mass`` is the whole string's mass (Table 2: 0.58 kg for the SDS string, couplings included);
    ``zeta`` the string's damping ratio, 0.01 for small steel pipes [37]: a modal damping ratio,
    so it is referred to the mode the string's compliance makes, the body that vibrates on it
    (:meth:`damping_on`). On the string's own lumped mass (0.19 kg) it would leave the top mass
    of the rigid string at zeta = 0.0004, a peak no steel string has.
    """

    outer_diameter: float
    inner_diameter: float
    length: float
    mass: float
    E: float = 200e9
    zeta: float = 0.01

    def __post_init__(self):
        check_positive("outer_diameter", self.outer_diameter)
        check_range("inner_diameter", self.inner_diameter, 0.0, self.outer_diameter, high_open=True)
        check_positive("length", self.length)
        check_positive("mass", self.mass)
        check_positive("E", self.E)
        check_range("zeta", self.zeta, 0.0)

    @classmethod
    def sds(cls):
        """The SDS string of Table 2: 1 in OD, 0.75 in ID, 12 in long, 0.58 kg."""
        return cls(1.0 * INCH, 0.75 * INCH, 12.0 * INCH, 0.58)

    @property
    def area(self):
        return math.pi / 4 * (self.outer_diameter**2 - self.inner_diameter**2)

    @property
    def stiffness(self):
        """k = AE/l (eq. viii)."""
        return self.area * self.E / self.length

    @property
    def lumped_mass(self):
        """m = mass/3 (eq. ix)."""
        return self.mass / 3

    def damping_on(self, mass):
        """c = 2 zeta sqrt(k m) [N s/m]: the ratio zeta for ``mass`` [kg] vibrating on the string."""
        return damping_coefficient(self.zeta, self.stiffness, check_positive("mass", mass))


def damping_coefficient(zeta, stiffness, mass, xp=NUMPY):
    """c = 2 zeta sqrt(k m): the viscous damping that gives a spring-mass the ratio zeta."""
    return 2 * zeta * xp.sqrt(stiffness * mass)


# The study gives no formation stiffness. We take the bit as a rigid flat punch of the bit's
# radius on an elastic half-space (Boussinesq): k = 2 E a / (1 - nu^2). The SDS drills
# fine-grained concrete of UCS ~ 50 MPa with a 35 mm bit [24]; ACI 318 puts its modulus at
# E = 4700 sqrt(50) MPa = 33.2 GPa, with nu = 0.2.
ROCK_MODULUS = 4700e6 * math.sqrt(50.0)
ROCK_POISSON = 0.2
SDS_BIT_DIAMETER = 35e-3


def formation_stiffness(E=ROCK_MODULUS, nu=ROCK_POISSON, bit_diameter=SDS_BIT_DIAMETER):
    """Contact stiffness [N/m] of a flat bit of ``bit_diameter`` on rock of modulus ``E``."""
    check_positive("E", E)
    check_range("nu", nu, 0.0, 0.5, high_open=True)
    check_positive("bit_diameter", bit_diameter)
    return 2 * E * (bit_diameter / 2) / (1 - nu**2)
