"""Atmosphere models: Table 2, US 1962, hydrostatics, continuity, tabulated profiles.

Tolerances:
* Table 2 beta, 0.06%: the paper's g is given to three figures (3.75 m/s^2 or
  12.30 ft/s^2, +-0.04%) and beta is printed to four (+-0.01%); the model with
  g = 12.30 ft/s^2 is within 0.052% (G). Surface density 0.15% and artificial
  density 0.7% (G, H, I) are the bounds docs/reference.md section 2 found by an
  independent calculation; the measured values are in docs/validation.md.
* US 1962, 1e-4 relative: the printed tables carry 5 significant figures.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from sim.config import ConfigError
from sim.physics.atmosphere import (
    AtmosphereKind,
    atmosphere_state,
    available_atmospheres,
    load_atmosphere,
    read_profile_csv,
)
from sim.units import FT_M, SLUG_FT3_KG_M3

KAPLAN = ("G", "H", "I", "J")


@pytest.mark.parametrize("name", KAPLAN)
def test_table2_beta_and_surface_density(name: str) -> None:
    atm = load_atmosphere(name)
    beta_per_ft = atm.model.beta_per_m * FT_M
    assert beta_per_ft == pytest.approx(atm.printed["beta_per_ft"], rel=6e-4)
    rho_s = atm.model.surface_density_kg_m3 / SLUG_FT3_KG_M3
    assert rho_s == pytest.approx(atm.printed["surface_density_slug_ft3"], rel=1.5e-3)


@pytest.mark.parametrize("name", ("G", "H", "I"))
def test_table2_artificial_density(name: str) -> None:
    atm = load_atmosphere(name)
    rho_art = atm.model.reference_density_kg_m3 / SLUG_FT3_KG_M3
    assert rho_art == pytest.approx(atm.printed["artificial_surface_density_slug_ft3"], rel=7e-3)


def test_j_artificial_density_is_the_documented_misprint() -> None:
    atm = load_atmosphere("J")
    rho_art = atm.model.reference_density_kg_m3 / SLUG_FT3_KG_M3
    assert rho_art == pytest.approx(27.06e-5, rel=1e-3)
    printed = atm.printed["artificial_surface_density_slug_ft3"]
    assert abs(rho_art / printed - 1.0) > 0.015


@pytest.mark.parametrize("name", KAPLAN)
def test_two_layer_gamma_is_the_dry_adiabat(name: str) -> None:
    expected = {"G": 1.369, "H": 1.369, "I": 1.390, "J": 1.402}[name]
    assert load_atmosphere(name).model.gamma == pytest.approx(expected, abs=1.5e-3)


@pytest.mark.parametrize("name", KAPLAN)
def test_continuous_at_tropopause(name: str) -> None:
    atm = load_atmosphere(name)
    h = atm.model.tropopause_altitude_m
    below = atmosphere_state(atm.model, atm.table, math.nextafter(h, 0.0))
    above = atmosphere_state(atm.model, atm.table, h)
    for b, a in zip(below, above, strict=True):
        assert a == pytest.approx(b, rel=1e-12)


@pytest.mark.parametrize("name", [*KAPLAN, "us1962", "J-exp"])
def test_hydrostatic(name: str) -> None:
    """dp/dh = -rho g(h) by central differences (an independent check of each layer)."""
    atm = load_atmosphere(name)
    m = atm.model
    for h in np.linspace(100.0, min(atm.max_altitude_m, 150e3) - 100.0, 37):
        step = 1.0
        dp = (atm.pressure(h + step) - atm.pressure(h - step)) / (2 * step)
        g = m.gravity_mps2
        if atm.kind == AtmosphereKind.LAYERED:
            r0 = m.geopotential_radius_m
            g = g * (r0 / (r0 + h)) ** 2
        assert dp == pytest.approx(-atm.density(h) * g, rel=2e-6), h


@pytest.mark.parametrize("name", KAPLAN)
def test_artificial_exponential_is_the_stratosphere(name: str) -> None:
    atm = load_atmosphere(name)
    art = load_atmosphere(f"{name}-exp")
    assert art.kind == AtmosphereKind.EXPONENTIAL
    for h in np.linspace(atm.model.tropopause_altitude_m, 4e5, 9):
        assert art.density(h) == pytest.approx(atm.density(h), rel=1e-13)
        assert art.temperature(h) == pytest.approx(atm.temperature(h), rel=1e-13)
    # below the tropopause the real troposphere is warmer than the isothermal
    # extrapolation, so its scale height is larger and its density grows more slowly
    # downward: it is less dense, and falls further behind the lower it goes
    below = np.linspace(atm.model.tropopause_altitude_m, 0.0, 9)
    ratio = [atm.density(h) / art.density(h) for h in below]
    assert ratio[0] == pytest.approx(1.0, rel=1e-12)
    assert all(b < a for a, b in itertools.pairwise(ratio))
    assert all(atm.temperature(h) > art.temperature(h) for h in below[1:])


# Published U.S. Standard Atmosphere values (1962 = 1976 below 51 km), geometric km.
US_TABLE = [
    # km, T K, p Pa, rho kg/m3
    (0.0, 288.150, 101325.0, 1.2250),
    (5.0, 255.676, 54048.0, 0.73643),
    (10.0, 223.252, 26500.0, 0.41351),
    (15.0, 216.650, 12111.0, 0.19476),
    (20.0, 216.650, 5529.3, 0.088910),
    (25.0, 221.552, 2549.2, 0.040084),
    (30.0, 226.509, 1197.0, 0.018410),
    (35.0, 236.513, 574.59, 0.0084634),
    (40.0, 250.350, 287.14, 0.0039957),
    (45.0, 264.164, 149.10, 0.0019663),
    (50.0, 270.650, 79.779, 0.0010269),
]
# Layer bases (geopotential km) and their pressures, Pa, as printed.
US_BASES = [(11.0, 216.65, 22632.06), (20.0, 216.65, 5474.889), (32.0, 228.65, 868.0187),
            (47.0, 270.65, 110.9063)]


@pytest.mark.parametrize(("km", "t", "p", "rho"), US_TABLE)
def test_us1962_tabulated_values(km: float, t: float, p: float, rho: float) -> None:
    atm = load_atmosphere("us1962")
    d, pr, tk, _ = atm.state(km * 1000.0)
    assert tk == pytest.approx(t, rel=1e-5)
    assert pr == pytest.approx(p, rel=1e-4)
    assert d == pytest.approx(rho, rel=1e-4)


@pytest.mark.parametrize(("h_geopot_km", "t", "p"), US_BASES)
def test_us1962_breakpoints(h_geopot_km: float, t: float, p: float) -> None:
    atm = load_atmosphere("us1962")
    r0 = atm.model.geopotential_radius_m
    hg = h_geopot_km * 1000.0
    z = r0 * hg / (r0 - hg)
    _, pr, tk, _ = atm.state(z)
    assert tk == pytest.approx(t, rel=1e-9)
    assert pr == pytest.approx(p, rel=2e-6)


def test_hyperflo_point() -> None:
    """docs/reference.md section 1: 120,000 ft, rho = 1.290e-5 slug/ft3, a = 1020.8 ft/s."""
    atm = load_atmosphere("us1962")
    rho, _, _, a = atm.state(120_000 * FT_M)
    assert rho / SLUG_FT3_KG_M3 == pytest.approx(1.290e-5, rel=5e-4)
    assert a / FT_M == pytest.approx(1020.8, rel=1e-4)


def test_tabulated_profile_reproduces_its_rows_and_the_layered_model() -> None:
    tab = load_atmosphere("us_standard_tabulated")
    us = load_atmosphere("us1962")
    for km, t, p, rho in US_TABLE:
        d, pr, tk, _ = tab.state(km * 1000.0)
        assert (d, pr, tk) == pytest.approx((rho, p, t), rel=1e-12)
    # between rows the log-linear error is about (dh^2/8)|d2 ln(rho)/dh2|, largest
    # where a row straddles a temperature kink (11 km, 47 km): measured 1.6% at
    # 12.5 km and 1.4% at 47.5 km for 5 km rows, under 0.6% elsewhere
    for km in np.arange(2.5, 50.0, 5.0):
        tol = 2e-2 if km in (12.5, 47.5) else 1e-2
        assert tab.density(km * 1000.0) == pytest.approx(us.density(km * 1000.0), rel=tol)


def test_unknown_atmosphere_lists_valid_names() -> None:
    with pytest.raises(ConfigError) as err:
        load_atmosphere("K")
    msg = str(err.value)
    assert "unknown atmosphere 'K'" in msg
    for name in ("G", "H", "I", "J", "us1962"):
        assert name in msg


def test_query_below_surface_is_rejected() -> None:
    with pytest.raises(ConfigError, match="below the surface"):
        load_atmosphere("J").density(-1.0)
    with pytest.raises(ConfigError, match="not finite"):
        load_atmosphere("J").density(math.nan)


def test_bad_definition_reports_every_problem(config_copy: Path) -> None:
    (config_copy / "atmospheres" / "bad.toml").write_text(
        'kind = "two_layer"\nplanet = "mars"\n'
        "surface_pressure = 11\n"  # no unit
        "surface_temperature_r = 468\n"
        "stratosphere_temperatur_r = 234\n"  # misspelled
        "molecular_weight_kg_kmol = -4\n"  # out of range
        "tropopause_altitude_ft = inf\n"  # not finite
    )
    with pytest.raises(ConfigError) as err:
        load_atmosphere("bad")
    problems = err.value.problems
    text = "\n".join(problems)
    assert "'surface_pressure' has no unit" in text and "surface_pressure_mb" in text
    assert "unknown key 'stratosphere_temperatur_r'" in text
    assert "did you mean 'stratosphere_temperature_r'" in text
    assert "'molecular_weight_kg_kmol' = -4" in text and "allowed [1, 400] kg_kmol" in text
    assert "'tropopause_altitude_ft' = inf is not finite" in text
    assert len(problems) >= 4


def test_new_atmosphere_needs_no_code(config_copy: Path) -> None:
    (config_copy / "atmospheres" / "mars_warm.toml").write_text(
        'kind = "exponential"\nplanet = "mars"\n'
        "surface_density_slug_ft3 = 2.0e-5\nbeta_per_ft = 3.0e-5\n"
        "molecular_weight_kg_kmol = 44.0\ngamma = 1.3\n"
    )
    assert "mars_warm" in available_atmospheres()
    atm = load_atmosphere("mars_warm")
    assert atm.density(1000.0 * FT_M) == pytest.approx(
        2.0e-5 * SLUG_FT3_KG_M3 * math.exp(-0.03), rel=1e-13)


def test_bad_profile_csv(tmp_path: Path) -> None:
    p = tmp_path / "p.csv"
    p.write_text("altitude_km,density_kg_m3,pressure_pa,temperature_c\n0,1,1,1\n1,1,1,1\n")
    with pytest.raises(ConfigError, match="unknown unit 'c'"):
        read_profile_csv(p)
    p.write_text("altitude_km,density_kg_m3,pressure_pa,temperature_k\n0,1,1,1\n0,1,1,1\n")
    with pytest.raises(ConfigError, match="strictly increasing"):
        read_profile_csv(p)
    p.write_text("altitude_km,density_kg_m3,pressure_pa,temperature_k\n0,1,-1,1\n1,x,1,1\n")
    with pytest.raises(ConfigError) as err:
        read_profile_csv(p)
    assert len(err.value.problems) == 2
