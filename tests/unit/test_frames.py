"""Inertial and planet-relative entry states (``sim.physics.frames``): a published pair,
hand cases, and the two conversions as each other's inverse."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.physics.frames import (
    MARS_ROTATION_RATE_RAD_S,
    EntryState,
    inertial_to_relative,
    relative_to_inertial,
    surface_speed_mps,
)
from sim.physics.planet import load_planet

# Mars Pathfinder, orbit determination (Spencer et al. 1998, AAS 98-146, table 1), inertial
PATHFINDER = EntryState(radius_m=3522.2e3, latitude_rad=math.radians(22.6303),
                        longitude_rad=math.radians(338.1691), speed_mps=7264.2,
                        flight_path_angle_rad=math.radians(-14.0610),
                        heading_rad=math.radians(253.1479))


def test_pathfinder_inertial_entry_is_the_published_relative_one() -> None:
    rel = inertial_to_relative(PATHFINDER, MARS_ROTATION_RATE_RAD_S)
    # relative to Mars as Tacode's validation/pathfinder converts the same table:
    # 7478.63 m/s, -13.6499 deg, 253.6746 deg (printed to those digits)
    assert rel.speed_mps == pytest.approx(7478.63, abs=0.005)
    assert math.degrees(rel.flight_path_angle_rad) == pytest.approx(-13.6499, abs=5e-5)
    assert math.degrees(rel.heading_rad) == pytest.approx(253.6746, abs=5e-5)
    assert rel[:3] == PATHFINDER[:3]  # the same position and epoch
    # the figures: 214 m/s faster relative to Mars, 0.41 deg shallower
    assert rel.speed_mps - PATHFINDER.speed_mps == pytest.approx(214.4, abs=0.05)
    assert math.degrees(rel.flight_path_angle_rad - PATHFINDER.flight_path_angle_rad) \
        == pytest.approx(0.411, abs=5e-4)


def test_the_planet_file_carries_the_iau_rate() -> None:
    assert load_planet("mars_mean").rotation_rate_rad_s == pytest.approx(
        MARS_ROTATION_RATE_RAD_S, rel=1e-15)
    assert load_planet("mars_mean").rotation_rate_rad_s == pytest.approx(7.0882181e-5, rel=1e-7)
    assert load_planet("mars").rotation_rate_rad_s == 0.0  # the 1965 note's sphere


def test_hand_cases() -> None:
    omega, r = 7.0e-5, 3.4e6
    east = EntryState(r, 0.0, 0.0, 5000.0, 0.0, math.pi / 2)
    rel = inertial_to_relative(east, omega)
    assert rel.speed_mps == pytest.approx(5000.0 - omega * r, rel=1e-15)  # due east, equator
    assert rel.heading_rad == pytest.approx(math.pi / 2, rel=1e-15)
    west = east._replace(heading_rad=3 * math.pi / 2)
    assert inertial_to_relative(west, omega).speed_mps == pytest.approx(5000.0 + omega * r,
                                                                         rel=1e-15)
    # at a pole the surface does not move: nothing changes
    pole = EntryState(r, math.pi / 2, 1.0, 5000.0, -0.2, 0.7)
    assert inertial_to_relative(pole, omega).speed_mps == pytest.approx(5000.0, rel=1e-12)
    assert surface_speed_mps(r, math.radians(60.0), omega) == pytest.approx(omega * r / 2)
    # vertical descent gains a westward relative velocity of omega r cos(lat)
    down = EntryState(r, 0.0, 0.0, 1000.0, -math.pi / 2, 0.0)
    rel = inertial_to_relative(down, omega)
    assert rel.speed_mps == pytest.approx(math.hypot(1000.0, omega * r), rel=1e-14)
    assert rel.heading_rad == pytest.approx(3 * math.pi / 2, rel=1e-14)


def test_a_state_that_moves_with_the_surface_has_no_relative_direction() -> None:
    omega, r = 7.0e-5, 3.4e6
    co_rotating = EntryState(r, 0.0, 0.0, omega * r, 0.0, math.pi / 2)
    with pytest.raises(ValueError, match="moves with the planet's surface"):
        inertial_to_relative(co_rotating, omega)


@given(radius=st.floats(3.0e6, 4.0e6), lat=st.floats(-1.5, 1.5), speed=st.floats(500.0, 8000.0),
       gamma=st.floats(-1.4, 1.4), heading=st.floats(0.0, 6.28),
       omega=st.floats(-1e-4, 1e-4))
def test_the_conversions_are_each_others_inverse(radius: float, lat: float, speed: float,
                                                 gamma: float, heading: float,
                                                 omega: float) -> None:
    s = EntryState(radius, lat, 0.3, speed, gamma, heading)
    back = relative_to_inertial(inertial_to_relative(s, omega), omega)
    assert back.speed_mps == pytest.approx(speed, rel=1e-12)
    assert back.flight_path_angle_rad == pytest.approx(gamma, abs=1e-11)
    assert math.cos(back.heading_rad - heading) == pytest.approx(1.0, abs=1e-11)
    # the rotation changes only the east component: up and north are kept
    rel = inertial_to_relative(s, omega)
    assert rel.speed_mps * math.sin(rel.flight_path_angle_rad) == pytest.approx(
        speed * math.sin(gamma), rel=1e-12, abs=1e-9)
    assert rel.speed_mps * math.cos(rel.flight_path_angle_rad) * math.cos(rel.heading_rad) \
        == pytest.approx(speed * math.cos(gamma) * math.cos(heading), rel=1e-9, abs=1e-8)
