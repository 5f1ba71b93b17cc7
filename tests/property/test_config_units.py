"""The unit-suffixed config keys: any spelling of the same quantity gives the same
SI value, and out-of-range values are always rejected (fault scenario F13)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.config import Field, parse_table
from sim.units import UNIT_FAMILIES

ALT = Field("tropopause_altitude", "length", 0.0, 1e6, open_minimum=True)
RATIO = Field("deploy_ratio", "dimensionless", 0.0, 1.0, open_minimum=True, open_maximum=True)


@given(st.floats(1e-3, 1e6), st.sampled_from(sorted(UNIT_FAMILIES["length"])))
def test_every_unit_spelling_converts_to_the_same_si_value(x_m: float, suffix: str) -> None:
    factor = UNIT_FAMILIES["length"][suffix]
    problems: list[str] = []
    out = parse_table({f"tropopause_altitude_{suffix}": x_m / factor}, [ALT], "t", problems)
    assert problems == []
    assert out["tropopause_altitude"] == pytest.approx(x_m, rel=1e-14)


@given(st.one_of(st.floats(max_value=0.0), st.floats(min_value=1.0), st.just(math.nan)))
def test_out_of_range_ratio_always_rejected(r: float) -> None:
    problems: list[str] = []
    parse_table({"deploy_ratio": r}, [RATIO], "fsw", problems)
    assert len(problems) == 1 and "'deploy_ratio'" in problems[0]


def test_percentage_names_key_value_and_range() -> None:
    problems: list[str] = []
    parse_table({"deploy_ratio": 12}, [RATIO], "fsw", problems)
    assert problems == ["fsw: 'deploy_ratio' = 12 (dimensionless) is out of range; allowed (0, 1)"]
