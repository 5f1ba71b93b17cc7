"""Vehicle configs: both drag forms, C_D(Mach) interpolation and range checks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sim.config import ConfigError
from sim.physics.atmosphere import load_atmosphere
from sim.physics.dynamics import TrajectoryState, drag_coefficient, sensed_deceleration
from sim.physics.entry import EntryCase
from sim.physics.vehicle import load_vehicle
from sim.units import SLUG_FT2_KG_M2


def test_paper_capsule() -> None:
    v = load_vehicle("paper_capsule")
    assert v.constant_cd and v.mass_over_area_kg_m2 == pytest.approx(0.2 * SLUG_FT2_KG_M2)


def write(config_copy: Path, text: str) -> None:
    (config_copy / "vehicles" / "v.toml").write_text(text)


def test_cd_table_interpolates(config_copy: Path) -> None:
    write(config_copy, "mass_over_area_kg_m2 = 300\n"
                       "cd_mach_table = [[0, 0.8], [2, 1.2], [10, 1.6], [60, 1.5]]\n")
    v = load_vehicle("v")
    case = EntryCase(load_atmosphere("J"), v, 6000.0, math.radians(-30), 1e5)
    p, tables = case.plant()
    assert drag_coefficient(p, tables, 1.0) == pytest.approx(1.0)
    assert drag_coefficient(p, tables, 6.0) == pytest.approx(1.4)
    assert drag_coefficient(p, tables, 2.0) == 1.2
    s = TrajectoryState(3000.0, -0.5, 30e3, 0.0)
    rho, _, _, a = load_atmosphere("J").state(30e3)
    cd = np.interp(3000.0 / a, [0, 2, 10, 60], [0.8, 1.2, 1.6, 1.5])
    expected = 0.5 * rho * 3000.0**2 * cd / 300
    assert sensed_deceleration(s, p, tables) == pytest.approx(expected, rel=1e-13)


def test_cd_table_too_short_for_the_run(config_copy: Path) -> None:
    write(config_copy, "mass_over_area_kg_m2 = 300\ncd_mach_table = [[0, 0.8], [5, 1.2]]\n")
    with pytest.raises(ConfigError, match="ends at Mach 5"):
        EntryCase(load_atmosphere("J"), load_vehicle("v"), 6000.0, -0.5, 1e5)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("m_over_cda_slug_ft2 = -0.2\n", "allowed (0, 636.588] slug_ft2"),
        ("m_over_cda = 0.2\n", "has no unit"),
        ("m_over_cda_slug_ft2 = 0.2\nmass_over_area_kg_m2 = 3\ncd_mach_table = [[0, 1]]\n",
         "not both"),
        ("lift_to_drag = 0.1\n", "missing drag"),
        ("mass_over_area_kg_m2 = 3\ncd_mach_table = [[1, 1], [2, 1]]\n", "starts at Mach 1"),
        ("mass_over_area_kg_m2 = 3\ncd_mach_table = [[0, 1], [0, 1]]\n", "strictly increasing"),
        ("m_over_cda_slug_ft2 = 0.2\nlift_to_drag = 'x'\n", "must be a number"),
    ],
)
def test_bad_vehicle(config_copy: Path, text: str, needle: str) -> None:
    write(config_copy, text)
    with pytest.raises(ConfigError) as err:
        load_vehicle("v")
    assert needle in str(err.value)


def test_unknown_vehicle_lists_valid() -> None:
    with pytest.raises(ConfigError, match="valid: paper_capsule"):
        load_vehicle("nope")
