"""Tests of pvard_cosim.physics, the disc-spring library: every expected number is derived in the test."""

import math
from math import inf as INF, nan as NAN

import numpy as np
import pytest

from pvard_cosim.physics import (
    INCH, MM, DiscSpring, DrillString, FrictionGeometry, SpringStack, formation_stiffness, lab_damping,
    spring, top_mass, weight_on_bit, zhong_rubber,
)
from pvard_cosim.physics.fatigue import preload_ok
from pvard_cosim.physics.friction import ENERGY, STUDY as STUDY_LAW
from pvard_cosim.physics.units import G

# Figures 20 and 40-42 of the study: H = 1.7, r1 = 18.08, r2 = 24.45 mm.
STUDY = dict(outer_diameter=48.9 * MM, inner_diameter=36.16 * MM, height=1.7 * MM)


def study_disc(thickness_mm):
    return DiscSpring(thickness=thickness_mm * MM, **STUDY)


def study_disc_by_ratio(h_over_t):
    return study_disc(1.7 / (1 + h_over_t))  # H fixed, h = H - t = (h/t) t


def test_load_is_zero_at_rest_and_slope_is_the_analytic_initial_stiffness():
    disc = spring("SDS")
    # eq. i at small delta: P ~ E delta / ((1 - nu^2) r2^2) (h^2 t/M + t^3/N)
    expected = disc.E / ((1 - disc.nu**2) * disc.r2**2) * (
        disc.free_height**2 * disc.thickness * disc.inv_M + disc.thickness**3 * disc.inv_N)
    step = disc.free_height * 1e-6
    assert disc.load(0.0) == 0.0
    assert disc.load(step) / step == pytest.approx(expected, rel=1e-5)  # O(step/h) curvature error
    assert disc.initial_stiffness == pytest.approx(expected, rel=1e-12)


def test_constants_M_and_N_of_eq_ii_iii():
    disc = study_disc(0.5)
    g = 24.45 / 18.08
    assert disc.diameter_ratio == pytest.approx(g)
    assert disc.inv_M == pytest.approx(((g + 1) / (g - 1) - 2 / math.log(g)) * math.pi * (g / (g - 1)) ** 2)
    assert disc.inv_N == pytest.approx(math.pi / 6 * math.log(g) * (g / (g - 1)) ** 2)


@pytest.mark.parametrize("series, parallel", [(1, 1), (3, 1), (1, 4), (20, 2)])
def test_stack_is_J_times_the_disc_at_delta_over_I(series, parallel):
    disc = spring("SDS")
    stack = SpringStack(disc, series, parallel)
    delta = np.linspace(0, stack.stroke, 50)
    np.testing.assert_allclose(stack.load(delta), parallel * disc.load(delta / series), rtol=1e-12)
    assert stack.stroke == pytest.approx(series * disc.free_height)


def test_stack_does_not_pull_in_tension():
    stack = SpringStack(spring("SDS"), 5, 2, mu_edge=0.3, mu_surface=0.3)
    tension = -np.linspace(1e-6, 5e-3, 20)
    for direction in (1.0, -1.0, 0.3):
        assert np.all(stack.load(tension, direction) == 0.0)
    assert np.all(stack.tangent_stiffness(tension) == 0.0)


def test_flat_stack_stiffens_to_the_solid_stiffness():
    stack = SpringStack(spring("SDS"), 20, 1)
    beyond = np.array([1e-6, 1e-5, 1e-4])
    rise = stack.load(stack.stroke + beyond) - stack.load(stack.stroke)
    np.testing.assert_allclose(rise, DrillString.sds().stiffness * beyond, rtol=1e-9)
    # default solid stiffness is the SDS string's AE/l: (pi/4)(1^2 - 0.75^2) in^2 * 200 GPa / 12 in
    assert stack.solid_stiffness == pytest.approx(math.pi / 4 * 0.4375 * INCH**2 * 200e9 / (12 * INCH))
    assert stack.tangent_stiffness(stack.stroke * 1.01) == stack.solid_stiffness


def test_force_adjusting_disc_has_a_falling_branch_and_high_load_disc_does_not():
    def slopes(disc):
        d = np.linspace(0, disc.free_height, 400)
        return disc.stiffness(d)

    assert slopes(study_disc_by_ratio(2.4)).min() < 0
    assert slopes(study_disc_by_ratio(0.5)).min() > 0


@pytest.mark.parametrize("ratio, expected", [
    (0.5, "high-load"), (1.0, "standard"), (1.4, "force-limiting"), (2.4, "force-adjusting")])
def test_spring_class_of_the_study_examples(ratio, expected):
    disc = study_disc_by_ratio(ratio)
    assert disc.h_over_t == pytest.approx(ratio)
    assert disc.spring_class == expected


def test_friction_loop_opens_with_mu_and_closes_without():
    disc = study_disc(0.5)
    delta = np.linspace(1e-6, 3 * disc.free_height, 200)
    widths = []
    for mu in (0.0, 0.1, 0.3):
        stack = SpringStack(disc, 3, 2, mu_edge=mu, mu_surface=mu)
        loading, unloading, frictionless = stack.load(delta, 1), stack.load(delta, -1), stack.load(delta, 0)
        assert np.all(loading >= frictionless) and np.all(frictionless >= unloading)
        widths.append(np.max(loading - unloading))
    assert widths[0] == 0.0
    assert 0 < widths[1] < widths[2]


def test_no_surface_friction_with_a_single_disc_in_parallel():
    disc = study_disc(0.5)
    delta = np.linspace(0, 2 * disc.free_height, 50)
    edge_only = SpringStack(disc, 2, 1, mu_edge=0.2, mu_surface=0.0).load(delta, 1)
    with_surface = SpringStack(disc, 2, 1, mu_edge=0.2, mu_surface=0.9).load(delta, 1)
    np.testing.assert_array_equal(edge_only, with_surface)
    stacked = SpringStack(disc, 2, 2, mu_edge=0.2, mu_surface=0.9).load(delta[1:], 1)
    assert np.all(stacked > SpringStack(disc, 2, 2, mu_edge=0.2).load(delta[1:], 1))


def test_the_studys_friction_law_follows_eq_xxiii_to_xxv_as_written():
    disc, (I, J, mu_e, mu_s) = study_disc(0.5), (3, 2, 0.3, 0.1)
    g = FrictionGeometry.of(disc)
    stack = SpringStack(disc, I, J, mu_e, mu_s, friction_law=STUDY_LAW)
    d = 0.4 * disc.free_height
    p_m = disc.load(d)
    phi_now = g.phi * (1 - d / g.travel)  # Table 5
    delta_p = (2 * p_m * mu_e * g.edge_slip + I * (J - 1) * p_m * math.cos(phi_now) * mu_s * g.surface_slip) / g.travel
    assert stack.load(I * d, 1) == pytest.approx(J * p_m + delta_p, rel=1e-12)
    assert stack.load(I * d, -1) == pytest.approx(J * p_m - delta_p, rel=1e-12)


def test_the_friction_loop_encloses_the_energy_the_sliding_contacts_dissipate():
    # a quasi-static cycle to flat and back: the loop's area must equal what the contacts
    # dissipate, counted on their own from the slips (docs/friction.md): I (J - 1) nested
    # interfaces each pressed by the group's load J P_m cos(phi') over du_s (every cut through a
    # group carries its load), and the two end edges pressed by J P_m over du_e. The study's
    # eq. xxv counts one disc's load at an interface, and the surface term I times.
    disc, (I, J, mu_e, mu_s) = study_disc(0.5), (4, 3, 0.2, 0.3)
    g = FrictionGeometry.of(disc)
    d = np.linspace(0.0, disc.free_height, 4001)
    p_m = disc.load(d)
    surface = I * (J - 1) * mu_s * np.trapezoid(J * p_m * np.cos(g.phi * (1 - d / g.travel)), d) * g.surface_slip / g.travel
    edges = 2 * mu_e * J * np.trapezoid(p_m, d) * g.edge_slip / g.travel
    dissipated = 2 * (surface + edges)  # compressing and relaxing
    # the study's law puts one disc's load P_m (not J P_m) at every contact and the whole stack's
    # energy over one disc's deflection (I times): I / J of what its contacts dissipate
    for law, expected in ((ENERGY, dissipated), (STUDY_LAW, dissipated * I / J)):
        stack = SpringStack(disc, I, J, mu_e, mu_s, friction_law=law)
        area = np.trapezoid(stack.load(I * d, 1) - stack.load(I * d, -1), I * d)
        assert area == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("parallel", [1, 2, 3])
def test_the_friction_share_of_the_load_depends_on_J_not_on_I(parallel):
    disc = spring("SDS")
    shares = []
    for series in (1, 5, 20, 25):
        stack = SpringStack(disc, series, parallel, mu_edge=0.1, mu_surface=0.3)
        d = 0.5 * stack.stroke
        shares.append(stack.load(d, 1) / stack.load(d, 0) - 1)
    # the edge friction is shared by the series discs: only the surface term stays
    surface = [s - 2 * 0.1 * FrictionGeometry.of(disc).edge_slip / FrictionGeometry.of(disc).travel / series
               for s, series in zip(shares, (1, 5, 20, 25))]
    np.testing.assert_allclose(surface, surface[0], rtol=1e-12, atol=1e-15)
    study = [SpringStack(disc, n, parallel, mu_surface=0.3, friction_law=STUDY_LAW) for n in (1, 20)]
    grown = [s.load(0.5 * s.stroke, 1) / s.load(0.5 * s.stroke, 0) - 1 for s in study]
    assert grown[1] == pytest.approx(20 * grown[0], rel=1e-12)


# DIN 2093 / EN 16983 series A disc 40 x 20.4 x 2.25, l0 = 3.15 mm (the standard's dimension
# table): a stiff, thick disc of the kind the handbooks' friction rules are written for.
DIN_A40 = dict(outer_diameter=40 * MM, inner_diameter=20.4 * MM, thickness=2.25 * MM, height=3.15 * MM)


@pytest.mark.parametrize("mu", [0.1, 0.15])
def test_the_friction_per_nested_interface_is_in_the_handbooks_band(mu):
    # Disc-spring practice: roughly 2-5 % more force per parallel interface, of the set's load,
    # about 3 % for lubricated steel (Springmasters, "Stacking disc springs in parallel":
    # springmasters.com/disc-springs/stacking-in-parallel.html; DIN EN 16984's parallel set,
    # F n / (1 - w_M (n - 1) - w_R)). Per interface, the energy-consistent law adds
    # mu cos(phi') u_s / travel of the set's load (docs/friction.md); a set of two has one.
    disc = DiscSpring(**DIN_A40)
    pair = SpringStack(disc, 1, 2, mu_surface=mu)
    d = 0.5 * pair.stroke
    per_interface = (pair.load(d, 1) - pair.load(d, 0)) / pair.load(d, 0)
    assert 0.02 <= per_interface <= 0.05


def test_an_unknown_friction_law_is_refused():
    with pytest.raises(ValueError, match=r"friction_law = 2 is not one of 0 \(energy-consistent\), 1 \(the study's"):
        SpringStack(spring("SDS"), 20, 1, friction_law=2)


def test_edge_and_surface_slip_of_the_figure_40_geometry():
    disc = study_disc(0.5)
    g = FrictionGeometry.of(disc)
    width, t, H = disc.r2 - disc.r1, disc.thickness, disc.height
    assert math.tan(g.phi) == pytest.approx((H - t * math.cos(g.phi)) / (width - t * math.sin(g.phi)))  # eq. xvi
    assert 0 < g.edge_slip < t and 0 < g.surface_slip < t
    assert g.surface_slip == pytest.approx(t * math.sin(g.phi))
    assert g.travel == pytest.approx(H - t * math.cos(g.phi))


def test_tangent_stiffness_matches_finite_differences_with_friction():
    stack = SpringStack(study_disc(0.5), 3, 2, mu_edge=0.3, mu_surface=0.3)
    delta = np.linspace(0.05, 0.95, 7) * stack.stroke
    step = stack.stroke * 1e-7
    for direction in (1.0, -1.0):
        numeric = (stack.load(delta + step, direction) - stack.load(delta - step, direction)) / (2 * step)
        np.testing.assert_allclose(stack.tangent_stiffness(delta, direction), numeric, rtol=1e-6)


def test_static_deflection_inverts_the_load_curve_and_refuses_overload():
    stack = SpringStack(spring("SDS"), 20, 1)
    load = weight_on_bit(2)
    delta = stack.static_deflection(load)
    assert 0 < delta < stack.stroke
    assert stack.load(delta) == pytest.approx(load, rel=1e-12)
    with pytest.raises(ValueError, match=r"exceeds what the stack carries before it is flat: 1606\.\d+ N"):
        stack.static_deflection(1.01 * stack.capacity)


def test_static_deflection_stays_on_the_rising_branch_of_a_force_adjusting_stack():
    stack = SpringStack(study_disc_by_ratio(2.4), 2, 2)
    top, capacity = stack.peak()
    assert top < stack.stroke  # the peak lies before flat
    delta = stack.static_deflection(0.9 * capacity)
    assert delta < top and stack.load(delta) == pytest.approx(0.9 * capacity)


def test_weight_on_bit_and_top_mass_from_plates():
    assert weight_on_bit(0) == pytest.approx(831.3)
    assert weight_on_bit(3) - weight_on_bit(2) == pytest.approx(148.7)
    assert top_mass(2) == pytest.approx((831.3 + 2 * 148.7) / G)


def test_drill_string_lumped_parameters():
    string = DrillString.sds()
    assert string.lumped_mass == pytest.approx(0.58 / 3)
    # the damping ratio is modal: referred to the body vibrating on the string
    assert string.damping_on(115.0) == pytest.approx(2 * 0.01 * math.sqrt(string.stiffness * 115.0))


def test_formation_stiffness_of_a_flat_punch():
    # Boussinesq: k = 2 E a / (1 - nu^2); doubling the bit doubles it
    assert formation_stiffness(30e9, 0.25, 0.04) == pytest.approx(2 * 30e9 * 0.02 / (1 - 0.0625))
    assert formation_stiffness(bit_diameter=0.07) == pytest.approx(2 * formation_stiffness(bit_diameter=0.035))


def test_lab_rubbers_in_series_divide_the_damping():
    one = lab_damping(0.15, 6e4, 115.0, rubbers=1)
    assert one == pytest.approx(2 * 0.15 * math.sqrt(6e4 * 115.0))
    assert lab_damping(0.15, 6e4, 115.0, rubbers=3) == pytest.approx(one / 3)


def test_zhong_law_in_si_and_its_refusal():
    k, c = zhong_rubber(0.5e-3, 15.0)
    a, f = 0.5, 15.0  # eq. x-xi in mm and Hz
    assert k == pytest.approx(1e6 * (0.43*a*a*f*f - 9.22*a*a*f - 0.19*a*f*f + 45.75*a*a - 10.57*a - 1.59*f*f + 43.87*f - 224.7))
    assert c == pytest.approx(1e3 * (0.02*a*a*f*f - 1.45*a*a*f + 0.15*a*f*f + 40.45*a*a - 90.09*a - 0.70*f*f + 14.63*f - 3.95))
    assert k > 0 and c > 0
    # at 0.5 mm, 5 Hz eq. x sums to 2.6875 - 11.525 - 2.375 + 11.4375 - 5.285 - 39.75 + 219.35 - 224.7
    with pytest.raises(ValueError, match=r"frequency = 5 Hz gives k = -50\.16 kN/mm"):
        zhong_rubber(0.5e-3, 5.0)


def test_catalogue_matches_table_6_and_the_sds_spring():
    sds = spring("McMaster 9712K86")
    assert (sds.inner_diameter, sds.outer_diameter) == pytest.approx((0.755 * INCH, 1.5 * INCH))
    assert (sds.thickness, sds.height) == pytest.approx((0.045 * INCH, 0.093 * INCH))
    for number, h_over_t in zip(range(1, 5), (1.00, 0.62, 0.50, 0.25)):  # Table 6's last column
        assert spring(f"LDS #{number}").h_over_t == pytest.approx(h_over_t, abs=0.006)
    with pytest.raises(ValueError, match="not in the catalogue"):
        spring("LDS-5")


GOOD = dict(outer_diameter=40e-3, inner_diameter=20e-3, thickness=1e-3, height=2e-3)


@pytest.mark.parametrize("make, message", [
    (lambda: DiscSpring(**{**GOOD, "inner_diameter": 40e-3}), r"inner_diameter = 0\.04 is outside the allowed range \(0, 0\.04\)"),
    (lambda: DiscSpring(**{**GOOD, "inner_diameter": 50e-3}), r"inner_diameter = 0\.05 is outside"),
    (lambda: DiscSpring(**{**GOOD, "thickness": 0.0}), r"thickness = 0 is outside the allowed range \(0, inf\)"),
    (lambda: DiscSpring(**{**GOOD, "height": 1e-3}), r"height = 0\.001 is outside the allowed range \(0\.001, inf\)"),
    (lambda: DiscSpring(**{**GOOD, "thickness": 12e-3, "height": 13e-3}), r"annulus width .* must exceed thickness"),
    (lambda: DiscSpring(**GOOD, nu=0.5), r"nu = 0\.5 is outside the allowed range \[0, 0\.5\)"),
    (lambda: DiscSpring(**GOOD, E=-1.0), r"E = -1 is outside"),
    (lambda: SpringStack(DiscSpring(**GOOD), series=0), r"series \(I\) = 0 must be a whole number from 1 to 2147483647"),
    (lambda: SpringStack(DiscSpring(**GOOD), series=2.5), r"series \(I\) = 2\.5 must be a whole number from 1 to 2147483647"),
    (lambda: SpringStack(DiscSpring(**GOOD), parallel=0), r"parallel \(J\) = 0 must be a whole number from 1 to 2147483647"),
    (lambda: SpringStack(DiscSpring(**GOOD), mu_edge=-0.1), r"mu_edge = -0\.1 is outside the allowed range \[0, 1\]"),
    (lambda: SpringStack(DiscSpring(**GOOD), mu_surface=1.5), r"mu_surface = 1\.5 is outside"),
    (lambda: SpringStack(DiscSpring(**GOOD), solid_stiffness=0.0), r"solid_stiffness = 0 is outside"),
    (lambda: SpringStack(DiscSpring(**GOOD)).load(1e-4, direction=2.0), r"direction = 2\.0 is outside the allowed range \[-1, 1\]"),
    (lambda: SpringStack(DiscSpring(**GOOD)).static_deflection(-1.0), r"load = -1\.0 must be finite and >= 0 N"),
    (lambda: lab_damping(-0.1, 1e5, 10.0), r"zeta = -0\.1 is outside the allowed range \[0, inf\)"),
    (lambda: lab_damping(0.1, 1e5, 10.0, rubbers=0), r"rubbers = 0 must be a whole number from 1 to 2147483647"),
    (lambda: zhong_rubber(0.0, 10.0), r"amplitude = 0 is outside"),
    (lambda: weight_on_bit(-1), r"plates = -1 must be a whole number from 0 to 2147483647"),
    (lambda: weight_on_bit(1.5), r"plates = 1\.5 must be a whole number from 0 to 2147483647"),
    (lambda: DrillString(1e-2, 2e-2, 0.3, 0.5), r"inner_diameter = 0\.02 is outside the allowed range \[0, 0\.01\)"),
    (lambda: DrillString(1e-2, 5e-3, 0.3, 0.5, zeta=-0.01), r"zeta = -0\.01 is outside"),
    (lambda: formation_stiffness(bit_diameter=0.0), r"bit_diameter = 0 is outside"),
])
def test_bad_input_is_refused_with_name_value_and_range(make, message):
    with pytest.raises(ValueError, match=message):
        make()


@pytest.mark.parametrize("make, message", [
    (lambda: DiscSpring(INF, 0.02, 0.001, 0.002), r"outer_diameter = inf is outside the allowed range \(0, inf\)"),
    (lambda: DiscSpring(0.04, 0.02, 0.001, 0.002, E=INF), r"E = inf is outside"),
    (lambda: DiscSpring(0.04, 0.02, 0.001, INF), r"height = inf is outside"),
    (lambda: SpringStack(spring("SDS"), NAN, 1), r"series \(I\) = nan must be a whole number from 1 to 2147483647"),
    (lambda: SpringStack(spring("SDS"), 20, 1, solid_stiffness=INF), r"solid_stiffness = inf is outside"),
    (lambda: SpringStack("9712K86", 20, 1), r"disc = '9712K86' must be a DiscSpring \(the catalogue's: spring"),
    (lambda: SpringStack(spring("SDS"), 20, 1).load(NAN), r"deflection = nan must be finite"),
    (lambda: DrillString(**{**DrillString.sds().__dict__, "length": INF}), r"length = inf is outside"),
], ids=["diameter", "E", "height", "I-nan", "solid", "name", "load-nan", "string"])
def test_physics_constructors_refuse_non_finite_values_by_name(make, message):
    with pytest.raises(ValueError, match=message):
        make()


# --- a disc asked beyond its law ----------------------------------------------------------------

DISC = spring("9712K86")


@pytest.mark.parametrize("call, message", [
    (lambda: DISC.load(3 * DISC.free_height), r"deflection = 0.00365\d* m is beyond flat \(h = 0.00121\d* m\)"),
    (lambda: DISC.load(math.nan), r"deflection = nan must be a finite number"),
    (lambda: DISC.stiffness(math.nan), r"deflection = nan must be a finite number"),
    (lambda: DISC.load(np.array([0.0, 2 * DISC.free_height])), r"is beyond flat"),
    (lambda: preload_ok(DISC, math.nan), r"static_deflection = nan must be a deflection in \[0, 0.00121\d*\] m"),
    (lambda: preload_ok(DISC, -1.0), r"static_deflection = -1.0 must be a deflection"),
], ids=["3 h0", "load nan", "stiffness nan", "array beyond flat", "preload nan", "preload negative"])
def test_a_disc_is_asked_only_where_its_law_holds(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_a_disc_up_to_flat_is_eq_i_and_unpressed_carries_nothing():
    assert DISC.load(DISC.free_height) == pytest.approx(DISC.flat_load, rel=1e-12)
    assert DISC.load(-1e-4) == 0.0


def test_a_disc_whose_load_is_beyond_floating_point_is_refused_by_name():
    with pytest.raises(ValueError, match=r"disc 1e\+297 x 1 x 0.1 m \(H = 0.2 m\): its load \(eq. i\) is beyond floating"):
        DiscSpring(outer_diameter=1e297, inner_diameter=1.0, thickness=0.1, height=0.2)
