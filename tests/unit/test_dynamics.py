"""3-DOF dynamics: conservation laws, RK4 order, RK4 against DOP853, input checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.config import ConfigError
from sim.physics.atmosphere import exponential_model, load_atmosphere
from sim.physics.dynamics import (
    GRAVITY_INVERSE_SQUARE,
    DynamicsParams,
    TrajectoryState,
    rk4_step,
)
from sim.physics.entry import EntryCase
from sim.physics.trajectory import integrate_fixed, integrate_reference
from sim.physics.vehicle import constant_cd_vehicle
from sim.units import FT_M

MARS_R = 11.1e6 * FT_M
MARS_G = 12.30 * FT_M


#: A constant C_D of 1 at Mach 0: the flat tables of a plant without atmosphere rows.
VACUUM_TABLES = np.array([0.0, 1.0])


def vacuum_params(flat: bool = False) -> DynamicsParams:
    # zero density: the drag-free two-body problem
    atm = exponential_model(0.0, 1e-4, 191.0, 1.3, MARS_G)
    return DynamicsParams(MARS_R, MARS_G, GRAVITY_INVERSE_SQUARE, flat, 30.0,
                          0, 1, 0.0, atm, cd_constant=1.0)


def test_drag_free_sphere_conserves_energy_and_angular_momentum() -> None:
    p = vacuum_params()
    mu = MARS_G * MARS_R**2
    s = TrajectoryState(3600.0, math.radians(12.0), 200e3, 0.0)

    def invariants(st: TrajectoryState) -> tuple[float, float]:
        r = MARS_R + st.altitude_m
        return (0.5 * st.velocity_mps**2 - mu / r,
                r * st.velocity_mps * math.cos(st.flight_path_angle_rad))

    e0, h0 = invariants(s)
    for _ in range(3000):  # 3000 s of a sub-orbital arc with a 1 s step
        s = rk4_step(s, 1.0, p, VACUUM_TABLES)
    e1, h1 = invariants(s)
    assert s.altitude_m > 200e3  # it went up and over: a real test of the arc
    assert e1 == pytest.approx(e0, rel=1e-9)
    assert h1 == pytest.approx(h0, rel=1e-9)


def test_rk4_converges_at_fourth_order() -> None:
    atm = load_atmosphere("J-exp")
    case = EntryCase(atm, constant_cd_vehicle(31.4), 7620.0, math.radians(-30), 120e3)
    (params, tables), s0 = case.plant(), case.initial_state()
    t_end = 60.0
    ref = integrate_reference(params, tables, s0, t_end + 1, rtol=1e-13).state(t_end)
    errors = []
    for dt in (0.4, 0.2, 0.1):
        tr = integrate_fixed(params, tables, s0, dt, t_end)
        errors.append(abs(tr.velocity_mps[-1] - ref.velocity_mps))
    assert errors[0] / errors[1] == pytest.approx(16.0, rel=0.1)
    assert errors[1] / errors[2] == pytest.approx(16.0, rel=0.1)


def test_rk4_agrees_with_dop853_through_the_pulse() -> None:
    case = EntryCase(load_atmosphere("J"), constant_cd_vehicle(31.4), 7620.0,
                     math.radians(-60), 1.089e6 * FT_M)
    (params, tables), s0 = case.plant(), case.initial_state()
    tr = integrate_fixed(params, tables, s0, 0.01, 80.0)
    ref = integrate_reference(params, tables, s0, 81.0)
    for k in range(0, tr.time_s.size, 500):
        r = ref.state(float(tr.time_s[k]))
        assert tr.velocity_mps[k] == pytest.approx(r.velocity_mps, rel=1e-9)
        assert tr.altitude_m[k] == pytest.approx(r.altitude_m, rel=1e-9, abs=1e-4)


def test_time_is_an_integer_step_count() -> None:
    case = EntryCase(load_atmosphere("J"), constant_cd_vehicle(31.4), 7620.0,
                     math.radians(-60), 1.089e6 * FT_M)
    tr = integrate_fixed(*case.plant(), case.initial_state(), 0.01, 10.0)
    assert tr.time_s[-1] == 1000 * 0.01  # k * dt, not a sum of 1000 floats


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"entry_flight_path_angle_rad": math.radians(-95)}, "allowed [-90, 90] deg"),
        ({"entry_velocity_mps": -1.0}, "entry_velocity = -1.0 m/s is out of range"),
        ({"entry_altitude_m": -10.0}, "below the surface"),
        ({"entry_altitude_m": math.nan}, "entry_altitude = nan"),
        ({"gravity_model": "flat"}, "gravity_model = 'flat'"),
    ],
)
def test_entry_case_rejects_bad_values(kwargs: dict, needle: str) -> None:
    base = dict(atmosphere=load_atmosphere("J"), vehicle=constant_cd_vehicle(31.4),
                entry_velocity_mps=7620.0, entry_flight_path_angle_rad=-1.0,
                entry_altitude_m=3e5)
    base.update(kwargs)
    with pytest.raises(ConfigError) as err:
        EntryCase(**base)
    assert needle in str(err.value)


def test_negative_ballistic_parameter_rejected() -> None:
    with pytest.raises(ConfigError, match="m_over_cda"):
        constant_cd_vehicle(-0.2)


def test_lift_turns_the_path_by_l_over_d_times_drag() -> None:
    """dgamma/dt gains exactly (L/D)(D/m)/V; nothing else changes."""
    from sim.physics.dynamics import rhs, sensed_deceleration
    from sim.physics.vehicle import Vehicle

    atm = load_atmosphere("J")
    ballistic, tables = EntryCase(atm, constant_cd_vehicle(31.4), 7000.0, -0.6, 3e5).plant()
    v = constant_cd_vehicle(31.4)
    lifting = EntryCase(atm, Vehicle("l", v.mass_over_area_kg_m2, v.cd_mach, v.cd_values, 0.25),
                        7000.0, -0.6, 3e5).params()
    s = TrajectoryState(5000.0, -0.4, 40e3, 0.0)
    a, b = rhs(s, ballistic, tables), rhs(s, lifting, tables)
    drag = sensed_deceleration(s, ballistic, tables)
    assert b.flight_path_angle_rad - a.flight_path_angle_rad == pytest.approx(
        0.25 * drag / 5000.0, rel=1e-12)
    assert (b.velocity_mps, b.altitude_m, b.downrange_m) == (
        a.velocity_mps, a.altitude_m, a.downrange_m)


def test_flat_planet_and_constant_gravity_terms() -> None:
    from sim.physics.dynamics import GRAVITY_CONSTANT, GRAVITY_NONE, gravity, rhs

    p = vacuum_params()
    assert gravity(p, 1e6) == pytest.approx(MARS_G * (MARS_R / (MARS_R + 1e6)) ** 2)
    assert gravity(p._replace(gravity_model=GRAVITY_CONSTANT), 1e6) == MARS_G
    assert gravity(p._replace(gravity_model=GRAVITY_NONE), 1e6) == 0.0
    s = TrajectoryState(4000.0, -0.3, 1e5, 0.0)
    flat = rhs(s, vacuum_params(flat=True), VACUUM_TABLES)
    sphere = rhs(s, p, VACUUM_TABLES)
    r = MARS_R + 1e5
    g = MARS_G * (MARS_R / r) ** 2
    assert flat.flight_path_angle_rad == pytest.approx(-g / 4000.0 * math.cos(-0.3), rel=1e-14)
    assert sphere.flight_path_angle_rad == pytest.approx(
        -(g / 4000.0 - 4000.0 / r) * math.cos(-0.3), rel=1e-14)
    assert sphere.downrange_m == pytest.approx(4000.0 * math.cos(-0.3) * MARS_R / r, rel=1e-14)
    assert flat.downrange_m == pytest.approx(4000.0 * math.cos(-0.3), rel=1e-14)


def test_integration_stops_at_the_atmosphere_floor_and_ceiling(config_copy) -> None:
    """A tabulated atmosphere is never run outside its rows."""
    prof = config_copy / "atmospheres" / "profiles" / "high.csv"
    prof.write_text("altitude_km,density_kg_m3,pressure_pa,temperature_k\n"
                    "10,0.4,26000,223\n60,3e-4,20,247\n")
    (config_copy / "atmospheres" / "high.toml").write_text(
        'kind = "tabulated"\nplanet = "earth"\nprofile_csv = "profiles/high.csv"\n'
        "molecular_weight_kg_kmol = 28.96\ngamma = 1.4\n")
    atm = load_atmosphere("high")
    down = EntryCase(atm, constant_cd_vehicle(300.0), 3000.0, math.radians(-60), 59e3)
    assert down.floor_altitude_m == 10e3
    tr = integrate_fixed(*down.plant(), down.initial_state(), 0.01, 600.0,
                         stop_altitude_m=down.floor_altitude_m,
                         ceiling_altitude_m=atm.max_altitude_m)
    assert tr.end_reason == "ground" and 9e3 < tr.altitude_m[-1] <= 10e3
    up = EntryCase(atm, constant_cd_vehicle(300.0), 3000.0, math.radians(30), 59e3)
    tr = integrate_fixed(*up.plant(), up.initial_state(), 0.01, 600.0,
                         ceiling_altitude_m=atm.max_altitude_m)
    assert tr.end_reason == "above_atmosphere" and tr.altitude_m[-1] > 60e3
    assert np.all(tr.altitude_m[:-1] <= 60e3)
