"""One-dimensional translational mechanics, after Modelica.Mechanics.Translational.

Axis: +s points down the string (the drilling direction), so gravity acts along +s. A flange
carries the velocity ``v`` and the cut force ``f`` acting on the component, positive along +s.
Positions are states of the bodies (``s``, measured from the static equilibrium) and of the
compliances (``s_rel``, the elongation from the unloaded length): the bond-graph integral
causality, which is what lets a compliant element be its own FMU.

A run starts at static equilibrium unless the start parameters say otherwise: a body's
``s_start`` and ``v_start``, a compliance's ``s_rel_offset`` (its elongation beyond the static
one). An assembly binds each offset to the ``s_start`` of the bodies at its ends, so that a start
off equilibrium (e.g. on the linearised periodic response) is consistent.
"""

import sympy as sp

from pvard_cosim.blocks import Component, der
from pvard_cosim.physics.units import G


class Mass(Component):
    """Sliding mass under gravity.

    Parameters: m [kg]; s_start [m], v_start [m/s] position (from the static equilibrium) and
    velocity at t = 0
    States: s [m] position from the static equilibrium, v [m/s] velocity
    Connectors: flange_a (top), flange_b (bottom)
    """

    def __init__(self, name, m=1.0, flanges=("flange_a", "flange_b")):
        super().__init__(name)
        self.build(m, flanges)

    def build(self, m, flanges, force=0.0):
        """Declare the body; ``force`` is an applied force along +s besides gravity."""
        m = self.parameter("m", m, "kg", min=0.0, min_open=True, description="mass")
        s0 = self.parameter("s_start", 0.0, "m", description="position at t = 0, from the static equilibrium")
        v0 = self.parameter("v_start", 0.0, "m/s", description="velocity at t = 0")
        ends = [self.flange(n) for n in flanges]
        # nominals: the study's excitation, 0.5-2 mm at up to 600 rpm (a omega ~ 0.1 m/s)
        s = self.variable("s", "m", start=s0, description="position from the static equilibrium, down", nominal=1e-3)
        v = self.variable("v", "m/s", start=v0, description="velocity, down", nominal=0.1)
        self.equation(der(s), v)
        self.equation(m * der(v), sum(e.f for e in ends) + m * G + force)
        for end in ends:
            self.equation(end.v, v)


class PartialTwoFlanges(Component):
    """A massless element between two flanges: ``f`` is its tension (flange_b.f = f,
    flange_a.f = -f); ``v_rel`` its rate of elongation."""

    def __init__(self, name):
        super().__init__(name)
        self.flange_a = self.flange("flange_a")
        self.flange_b = self.flange("flange_b")
        self.v_rel = self.variable("v_rel", "m/s", description="elongation rate flange_b.v - flange_a.v")
        self.f = self.variable("f", "N", description="tension (compression is negative)")
        self.equation(self.v_rel, self.flange_b.v - self.flange_a.v)
        self.equation(self.flange_b.f, self.f)
        self.equation(self.flange_a.f, -self.f)


class PartialCompliant(PartialTwoFlanges):
    """A massless compliant element with its elongation ``s_rel`` as a state. A subclass that
    carries a static load starts ``s_rel`` at the deflection it causes plus ``s_rel_offset``."""

    def __init__(self, name):
        super().__init__(name)
        self.s_rel_offset = self.parameter("s_rel_offset", 0.0, "m",
                                           description="elongation at t = 0 beyond the static deflection")
        self.s_rel = self.variable("s_rel", "m", start=self.s_rel_offset, description="elongation from the unloaded length")
        self.equation(der(self.s_rel), self.v_rel)


class SpringDamper(PartialCompliant):
    """Linear spring and damper in parallel, compressed by ``static_load`` at rest.

    Parameters: c [N/m], d [N.s/m], static_load [N]
    States: s_rel [m]
    """

    def __init__(self, name, c, d, static_load=0.0):
        super().__init__(name)
        self.c = c = self.parameter("c", c, "N/m", min=0.0, min_open=True, description="stiffness")
        self.d = d = self.parameter("d", d, "N.s/m", min=0.0, description="damping")
        load = self.parameter("static_load", static_load, "N", description="compression at rest")
        # nominal: the static deflection, or a micrometre for an unloaded element
        self.set_start(self.s_rel, -load / c + self.s_rel_offset, nominal=sp.Max(load / c, 1e-6))
        self.equation(self.f, self.tension(c * self.s_rel + d * self.v_rel))

    def tension(self, linear):
        """The element's tension given the linear spring-damper law (a subclass may bound it)."""
        return linear


class Damper(PartialTwoFlanges):
    """Linear damper. Parameters: d [N.s/m]."""

    def __init__(self, name, d):
        super().__init__(name)
        d = self.parameter("d", d, "N.s/m", min=0.0, description="damping")
        self.equation(self.f, d * self.v_rel)
