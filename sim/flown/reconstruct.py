"""A flown entry flown again: the rotating-planet 3-DOF from the published entry state.

The state is the planet-relative one of :mod:`sim.physics.rotating` (radius,
longitude, latitude, speed, flight-path angle, heading), started from the
entry state converted out of its published frame, and integrated with
``scipy.integrate.solve_ivp`` (DOP853, relative tolerance 1e-10: at 1e-8 the
radius and speed move by at most 2.3 cm and 1.8 cm/s over the flight, at 1e-12
by 1.3 mm and 5 mm/s; ``tests/integration/test_flown.py``).
Forces per unit mass:

* gravity: GM / r^2 with the planet's J2 (:func:`sim.physics.rotating.zonal_gravity`,
  normalised with the planet's mean radius);
* drag D / m = q CD(Mach, Kn) A / m with q = rho V^2 / 2 from the planet-relative
  speed (no wind: none is published with this reconstruction), CD = CD_c(Mach) +
  dCD(Kn), Mach = V / sqrt(gamma R T) and the hard-sphere Knudsen number
  Kn = k T / (sqrt(2) pi d^2 p L), with the flown entry's gas and table;
* no lift: a ballistic entry.

The atmosphere is either the one measured on the way down (the reconstruction's
rows, their radii moved into the flown frame, log-linear in density and pressure
and linear in temperature between rows, the end segments extended) or any of
the project's atmosphere models, read at the height above the planet's sphere.

The accelerometer of a ballistic vehicle at zero angle of attack reads the drag,
D / m: that is the deceleration compared with the measured one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from sim.flown.data import FlownEntry
from sim.physics.atmosphere import Atmosphere
from sim.physics.rotating import RotatingState, rotating_rhs, zonal_gravity

#: Boltzmann's constant, J/K (SI 2019, exact)
BOLTZMANN_J_K = 1.380649e-23
#: The integrator's relative tolerance (its absolute tolerances are per state below)
RTOL = 1e-10
_ATOL = (1e-4, 1e-12, 1e-12, 1e-7, 1e-12, 1e-12)


class AirState(NamedTuple):
    """The atmosphere at one radius: density kg/m^3, pressure Pa, temperature K, and
    whether the point lies outside the measured rows (extended)."""

    density_kg_m3: float
    pressure_pa: float
    temperature_k: float
    extended: bool


@dataclass(frozen=True)
class FlightAtmosphere:
    """The atmosphere measured on the way down, against radius in the flown frame.

    Attributes
    ----------
    radius_m : numpy.ndarray
        Increasing radii, m (the archive's, less the datum offset).
    log_density, log_pressure, temperature_k : numpy.ndarray
        ln rho, ln p and T at those radii.
    """

    radius_m: np.ndarray
    log_density: np.ndarray
    log_pressure: np.ndarray
    temperature_k: np.ndarray

    def __call__(self, radius_m: float) -> AirState:
        r = self.radius_m
        k = min(max(int(np.searchsorted(r, radius_m)) - 1, 0), r.size - 2)
        w = (radius_m - r[k]) / (r[k + 1] - r[k])
        return AirState(
            density_kg_m3=math.exp(self.log_density[k] + w * (self.log_density[k + 1]
                                                               - self.log_density[k])),
            pressure_pa=math.exp(self.log_pressure[k] + w * (self.log_pressure[k + 1]
                                                             - self.log_pressure[k])),
            temperature_k=float(self.temperature_k[k] + w * (self.temperature_k[k + 1]
                                                               - self.temperature_k[k])),
            extended=not (r[0] <= radius_m <= r[-1]))


def flight_atmosphere(entry: FlownEntry) -> FlightAtmosphere:
    """The reconstruction's atmosphere in the flown frame (rows sorted by radius)."""
    rec = entry.reconstruction
    order = np.argsort(rec.radius_m)
    return FlightAtmosphere(radius_m=rec.radius_m[order] - entry.archive_radius_offset_m,
                            log_density=np.log(rec.density_kg_m3[order]),
                            log_pressure=np.log(rec.pressure_pa[order]),
                            temperature_k=rec.temperature_k[order])


def model_atmosphere(model: Atmosphere, sphere_radius_m: float) -> Callable[[float], AirState]:
    """A project atmosphere read at the height above the sphere, r - R (its own valid
    range; outside it, ``extended``)."""
    def air(radius_m: float) -> AirState:
        h = radius_m - sphere_radius_m
        rho, p, t, _a = model.state(h)
        return AirState(rho, p, t, not (model.min_altitude_m <= h <= model.max_altitude_m))
    return air


def drag_coefficient(entry: FlownEntry, mach: float, knudsen: float) -> float:
    """CD(Mach, Kn) = CD_c(Mach) + dCD(Kn): linear in Mach and in log10 Kn, the ends held."""
    cd = float(np.interp(mach, entry.cd_mach, entry.cd_continuum))
    return cd + float(np.interp(math.log10(max(knudsen, 1e-300)), np.log10(entry.knudsen),
                                entry.cd_knudsen_increment))


def knudsen_number(entry: FlownEntry, air: AirState) -> float:
    """Kn = k T / (sqrt(2) pi d^2 p L): the hard-sphere mean free path over the table's length."""
    d = entry.collision_diameter_m
    return BOLTZMANN_J_K * air.temperature_k / (math.sqrt(2.0) * math.pi * d * d
                                                * air.pressure_pa * entry.knudsen_length_m)


class Aero(NamedTuple):
    """The aerodynamics at one state: drag per unit mass m/s^2, Mach, dynamic pressure Pa,
    CD, Knudsen number, and whether the atmosphere was extended there."""

    drag_per_mass_mps2: float
    mach: float
    dynamic_pressure_pa: float
    drag_coefficient: float
    knudsen: float
    extended: bool


def aero(entry: FlownEntry, air: Callable[[float], AirState], radius_m: float,
         speed_mps: float) -> Aero:
    """Drag per unit mass, Mach and q at a radius and planet-relative speed."""
    a = air(radius_m)
    mach = speed_mps / math.sqrt(entry.gamma * entry.gas_constant_j_kgk * a.temperature_k)
    kn = knudsen_number(entry, a)
    cd = drag_coefficient(entry, mach, kn)
    q = 0.5 * a.density_kg_m3 * speed_mps * speed_mps
    return Aero(drag_per_mass_mps2=q * cd * entry.area_m2 / entry.mass_kg, mach=mach,
                dynamic_pressure_pa=q, drag_coefficient=cd, knudsen=kn, extended=a.extended)


@dataclass(frozen=True)
class FlownTrajectory:
    """A flight of the rotating 3-DOF: its dense solution and what it was flown with.

    Attributes
    ----------
    entry : FlownEntry
        The flown entry.
    air : callable
        radius -> :class:`AirState`.
    atmosphere : str
        ``"flight"`` or the model's name.
    solution : object
        ``solve_ivp``'s dense output, time after the entry interface -> state.
    end_s : float
        The last time flown, s.
    """

    entry: FlownEntry
    air: Callable[[float], AirState]
    atmosphere: str
    solution: object
    end_s: float

    def state(self, time_s: float) -> RotatingState:
        """The planet-relative state at a time after the entry interface."""
        return RotatingState(*(float(x) for x in self.solution(time_s)))  # type: ignore[operator]

    def aero(self, time_s: float) -> Aero:
        """Drag, Mach and q at a time after the entry interface."""
        s = self.state(time_s)
        return aero(self.entry, self.air, s.radius_m, s.velocity_mps)

    def sensed_mps2(self, times_s: np.ndarray) -> np.ndarray:
        """The axial accelerometer's reading (D/m) at each time, m/s^2."""
        return np.array([self.aero(float(t)).drag_per_mass_mps2 for t in times_s])

    def altitude_m(self, time_s: float) -> float:
        """Height above the planet's sphere in the flown frame, m."""
        return self.state(time_s).radius_m - self.entry.planet.radius_m


def fly(entry: FlownEntry, end_s: float, air: Callable[[float], AirState] | None = None,
        atmosphere: str = "flight", rtol: float = RTOL) -> FlownTrajectory:
    """Fly the entry from its entry interface (t = 0) to ``end_s`` seconds after it.

    Parameters
    ----------
    entry : FlownEntry
        The flown entry (its planet, entry state, vehicle and drag table).
    end_s : float
        The last time to fly, s after the entry interface.
    air : callable, optional
        radius -> :class:`AirState`; default the measured atmosphere
        (:func:`flight_atmosphere`).
    atmosphere : str
        Its name in the results.
    rtol : float
        The integrator's relative tolerance.
    """
    planet = entry.planet
    gm = planet.surface_gravity_mps2 * planet.radius_m ** 2
    air = flight_atmosphere(entry) if air is None else air
    omega = planet.rotation_rate_rad_s
    start = entry.relative_entry

    def rhs(_t: float, y: np.ndarray) -> tuple[float, ...]:
        s = RotatingState(*y)
        g, g_north = zonal_gravity(s.radius_m, s.latitude_rad, gm, planet.j2, planet.radius_m)
        drag = aero(entry, air, s.radius_m, s.velocity_mps).drag_per_mass_mps2
        return tuple(rotating_rhs(s, drag, 0.0, 0.0, g, omega, g_north))

    y0 = (start.radius_m, start.longitude_rad, start.latitude_rad, start.speed_mps,
          start.flight_path_angle_rad, start.heading_rad)
    sol = solve_ivp(rhs, (0.0, end_s), y0, method="DOP853", rtol=rtol, atol=_ATOL,
                    dense_output=True)
    if not sol.success:  # pragma: no cover - a smooth, bounded right-hand side
        raise RuntimeError(f"the flown entry's integration failed: {sol.message}")
    return FlownTrajectory(entry=entry, air=air, atmosphere=atmosphere, solution=sol.sol,
                           end_s=end_s)


def peak(traj: FlownTrajectory, start_s: float, end_s: float) -> tuple[float, float]:
    """The largest D/m between two times and when: a 0.05 s scan refined on a 1 ms grid,
    (m/s^2, s)."""
    coarse = np.arange(start_s, end_s, 0.05)
    k = int(np.argmax(traj.sensed_mps2(coarse)))
    fine = np.arange(max(start_s, coarse[k] - 0.1), min(end_s, coarse[k] + 0.1), 0.001)
    values = traj.sensed_mps2(fine)
    j = int(np.argmax(values))
    return float(values[j]), float(fine[j])
