"""An entry case: atmosphere, vehicle, planet options and entry state, validated.

This is the small, checked front door to :mod:`sim.physics.dynamics`: it turns names
and paper-unit values into :class:`~sim.physics.dynamics.DynamicsParams` and an
initial :class:`~sim.physics.dynamics.TrajectoryState`, rejecting bad values with a
:class:`~sim.config.ConfigError` that names key, value, unit and range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.config import ConfigError
from sim.physics.atmosphere import Atmosphere, atmosphere_state
from sim.physics.dynamics import GRAVITY_MODELS, DynamicsParams, TrajectoryState, plant_tables
from sim.physics.vehicle import Vehicle


def entry_state_problems(velocity_mps: float, flight_path_angle_rad: float) -> list[str]:
    """What is wrong with an entry velocity and flight-path angle on their own (no
    atmosphere needed, so a caller can name them beside a bad atmosphere or vehicle)."""
    problems: list[str] = []
    v = velocity_mps
    if not (math.isfinite(v) and 0.0 < v <= 2.0e4):
        problems.append(f"entry_velocity = {v!r} m/s is out of range; allowed (0, 20000] m/s")
    g = flight_path_angle_rad
    if not (math.isfinite(g) and abs(g) <= math.pi / 2):
        problems.append(
            f"entry_flight_path_angle = {math.degrees(g) if math.isfinite(g) else g!r} deg "
            "is out of range; allowed [-90, 90] deg"
        )
    return problems


@dataclass(frozen=True)
class EntryCase:
    """A ballistic (or lifting) entry to integrate.

    Attributes
    ----------
    atmosphere : Atmosphere
        Atmosphere (and through it, the planet).
    vehicle : Vehicle
        Drag and lift.
    entry_velocity_mps : float
        V_E, m/s (> 0).
    entry_flight_path_angle_rad : float
        theta_E, rad, negative downward, in [-pi/2, pi/2].
    entry_altitude_m : float
        h_E, m, inside the atmosphere's range and above the surface.
    gravity_model : str
        ``"inverse_square"``, ``"constant"`` or ``"none"``.
    flat_planet : bool
        Drop the curvature terms.
    """

    atmosphere: Atmosphere
    vehicle: Vehicle
    entry_velocity_mps: float
    entry_flight_path_angle_rad: float
    entry_altitude_m: float
    gravity_model: str = "inverse_square"
    flat_planet: bool = False
    #: the ground at the site above the atmosphere's datum, m (``[site] elevation``)
    ground_altitude_m: float = 0.0

    def __post_init__(self) -> None:
        problems = entry_state_problems(self.entry_velocity_mps,
                                        self.entry_flight_path_angle_rad)
        v = self.entry_velocity_mps
        h = self.entry_altitude_m
        a = self.atmosphere
        low = max(self.ground_altitude_m, a.min_altitude_m)
        if not (math.isfinite(h) and low < h <= a.max_altitude_m):
            problems.append(
                f"entry_altitude = {h!r} m is out of range for atmosphere '{a.name}'; allowed "
                f"({low:.6g}, {a.max_altitude_m:.6g}] m"
                + (" (below the surface)" if math.isfinite(h) and h <= 0.0
                   else " (at or below the ground at the site)"
                   if math.isfinite(h) and h <= self.ground_altitude_m else "")
            )
        if self.gravity_model not in GRAVITY_MODELS:
            problems.append(
                f"gravity_model = {self.gravity_model!r} is not one of "
                + ", ".join(repr(k) for k in GRAVITY_MODELS)
            )
        if problems:
            raise ConfigError(problems)
        _, _, _, sound = atmosphere_state(a.model, a.table, h)
        # margin: gravity can speed a shallow entry up a little before drag builds
        self.vehicle.check_mach_range(1.1 * v / sound)

    @property
    def floor_altitude_m(self) -> float:
        """Lowest altitude a run may reach: the ground at the site
        (:attr:`ground_altitude_m`, the datum's surface unless a site says otherwise),
        or the bottom of a tabulated atmosphere that starts above it (never
        extrapolated), m above the datum."""
        return max(self.ground_altitude_m, self.atmosphere.min_altitude_m)

    def tables(self) -> np.ndarray:
        """The flat tables :meth:`params` points into (atmosphere rows, then C_D)."""
        return plant_tables(self.atmosphere.table, self.vehicle.cd_mach,
                            self.vehicle.cd_values)[0]

    def plant(self) -> tuple[DynamicsParams, np.ndarray]:
        """(:meth:`params`, :meth:`tables`): what the dynamics functions take."""
        return self.params(), self.tables()

    def params(self) -> DynamicsParams:
        """The dynamics parameters of this case (their tables: :meth:`tables`)."""
        return DynamicsParams(
            planet_radius_m=self.atmosphere.planet.radius_m,
            surface_gravity_mps2=self.atmosphere.planet.surface_gravity_mps2,
            gravity_model=GRAVITY_MODELS[self.gravity_model],
            flat_planet=self.flat_planet,
            mass_over_area_kg_m2=self.vehicle.mass_over_area_kg_m2,
            cd_offset=int(self.atmosphere.table.size),
            cd_rows=int(self.vehicle.cd_mach.size),
            lift_to_drag=self.vehicle.lift_to_drag,
            atmosphere=self.atmosphere.model,
            cd_constant=(float(self.vehicle.cd_values[0]) if self.vehicle.cd_mach.size == 1
                         else math.nan),
        )

    def initial_state(self) -> TrajectoryState:
        """The entry state."""
        return TrajectoryState(
            float(self.entry_velocity_mps),
            float(self.entry_flight_path_angle_rad),
            float(self.entry_altitude_m),
            0.0,
        )
