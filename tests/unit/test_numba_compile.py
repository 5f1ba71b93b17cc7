"""The physics core's scalar functions compile with numba.njit and give the
interpreted results bit for bit (the campaign kernel relies on it)."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from sim.jit import compile_function
from sim.physics.atmosphere import atmosphere_state, load_atmosphere
from sim.physics.dynamics import TrajectoryState, rhs, rk4_step
from sim.physics.entry import EntryCase
from sim.physics.vehicle import Vehicle, constant_cd_vehicle
from sim.units import FT_M

atmosphere_state_c = compile_function(atmosphere_state)
rhs_c = compile_function(rhs)
rk4_step_c = compile_function(rk4_step)


def integrate_py(state, dt, params, tables, n):
    for _ in range(n):
        state = rk4_step(state, dt, params, tables)
    return state


_step = rk4_step_c


@numba.njit
def integrate_c(state, dt, params, tables, n):
    for _ in range(n):
        state = _step(state, dt, params, tables)
    return state


NAMES = ["G", "H", "I", "J", "J-exp", "us1962", "us_standard_tabulated"]


@pytest.mark.parametrize("name", NAMES)
def test_atmosphere_bit_identical(name: str) -> None:
    atm = load_atmosphere(name)
    rng = np.random.default_rng(1)
    for h in rng.uniform(0.0, min(atm.max_altitude_m, 4e5), 300):
        assert (atmosphere_state_c(atm.model, atm.table, float(h))
                == atmosphere_state(atm.model, atm.table, float(h)))


def table_vehicle() -> Vehicle:
    return Vehicle("t", 400.0, np.array([0.0, 1.0, 2.0, 5.0, 60.0]),
                   np.array([0.9, 1.1, 1.5, 1.6, 1.55]), 0.1)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("vehicle", ["constant", "table"])
def test_rhs_and_rk4_bit_identical(name: str, vehicle: str) -> None:
    atm = load_atmosphere(name)
    veh = constant_cd_vehicle(31.4) if vehicle == "constant" else table_vehicle()
    top = min(atm.max_altitude_m, 3.3e5)
    case = EntryCase(atm, veh, 7000.0, math.radians(-45), top * 0.99)
    params, tables = case.plant()
    rng = np.random.default_rng(2)
    for _ in range(200):
        s = TrajectoryState(float(rng.uniform(100, 7600)), float(rng.uniform(-1.5, 0.3)),
                            float(rng.uniform(100, top * 0.99)), float(rng.uniform(0, 1e6)))
        assert rhs_c(s, params, tables) == rhs(s, params, tables)
        assert rk4_step_c(s, 0.01, params, tables) == rk4_step(s, 0.01, params, tables)


def test_trajectory_bit_identical() -> None:
    case = EntryCase(load_atmosphere("G"), constant_cd_vehicle(31.4), 7620.0,
                     math.radians(-40), 1.089e6 * FT_M)
    (p, tables), s0 = case.plant(), case.initial_state()
    n = 9000  # through the peak and into the troposphere
    a = integrate_c(s0, 0.01, p, tables, n)
    b = integrate_py(s0, 0.01, p, tables, n)
    assert a.altitude_m < case.atmosphere.model.tropopause_altitude_m
    assert tuple(a) == tuple(b)


def test_integrate_fixed_compiled_equals_interpreted_across_blocks() -> None:
    """integrate_fixed writes its rows in growing blocks: 9,001 rows span three of them."""
    from sim.physics.trajectory import integrate_fixed

    case = EntryCase(load_atmosphere("G"), constant_cd_vehicle(31.4), 7620.0,
                     math.radians(-40), 1.089e6 * FT_M)
    plant = case.plant()
    a = integrate_fixed(*plant, case.initial_state(), 0.01, 90.0)
    b = integrate_fixed(*plant, case.initial_state(), 0.01, 90.0, compiled=True)
    assert a.end_reason == b.end_reason == "time_limit"
    assert a.time_s.size == 9001  # the entry state and 9,000 steps
    for name in ("velocity_mps", "flight_path_angle_rad", "altitude_m", "downrange_m",
                 "sensed_decel_mps2"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    # the same run stepped by hand: rows are the states, in order, with no gap at a block edge
    params, tables = plant
    t = case.initial_state()
    for k in range(9001):
        if k in (0, 4095, 4096, 4097, 9000):
            assert a.state(k) == t, k
        t = rk4_step(t, 0.01, params, tables)
