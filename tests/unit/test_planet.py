"""Planet files against their published values."""

from __future__ import annotations

import pytest

from sim.physics.planet import available_planets, load_planet
from sim.units import FT_M


def test_mars_mean_is_the_fact_sheet_radius_and_gm() -> None:
    # NASA NSSDCA Mars Fact Sheet: volumetric mean radius 3389.5 km, GM 0.042828e6 km^3/s^2
    # (5 significant figures: the file's g may differ from GM / R^2 by its last digit)
    p = load_planet("mars_mean")
    assert p.radius_m == 3389.5e3
    assert p.surface_gravity_mps2 * p.radius_m**2 == pytest.approx(42828e9, rel=1e-6)
    assert p.surface_gravity_mps2 == pytest.approx(3.73, abs=0.005)  # the sheet's mean g


def test_the_paper_sphere_stays_for_the_paper() -> None:
    p = load_planet("mars")
    assert p.radius_m == pytest.approx(11.1e6 * FT_M, rel=1e-12)
    assert {"mars", "mars_mean", "earth"} <= set(available_planets())
