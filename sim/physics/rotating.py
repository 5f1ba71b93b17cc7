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
accelerations of the rotating frame. With Omega = 0 and the motion in one plane
(along the equator, psi = 90 deg) the V, gamma and r equations are the planar
model's (:func:`sim.physics.dynamics.rhs_from_aero`), which the tests check, as
they check that a drag-free flight keeps the inertial energy and angular
momentum of its Kepler orbit.

These are the equations only; the closed loop and the campaign kernel still fly
the planar model (``docs/validation.md``).
"""

from __future__ import annotations

import math
from typing import NamedTuple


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


def rotating_rhs(state: RotatingState, drag_per_mass_mps2: float, lift_per_mass_mps2: float,
                 bank_rad: float, gravity_mps2: float,
                 rotation_rate_rad_s: float) -> RotatingState:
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
        g at ``state.radius_m``, m/s^2 (radial; J2 is not in these equations).
    rotation_rate_rad_s : float
        Omega, rad/s, eastward positive.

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
    dv = (-drag_per_mass_mps2 - gravity_mps2 * sin_g
          + centripetal * (sin_g * cos_p - cos_g * sin_p * cos_h))
    dgamma = (lift_per_mass_mps2 * math.cos(bank_rad) + (v * v / r - gravity_mps2) * cos_g
              + 2.0 * w * v * cos_p * sin_h
              + centripetal * (cos_g * cos_p + sin_g * sin_p * cos_h)) / v
    dpsi = (lift_per_mass_mps2 * math.sin(bank_rad) / cos_g
            + v * v / r * cos_g * sin_h * sin_p / cos_p
            - 2.0 * w * v * (sin_g / cos_g * cos_h * cos_p - sin_p)
            + centripetal * sin_p * sin_h / cos_g) / v
    return RotatingState(dr, dtheta, dphi, dv, dgamma, dpsi)
