"""Point-mass entry over a rotating spherical planet: the planet-relative equations.

The state is planet-relative (what the atmosphere sees): radius r, body-fixed
longitude theta and latitude phi, relative speed V, flight-path angle gamma above
the local horizontal and heading psi (azimuth of the horizontal velocity,
clockwise from north). With drag D and lift L per unit mass, bank angle sigma,
gravity g(r) and the planet's rotation rate Omega, the planet-relative point-mass
equations of Vinh, Busemann and Culp (*Hypersonic and Planetary Entry Flight
Mechanics*, 1980), written with the heading measured clockwise from north:

    dr/dt     = V sin(gamma)
    dtheta/dt = V cos(gamma) sin(psi) / (r cos(phi))
    dphi/dt   = V cos(gamma) cos(psi) / r
    dV/dt     = -D - g sin(gamma)
                + Omega^2 r cos(phi) (sin(gamma) cos(phi) - cos(gamma) sin(phi) cos(psi))
    V dgamma/dt = L cos(sigma) + (V^2 / r - g) cos(gamma) + 2 Omega V cos(phi) sin(psi)
                + Omega^2 r cos(phi) (cos(gamma) cos(phi) + sin(gamma) sin(phi) cos(psi))
    V dpsi/dt = L sin(sigma) / cos(gamma) + V^2 / r cos(gamma) sin(psi) tan(phi)
                - 2 Omega V (tan(gamma) cos(psi) cos(phi) - sin(phi))
                + Omega^2 r sin(phi) cos(phi) sin(psi) / cos(gamma)

The Omega terms are the Coriolis (linear in Omega) and centripetal (Omega^2)
accelerations of the rotating frame. An oblate planet's gravity has a northward
part g_n beside the radial g (:func:`zonal_gravity`); projected on the velocity
and its two normals it adds

    dV/dt += g_n cos(gamma) cos(psi),   V dgamma/dt -= g_n sin(gamma) cos(psi),
    V cos(gamma) dpsi/dt -= g_n sin(psi).

With Omega = 0, no g_n and the motion in one plane (along the equator,
psi = 90 deg) the V, gamma and r equations are the planar model's
(:func:`sim.physics.dynamics.rhs_from_aero`), which the tests check, as they
check that a drag-free flight keeps the inertial energy and angular momentum of
its Kepler orbit, and over an oblate planet its energy and the angular momentum
about the pole (the field is steady and axisymmetric in the inertial frame,
rotating or not).

A horizontal wind W (east, north; :func:`wind_at`) moves the air: drag, Mach and q
are taken at the air-relative speed |V - W| and the drag acts along -(V - W)
(:func:`air_relative`, :func:`drag_in_wind`), while the state stays the
planet-relative one. The closed loop flies these equations with
``[entry] model = "rotating"`` (:mod:`sim.closedloop.globe`); :mod:`sim.flown`
flies them for a flown entry (``docs/validation.md``); the campaign kernel flies
the planar model.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class RotatingState(NamedTuple):
    """Planet-relative point-mass state over a rotating sphere (or its rate, per second).

    Attributes
    ----------
    radius_m : float
        Distance from the planet's centre, m.
    longitude_rad, latitude_rad : float
        Body-fixed longitude (east positive) and planetocentric latitude, rad.
    velocity_mps : float
        Speed relative to the rotating planet, m/s.
    flight_path_angle_rad : float
        Relative flight-path angle above the local horizontal, rad.
    heading_rad : float
        Relative heading, rad, clockwise from north.
    """

    radius_m: float
    longitude_rad: float
    latitude_rad: float
    velocity_mps: float
    flight_path_angle_rad: float
    heading_rad: float


def zonal_gravity(radius_m: float, latitude_rad: float, gm_m3_s2: float, j2: float,
                  reference_radius_m: float) -> tuple[float, float]:
    """Gravity of a planet with a second zonal harmonic: (radial, northward), m/s^2.

    From the potential Phi = (GM / r) (1 - J2 (R / r)^2 P2(sin phi)), P2(x) = (3 x^2 - 1) / 2,

        g   = GM / r^2 (1 - 3/2 J2 (R / r)^2 (3 sin^2 phi - 1))      (toward the centre)
        g_n = -3 GM / r^2 J2 (R / r)^2 sin phi cos phi            (northward)

    (Vinh, Busemann and Culp 1980, ch. 1); with ``j2 = 0`` a point mass.

    Parameters
    ----------
    radius_m, latitude_rad : float
        Position: distance from the centre, m; planetocentric latitude, rad.
    gm_m3_s2 : float
        The planet's GM, m^3/s^2.
    j2 : float
        Second zonal harmonic, dimensionless.
    reference_radius_m : float
        The radius J2 is normalised with, m.
    """
    s = math.sin(latitude_rad)
    point = gm_m3_s2 / (radius_m * radius_m)
    k = j2 * (reference_radius_m / radius_m) ** 2
    return point * (1.0 - 1.5 * k * (3.0 * s * s - 1.0)), -3.0 * point * k * s * math.cos(
        latitude_rad)


def rotating_rhs(state: RotatingState, drag_per_mass_mps2: float, lift_per_mass_mps2: float,
                 bank_rad: float, gravity_mps2: float,
                 rotation_rate_rad_s: float, gravity_north_mps2: float = 0.0) -> RotatingState:
    """Time derivative of a :class:`RotatingState` (the module docstring's equations).

    Parameters
    ----------
    state : RotatingState
        The planet-relative state.
    drag_per_mass_mps2, lift_per_mass_mps2 : float
        D/m and L/m from the relative velocity, m/s^2.
    bank_rad : float
        Bank angle sigma, rad (0: lift in the vertical plane, upward).
    gravity_mps2 : float
        Radial gravity (toward the centre) at the state, m/s^2.
    rotation_rate_rad_s : float
        Omega, rad/s, eastward positive.
    gravity_north_mps2 : float
        Northward gravity, m/s^2 (an oblate planet's, :func:`zonal_gravity`; 0 for a
        sphere).

    Returns
    -------
    RotatingState
        (dr/dt m/s, dtheta/dt rad/s, dphi/dt rad/s, dV/dt m/s^2, dgamma/dt rad/s,
        dpsi/dt rad/s).
    """
    r = state.radius_m
    v = state.velocity_mps
    sin_g, cos_g = math.sin(state.flight_path_angle_rad), math.cos(state.flight_path_angle_rad)
    sin_p, cos_p = math.sin(state.latitude_rad), math.cos(state.latitude_rad)
    sin_h, cos_h = math.sin(state.heading_rad), math.cos(state.heading_rad)
    w = rotation_rate_rad_s
    centripetal = w * w * r * cos_p
    dr = v * sin_g
    dtheta = v * cos_g * sin_h / (r * cos_p)
    dphi = v * cos_g * cos_h / r
    g_n = gravity_north_mps2
    dv = (-drag_per_mass_mps2 - gravity_mps2 * sin_g + g_n * cos_g * cos_h
          + centripetal * (sin_g * cos_p - cos_g * sin_p * cos_h))
    dgamma = (lift_per_mass_mps2 * math.cos(bank_rad) + (v * v / r - gravity_mps2) * cos_g
              - g_n * sin_g * cos_h + 2.0 * w * v * cos_p * sin_h
              + centripetal * (cos_g * cos_p + sin_g * sin_p * cos_h)) / v
    dpsi = (lift_per_mass_mps2 * math.sin(bank_rad) / cos_g
            + v * v / r * cos_g * sin_h * sin_p / cos_p - g_n * sin_h / cos_g
            - 2.0 * w * v * (sin_g / cos_g * cos_h * cos_p - sin_p)
            + centripetal * sin_p * sin_h / cos_g) / v
    return RotatingState(dr, dtheta, dphi, dv, dgamma, dpsi)


class AirRelative(NamedTuple):
    """The velocity relative to the air, in the ground velocity's frame.

    Attributes
    ----------
    speed_mps : float
        |V - W|, the speed drag, Mach and q are taken at, m/s.
    along_mps, normal_mps, lateral_mps : float
        (V - W) along the ground velocity, along its upward normal in the vertical
        plane (the direction gamma increases) and along its horizontal normal (the
        direction psi increases), m/s.
    """

    speed_mps: float
    along_mps: float
    normal_mps: float
    lateral_mps: float


def wind_at(tables: np.ndarray, offset: int, rows: int, altitude_m: float
            ) -> tuple[float, float]:
    """The wind (east, north), m/s, at ``altitude_m``: linear between the profile's rows.

    The profile is ``rows`` rows of (altitude m, east m/s, north m/s) from
    ``tables[offset]`` on, altitudes increasing; a scenario's profile covers every
    altitude its flight can reach (``[wind]``, checked when it is read), so nothing is
    extrapolated.
    """
    h = tables[offset:offset + 3 * rows:3]
    east = tables[offset + 1:offset + 3 * rows:3]
    north = tables[offset + 2:offset + 3 * rows:3]
    return float(np.interp(altitude_m, h, east)), float(np.interp(altitude_m, h, north))


def air_relative(state: RotatingState, wind_east_mps: float, wind_north_mps: float
                 ) -> AirRelative:
    """The air-relative velocity V - W of a planet-relative state in a horizontal wind W.

    With the ground velocity's unit vector u_V = (cos g sin p, cos g cos p, sin g) in
    (east, north, up), its normals u_g = (-sin g sin p, -sin g cos p, cos g) and
    u_p = (cos p, -sin p, 0) (g the flight-path angle, p the heading) and
    W = (W_e, W_n, 0):

        (V - W) . u_V = V - cos g (W_e sin p + W_n cos p)
        (V - W) . u_g = sin g (W_e sin p + W_n cos p)
        (V - W) . u_p = -(W_e cos p - W_n sin p)
    """
    sin_g, cos_g = math.sin(state.flight_path_angle_rad), math.cos(state.flight_path_angle_rad)
    sin_h, cos_h = math.sin(state.heading_rad), math.cos(state.heading_rad)
    along_track = wind_east_mps * sin_h + wind_north_mps * cos_h
    along = state.velocity_mps - cos_g * along_track
    normal = sin_g * along_track
    lateral = -(wind_east_mps * cos_h - wind_north_mps * sin_h)
    return AirRelative(math.sqrt(along * along + normal * normal + lateral * lateral), along,
                       normal, lateral)


def drag_in_wind(air: AirRelative, drag_per_mass_mps2: float) -> tuple[float, float, float]:
    """Drag along -(V - W), as :func:`rotating_rhs` takes its forces: (D_V, L, sigma).

    The drag's components along -u_V, u_g and u_p are D (V-W).u / |V-W|; the first is
    the equations' drag, the other two a force normal to the ground velocity, given as
    a lift L = hypot of the two at bank sigma = atan2(lateral, normal) (so that
    L cos(sigma) and L sin(sigma) are the two components). No wind: (D, 0, 0).
    """
    if air.speed_mps <= 0.0:
        return 0.0, 0.0, 0.0
    scale = drag_per_mass_mps2 / air.speed_mps
    normal, lateral = -scale * air.normal_mps, -scale * air.lateral_mps
    if normal == 0.0 and lateral == 0.0:  # atan2(-0, -0) would give a bank of pi
        return scale * air.along_mps, 0.0, 0.0
    return scale * air.along_mps, math.hypot(normal, lateral), math.atan2(lateral, normal)
