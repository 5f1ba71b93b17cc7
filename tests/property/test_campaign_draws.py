"""Campaign draws: inside their distribution's support, pure functions of (seed, run)."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from sim.campaign.spec import Dispersion, _draw

finite = st.floats(-1e4, 1e4, allow_nan=False)


def dispersion(dist: str, **params: object) -> Dispersion:
    return Dispersion("x", "x", "x", False, dist, dict(params), 0x80000001)


@given(finite, st.floats(1e-3, 1e3), st.integers(0, 2**63 - 1), st.integers(0, 2**32 - 1))
def test_uniform_and_truncated_normal_stay_inside(lo: float, width: float, seed: int,
                                                  run: int) -> None:
    hi = lo + width
    u = _draw(dispersion("uniform", low=lo, high=hi), seed, run, 0)
    assert lo <= u <= hi
    t = _draw(dispersion("truncated_normal", mean=lo + 0.3 * width, std=width / 7, low=lo,
                         high=hi), seed, run, 1)
    assert lo <= t <= hi
    # the same (seed, run, channel) gives the same value; another channel or run draws
    # afresh (equal only by a 2^-52 chance per pair; the channels' independence over many
    # runs is checked in tests/unit/test_dispersion_parsing.py)
    d = dispersion("uniform", low=0.0, high=1.0)
    assert _draw(d, seed, run, 0) == _draw(d, seed, run, 0)
    fresh = {_draw(d, seed, run, 0), _draw(d, seed, run, 1), _draw(d, seed, run, 2),
             _draw(d, seed, run ^ 1, 0), _draw(d, seed ^ 1, run, 0)}
    assert len(fresh) == 5


@given(st.integers(0, 2**63 - 1), st.integers(0, 2**32 - 1))
def test_choice_draws_only_listed_values_with_positive_weight(seed: int, run: int) -> None:
    d = dispersion("choice", values=["G", "H", "I", "J"], weights=[0.5, 0.0, 0.25, 0.25])
    assert _draw(d, seed, run, 0) in {"G", "I", "J"}
