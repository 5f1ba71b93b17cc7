"""Planar 3-DOF point-mass entry dynamics (SI, scalar, numba-compatible).

State: speed V (m/s), flight-path angle gamma (rad, negative below the local
horizontal, -pi/2 = vertical descent), geometric altitude h (m) and surface
downrange x (m). Over a spherical non-rotating planet of radius R, with
r = R + h (Vinh, *Hypersonic and Planetary Entry Flight Mechanics*, 1980,
Eqs 2.6 without rotation)::

    dV/dt     = -D/m - g sin(gamma)
    dgamma/dt = L/(m V) - (g/V - V/r) cos(gamma)
    dh/dt     = V sin(gamma)
    dx/dt     = V cos(gamma) R / r

The flat-planet option drops the curvature terms (V/r and R/r -> 1). Gravity
is inverse-square g0 (R/r)^2, constant g0, or zero. Drag per unit mass is
D/m = rho V^2 C_D(M) / (2 m/A) (+ q (C_D A)_c / m with the parachute open);
lift is (L/D) times the body's drag.

:func:`rhs` and :func:`rk4_step` use only scalar arithmetic, ``math`` and
NamedTuples, so ``numba.njit`` compiles the same source (checked bit for bit
in the tests).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sim.physics.atmosphere import AtmosphereModel, analytic_state, atmosphere_state

#: Gravity models (values are part of the compiled interface).
GRAVITY_NONE = 0
GRAVITY_CONSTANT = 1
GRAVITY_INVERSE_SQUARE = 2
GRAVITY_MODELS = {"none": GRAVITY_NONE, "constant": GRAVITY_CONSTANT,
                  "inverse_square": GRAVITY_INVERSE_SQUARE}


class TrajectoryState(NamedTuple):
    """Point-mass state (or its time derivative, per second)."""

    velocity_mps: float
    flight_path_angle_rad: float
    altitude_m: float
    downrange_m: float


class DynamicsParams(NamedTuple):
    """Everything the right-hand side needs, SI.

    Attributes
    ----------
    planet_radius_m : float
        R, m.
    surface_gravity_mps2 : float
        g0, m/s^2.
    gravity_model : int
        ``GRAVITY_NONE``, ``GRAVITY_CONSTANT`` or ``GRAVITY_INVERSE_SQUARE``.
    flat_planet : bool
        Drop curvature terms.
    mass_over_area_kg_m2 : float
        m/A, or m/(C_D A) when the C_D table is the single value 1.
    cd_offset, cd_rows : int
        Where the C_D(Mach) table lies in the plant's flat ``tables`` array:
        ``cd_rows`` (Mach, C_D) pairs from ``cd_offset``, linear between points,
        end values held outside it (runs are range-checked before they start).
    lift_to_drag : float
        L/D.
    atmosphere : AtmosphereModel
        The atmosphere (its rows, if any, also in ``tables``).
    cd_constant : float
        C_D of a single-row table (its value, held as a scalar so the closed loop
        need not read the tables for it); NaN for a C_D(Mach) table.
    density_scale : float
        Multiplies the atmosphere's density (dispersions off the design set);
        temperature and sound speed are unchanged.
    parachute_cda_over_mass_m2_kg : float
        Canopy drag area over vehicle mass, (C_D A)_c / m, m^2/kg, added to the
        body's drag once the parachute is open (0 before).
    perturbation_offset, perturbation_rows : int
        Where a run's density perturbation delta(h) lies in ``tables``:
        ``perturbation_rows`` values from ``perturbation_offset`` on a uniform
        altitude grid (0 rows: none). Density is rho_ref (1 + delta(h))
        (:mod:`sim.physics.perturbation`).
    perturbation_base_m, perturbation_step_m : float
        Altitude of the grid's first node and the node spacing, m; delta is
        linear between nodes and held at the end nodes outside the grid.
    """

    planet_radius_m: float
    surface_gravity_mps2: float
    gravity_model: int
    flat_planet: bool
    mass_over_area_kg_m2: float
    cd_offset: int
    cd_rows: int
    lift_to_drag: float
    atmosphere: AtmosphereModel
    density_scale: float = 1.0
    parachute_cda_over_mass_m2_kg: float = 0.0
    cd_constant: float = math.nan
    perturbation_offset: int = 0
    perturbation_rows: int = 0
    perturbation_base_m: float = 0.0
    perturbation_step_m: float = 1.0


def with_canopy(params: DynamicsParams, canopy_cda_over_mass_m2_kg: float) -> DynamicsParams:
    """The same model with the canopy's (C_D A)_c / m acting, m^2/kg.

    Built field by field (``NamedTuple._replace`` does not compile with numba).
    """
    return DynamicsParams(
        params.planet_radius_m, params.surface_gravity_mps2, params.gravity_model,
        params.flat_planet, params.mass_over_area_kg_m2, params.cd_offset, params.cd_rows,
        params.lift_to_drag, params.atmosphere, params.density_scale,
        canopy_cda_over_mass_m2_kg, params.cd_constant, params.perturbation_offset,
        params.perturbation_rows, params.perturbation_base_m, params.perturbation_step_m)


def drag_coefficient(params: DynamicsParams, tables: np.ndarray, mach: float) -> float:
    """C_D at a Mach number by linear interpolation in the vehicle's table.

    Parameters
    ----------
    params : DynamicsParams
        Holds where the table lies (``cd_offset``, ``cd_rows``).
    tables : numpy.ndarray
        The plant's flat tables (:func:`plant_tables`).
    mach : float
        Mach number.
    """
    off = params.cd_offset
    n = params.cd_rows
    if n == 1 or mach <= tables[off]:
        return float(tables[off + 1])
    if mach >= tables[off + 2 * (n - 1)]:
        return float(tables[off + 2 * (n - 1) + 1])
    return interpolate_pairs(tables, off, mach)


def interpolate_pairs(tables: np.ndarray, offset: int, x: float) -> float:
    """Linear interpolation in (x, y) pairs from ``offset``, for x strictly inside
    the first and last x (the caller handles the ends)."""
    i = 0
    while x >= tables[offset + 2 * (i + 1)]:
        i += 1
    x0 = float(tables[offset + 2 * i])
    y0 = float(tables[offset + 2 * i + 1])
    x1 = float(tables[offset + 2 * i + 2])
    y1 = float(tables[offset + 2 * i + 3])
    w = (x - x0) / (x1 - x0)
    return y0 + w * (y1 - y0)


def perturbation_at(params: DynamicsParams, tables: np.ndarray, altitude_m: float) -> float:
    """delta(h) of the run's density perturbation: linear on its uniform grid.

    Parameters
    ----------
    params : DynamicsParams
        Holds the grid (``perturbation_*``).
    tables : numpy.ndarray
        The plant's flat tables.
    altitude_m : float
        h, m.
    """
    off = params.perturbation_offset
    last = params.perturbation_rows - 1
    x = (altitude_m - params.perturbation_base_m) / params.perturbation_step_m
    if not x > 0.0:  # below the grid, and NaN altitudes: the first node
        return float(tables[off])
    if x >= last:
        return float(tables[off + last])
    i = int(x)
    w = x - i
    return float(tables[off + i]) + w * float(tables[off + i + 1] - tables[off + i])


def plant_tables(atmosphere_table: np.ndarray, cd_mach: np.ndarray,
                 cd_values: np.ndarray) -> tuple[np.ndarray, int, int]:
    """Pack a plant's tables into one flat float64 array.

    The atmosphere's rows come first (so its ``table_offset`` 0 holds), then the
    C_D(Mach) table as (Mach, C_D) pairs.

    Returns
    -------
    (tables, cd_offset, cd_rows)
    """
    cd = np.column_stack([np.asarray(cd_mach, dtype=np.float64),
                          np.asarray(cd_values, dtype=np.float64)]).ravel()
    tables = np.ascontiguousarray(np.concatenate([np.asarray(atmosphere_table, np.float64), cd]))
    return tables, int(np.asarray(atmosphere_table).size), int(np.asarray(cd_mach).size)


def cd_table(params: DynamicsParams, tables: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The C_D(Mach) table of a plant as (Mach, C_D) arrays."""
    pairs = tables[params.cd_offset:params.cd_offset + 2 * params.cd_rows].reshape(-1, 2)
    return pairs[:, 0].copy(), pairs[:, 1].copy()


def gravity(params: DynamicsParams, altitude_m: float) -> float:
    """Gravitational acceleration at an altitude, m/s^2."""
    if params.gravity_model == GRAVITY_INVERSE_SQUARE:
        ratio = params.planet_radius_m / (params.planet_radius_m + altitude_m)
        return params.surface_gravity_mps2 * ratio * ratio
    if params.gravity_model == GRAVITY_CONSTANT:
        return params.surface_gravity_mps2
    return 0.0


class AeroConditions(NamedTuple):
    """Aerodynamic conditions at a state."""

    drag_per_mass_mps2: float
    lift_per_mass_mps2: float
    mach: float
    dynamic_pressure_pa: float
    density_kg_m3: float
    sound_speed_mps: float


def aero_conditions(state: TrajectoryState, params: DynamicsParams,
                    tables: np.ndarray) -> AeroConditions:
    """Drag and lift per unit mass, Mach, dynamic pressure, density and sound speed.

    The drag per unit mass D/m is what an axial accelerometer on a non-lifting
    body senses (specific force), not -dV/dt, which also holds gravity.

    Parameters
    ----------
    state : TrajectoryState
        Current state, SI.
    params : DynamicsParams
        Vehicle, planet and atmosphere.
    tables : numpy.ndarray
        The plant's flat tables (atmosphere rows, C_D table).
    """
    # the kinds without rows, and a constant C_D, are evaluated without the tables:
    # every inlined use of the array costs the compiled loop a reference count
    atm = params.atmosphere
    if atm.kind <= 1:
        density, _, _, sound_speed = analytic_state(atm, state.altitude_m)
    else:
        density, _, _, sound_speed = atmosphere_state(atm, tables, state.altitude_m)
    density = density * params.density_scale
    if params.perturbation_rows > 0:
        density = density * (1.0 + perturbation_at(params, tables, state.altitude_m))
    v = state.velocity_mps
    q = 0.5 * density * v * v
    mach = v / sound_speed
    cd = params.cd_constant if params.cd_rows == 1 else drag_coefficient(params, tables, mach)
    body = q * cd / params.mass_over_area_kg_m2
    # lift is the body's (L/D) D; the canopy adds drag only
    drag = body + q * params.parachute_cda_over_mass_m2_kg
    return AeroConditions(drag, params.lift_to_drag * body, mach, q, density, sound_speed)


def sensed_deceleration(state: TrajectoryState, params: DynamicsParams,
                        tables: np.ndarray) -> float:
    """Axial specific force D/m, m/s^2 (positive while decelerating)."""
    return aero_conditions(state, params, tables).drag_per_mass_mps2


def rhs(state: TrajectoryState, params: DynamicsParams, tables: np.ndarray) -> TrajectoryState:
    """Time derivative of the state (equations in the module docstring).

    Parameters
    ----------
    state : TrajectoryState
        V (m/s), gamma (rad), h (m), x (m).
    params : DynamicsParams
        Model.
    tables : numpy.ndarray
        The plant's flat tables.

    Returns
    -------
    TrajectoryState
        (dV/dt m/s^2, dgamma/dt rad/s, dh/dt m/s, dx/dt m/s).
    """
    return rhs_from_aero(state, aero_conditions(state, params, tables), params)


def rhs_from_aero(state: TrajectoryState, aero: AeroConditions,
                  params: DynamicsParams) -> TrajectoryState:
    """:func:`rhs` given the state's :func:`aero_conditions` (a caller that already
    has them, such as the closed loop at a sample tick, saves an evaluation)."""
    v = state.velocity_mps
    sin_g = math.sin(state.flight_path_angle_rad)
    cos_g = math.cos(state.flight_path_angle_rad)
    g = gravity(params, state.altitude_m)
    if params.flat_planet:
        centrifugal = 0.0
        ground_factor = 1.0
    else:
        r = params.planet_radius_m + state.altitude_m
        centrifugal = v / r
        ground_factor = params.planet_radius_m / r
    dv = -aero.drag_per_mass_mps2 - g * sin_g
    dgamma = aero.lift_per_mass_mps2 / v - (g / v - centrifugal) * cos_g
    dh = v * sin_g
    dx = v * cos_g * ground_factor
    return TrajectoryState(dv, dgamma, dh, dx)


def advance(state: TrajectoryState, rate: TrajectoryState, dt_s: float) -> TrajectoryState:
    """state + dt * rate, component-wise (an Euler stage of the RK4 step)."""
    return TrajectoryState(
        state.velocity_mps + dt_s * rate.velocity_mps,
        state.flight_path_angle_rad + dt_s * rate.flight_path_angle_rad,
        state.altitude_m + dt_s * rate.altitude_m,
        state.downrange_m + dt_s * rate.downrange_m,
    )


def rk4_step(state: TrajectoryState, dt_s: float, params: DynamicsParams,
             tables: np.ndarray) -> TrajectoryState:
    """One classical fourth-order Runge-Kutta step.

    Parameters
    ----------
    state : TrajectoryState
        State at t.
    dt_s : float
        Step, s.
    params : DynamicsParams
        Model.
    tables : numpy.ndarray
        The plant's flat tables.

    Returns
    -------
    TrajectoryState
        State at t + dt.
    """
    return rk4_step_from(state, rhs(state, params, tables), dt_s, params, tables)


def rk4_step_from(state: TrajectoryState, k1: TrajectoryState, dt_s: float,
                  params: DynamicsParams, tables: np.ndarray) -> TrajectoryState:
    """:func:`rk4_step` given its first stage, k1 = rhs(state) (bit-identical)."""
    h2 = 0.5 * dt_s
    k2 = rhs(advance(state, k1, h2), params, tables)
    k3 = rhs(advance(state, k2, h2), params, tables)
    k4 = rhs(advance(state, k3, dt_s), params, tables)
    # Simpson weights (k1 + 2 k2 + 2 k3 + k4) / 6, summed per component
    slope = TrajectoryState(
        k1.velocity_mps + 2.0 * k2.velocity_mps + 2.0 * k3.velocity_mps + k4.velocity_mps,
        k1.flight_path_angle_rad + 2.0 * k2.flight_path_angle_rad
        + 2.0 * k3.flight_path_angle_rad + k4.flight_path_angle_rad,
        k1.altitude_m + 2.0 * k2.altitude_m + 2.0 * k3.altitude_m + k4.altitude_m,
        k1.downrange_m + 2.0 * k2.downrange_m + 2.0 * k3.downrange_m + k4.downrange_m,
    )
    return advance(state, slope, dt_s / 6.0)
