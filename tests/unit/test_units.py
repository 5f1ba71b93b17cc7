"""Unit conversions are the exact definitions (docs/reference.md section 1)."""

from __future__ import annotations

import pytest

from sim import units


def test_exact_factors() -> None:
    assert units.FT_M == 0.3048
    assert units.LBF_N == pytest.approx(4.4482216152605, rel=1e-15)
    assert units.SLUG_KG == pytest.approx(14.5939029372, rel=1e-11)
    assert units.RANKINE_K == 5.0 / 9.0
    assert units.MB_PA == 100.0
    assert units.G0_MPS2 == 9.80665


def test_derived_factors_match_printed_values() -> None:
    # 1 mb = 2.08854 lbf/ft^2 (printed to 6 figures)
    assert units.MB_PA / units.LBF_FT2_PA == pytest.approx(2.08854, rel=5e-6)
    # g0 = 32.174 ft/s^2
    assert units.G0_FPS2 == pytest.approx(32.17404856, rel=1e-9)


def test_round_trips() -> None:
    for x in (0.0, 1.0, 1.089e6, -3.5):
        assert units.m_to_ft(units.ft_to_m(x)) == pytest.approx(x, rel=1e-15, abs=0)
        assert units.kelvin_to_rankine(units.rankine_to_kelvin(x)) == pytest.approx(x, rel=1e-15)
        assert units.kg_m3_to_slug_ft3(units.slug_ft3_to_kg_m3(x)) == pytest.approx(x, rel=1e-15)
    assert units.mb_to_pa(11.0) == 1100.0
