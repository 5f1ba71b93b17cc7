"""The rotating-planet plant of the closed loop: ``[entry] model = "rotating"``.

The state is the planet-relative one of :mod:`sim.physics.rotating` (radius,
longitude, latitude, relative speed, flight-path angle, heading) and the distance
flown over the ground; each tick it advances by the same classical RK4 as the
planar plant (:mod:`sim.closedloop.threedof`), on

* :func:`sim.physics.rotating.rotating_rhs` with the planet's rotation (Coriolis and
  centripetal terms) and bank angle 0 (a lifting vehicle's lift in the vertical
  plane, as the planar model's);
* gravity GM / r^2 with the planet's J2, radial and northward
  (:func:`sim.physics.rotating.zonal_gravity`; GM = g0 R^2, J2 normalised with R);
* the same drag, lift, Mach and q as the planar plant (:func:`sim.physics.dynamics.
  aero_conditions` of the relative speed and the height above the sphere), so a
  scenario's atmosphere, vehicle, canopy and perturbations fly unchanged;
* the ground distance dx/dt = V cos(gamma) R / r, as the planar model's;
* with a wind profile (``[wind]``), the aerodynamics at the air-relative speed and
  the drag along -(V - W) (:func:`sim.physics.rotating.drag_in_wind`): what the IMU
  senses and the deploy's Mach and q are the air's, the state the ground's.

To the loop it shows the planar state (:func:`plant_state`: V, gamma, h, the
ground distance), so every stage after it (the IMU, the deploy latch, the end
checks, the history) is the one the planar plant uses; its position on the
planet is its :func:`plant_track`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sim.closedloop.loop import FlightOptions, FlightSetup, Plant, Track, sample_offset_s
from sim.physics.dynamics import (
    AeroConditions,
    DynamicsParams,
    TrajectoryState,
    aero_conditions,
    with_canopy,
)
from sim.physics.frames import EntryState
from sim.physics.rotating import (
    AirRelative,
    RotatingState,
    air_relative,
    drag_in_wind,
    rotating_rhs,
    wind_at,
    zonal_gravity,
)


class GlobeState(NamedTuple):
    """The planet-relative state and the ground distance (or their rates, per second)."""

    radius_m: float
    longitude_rad: float
    latitude_rad: float
    velocity_mps: float
    flight_path_angle_rad: float
    heading_rad: float
    downrange_m: float


class PlanetMotion(NamedTuple):
    """What the rotating equations add to the planar plant's parameters (and where the
    wind profile's rows of (altitude, east, north) sit in the tables; none: 0 rows)."""

    rotation_rate_rad_s: float
    gm_m3_s2: float
    j2: float
    wind_offset: int = 0
    wind_rows: int = 0


class GlobePlant(NamedTuple):
    """The plant at t_k: the truth, the vehicle alone, the vehicle with the canopy acting
    now, and the planet's motion."""

    state: GlobeState
    body: DynamicsParams
    acting: DynamicsParams
    motion: PlanetMotion


class GlobeSetup(NamedTuple):
    """The scalars of one flight over the rotating planet: the planar flight's (its loop
    options, IMU, trigger, vehicle; ``flight.initial`` is the planar reading of the
    entry) and the state and motion the rotating plant starts from."""

    flight: FlightSetup
    initial: GlobeState
    motion: PlanetMotion


def globe_initial(entry: EntryState) -> GlobeState:
    """The plant's state at a (planet-relative) entry state, no ground flown yet."""
    return GlobeState(entry.radius_m, entry.longitude_rad, entry.latitude_rad, entry.speed_mps,
                      entry.flight_path_angle_rad, entry.heading_rad, 0.0)


def planet_motion(body: DynamicsParams, rotation_rate_rad_s: float, j2: float,
                  wind_offset: int = 0, wind_rows: int = 0) -> PlanetMotion:
    """The planet's rotation and J2, GM = g0 R^2 of the planar plant's planet, and the
    wind profile's place in the tables."""
    return PlanetMotion(rotation_rate_rad_s, body.surface_gravity_mps2 * body.planet_radius_m ** 2,
                        j2, wind_offset, wind_rows)


def globe_plant(body: DynamicsParams, initial: GlobeState, motion: PlanetMotion) -> GlobePlant:
    """The plant at entry, no canopy."""
    return GlobePlant(state=initial, body=body, acting=body, motion=motion)


def planar_view(s: GlobeState, params: DynamicsParams) -> TrajectoryState:
    """The planar state the loop and the aerodynamics read: V, gamma, r - R, ground."""
    return TrajectoryState(s.velocity_mps, s.flight_path_angle_rad,
                           s.radius_m - params.planet_radius_m, s.downrange_m)


def _rotating(s: GlobeState) -> RotatingState:
    return RotatingState(s.radius_m, s.longitude_rad, s.latitude_rad, s.velocity_mps,
                         s.flight_path_angle_rad, s.heading_rad)


def _air(s: GlobeState, params: DynamicsParams, motion: PlanetMotion,
         tables: np.ndarray) -> AirRelative:
    east, north = wind_at(tables, motion.wind_offset, motion.wind_rows,
                          s.radius_m - params.planet_radius_m)
    return air_relative(_rotating(s), east, north)


def globe_aero(s: GlobeState, params: DynamicsParams, motion: PlanetMotion,
               tables: np.ndarray) -> AeroConditions:
    """The state's aerodynamics: at its speed, or in a wind at the air-relative speed."""
    view = planar_view(s, params)
    if motion.wind_rows > 0:
        # built whole: the compiled loop has no NamedTuple._replace
        view = TrajectoryState(_air(s, params, motion, tables).speed_mps,
                               view.flight_path_angle_rad, view.altitude_m, view.downrange_m)
    return aero_conditions(view, params, tables)


def globe_rhs_from_aero(s: GlobeState, aero: AeroConditions, params: DynamicsParams,
                        motion: PlanetMotion, tables: np.ndarray) -> GlobeState:
    """The state's rate given its aerodynamics (module docstring)."""
    g, g_north = zonal_gravity(s.radius_m, s.latitude_rad, motion.gm_m3_s2, motion.j2,
                               params.planet_radius_m)
    drag, lift, bank = aero.drag_per_mass_mps2, aero.lift_per_mass_mps2, 0.0
    if motion.wind_rows > 0:  # a lifting vehicle is refused a wind ([wind])
        drag, lift, bank = drag_in_wind(_air(s, params, motion, tables), drag)
    d = rotating_rhs(_rotating(s), drag, lift, bank, g, motion.rotation_rate_rad_s, g_north)
    ground = s.velocity_mps * math.cos(s.flight_path_angle_rad) * params.planet_radius_m / (
        s.radius_m)
    return GlobeState(d.radius_m, d.longitude_rad, d.latitude_rad, d.velocity_mps,
                      d.flight_path_angle_rad, d.heading_rad, ground)


def globe_rhs(s: GlobeState, params: DynamicsParams, motion: PlanetMotion,
              tables: np.ndarray) -> GlobeState:
    """The state's rate."""
    return globe_rhs_from_aero(s, globe_aero(s, params, motion, tables), params, motion,
                               tables)


def globe_advance(s: GlobeState, rate: GlobeState, dt_s: float) -> GlobeState:
    """s + dt rate, component by component."""
    return GlobeState(s.radius_m + dt_s * rate.radius_m,
                      s.longitude_rad + dt_s * rate.longitude_rad,
                      s.latitude_rad + dt_s * rate.latitude_rad,
                      s.velocity_mps + dt_s * rate.velocity_mps,
                      s.flight_path_angle_rad + dt_s * rate.flight_path_angle_rad,
                      s.heading_rad + dt_s * rate.heading_rad,
                      s.downrange_m + dt_s * rate.downrange_m)


def globe_rk4_from(s: GlobeState, k1: GlobeState, dt_s: float, params: DynamicsParams,
                   motion: PlanetMotion, tables: np.ndarray) -> GlobeState:
    """One classical RK4 step given its first stage."""
    h2 = 0.5 * dt_s
    k2 = globe_rhs(globe_advance(s, k1, h2), params, motion, tables)
    k3 = globe_rhs(globe_advance(s, k2, h2), params, motion, tables)
    k4 = globe_rhs(globe_advance(s, k3, dt_s), params, motion, tables)
    # Simpson weights (k1 + 2 k2 + 2 k3 + k4) / 6, summed per component (written out: the
    # compiled loop takes no generator over a NamedTuple)
    slope = GlobeState(
        k1.radius_m + 2.0 * k2.radius_m + 2.0 * k3.radius_m + k4.radius_m,
        k1.longitude_rad + 2.0 * k2.longitude_rad + 2.0 * k3.longitude_rad + k4.longitude_rad,
        k1.latitude_rad + 2.0 * k2.latitude_rad + 2.0 * k3.latitude_rad + k4.latitude_rad,
        k1.velocity_mps + 2.0 * k2.velocity_mps + 2.0 * k3.velocity_mps + k4.velocity_mps,
        k1.flight_path_angle_rad + 2.0 * k2.flight_path_angle_rad
        + 2.0 * k3.flight_path_angle_rad + k4.flight_path_angle_rad,
        k1.heading_rad + 2.0 * k2.heading_rad + 2.0 * k3.heading_rad + k4.heading_rad,
        k1.downrange_m + 2.0 * k2.downrange_m + 2.0 * k3.downrange_m + k4.downrange_m)
    return globe_advance(s, slope, dt_s / 6.0)


def plant_state(plant: GlobePlant) -> TrajectoryState:
    """The truth at t_k, as the planar state."""
    return planar_view(plant.state, plant.body)


def plant_aero(plant: GlobePlant, state: TrajectoryState, tables: np.ndarray) -> AeroConditions:
    """The truth's aerodynamics at t_k with the canopy acting now."""
    return globe_aero(plant.state, plant.acting, plant.motion, tables)


def plant_sensed(plant: GlobePlant, state: TrajectoryState, aero: AeroConditions,
                 tables: np.ndarray, k: int, opts: FlightOptions) -> AeroConditions:
    """The conditions the IMU samples at tick ``k`` (with jitter, t_k + delta)."""
    if opts.sample_jitter_fraction > 0.0:
        s = plant.state
        dt = sample_offset_s(k, opts)
        later = globe_rk4_from(s, globe_rhs(s, plant.acting, plant.motion, tables), dt,
                               plant.acting, plant.motion, tables)
        return globe_aero(later, plant.acting, plant.motion, tables)
    return aero


def plant_advance(plant: GlobePlant, state: TrajectoryState, aero: AeroConditions,
                  tables: np.ndarray, canopy_changed: bool, canopy_cda_over_mass_m2_kg: float,
                  opts: FlightOptions) -> GlobePlant:
    """truth_{k+1}: ``rk4_substeps`` RK4 steps of 1 / (rate substeps) s (the first stage
    reuses ``aero`` unless the canopy changes the plant at this tick)."""
    acting = plant.acting
    if canopy_changed:
        acting = with_canopy(plant.body, canopy_cda_over_mass_m2_kg)
    dt = 1.0 / (opts.sample_rate_hz * opts.rk4_substeps)
    s = plant.state
    k1 = (globe_rhs(s, acting, plant.motion, tables) if canopy_changed
          else globe_rhs_from_aero(s, aero, acting, plant.motion, tables))
    s = globe_rk4_from(s, k1, dt, acting, plant.motion, tables)
    for _ in range(opts.rk4_substeps - 1):
        s = globe_rk4_from(s, globe_rhs(s, acting, plant.motion, tables), dt, acting,
                           plant.motion, tables)
    return GlobePlant(state=s, body=plant.body, acting=acting, motion=plant.motion)


def plant_track(plant: GlobePlant) -> Track:
    """Where the vehicle is over the planet: latitude, longitude, heading (rad)."""
    s = plant.state
    return Track(s.latitude_rad, s.longitude_rad, s.heading_rad)


#: The rotating-planet plant's hooks.
GLOBE = Plant(state=plant_state, aero=plant_aero, sensed=plant_sensed, advance=plant_advance,
              track=plant_track)
