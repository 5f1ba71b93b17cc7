"""The magnetic field in a stagnation flow: closed forms against Eq 5's kernel and an
independent numerical solver of Eq 3 (method of lines, fourth order in space)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.gas import magnetic as mg

PROFILES = list(mg.Profile)


@given(st.sampled_from(PROFILES), st.booleans(), st.floats(0.01, 2.0), st.floats(0.0, 2.0),
       st.floats(-4.0, 4.0))
@settings(max_examples=60)
def test_property_closed_forms_equal_the_kernel_of_eq5(profile: mg.Profile, rev: bool,
                                                      eps: float, t: float, x: float) -> None:
    closed = float(mg.field(profile, x, t, eps, rev))
    kernel = mg.field_from_kernel(mg.initial_profile(profile), x, t, eps, rev)
    assert closed == pytest.approx(kernel, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("rev", [False, True])
def test_numerical_solver_confirms_h_e_and_d(profile: mg.Profile, rev: bool) -> None:
    eps = 0.3
    times = [0.25, 0.7]
    x, h = mg.solve_numerically(profile, eps, times, rev)
    for j, t in enumerate(times):
        exact = mg.field(profile, x, t, eps, rev)
        scale = float(np.max(np.abs(exact)))
        assert float(np.max(np.abs(h[j] - exact))) / scale < 1e-6
        e_num, d_num = mg.numerical_energy_dissipation(x, h[j], eps)
        assert e_num == pytest.approx(mg.energy(profile, t, eps, rev), rel=1e-6)
        assert d_num == pytest.approx(mg.dissipation(profile, t, eps, rev), rel=1e-6)


@given(st.sampled_from(PROFILES), st.booleans(), st.floats(0.05, 1.0), st.floats(0.05, 1.5))
@settings(max_examples=40)
def test_property_eq4_energy_balance(profile: mg.Profile, rev: bool, eps: float,
                                     t: float) -> None:
    h = 1e-5
    de = (mg.energy(profile, t + h, eps, rev) - mg.energy(profile, t - h, eps, rev)) / (2 * h)
    a = -1.0 if rev else 1.0
    rhs = -a * mg.energy(profile, t, eps, rev) - mg.dissipation(profile, t, eps, rev)
    assert de == pytest.approx(rhs, rel=1e-7, abs=1e-10)


def test_corrected_scalings_of_e_and_d() -> None:
    """docs/reference.md section 6: the printed D of profile 7 and E, D of profile 8 are wrong."""
    eps = 0.4
    for t in (0.3, 1.1):
        lm = mg.lam(t, eps)
        r_odd = mg.dissipation(mg.Profile.ODD, t, eps) * lm ** 2.5 * math.exp(3 * t)
        r_e8 = mg.energy(mg.Profile.EVEN, t, eps) / (lm ** -2.5 * (4 * lm * lm - 4 * lm + 3)
                                                     * math.exp(-t))
        r_d8 = mg.dissipation(mg.Profile.EVEN, t, eps) / (
            lm ** -3.5 * (4 * lm * lm - 12 * lm + 15) * math.exp(-3 * t))
        if t == 0.3:
            ref = (r_odd, r_e8, r_d8)
        else:
            assert (r_odd, r_e8, r_d8) == pytest.approx(ref, rel=1e-12)
    # and the printed lambda^-7/2 for profile 7 is not constant
    d7 = [mg.dissipation(mg.Profile.ODD, t, eps) * mg.lam(t, eps) ** 3.5 * math.exp(3 * t)
          for t in (0.3, 1.1)]
    assert abs(d7[0] / d7[1] - 1) > 0.05


@pytest.mark.parametrize("t", [0.2, 0.8, 1.5])
def test_growth_thresholds(t: float) -> None:
    eps = 0.3
    g = mg.growth_threshold_x(mg.Profile.GAUSSIAN, t, eps)
    assert g == pytest.approx(math.sqrt(mg.lam(t, eps) * math.exp(2 * t)), rel=1e-14)  # Eq 12
    for profile in PROFILES:
        x0 = mg.growth_threshold_x(profile, t, eps)
        assert mg.growth_rate(profile, x0 * (1 - 1e-6), t, eps) < 0.0
        assert mg.growth_rate(profile, x0 * (1 + 1e-6), t, eps) > 0.0
    # Eq 12 is exact for the Gaussian only: the odd and even thresholds lie elsewhere
    assert abs(mg.growth_threshold_x(mg.Profile.ODD, t, eps) / g - 1) > 1e-3
    assert abs(mg.growth_threshold_x(mg.Profile.EVEN, t, eps) / g - 1) > 1e-3


def test_growth_rate_agrees_with_the_numerical_solver() -> None:
    eps, t = 0.3, 0.6
    x, h = mg.solve_numerically(mg.Profile.EVEN, eps, [t])
    rate = mg.numerical_rate(x, h[0], eps)
    for xv in (0.5, 1.7, 4.0):
        i = int(np.argmin(np.abs(x - xv)))
        assert rate[i] / h[0][i] == pytest.approx(
            mg.growth_rate(mg.Profile.EVEN, float(x[i]), t, eps), rel=1e-5)


def test_clark_bound_and_t_e() -> None:
    eps = 0.2
    for t in (0.1, 0.5, 0.9):
        bound = mg.clark_growth_bound(t, eps)
        for x in np.linspace(0.05, 2.0, 40):
            grows = mg.growth_rate(mg.Profile.ODD, float(x), t, eps, reversed_flow=True) >= 0
            if abs(x * x - bound) > 1e-9:
                assert grows == (x * x <= bound)
    t_e = mg.clark_t_e(eps)
    assert t_e == pytest.approx(0.5 * math.log(2 * 0.8 / 0.2))
    assert mg.clark_growth_bound(t_e, eps) == pytest.approx(0.0, abs=1e-14)


def test_t_e_from_the_numerical_solver() -> None:
    """d|H|/dt near y = 0 changes sign at t_E: the slope H_x(0) peaks there."""
    from scipy.optimize import brentq

    eps = 0.2

    def slope_rate(t: float) -> float:
        x, h = mg.solve_numerically(mg.Profile.ODD, eps, [t], reversed_flow=True,
                                    half_width=20.0, points=2001)
        rate = mg.numerical_rate(x, h[0], eps, reversed_flow=True)
        i = x.size // 2
        dx = x[1] - x[0]

        def d1(f: np.ndarray) -> float:
            return float((-f[i + 2] + 8 * f[i + 1] - 8 * f[i - 1] + f[i - 2]) / (12 * dx))

        return d1(rate) / d1(h[0])

    t_num = brentq(slope_rate, 0.5, 1.5, xtol=1e-12)
    assert t_num == pytest.approx(mg.clark_t_e(eps), rel=1e-6)


@pytest.mark.parametrize("bad", [0.0, -0.1, float("nan")])
def test_bad_eps_and_times(bad: float) -> None:
    with pytest.raises(ValueError, match="eps"):
        mg.lam(0.5, bad)
    with pytest.raises(ValueError, match="time"):
        mg.energy(mg.Profile.GAUSSIAN, -1.0, 0.2)
    with pytest.raises(ValueError, match="2/3"):
        mg.clark_t_e(0.7)
