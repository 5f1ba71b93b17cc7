"""Correlated density perturbations: the statistics of the drawn profiles (a lognormal
factor of mean 1 and standard deviation sigma), their independence from chunking, the
campaign file's validation, and their effect in the flight (the dynamics read
rho_ref (1 + delta(h)))."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sim.campaign.spec import load_campaign, run_inputs, run_scenario
from sim.closedloop.flight import scenario_plant
from sim.config import ConfigError
from sim.physics.dynamics import TrajectoryState, aero_conditions
from sim.physics.perturbation import (
    MAX_SIGMA,
    DensityPerturbation,
    factor_correlation,
    log_sigma,
)
from sim.rng import normal

KM = 1000.0


def model(length_km: float = 8.0) -> DensityPerturbation:
    # sigma rising 4% -> 12% over 0-100 km, as a GRAM-like table does
    return DensityPerturbation((0.0, 50 * KM, 100 * KM), (0.04, 0.08, 0.12),
                               length_km * KM, 0x80001234)


def test_sample_sigma_and_lag_correlation_match_the_model_over_10k_runs() -> None:
    m = model()
    n = 10_000
    base, step, nodes = m.grid()
    draws = np.stack([m.nodes(2026, i) for i in range(n)])
    assert draws.shape == (n, nodes)
    alt = base + step * np.arange(nodes)
    for h in (10 * KM, 50 * KM, 90 * KM):
        k = round((h - base) / step)
        sample = float(np.std(draws[:, k]))
        expect = float(m.sigma_at(alt[k]))
        # sampling error of a standard deviation: sigma / sqrt(2 n) = 0.71%; 4 of them
        assert abs(sample / expect - 1.0) < 4.0 / math.sqrt(2 * n)
        assert abs(float(np.mean(draws[:, k]))) < 4.0 * expect / math.sqrt(n)
    # lag-L correlation: the lognormal pair's of z's exp(-1) = 0.368 (within 0.001 of it at
    # these sigmas); its sampling error (1 - r^2) / sqrt(n) = 0.0086
    lag = round(m.correlation_length_m / step)
    for k in (100, 400):
        s1, s2 = float(m.sigma_at(alt[k])), float(m.sigma_at(alt[k + lag]))
        expect = float(factor_correlation(s1, s2, math.exp(-1.0)))
        r = float(np.corrcoef(draws[:, k], draws[:, k + lag])[0, 1])
        assert abs(r - expect) < 4.0 * (1 - expect**2) / math.sqrt(n)
        # and at half a length, exp(-1/2)
        s2 = float(m.sigma_at(alt[k + lag // 2]))
        expect = float(factor_correlation(s1, s2, math.exp(-0.5)))
        r2 = float(np.corrcoef(draws[:, k], draws[:, k + lag // 2])[0, 1])
        assert abs(r2 - expect) < 4.0 * (1 - expect**2) / math.sqrt(n)


def test_a_longer_correlation_length_correlates_more_at_the_same_lag() -> None:
    n = 3000
    short, long_ = model(4.0), model(16.0)
    lag_m = 8 * KM
    rs = []
    for m in (short, long_):
        _, step, _ = m.grid()
        k0 = int(20 * KM / step)
        k1 = k0 + round(lag_m / step)
        d = np.stack([m.nodes(1, i) for i in range(n)])
        rs.append(float(np.corrcoef(d[:, k0], d[:, k1])[0, 1]))
    assert rs[0] == pytest.approx(math.exp(-2.0), abs=0.07)
    assert rs[1] == pytest.approx(math.exp(-0.5), abs=0.07)


def test_run_i_profile_is_a_function_of_seed_and_run_only() -> None:
    m = model()
    alone = m.nodes(99, 1234)
    for _ in m.nodes(99, 1233), m.nodes(5, 1234):
        pass
    assert np.array_equal(m.nodes(99, 1234), alone)
    assert not np.array_equal(m.nodes(99, 1235), alone)
    assert np.array_equal(m.nodes(99, 1234, compiled=False), alone)


def test_the_factor_is_lognormal_positive_and_keeps_mean_and_sigma_at_the_largest_sigma(
        ) -> None:
    """At sigma = MAX_SIGMA: mean 1, standard deviation sigma, the lognormal's skewness
    (sigma^2 + 3) sigma (a Gaussian factor's would be 0), and every node positive."""
    m = DensityPerturbation((0.0, 100 * KM), (MAX_SIGMA, MAX_SIGMA), 20 * KM, 7)
    n = 20_000
    factor = 1.0 + np.stack([m.profile(3, i)[::64] for i in range(n)])  # a node per L
    assert float(factor.min()) > 0.0
    x = factor[:, 2]
    # standard errors: sigma / sqrt(n) = 0.0035 for the mean; sigma's and the skewness's
    # from the lognormal's kurtosis (excess w^4 + 2w^3 + 3w^2 - 6 = 5.0 at w = 1 + sigma^2
    # = 1.25): 0.94% and, by simulation, about 0.05
    assert abs(float(np.mean(x)) - 1.0) < 4.0 * MAX_SIGMA / math.sqrt(n)
    assert abs(float(np.std(x)) / MAX_SIGMA - 1.0) < 4.0 * math.sqrt((5.0 + 2) / (4 * n))
    skew = float(np.mean((x - x.mean()) ** 3) / np.std(x) ** 3)
    assert skew == pytest.approx((MAX_SIGMA**2 + 3) * MAX_SIGMA, abs=0.25)
    # the correlation at one length is the lognormal pair's, 0.028 below exp(-1) at most
    r = float(np.corrcoef(factor[:, 2], factor[:, 3])[0, 1])
    assert r == pytest.approx(float(factor_correlation(MAX_SIGMA, MAX_SIGMA, math.exp(-1))),
                              abs=4.0 / math.sqrt(n))


def test_a_draw_that_would_have_made_a_gaussian_density_negative_stays_positive() -> None:
    """A seeded search for the kind of run that crashed a design (1 + sigma z = -0.048 at
    116.6 km at sigma 0.25): its z, rebuilt here from the counter RNG by the AR(1)
    recursion, is below -4 somewhere, and its factor there is exp(s z - s^2 / 2) > 0,
    drawn without a refusal."""
    m = DensityPerturbation((0.0, 140 * KM), (0.25, 0.25), 0.5 * KM, 7)
    s = float(log_sigma(0.25))
    _, step, n = m.grid()
    phi = math.exp(-step / m.correlation_length_m)
    for run in range(20_000):
        delta = m.nodes(0, run)
        # the search reads z back from the factor; the check below does not
        with np.errstate(invalid="ignore"):
            z_read = (np.log1p(delta) + 0.5 * s * s) / s
        if not float(np.nanmin(z_read)) <= -4.0:
            continue
        z = np.empty(n)
        for k in range(n):
            e = normal(0, run, m.stream, k)
            z[k] = e if k == 0 else phi * z[k - 1] + math.sqrt(1 - phi * phi) * e
        k = int(np.argmin(z))
        assert 1.0 + 0.25 * z[k] <= 0.0  # a Gaussian factor would be non-positive here
        profile = m.profile(0, run)
        np.testing.assert_allclose(1.0 + profile, np.exp(s * z - 0.5 * s * s), rtol=1e-9)
        assert float(np.min(1.0 + profile)) > 0.0
        return
    pytest.fail("no profile reached sigma z <= -1 in 20,000 runs (the draws are seeded: "
                "the search itself is broken)")


def campaign(tmp_path: Path, gp: str, runs: int = 8) -> Path:
    p = tmp_path / "c.toml"
    p.write_text(f'scenario = "nominal"\nruns = {runs}\nseed = 11\n[dispersions]\n'
                 f"density_perturbation = {gp}\n")
    return p


GOOD = ('{ distribution = "lognormal_process", sigma_table_km = [[0, 0.05], [340, 0.10]], '
        "correlation_length_km = 10.0, reference_altitude_km = 40 }")


def test_the_flight_reads_the_drawn_density(tmp_path: Path) -> None:
    spec = load_campaign(campaign(tmp_path, GOOD))
    for run in range(3):
        v = run_inputs(spec, run)
        sc = run_scenario(spec, run, v)
        params, tables = scenario_plant(sc)
        flat = sc.case.params()
        m = sc.density_perturbation
        delta = m.profile(spec.seed, run)
        for h in (12.3 * KM, 40 * KM, 77.7 * KM):
            state = TrajectoryState(5000.0, -0.5, h, 0.0)
            got = aero_conditions(state, params, tables).density_kg_m3
            ref = aero_conditions(state, flat, sc.case.tables()).density_kg_m3
            assert got / ref - 1.0 == pytest.approx(m.value_at(delta, h), rel=1e-9, abs=1e-12)
        # the recorded input is delta at the reference altitude
        assert v["density_perturbation"] == pytest.approx(m.value_at(delta, 40 * KM))


def test_campaign_file_errors_are_all_named(tmp_path: Path) -> None:
    bad = ('{ distribution = "gaussian_process", sigma_table_km = [[0, 0.05], [0, 0.6]], '
           "correlation_length_km = -1, colour = 1 }")
    with pytest.raises(ConfigError) as e:
        load_campaign(campaign(tmp_path, bad))
    text = "\n".join(e.value.problems)
    assert "strictly increasing" in text
    assert "outside [0, 0.5]" in text
    assert "correlation_length = -1" in text
    assert "unknown key 'colour'" in text
    short = GOOD.replace("[340, 0.10]", "[100, 0.10]")
    with pytest.raises(ConfigError, match="below the entry altitude"):
        load_campaign(campaign(tmp_path, short))
    with pytest.raises(ConfigError, match="lognormal_process"):
        load_campaign(campaign(tmp_path, "0.1"))


def test_the_default_reference_altitude_is_the_nominal_peak(tmp_path: Path) -> None:
    from sim.closedloop.flight import reference_peak

    spec = load_campaign(campaign(tmp_path, GOOD.replace(", reference_altitude_km = 40", "")))
    (d,) = spec.dispersions
    assert d.params["reference_altitude_m"] == reference_peak(spec.baseline).altitude_m
    assert 20 * KM < d.params["reference_altitude_m"] < 60 * KM
