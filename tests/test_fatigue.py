"""Tests of pvard_cosim.physics.fatigue: disc-spring stresses and fatigue life, against the standard's formulas."""

# ... and manufacturers' worked examples (E = 206 GPa, nu = 0.3, as the examples take them).

import math

import numpy as np
import pytest

from pvard_cosim.physics import MM, DiscSpring, spring
from pvard_cosim.physics.fatigue import (FATIGUE_FIT, LONG_LIFE, fatigue_life, preload_ok, stress_constants,
                                         thickness_group)

MPA = 1e6


def disc(outer, inner, t, l0):
    return DiscSpring(outer * MM, inner * MM, t * MM, l0 * MM, E=206e9, nu=0.3)


# SPIROL, "Disc springs: design guide" (spirol.com/assets/files/dsc-disc-spring-design-guide-us.pdf),
# tables computed "per DIN EN 16984": series A 40 x 20.4 x 2.25, l0 = 3.15 mm, and series C
# 40 x 20.4 x 1.0, l0 = 2.3 mm, at s = 0.75 h0: force, sigma_II, sigma_III (the tables round to
# about 1 %: their stated digits).
@pytest.mark.parametrize("dimensions, s, force, sigma_ii, sigma_iii", [
    ((40, 20.4, 2.25, 3.15), 0.675, 6500, 1328, 1112),
    ((40, 20.4, 1.0, 2.3), 0.975, 1017, 305, 1063),
    ((100, 51, 3.5, 6.3), 2.1, 13070, 734, 1049),
    ((63, 31, 3.5, 4.9), 1.05, 15025, 1296, 1047),
], ids=["A40", "C40", "B100", "A63"])
def test_stresses_and_force_match_the_manufacturers_tables(dimensions, s, force, sigma_ii, sigma_iii):
    d = disc(*dimensions)
    sigma = d.stresses(s * MM)
    assert float(d.load(s * MM)) == pytest.approx(force, rel=0.01)  # Almen-Laszlo, eq. i: the same law
    assert sigma["II"] / MPA == pytest.approx(sigma_ii, rel=0.01)
    assert sigma["III"] / MPA == pytest.approx(sigma_iii, rel=0.01)


def test_the_schnorr_handbook_example_2():
    # Schnorr, "Disc springs handy for use", example 2: 60 x 30.5 x 1.5, l0 = 3.5 mm
    d = disc(60, 30.5, 1.5, 3.5)
    np.testing.assert_allclose(stress_constants(d), (0.688, 1.212, 1.365), atol=5e-4)
    # the study's eq. i keeps Almen-Laszlo's own bending constant (N, eq. iii) where the standard's
    # force folds it into K1: the two differ by up to 0.6 % on this disc
    np.testing.assert_allclose(d.load(np.array([0.5, 1.0, 1.5, 2.0]) * MM), [1338, 2058, 2367, 2469], rtol=1e-2)
    assert d.stresses(2.0 * MM)["OM"] / MPA == pytest.approx(-1048, rel=1e-3)


def test_the_stresses_follow_the_standards_formulas_written_from_the_almen_laszlo_constants():
    # an independent evaluation: K1 is Almen-Laszlo's M (1/inv_M, eq. ii); the common factor is
    # the load's prefactor; the points as DIN 2092 writes them
    d = spring("SDS")
    s = np.linspace(0.0, d.free_height, 7)
    k1 = 1 / d.inv_M
    gamma, t, h0 = d.diameter_ratio, d.thickness, d.free_height
    k2 = 6 / math.pi * ((gamma - 1) / math.log(gamma) - 1) / math.log(gamma)
    k3 = 3 / math.pi * (gamma - 1) / math.log(gamma)
    factor = -4 * d.E / (1 - d.nu**2) * t / (k1 * d.outer_diameter**2) * s
    u = h0 / t - s / (2 * t)
    expected = {"OM": factor * 3 / math.pi, "I": factor * (k2 * u + k3), "II": factor * (k2 * u - k3),
                "III": factor / gamma * ((k2 - 2 * k3) * u - k3), "IV": factor / gamma * ((k2 - 2 * k3) * u + k3)}
    got = d.stresses(s)
    for point, values in expected.items():
        np.testing.assert_allclose(got[point], values, rtol=1e-12, atol=1e-6)
    assert np.all(got["I"][1:] < 0) and np.all(got["OM"][1:] < 0)  # the upper inner edge is compressed
    assert np.all(got["III"][1:] > 0)  # the lower outer edge is stretched


def test_a_deflection_outside_the_disc_is_refused():
    with pytest.raises(ValueError, match=r"deflection = 0.002 is outside the allowed range \[0, 0.0012192\] m"):
        spring("SDS").stresses(2e-3)


def test_the_fatigue_life_follows_the_diagrams_lines_and_says_long_life_above_2e6():
    d = disc(40, 20.4, 2.25, 3.15)  # group 2
    assert thickness_group(d) == 2 and thickness_group(spring("SDS")) == 1
    h0 = d.free_height
    life = fatigue_life(d, 0.2 * h0, 0.6 * h0)
    a, b = FATIGUE_FIT[2]
    assert life.point == "II" and 1e5 < life.cycles < 5e5  # series A: II governs (SPIROL tabulates II for A)
    assert life.cycles == pytest.approx(10 ** (a - b * (life.upper - 0.5 * life.lower) / MPA), rel=1e-12)
    # the 5e5 line of group 2 is sigma_o = 820 + sigma_u / 2 MPa (Machinery's Handbook's own check)
    assert (a - math.log10(5e5)) / b == pytest.approx(820.0, abs=0.5)
    small = fatigue_life(d, 0.2 * h0, 0.25 * h0)
    assert small.long_life and small.cycles == LONG_LIFE  # reported as the 2e6 line, not infinity
    assert preload_ok(d, 0.15 * h0) and not preload_ok(d, 0.1 * h0)


def test_group_3_and_very_short_lives_are_not_estimated():
    thick = disc(200, 102, 12, 16.2)
    assert thickness_group(thick) == 3 and math.isnan(fatigue_life(thick, 0, 0.5 * thick.free_height).cycles)
    d = disc(40, 20.4, 1.0, 2.3)
    full = fatigue_life(d, 0.0, d.free_height)
    assert math.isnan(full.cycles) or full.cycles >= 1e4


def test_stresses_scale_with_the_deflection_as_the_standard_says():
    # sigma_OM is linear in s; the edge stresses are s times a linear function of s (u = h0/t - s/2t)
    from pvard_cosim.physics import spring

    disc = spring("SDS")
    s = np.linspace(0.1, 1.0, 10) * disc.free_height
    sigma = disc.stresses(s)
    np.testing.assert_allclose(sigma["OM"] / s, sigma["OM"][0] / s[0], rtol=1e-12)
    for point in ("I", "II", "III", "IV"):
        per_s = sigma[point] / s
        np.testing.assert_allclose(np.diff(per_s, 2), 0.0, atol=1e-9 * np.abs(per_s).max())
