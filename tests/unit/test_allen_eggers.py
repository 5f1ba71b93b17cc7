"""Allen-Eggers closed forms, Eq 7 roots, and the heating constraint."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from sim.physics import allen_eggers as ae
from sim.physics.heating import (
    equal_heating_density,
    heating_ratio,
    hyperflo_reference,
    max_deployment_velocity,
)
from sim.studies.paper import fig2_data
from sim.units import FT_M, SLUG_FT2_KG_M2


def test_eq7_roots_at_twelve_percent() -> None:
    roots = ae.velocity_ratios(0.12)
    assert roots.post_peak == pytest.approx(0.097340, abs=5e-7)
    assert roots.pre_peak == pytest.approx(0.977148, abs=5e-7)


def test_eq7_roots_match_independent_bracketing() -> None:
    for r in (0.01, 0.12, 0.5, 0.99):
        f = lambda u, r=r: ae.deceleration_ratio(u) - r  # noqa: E731
        peak = math.exp(-0.5)
        post = brentq(f, 1e-12, peak, xtol=1e-15)
        pre = brentq(f, peak, 1.0, xtol=1e-15)
        roots = ae.velocity_ratios(r)
        assert roots.post_peak == pytest.approx(post, rel=1e-10)
        assert roots.pre_peak == pytest.approx(pre, rel=1e-10)


def test_eq7_bad_ratio() -> None:
    for bad in (0.0, -0.1, 1.2, 12.0, math.nan):
        with pytest.raises(ValueError, match="must be in"):
            ae.velocity_ratios(bad)


def test_peak_is_the_maximum_of_eq6_and_eq7() -> None:
    assert ae.deceleration_ratio(math.exp(-0.5)) == pytest.approx(1.0, rel=1e-15)
    assert ae.deceleration_ratio_from_peak_offset(0.0) == 1.0
    assert ae.velocity_ratio_from_peak_offset(0.0) == pytest.approx(math.exp(-0.5), rel=1e-15)


def test_peak_deceleration_formula_against_eq1() -> None:
    """a = (rho V^2 / 2) / (m/CDA) along Eq 1 peaks where the closed form says."""
    v_e, rho0, beta, mcda, th = 7620.0, 0.014, 1.085e-4, 31.4, math.radians(-60)
    pk = ae.peak_deceleration(v_e, rho0, beta, mcda, th)
    h = np.linspace(pk.altitude_m - 3e3, pk.altitude_m + 3e3, 200001)
    v = np.array([ae.velocity_at_altitude(x, v_e, rho0, beta, mcda, th) for x in h[::100]])
    a = 0.5 * rho0 * np.exp(-beta * h[::100]) * v**2 / mcda
    i = int(np.argmax(a))
    assert a[i] == pytest.approx(pk.deceleration_mps2, rel=1e-6)
    assert h[::100][i] == pytest.approx(pk.altitude_m, abs=3.0)
    assert v[i] == pytest.approx(pk.velocity_mps, rel=1e-4)


def test_eq3_inverts_eq1() -> None:
    v_e, rho0, beta, mcda, th = 7620.0, 0.014, 1.085e-4, 31.4, math.radians(-40)
    for h in (20e3, 40e3, 60e3):
        v = ae.velocity_at_altitude(h, v_e, rho0, beta, mcda, th)
        rho = ae.density_from_velocity(v, v_e, beta, mcda, th)
        assert rho == pytest.approx(rho0 * math.exp(-beta * h), rel=1e-12)


def test_hyperflo_reference_and_heating_ratio() -> None:
    ref = hyperflo_reference()
    assert ref.velocity_mps / FT_M == pytest.approx(4083.0, rel=1e-4)
    assert heating_ratio(ref.density_kg_m3, ref.velocity_mps, 3.0, ref) == 1.0
    v = 1000.0
    rho = equal_heating_density(v, 3.5, ref)
    assert heating_ratio(rho, v, 3.5, ref) == pytest.approx(1.0, rel=1e-13)


@pytest.mark.parametrize("n", [3.0, 3.5])
def test_max_deployment_velocity_is_the_low_speed_crossing(n: float) -> None:
    ref = hyperflo_reference()
    beta = 3.308e-5 / FT_M
    mcda = 0.2 * SLUG_FT2_KG_M2
    v_e = 25_000 * FT_M
    vmax = max_deployment_velocity(beta, mcda, v_e, -math.pi / 2, n, ref)

    def ratio(v: float) -> float:
        return heating_ratio(ae.density_from_velocity(v, v_e, beta, mcda, -math.pi / 2), v, n, ref)

    assert ratio(vmax) == pytest.approx(1.0, rel=1e-10)
    # every speed below it heats less; just above it, more
    grid = np.linspace(1.0, vmax * (1 - 1e-9), 2000)
    assert max(ratio(v) for v in grid) < 1.0
    assert ratio(vmax * 1.001) > 1.0


def test_fig2_decreases_with_beta_and_n35_allows_more() -> None:
    d = fig2_data(np.linspace(2e-5, 5e-5, 7))
    assert np.all(np.diff(d["n3"]) < 0) and np.all(np.diff(d["n3.5"]) < 0)
    # below the reference speed a larger n lowers the heating ratio
    assert np.all(d["n3.5"] > d["n3"])
