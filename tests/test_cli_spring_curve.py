"""The spring-curve verb writes its CSV and PNG, for the study's figures and for any stack."""

import pandas as pd
import pytest

from pvard_cosim.cli import main
from pvard_cosim.physics import spring


@pytest.mark.parametrize("number", [20, 40, 41, 42, 43])
def test_figure_files(tmp_path, number):
    assert main(["spring-curve", "--figure", str(number), "--out", str(tmp_path)]) == 0
    table = pd.read_csv(tmp_path / f"figure_{number}.csv")
    assert (tmp_path / f"figure_{number}.png").stat().st_size > 10_000
    assert {"panel", "curve", "I", "J", "mu_edge", "mu_surface", "deflection_mm", "loading_N", "unloading_N"} <= set(table)
    assert (table["loading_N"] >= table["unloading_N"]).all()


def test_stack_by_dimensions_in_inches_equals_the_catalogue_spring(tmp_path):
    args = ["spring-curve", "--outer-diameter", "1.5", "--inner-diameter", "0.755", "--thickness", "0.045",
            "--height", "0.093", "--units", "in", "-I", "20", "-J", "1", "--mu", "0.2,0.1", "--mu", "0,0",
            "--out", str(tmp_path)]
    assert main(args) == 0
    table = pd.read_csv(tmp_path / "spring_curve.csv")
    assert set(table["curve"]) == {"mu_e=0.2, mu_s=0.1", "mu_e=0, mu_s=0"}
    frictionless = table[table["curve"] == "mu_e=0, mu_s=0"]
    stroke_mm = 20 * spring("9712K86").free_height * 1e3
    assert frictionless["deflection_mm"].max() == pytest.approx(stroke_mm)


def test_bad_dimensions_exit_with_the_message(tmp_path, capsys):
    args = ["spring-curve", "--outer-diameter", "20", "--inner-diameter", "30", "--thickness", "1", "--height", "2",
            "--out", str(tmp_path)]
    assert main(args) == 2
    assert "inner_diameter = 0.03 is outside the allowed range (0, 0.02)" in capsys.readouterr().err


def test_an_operating_map_marks_the_flat_stack_at_resonance(tmp_path):
    # 2 x 2 grid plus one point per amplitude at the natural frequency (214 rpm): at resonance
    # 2 mm of rock motion flattens the stack (I h = 24.4 mm), 0.2 mm does not
    args = ["map", "CompliantSDS", "--points", "2", "--x-range", "100", "400", "--y-range", "0.2e-3", "2e-3",
            "--out", str(tmp_path)]
    assert main(args) == 0
    table = pd.read_csv(tmp_path / "map_CompliantSDS_rpm_amplitude.csv")
    assert (tmp_path / "map_CompliantSDS_rpm_amplitude.png").exists()
    resonance = table[~table["rpm"].isin([100.0, 400.0])].set_index("amplitude")
    assert len(table) == 6 and resonance["rpm"].iloc[0] == pytest.approx(213.9, abs=0.1)
    assert resonance.loc[2e-3, "flat"] and not resonance.loc[0.2e-3, "flat"]
