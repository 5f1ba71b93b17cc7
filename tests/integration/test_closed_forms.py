"""Numerical integration against the Allen-Eggers closed forms (Eqs 1, 3, 5, 6, 7).

Under the closed forms' own assumptions (no gravity, flat planet, exponential
atmosphere, constant C_D) the ODE keeps gamma constant and Eq 1 is its exact
solution, so RK4 at 1 ms must agree to 1e-5 relative (measured: ~1e-12).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.physics import allen_eggers as ae
from sim.physics.atmosphere import Atmosphere, exponential_model, load_atmosphere
from sim.physics.entry import EntryCase
from sim.physics.trajectory import find_events, integrate_fixed
from sim.physics.vehicle import constant_cd_vehicle
from sim.units import FT_M, SLUG_FT2_KG_M2

TOL = 1e-5
V_E = 25_000 * FT_M
MCDA = 0.2 * SLUG_FT2_KG_M2
BETA = 3.308e-5 / FT_M
RHO0 = 0.05  # kg/m3: puts the 12% point of a vertical entry ~10 km up


def exponential_atmosphere() -> Atmosphere:
    mars = load_atmosphere("J").planet
    model = exponential_model(RHO0, BETA, 265.6, 1.4, mars.surface_gravity_mps2)
    return Atmosphere("test-exp", model, mars, 0.0, 5e6)


@pytest.fixture(scope="module", params=[-90.0, -40.0])
def run(request):
    angle = math.radians(request.param)
    h0 = 1.089e6 * FT_M
    # start on the Eq 1 curve (Eq 1 counts V_E at h = infinity)
    v0 = ae.velocity_at_altitude(h0, V_E, RHO0, BETA, MCDA, angle)
    case = EntryCase(exponential_atmosphere(), constant_cd_vehicle(MCDA), v0, angle, h0,
                     gravity_model="none", flat_planet=True)
    params, tables = case.plant()
    tr = integrate_fixed(params, tables, case.initial_state(), 0.001, 400.0,
                         stop_after_ratio=0.05)
    return angle, (params, tables), tr


def test_eq1_velocity_against_altitude(run) -> None:
    angle, _, tr = run
    v_closed = np.array([ae.velocity_at_altitude(h, V_E, RHO0, BETA, MCDA, angle)
                         for h in tr.altitude_m[::50]])
    assert np.max(np.abs(tr.velocity_mps[::50] / v_closed - 1.0)) < TOL
    assert np.all(tr.flight_path_angle_rad == angle)


def test_eq3_density_against_velocity(run) -> None:
    angle, _, tr = run
    # Eq 3 takes ln(V/V_E): where V/V_E = 1 - 1e-13 at entry, rounding alone is
    # 1e-3 relative, so compare once the capsule has lost 1% of its speed
    sel = tr.velocity_mps < 0.99 * V_E
    rho = RHO0 * np.exp(-BETA * tr.altitude_m[sel])
    rho_closed = np.array([ae.density_from_velocity(v, V_E, BETA, MCDA, angle)
                           for v in tr.velocity_mps[sel]])
    assert np.max(np.abs(rho / rho_closed - 1.0)) < TOL


def test_peak_and_eqs_5_6(run) -> None:
    angle, plant, tr = run
    ev = find_events(tr, *plant, 0.12, 1000.0)
    pk = ae.peak_deceleration(V_E, RHO0, BETA, MCDA, angle)
    assert ev.peak.sensed_decel_mps2 == pytest.approx(pk.deceleration_mps2, rel=TOL)
    assert ev.peak.velocity_mps == pytest.approx(pk.velocity_mps, rel=TOL)
    assert ev.peak.altitude_m == pytest.approx(pk.altitude_m, rel=TOL)
    dy = tr.altitude_m[::100] - pk.altitude_m
    by = BETA * dy
    v5 = np.array([ae.velocity_ratio_from_peak_offset(x) for x in by])
    a6 = np.array([ae.deceleration_ratio_from_peak_offset(x) for x in by])
    assert np.max(np.abs(tr.velocity_mps[::100] / V_E / v5 - 1.0)) < TOL
    keep = a6 > 1e-6  # Eq 6 relative error is meaningless where a ~ 0
    a = tr.sensed_decel_mps2[::100] / pk.deceleration_mps2
    assert np.max(np.abs(a[keep] / a6[keep] - 1.0)) < TOL


def test_eq7_at_the_twelve_percent_crossing(run) -> None:
    _, plant, tr = run
    ev = find_events(tr, *plant, 0.12, 1000.0)
    assert ev.crossing.velocity_mps / V_E == pytest.approx(0.097340418, rel=TOL)
    # the early root is where the same ratio is met before the peak
    pre = np.nonzero(tr.sensed_decel_mps2 >= 0.12 * ev.peak.sensed_decel_mps2)[0][0]
    assert tr.velocity_mps[pre] / V_E == pytest.approx(0.977148, rel=1e-4)
