"""Cone flow and oblique shocks against an independent perfect-gas implementation.

The reference here is written in a different formulation from sim.gas.cone:
the classical Taylor-Maccoll equation as one second-order ODE for the radial
velocity scaled by the maximum velocity, V_r(theta), with the theta-beta-M
shock relation and the isentropic pressure relation (Anderson, Modern
Compressible Flow, ch. 10), where sim.gas.cone integrates the note's Eqs 4-6
in (ln rho, ln T, u, v) through a generic Rankine-Hugoniot root. Agreement to
1e-7 over M 1.5-20 and 5-50 deg (where the shock is attached) checks both.
"""

from __future__ import annotations

import itertools
import math

import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from sim.gas.cone import (
    DetachedShockError,
    detachment_angle,
    free_stream,
    perfect_counterpart,
    solve_cone,
)
from sim.gas.lighthill import PerfectGas, load_gas
from sim.gas.shock import GasState, normal_shock, perfect_gas_density_ratio

R_AIR = 287.05


def reference_cone(gamma: float, mach: float, beta: float) -> tuple[float, float, float]:
    """(cone half-angle, surface pressure ratio p_c/p_inf, surface Mach) for shock angle beta."""
    mn1 = mach * math.sin(beta)
    delta = math.atan(2.0 / math.tan(beta) * (mn1 ** 2 - 1.0)
                      / (mach ** 2 * (gamma + math.cos(2.0 * beta)) + 2.0))
    mn2 = math.sqrt((1.0 + 0.5 * (gamma - 1.0) * mn1 ** 2)
                    / (gamma * mn1 ** 2 - 0.5 * (gamma - 1.0)))
    m2 = mn2 / math.sin(beta - delta)
    v2 = (2.0 / ((gamma - 1.0) * m2 ** 2) + 1.0) ** -0.5
    y0 = [v2 * math.cos(beta - delta), -v2 * math.sin(beta - delta)]
    k = 0.5 * (gamma - 1.0)

    def f(theta: float, y: list[float]) -> list[float]:
        vr, vt = y
        a = k * (1.0 - vr * vr - vt * vt)
        return [vt, (vr * vt * vt - a * (2.0 * vr + vt / math.tan(theta))) / (a - vt * vt)]

    def event(_t: float, y: list[float]) -> float:
        return y[1]

    event.terminal = True  # type: ignore[attr-defined]
    sol = solve_ivp(f, (beta, 1e-6), y0, method="DOP853", rtol=1e-12, atol=1e-14,
                    events=event)
    theta_c = float(sol.t_events[0][0])
    vc = float(sol.y_events[0][0][0])
    mc = math.sqrt(2.0 / (gamma - 1.0) * vc * vc / (1.0 - vc * vc))
    p2 = 1.0 + 2.0 * gamma / (gamma + 1.0) * (mn1 ** 2 - 1.0)
    pc = p2 * ((1.0 + k * m2 ** 2) / (1.0 + k * mc ** 2)) ** (gamma / (gamma - 1.0))
    return theta_c, pc, mc


def reference_solve(gamma: float, mach: float, theta_c: float) -> tuple[float, float, float]:
    mu = math.asin(1.0 / mach)
    lo = math.asin(1.0005 / mach)
    best = minimize_scalar(lambda b: -reference_cone(gamma, mach, b)[0],
                           bounds=(lo, math.pi / 2 - 1e-9), method="bounded",
                           options={"xatol": 1e-11})
    assert mu < lo < best.x
    if theta_c > -best.fun:
        raise DetachedShockError(math.degrees(theta_c), math.degrees(-best.fun))
    beta = brentq(lambda b: reference_cone(gamma, mach, b)[0] - theta_c, lo, best.x,
                  xtol=1e-14)
    _, pc, mc = reference_cone(gamma, mach, beta)
    return beta, pc, mc


def perfect_free_stream(mach: float, gamma: float = 1.4) -> object:
    t, p = 250.0, 1000.0
    gas = PerfectGas("air", gamma, R_AIR, t, p / (R_AIR * t))
    return free_stream(gas, p, t, mach * math.sqrt(gamma * R_AIR * t))


CASES = [(m, a) for m in (1.5, 2.0, 3.0, 5.0, 10.0, 20.0) for a in (5, 10, 20, 30, 40, 50)]


@pytest.mark.parametrize(("mach", "angle"), CASES)
def test_perfect_gas_cone_matches_the_independent_formulation(mach: float, angle: float) -> None:
    fs = perfect_free_stream(mach)
    theta = math.radians(angle)
    try:
        ref = reference_solve(1.4, mach, theta)
    except DetachedShockError:
        with pytest.raises(DetachedShockError):
            solve_cone(fs, theta)
        return
    sol = solve_cone(fs, theta)
    d = sol.as_dict()
    assert math.degrees(ref[0]) == pytest.approx(d["shock_angle_deg"], rel=1e-8)
    assert ref[1] == pytest.approx(d["pressure_ratio"], rel=1e-7)
    assert ref[2] == pytest.approx(d["surface_mach_equilibrium"], rel=1e-7)
    # total enthalpy along the fan: Eq 8 integrated, not imposed
    assert sol.enthalpy_error < 1e-9


@pytest.mark.parametrize("mach", [1.5, 2.0, 5.0, 20.0])
def test_detachment_angle_matches_the_independent_formulation(mach: float) -> None:
    fs = perfect_free_stream(mach)
    lo = math.asin(1.0005 / mach)
    best = minimize_scalar(lambda b: -reference_cone(1.4, mach, b)[0],
                           bounds=(lo, math.pi / 2 - 1e-9), method="bounded",
                           options={"xatol": 1e-11})
    assert math.degrees(detachment_angle(fs)) == pytest.approx(math.degrees(-best.fun),
                                                               abs=1e-6)


def test_perfect_gas_shock_is_rankine_hugoniot() -> None:
    gas = PerfectGas("air", 1.4, R_AIR)
    up = GasState.of(gas, 0.0, 1.0)
    for mn in (1.01, 1.5, 3.0, 10.0):
        jump = normal_shock(gas, up, mn * math.sqrt(1.4))
        assert jump.density_ratio == pytest.approx(perfect_gas_density_ratio(1.4, mn),
                                                   rel=1e-12)
        p_ratio = 1.0 + 2.8 / 2.4 * (mn * mn - 1.0)
        assert jump.downstream.p == pytest.approx(p_ratio, rel=1e-12)


def test_cold_dissociating_gas_shock_is_the_gamma_four_thirds_shock() -> None:
    oxygen = load_gas("oxygen")
    t = 220.0 / oxygen.temperature_unit_k
    sigma = math.log(1e-7)
    up = GasState.of(oxygen, sigma, t)
    assert up.alpha < 1e-50
    for mn in (1.2, 2.0, 3.0):  # behind-shock T stays far below dissociation
        jump = normal_shock(oxygen, up, mn * math.sqrt(4.0 / 3.0 * t))
        assert jump.downstream.alpha < 1e-12
        assert jump.density_ratio == pytest.approx(perfect_gas_density_ratio(4.0 / 3.0, mn),
                                                   rel=1e-9)


def note_case() -> object:
    oxygen = load_gas("oxygen")
    c = math.sqrt(4.0 / 3.0 * oxygen.gas_constant_j_kgk * 226.985)
    return free_stream(oxygen, 1114.28, 226.985, 26.24 * c)


def test_note_case_detaches_near_66_degrees_and_says_so() -> None:
    fs = note_case()
    limit = math.degrees(detachment_angle(fs))
    assert 65.5 < limit < 66.5  # docs/reference.md section 7: "about 66 deg"
    with pytest.raises(DetachedShockError, match=f"{limit:.3f} deg"):
        solve_cone(fs, math.radians(67.0))


def test_note_case_is_physical_and_conserves_enthalpy() -> None:
    fs = note_case()
    assert 1e-54 < fs.state.alpha < 1e-52  # computed in logarithms
    previous = None
    for angle in (10, 20, 30, 40, 50, 60):
        sol = solve_cone(fs, math.radians(angle))
        d = sol.as_dict()
        assert sol.enthalpy_error < 1e-9
        assert d["shock_angle_deg"] > angle
        # the surface is the isentropic compression of the behind-shock state
        assert d["pressure_ratio"] > d["shock_pressure_ratio"]
        assert d["alpha_surface"] > d["alpha_shock"] or d["alpha_surface"] < 1e-6
        if previous is not None:
            assert d["cp"] > previous["cp"] and d["alpha_surface"] > previous["alpha_surface"]
        previous = d
    # dissociation absorbs energy: cooler than the frozen gas, and denser
    frozen = solve_cone(perfect_counterpart(fs, 4.0 / 3.0), math.radians(40)).as_dict()
    eq = solve_cone(fs, math.radians(40)).as_dict()
    assert eq["surface_temperature_k"] < 0.5 * frozen["surface_temperature_k"]
    assert eq["density_ratio"] > frozen["density_ratio"]
    assert eq["surface_mach_equilibrium"] > eq["surface_mach_frozen"]


def test_hot_results_warn_about_ionisation() -> None:
    fs = note_case()
    frozen = solve_cone(perfect_counterpart(fs, 4.0 / 3.0), math.radians(40))
    assert any("ionisation" in w for w in frozen.warnings)
    assert not solve_cone(fs, math.radians(10)).warnings


@pytest.mark.parametrize("angle", [0.0, -5.0, 89.5, float("nan")])
def test_half_angles_outside_the_solver_range_are_errors(angle: float) -> None:
    with pytest.raises(ValueError, match="out of range"):
        solve_cone(note_case(), math.radians(angle))


def test_bad_free_streams_are_errors() -> None:
    gas = load_gas("oxygen")
    with pytest.raises(ValueError, match="not supersonic"):
        free_stream(gas, 1000.0, 226.0, 100.0)
    for p, t in ((1000.0, -5.0), (0.0, 226.0), (float("nan"), 226.0)):
        with pytest.raises(ValueError, match="must be positive"):
            free_stream(gas, p, t, 7000.0)


def test_cone_drag_table_is_the_surface_cp_and_beats_newtonian_limits() -> None:
    from sim.gas.cone import attachment_mach, cone_drag_table, modified_newtonian_cp

    theta = math.radians(20)
    m_att = attachment_mach(theta, 1.4)
    assert 1.2 < m_att < 1.22
    # at the attachment Mach the shock sits at the detachment limit
    assert math.degrees(detachment_angle(perfect_free_stream(m_att))) == pytest.approx(20.0,
                                                                                      abs=1e-6)
    machs, cds = cone_drag_table(theta, 1.4, 1.6, 40.0, points=12)
    assert machs[0] == 1.6 and machs[-1] == 40.0
    for m, cd in zip(machs, cds, strict=True):
        assert cd == pytest.approx(solve_cone(perfect_free_stream(m), theta).as_dict()["cp"],
                                   rel=1e-12)
    # C_D falls toward the hypersonic limit; modified Newtonian (Cp_max sin^2) sits below it
    assert all(a > b for a, b in itertools.pairwise(cds))
    assert modified_newtonian_cp(theta, 1.4, 40.0) < cds[-1]
    assert modified_newtonian_cp(theta, 1.4, 40.0) == pytest.approx(1.839 * math.sin(theta) ** 2,
                                                                    rel=1e-3)
