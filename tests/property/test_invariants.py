"""Property tests (hypothesis) of the closed forms and the atmospheres."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from sim.physics import allen_eggers as ae
from sim.physics.atmosphere import available_atmospheres, load_atmosphere

ATMOSPHERES = {n: load_atmosphere(n) for n in available_atmospheres()}
ratios = st.floats(min_value=1e-6, max_value=1.0 - 1e-9, allow_nan=False)


@given(ratios)
def test_eq7_roots_satisfy_eq7_and_straddle_the_peak(r: float) -> None:
    roots = ae.velocity_ratios(r)
    assert 0.0 < roots.post_peak < math.exp(-0.5) < roots.pre_peak <= 1.0
    assert ae.deceleration_ratio(roots.post_peak) == _close(r)
    assert ae.deceleration_ratio(roots.pre_peak) == _close(r)


@given(st.floats(min_value=-3.0, max_value=6.0, allow_nan=False))
def test_eqs_5_and_6_are_eq7(beta_dy: float) -> None:
    u = ae.velocity_ratio_from_peak_offset(beta_dy)
    a = ae.deceleration_ratio_from_peak_offset(beta_dy)
    assert ae.deceleration_ratio(u) == _close(a)


@settings(max_examples=300)
@given(st.sampled_from(sorted(ATMOSPHERES)), st.floats(0.0, 1.0), st.floats(1.0, 2000.0))
def test_density_and_pressure_fall_with_altitude(name: str, frac: float, dh: float) -> None:
    atm = ATMOSPHERES[name]
    top = min(atm.max_altitude_m, 4e5)
    h = atm.min_altitude_m + frac * (top - atm.min_altitude_m - dh)
    lo, hi = atm.state(h), atm.state(h + dh)
    assert hi[0] < lo[0] and hi[1] < lo[1]
    assert all(x > 0 and math.isfinite(x) for x in lo)


def _close(x: float):
    import pytest

    return pytest.approx(x, rel=1e-9, abs=1e-15)
