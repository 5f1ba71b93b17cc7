"""The 3-DOF plant of the closed loop: :mod:`sim.physics.dynamics` stepped by RK4.

Its hooks (:data:`THREE_DOF`) are what :func:`sim.closedloop.loop.closed_loop`
calls; the plant's state is a :class:`ThreeDofPlant` of scalars (the tables
array is passed beside it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from sim.closedloop.loop import FlightOptions, Plant, Track, sample_offset_s
from sim.physics.dynamics import (
    AeroConditions,
    DynamicsParams,
    TrajectoryState,
    aero_conditions,
    rhs,
    rhs_from_aero,
    rk4_step,
    rk4_step_from,
    with_canopy,
)


class ThreeDofPlant(NamedTuple):
    """The 3-DOF plant at t_k: the truth, the vehicle alone, and the vehicle with the
    canopy acting now (``acting`` is ``body`` until the canopy starts to fill)."""

    state: TrajectoryState
    body: DynamicsParams
    acting: DynamicsParams


def three_dof_plant(body: DynamicsParams, initial: TrajectoryState) -> ThreeDofPlant:
    """The plant at entry, no canopy."""
    return ThreeDofPlant(state=initial, body=body, acting=body)


def plant_state(plant: ThreeDofPlant) -> TrajectoryState:
    """The truth at t_k."""
    return plant.state


def plant_aero(plant: ThreeDofPlant, state: TrajectoryState,
               tables: np.ndarray) -> AeroConditions:
    """The truth's aerodynamics at t_k with the canopy acting now."""
    return aero_conditions(state, plant.acting, tables)


def plant_sensed(plant: ThreeDofPlant, state: TrajectoryState, aero: AeroConditions,
                 tables: np.ndarray, k: int, opts: FlightOptions) -> AeroConditions:
    """The conditions the IMU samples at tick ``k``.

    ``aero`` is the truth at t_k. With jitter the sample is taken at t_k + delta
    (delta uniform in +-jitter/rate from the timing stream,
    :func:`sim.closedloop.loop.sample_offset_s`) but carries tick k.
    """
    if opts.sample_jitter_fraction > 0.0:
        return aero_conditions(rk4_step(state, sample_offset_s(k, opts), plant.acting, tables),
                               plant.acting, tables)
    return aero


def plant_advance(plant: ThreeDofPlant, state: TrajectoryState, aero: AeroConditions,
                  tables: np.ndarray, canopy_changed: bool, canopy_cda_over_mass_m2_kg: float,
                  opts: FlightOptions) -> ThreeDofPlant:
    """truth_{k+1}: ``rk4_substeps`` RK4 steps of 1 / (rate substeps) s.

    ``aero`` is the truth's aerodynamics at t_k; the first RK4 stage reuses it
    unless the canopy changes the plant at this tick.
    """
    acting = plant.acting
    if canopy_changed:
        acting = with_canopy(plant.body, canopy_cda_over_mass_m2_kg)
    n_sub = opts.rk4_substeps
    dt = 1.0 / (opts.sample_rate_hz * n_sub)
    if canopy_changed:
        k1 = rhs(state, acting, tables)
    else:
        k1 = rhs_from_aero(state, aero, acting)
    state = rk4_step_from(state, k1, dt, acting, tables)
    if n_sub > 1:
        state = rk4_steps(state, n_sub - 1, dt, acting, tables)
    return ThreeDofPlant(state=state, body=plant.body, acting=acting)


def rk4_steps(state: TrajectoryState, n: int, dt_s: float, plant: DynamicsParams,
              tables: np.ndarray) -> TrajectoryState:
    """``n`` RK4 steps of ``dt_s`` s."""
    for _ in range(n):
        state = rk4_step(state, dt_s, plant, tables)
    return state


def plant_track(plant: ThreeDofPlant) -> Track:
    """The planar plant flies no position on a globe: NaN (its ground distance is in the
    state)."""
    return Track(math.nan, math.nan, math.nan)


#: The 3-DOF plant's hooks.
THREE_DOF = Plant(state=plant_state, aero=plant_aero, sensed=plant_sensed,
                  advance=plant_advance, track=plant_track)
