"""The rotating-planet equations (``sim.physics.rotating``) against two independent
facts: a drag-free flight is a Kepler orbit in the inertial frame (its energy and
angular momentum are constant), and without rotation, in one plane, they are the
planar model's equations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from sim.physics.atmosphere import load_atmosphere
from sim.physics.dynamics import AeroConditions, TrajectoryState, rhs_from_aero
from sim.physics.entry import EntryCase
from sim.physics.frames import MARS_ROTATION_RATE_RAD_S
from sim.physics.rotating import RotatingState, rotating_rhs, zonal_gravity
from sim.physics.vehicle import constant_cd_vehicle

MU = 4.282837e13  # Mars GM, m^3/s^2 (NSSDCA)


def _inertial(y: np.ndarray, t: float, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """Inertial position and velocity of a planet-relative state at time t (the body-fixed
    frame has turned by omega t since t = 0, when the two frames coincide)."""
    r, lon, lat, v, gam, psi = y
    lam = lon + omega * t
    up = np.array([math.cos(lat) * math.cos(lam), math.cos(lat) * math.sin(lam), math.sin(lat)])
    east = np.array([-math.sin(lam), math.cos(lam), 0.0])
    north = np.cross(up, east)
    v_rel = v * (math.cos(gam) * (math.sin(psi) * east + math.cos(psi) * north)
                 + math.sin(gam) * up)
    pos = r * up
    return pos, v_rel + np.cross([0.0, 0.0, omega], pos)


def _fly(y0: RotatingState, omega: float, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    def f(_t: float, y: np.ndarray) -> list[float]:
        g = MU / (y[0] * y[0])
        return list(rotating_rhs(RotatingState(*y), 0.0, 0.0, 0.0, g, omega))
    sol = solve_ivp(f, (0.0, t_end), list(y0), method="DOP853", rtol=1e-12, atol=1e-9,
                    dense_output=False, t_eval=np.linspace(0.0, t_end, 41))
    assert sol.success
    return sol.t, sol.y


@settings(max_examples=25, deadline=None)
@given(lat=st.floats(-1.2, 1.2), heading=st.floats(0.0, 6.2), gamma=st.floats(-0.4, 0.3),
       speed=st.floats(2000.0, 6000.0))
def test_a_drag_free_flight_keeps_its_inertial_energy_and_angular_momentum(
        lat: float, heading: float, gamma: float, speed: float) -> None:
    omega = MARS_ROTATION_RATE_RAD_S
    y0 = RotatingState(3522.2e3, 0.4, lat, speed, gamma, heading)
    t, ys = _fly(y0, omega, 400.0)
    energy, momentum = [], []
    for k in range(t.size):
        pos, vel = _inertial(ys[:, k], t[k], omega)
        energy.append(0.5 * vel @ vel - MU / math.sqrt(pos @ pos))
        momentum.append(np.cross(pos, vel))
    energy_scale = MU / 3522.2e3
    assert max(abs(e - energy[0]) for e in energy) < 1e-9 * energy_scale
    h0 = np.linalg.norm(momentum[0])
    assert max(np.linalg.norm(h - momentum[0]) for h in momentum) < 1e-9 * h0


J2 = 1.96045e-3  # Mars (NSSDCA)
R_J2 = 3396.2e3


def _fly_oblate(y0: RotatingState, omega: float, j2: float, t_end: float,
                north: bool = True) -> tuple[np.ndarray, np.ndarray]:
    def f(_t: float, y: np.ndarray) -> list[float]:
        g, g_n = zonal_gravity(y[0], y[2], MU, j2, R_J2)
        return list(rotating_rhs(RotatingState(*y), 0.0, 0.0, 0.0, g, omega,
                                 g_n if north else 0.0))
    sol = solve_ivp(f, (0.0, t_end), list(y0), method="DOP853", rtol=1e-12, atol=1e-9,
                    t_eval=np.linspace(0.0, t_end, 41))
    assert sol.success
    return sol.t, sol.y


def _oblate_invariants(t: np.ndarray, ys: np.ndarray, omega: float,
                       j2: float) -> tuple[list[float], list[float]]:
    energy, polar = [], []
    for k in range(t.size):
        pos, vel = _inertial(ys[:, k], t[k], omega)
        r = float(np.linalg.norm(pos))
        p2 = 1.5 * (pos[2] / r) ** 2 - 0.5
        energy.append(0.5 * vel @ vel - MU / r * (1.0 - j2 * (R_J2 / r) ** 2 * p2))
        polar.append(float(np.cross(pos, vel)[2]))
    return energy, polar


@settings(max_examples=20, deadline=None)
@given(lat=st.floats(-1.2, 1.2), heading=st.floats(0.0, 6.2), gamma=st.floats(-0.4, 0.3),
       speed=st.floats(2000.0, 6000.0), rotating=st.booleans())
def test_over_an_oblate_planet_energy_and_polar_angular_momentum_are_kept(
        lat: float, heading: float, gamma: float, speed: float, rotating: bool) -> None:
    omega = MARS_ROTATION_RATE_RAD_S if rotating else 0.0
    y0 = RotatingState(3522.2e3, 0.4, lat, speed, gamma, heading)
    t, ys = _fly_oblate(y0, omega, J2, 400.0)
    # the latitude-longitude equations are singular at the poles (1 / cos(phi)): a flight
    # over one is outside what they describe
    assume(np.max(np.abs(ys[2])) < 1.4)
    energy, polar = _oblate_invariants(t, ys, omega, J2)
    assert max(abs(e - energy[0]) for e in energy) < 1e-9 * MU / 3522.2e3
    # the integrator's error (rtol 1e-12 over 400 s) reaches 1.0e-9 of r V at lat 1.0 rad
    # heading north; the energy check below is the one the northward part must pass
    assert max(abs(h - polar[0]) for h in polar) < 1e-8 * 3522.2e3 * speed


def test_the_northward_gravity_matters_to_that_check() -> None:
    # without the J2 field's northward part the energy of the oblate potential drifts
    y0 = RotatingState(3522.2e3, 0.4, 0.5, 4000.0, -0.1, 0.3)
    t, ys = _fly_oblate(y0, 0.0, J2, 400.0, north=False)
    energy, _ = _oblate_invariants(t, ys, 0.0, J2)
    assert max(abs(e - energy[0]) for e in energy) > 1e-6 * MU / 3522.2e3


def test_zonal_gravity_at_the_equator_and_the_pole() -> None:
    # g = GM / r^2 (1 + 3/2 J2) on the equator, (1 - 3 J2) at the pole, no northward part
    r = 3500e3
    g_eq, n_eq = zonal_gravity(r, 0.0, MU, J2, R_J2)
    g_pole, n_pole = zonal_gravity(r, math.pi / 2, MU, J2, R_J2)
    k = J2 * (R_J2 / r) ** 2
    assert g_eq == pytest.approx(MU / r**2 * (1 + 1.5 * k), rel=1e-15)
    assert g_pole == pytest.approx(MU / r**2 * (1 - 3 * k), rel=1e-15)
    assert n_eq == 0.0 and abs(n_pole) < 1e-15 * g_pole
    # toward the equator in both hemispheres
    assert zonal_gravity(r, 0.5, MU, J2, R_J2)[1] < 0.0 < zonal_gravity(r, -0.5, MU, J2, R_J2)[1]


def test_the_rotation_terms_matter_to_that_check() -> None:
    # the same flight with the planet's rotation left out of the equations, but the
    # frames still turning, does not conserve them: the check sees the Omega terms
    omega = MARS_ROTATION_RATE_RAD_S
    y0 = RotatingState(3522.2e3, 0.4, 0.3, 4000.0, -0.1, 1.0)
    t, ys = _fly(y0, 0.0, 400.0)
    pos0, vel0 = _inertial(ys[:, 0], t[0], omega)
    pos1, vel1 = _inertial(ys[:, -1], t[-1], omega)
    e0 = 0.5 * vel0 @ vel0 - MU / np.linalg.norm(pos0)
    e1 = 0.5 * vel1 @ vel1 - MU / np.linalg.norm(pos1)
    assert abs(e1 - e0) > 1e-6 * MU / 3522.2e3


def test_without_rotation_in_one_plane_it_is_the_planar_model() -> None:
    case = EntryCase(load_atmosphere("J"), constant_cd_vehicle(31.4), 7000.0, -0.3, 9.0e4)
    params, _ = case.plant()
    radius = params.planet_radius_m
    for v, gamma, h, drag, lift in ((6500.0, -0.2, 60e3, 30.0, 0.0), (900.0, -0.9, 9e3, 12.0, 3.0),
                                    (4000.0, 0.05, 30e3, 100.0, -20.0)):
        g = params.surface_gravity_mps2 * (radius / (radius + h)) ** 2
        rot = rotating_rhs(RotatingState(radius + h, 0.0, 0.0, v, gamma, math.pi / 2), drag,
                           lift, 0.0, g, 0.0)
        aero = AeroConditions(*([0.0] * len(AeroConditions._fields)))._replace(
            drag_per_mass_mps2=drag, lift_per_mass_mps2=lift)
        planar = rhs_from_aero(TrajectoryState(v, gamma, h, 0.0), aero, params)
        assert rot.velocity_mps == pytest.approx(planar.velocity_mps, rel=1e-13)
        assert rot.flight_path_angle_rad == pytest.approx(planar.flight_path_angle_rad,
                                                          rel=1e-12, abs=1e-15)
        assert rot.radius_m == pytest.approx(planar.altitude_m, rel=1e-13)
        # downrange along the surface is R dtheta/dt
        assert radius * rot.longitude_rad == pytest.approx(planar.downrange_m, rel=1e-13)
        assert rot.latitude_rad == pytest.approx(0.0, abs=1e-12) and rot.heading_rad == 0.0


# ------------------------------------------------------------------ wind


@given(st.floats(-1.4, 1.4), st.floats(0.0, 6.28), st.floats(100.0, 8000.0),
       st.floats(-150.0, 150.0), st.floats(-150.0, 150.0), st.floats(0.0, 500.0))
def test_the_drag_in_a_wind_is_the_drag_along_the_air_relative_velocity(
        gamma: float, psi: float, v: float, east: float, north: float, d: float) -> None:
    from sim.physics.rotating import air_relative, drag_in_wind

    s = RotatingState(3.5e6, 0.3, 0.2, v, gamma, psi)
    air = air_relative(s, east, north)
    # the ground velocity and the air-relative one in east, north, up
    u_v = np.array([math.cos(gamma) * math.sin(psi), math.cos(gamma) * math.cos(psi),
                    math.sin(gamma)])
    va = v * u_v - np.array([east, north, 0.0])
    assert air.speed_mps == pytest.approx(float(np.linalg.norm(va)), rel=1e-12, abs=1e-9)
    # the force the equations are given, rebuilt from its three components ...
    drag, lift, bank = drag_in_wind(air, d)
    u_g = np.array([-math.sin(gamma) * math.sin(psi), -math.sin(gamma) * math.cos(psi),
                    math.cos(gamma)])
    u_p = np.array([math.cos(psi), -math.sin(psi), 0.0])
    force = -drag * u_v + lift * math.cos(bank) * u_g + lift * math.sin(bank) * u_p
    # ... is D along -(V - W)
    np.testing.assert_allclose(force, -d * va / np.linalg.norm(va), rtol=1e-9, atol=1e-9 * d)


def test_no_wind_leaves_the_drag_as_it_was() -> None:
    from sim.physics.rotating import air_relative, drag_in_wind

    air = air_relative(RotatingState(3.5e6, 0.3, 0.2, 7000.0, -0.2, 4.4), 0.0, 0.0)
    assert air.speed_mps == 7000.0
    assert drag_in_wind(air, 123.0) == (123.0, 0.0, 0.0)


def test_the_wind_profile_is_linear_between_its_rows() -> None:
    from sim.physics.rotating import wind_at

    tables = np.array([9.0, 9.0, 0.0, 10.0, -5.0, 1000.0, 30.0, 5.0, 3000.0, 30.0, 45.0])
    assert wind_at(tables, 2, 3, 0.0) == (10.0, -5.0)
    assert wind_at(tables, 2, 3, 500.0) == (20.0, 0.0)
    assert wind_at(tables, 2, 3, 2000.0) == (30.0, 25.0)
    assert wind_at(tables, 2, 3, 3000.0) == (30.0, 45.0)
