"""Lighthill's ideal dissociating gas: Eq 3 in logarithms, and Eqs 8-9 against the first law."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.config import ConfigError
from sim.gas.lighthill import LighthillGas, PerfectGas, load_gas, log_alpha

OXYGEN = load_gas("oxygen")
states = st.tuples(st.floats(-20.0, 2.0), st.floats(0.01, 0.5))  # (ln rho, T), reduced


def test_gas_constants_come_from_configs() -> None:
    assert OXYGEN.dissociation_temperature_k == 59000.0
    assert OXYGEN.characteristic_density_kg_m3 == pytest.approx(150_000.0)
    assert OXYGEN.gas_constant_j_kgk == pytest.approx(8314.46 / 31.998)
    n2 = load_gas("nitrogen")
    assert (n2.dissociation_temperature_k, n2.characteristic_density_kg_m3) == (113000.0,
                                                                                130_000.0)
    with pytest.raises(ConfigError, match="unknown gas 'argon'"):
        load_gas("argon")



# Ground-state bond energies D0 (Huber & Herzberg, Constants of Diatomic Molecules, 1979):
# O2 5.1156 eV, N2 9.759 eV. Lighthill rounds theta_d to 59,000 K and 113,000 K over his
# fitted range, 0.6% and 0.2% below D0 / k: hence 1%.
@pytest.mark.parametrize(("name", "bond_ev"), [("oxygen", 5.1156), ("nitrogen", 9.759)])
def test_the_enthalpy_carries_the_molecules_bond_energy(name: str, bond_ev: float) -> None:
    gas = load_gas(name)
    t = 0.07  # one temperature (4,130 K for oxygen), two densities: two alphas
    states = [(math.log(r), t) for r in (1e-7, 1e-5)]
    (a1, h1), (a2, h2) = ((gas.alpha(*s), gas.enthalpy(*s)) for s in states)
    assert 0.05 < a2 < a1 < 0.95  # well apart, so the difference is well conditioned
    unit = gas.gas_constant_j_kgk * gas.temperature_unit_k  # J/kg per reduced enthalpy
    # Eq 2: dh/dalpha at fixed T = R T (translation of the extra particles) + D
    per_kg = (h1 - h2) / (a1 - a2) * unit - gas.gas_constant_j_kgk * t * gas.temperature_unit_k
    ev = per_kg * gas.molar_mass_kg_kmol / 1000.0 / 6.02214076e23 / 1.602176634e-19
    assert ev == pytest.approx(bond_ev, rel=0.01)

@given(states)
def test_property_alpha_satisfies_eq3_in_logarithms(s: tuple[float, float]) -> None:
    sigma, t = s
    la = log_alpha(sigma, t)
    a = math.exp(la)
    assert 0.0 < a < 1.0
    # ln(rho alpha^2 / (1 - alpha)) = -1/T; near alpha = 1, 1 - alpha from a double carries
    # about 1e-16 / (1 - alpha) relative error, hence the tolerance
    tol = 1e-12 + 1e-15 / max(1.0 - a, 1e-16)
    assert sigma + 2.0 * la - math.log1p(-a) == pytest.approx(-1.0 / t, rel=tol, abs=tol)


def test_cold_free_stream_alpha_does_not_underflow() -> None:
    t = 226.985 / OXYGEN.temperature_unit_k
    sigma = math.log(0.0171 / OXYGEN.density_unit_kg_m3)
    la = log_alpha(sigma, t)
    assert -60.0 < la / math.log(10.0) < -50.0  # alpha about 1e-53 (docs/reference.md section 7)
    assert la == pytest.approx(0.5 * (-1.0 / t - sigma), rel=1e-12)  # alpha = sqrt(K)
    # a state cold enough that exp(-1/T) underflows still gives a finite ln alpha
    assert math.isfinite(log_alpha(0.0, 1e-3)) and log_alpha(0.0, 1e-3) < -499.0


def _step(gas: LighthillGas, sigma: float, t: float, d: float) -> tuple[float, float]:
    """Eq 8 integrated over d in ln rho by RK4 (the isentrope)."""
    def f(s: float, lt: float) -> float:
        return gas.dlogt_dsigma(s, math.exp(lt))

    lt = math.log(t)
    k1 = f(sigma, lt)
    k2 = f(sigma + d / 2, lt + d / 2 * k1)
    k3 = f(sigma + d / 2, lt + d / 2 * k2)
    k4 = f(sigma + d, lt + d * k3)
    return sigma + d, math.exp(lt + d / 6 * (k1 + 2 * k2 + 2 * k3 + k4))


@given(states)
def test_property_eq8_is_isentropic_and_eq9_is_its_sound_speed(s: tuple[float, float]) -> None:
    sigma, t = s
    h = 1e-4
    sp, tp = _step(OXYGEN, sigma, t, h)
    sm, tm = _step(OXYGEN, sigma, t, -h)
    rho = math.exp(sigma)
    # first law along the path: di = dp / rho (central differences, O(h^2))
    di = OXYGEN.enthalpy(sp, tp) - OXYGEN.enthalpy(sm, tm)
    dp = OXYGEN.pressure(sp, tp) - OXYGEN.pressure(sm, tm)
    assert di == pytest.approx(dp / rho, rel=1e-6, abs=1e-12)
    # Eq 9: c^2 = dp/drho along it
    c2 = dp / (math.exp(sp) - math.exp(sm))
    assert OXYGEN.sound_speed_sq(sigma, t) == pytest.approx(c2, rel=1e-6)


@given(states)
def test_property_frozen_sound_speed_holds_alpha(s: tuple[float, float]) -> None:
    sigma, t = s
    a = OXYGEN.alpha(sigma, t)
    # with alpha held: p = rho T (1 + a), i = (4 + a) T + a, di = dp/rho -> dT/T = (1+a)/3 drho/rho
    h = 1e-5
    k = (1.0 + a) / 3.0

    def p(ds: float) -> float:
        return math.exp(sigma + ds) * t * math.exp(k * ds) * (1.0 + a)

    c2 = (p(h) - p(-h)) / (math.exp(sigma + h) - math.exp(sigma - h))
    assert OXYGEN.frozen_sound_speed_sq(sigma, t) == pytest.approx(c2, rel=1e-8)
    # equilibrium sound is never faster than frozen sound
    assert OXYGEN.sound_speed_sq(sigma, t) <= OXYGEN.frozen_sound_speed_sq(sigma, t) * (1 + 1e-12)


@given(states)
def test_property_inverse_temperature_functions(s: tuple[float, float]) -> None:
    sigma, t = s
    assert OXYGEN.temperature_from_pressure(sigma, OXYGEN.pressure(sigma, t)) == pytest.approx(
        t, rel=1e-11)
    assert OXYGEN.temperature_from_enthalpy(sigma, OXYGEN.enthalpy(sigma, t)) == pytest.approx(
        t, rel=1e-11)


def test_undissociated_gas_has_gamma_four_thirds() -> None:
    sigma, t = math.log(1e-7), 0.004
    assert OXYGEN.alpha(sigma, t) < 1e-50
    assert OXYGEN.sound_speed_sq(sigma, t) / (OXYGEN.pressure(sigma, t) / math.exp(sigma)) == (
        pytest.approx(4.0 / 3.0, rel=1e-12))


def test_perfect_gas_interface_and_gamma_range() -> None:
    g = PerfectGas("air", 1.4, 287.05)
    assert g.sound_speed_sq(0.0, 2.0) == pytest.approx(2.8)
    assert g.enthalpy(0.0, 2.0) == pytest.approx(7.0)
    for bad in (1.0, 1.8):
        with pytest.raises(ValueError, match="gamma"):
            PerfectGas("x", bad, 287.05)
