"""Tests of pvard_cosim.blocks, the equation-block language: causalisation and its structural errors."""

import pytest
import sympy as sp

from pvard_cosim.blocks import Component, StructuralError, causalize, flatten
from pvard_cosim.models.translational import Damper, Mass, SpringDamper
from pvard_cosim.physics.units import G


def assembly(*parts, chain=True):
    class Assembly(Component):
        def __init__(self):
            super().__init__("Assembly")
            added = [self.add(p) for p in parts]
            for upper, lower in zip(added, added[1:]):
                self.connect(upper.flange_b, lower.flange_a)
    return Assembly()


def names(model, mapping):
    return {model.name_of(k): v for k, v in mapping.items()}


def test_mass_spring_mass_causalizes_to_newtons_law():
    top, spring, bottom = Mass("top", 2.0), SpringDamper("spring", 500.0, 3.0, static_load=2.0 * G), Mass("bottom", 5.0)
    model = causalize(flatten(assembly(top, spring, bottom)))
    assert sorted(model.name_of(x) for x in model.states) == ["bottom.s", "bottom.v", "spring.s_rel", "top.s", "top.v"]
    f = names(model, model.explicit)
    c, d, m_top = spring.c, spring.d, top.m
    tension = c * spring.s_rel + d * (bottom.v - top.v)
    # the spring's tension pulls the upper mass down and the lower one up
    assert sp.simplify(f["der(top.v)"] - (tension + m_top * G) / m_top) == 0
    assert sp.simplify(f["der(bottom.v)"] - (-tension + bottom.m * G) / bottom.m) == 0
    assert sp.simplify(f["der(spring.s_rel)"] - (bottom.v - top.v)) == 0


def test_spring_starts_deflected_by_its_static_load():
    spring = SpringDamper("spring", 500.0, 3.0, static_load=10.0)
    model = causalize(flatten(assembly(Mass("top", 1.0), spring, Mass("bottom", 1.0))))
    start = model.start[spring.s_rel]
    values = {spring.static_load: 10.0, spring.c: 500.0, spring.s_rel_offset: 0.0}
    assert float(start.xreplace(values)) == pytest.approx(-10.0 / 500.0)
    # started off equilibrium, its elongation is the static one plus the offset
    assert float(start.xreplace({**values, spring.s_rel_offset: 1e-3})) == pytest.approx(-10.0 / 500.0 + 1e-3)


def test_two_masses_rigidly_connected_are_refused_with_the_states_and_the_remedy():
    with pytest.raises(StructuralError) as error:
        causalize(flatten(assembly(Mass("upper", 1.0), Mass("lower", 2.0))))
    message = str(error.value)
    assert "structurally singular" in message
    assert "constrain the states lower.v, upper.v algebraically" in message
    assert "upper.flange_b.v - upper.v = 0" in message
    assert "add a compliance (spring) between them" in message


def test_two_dampers_in_series_form_a_solved_algebraic_loop():
    d1, d2 = Damper("d1", 3.0), Damper("d2", 6.0)
    a, b = Mass("a", 1.0), Mass("b", 2.0)
    model = causalize(flatten(assembly(a, d1, d2, b)))
    f = names(model, model.explicit)
    # series dampers: d = d1 d2 / (d1 + d2) on the relative velocity
    series = d1.d * d2.d / (d1.d + d2.d)
    assert sp.simplify(f["der(a.v)"] - (series * (b.v - a.v) + a.m * G) / a.m) == 0
    assert len(model.states) == 4  # no state at the massless node


def test_springs_in_series_need_their_parasitic_damping_not_a_mass():
    # A massless node between two spring-dampers is an algebraic loop in the node velocity
    # (the study adds parasitic damping to its springs for exactly this reason).
    k1, k2 = SpringDamper("k1", 100.0, 1.0), SpringDamper("k2", 300.0, 2.0)
    a, b = Mass("a", 1.0), Mass("b", 1.0)
    model = causalize(flatten(assembly(a, k1, k2, b)))
    assert len(model.states) == 6
    f = names(model, model.explicit)
    # the node moves so that both elements carry the same tension
    node = (k2.c * k2.s_rel - k1.c * k1.s_rel + k1.d * a.v + k2.d * b.v) / (k1.d + k2.d)
    assert sp.simplify(f["der(k1.s_rel)"] - (node - a.v)) == 0


def test_der_of_a_parameter_is_refused():
    from pvard_cosim.blocks import der

    class Bad(Component):
        def __init__(self):
            super().__init__("Bad")
            k = self.parameter("k", 1.0)
            x = self.variable("x")
            self.equation(der(k), x)

    with pytest.raises(StructuralError, match="only variables can be differentiated"):
        causalize(flatten(Bad()))


def test_unknown_interface_flange_is_refused():
    with pytest.raises(StructuralError, match="has no flange"):
        flatten(Mass("m", 1.0), {"flange_c": "velocity"})
