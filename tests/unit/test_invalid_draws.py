"""Invalid draws in a summary: one count per kind of refusal, whatever the drawn values,
and the comparisons of the refusal kept."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from sim.campaign.results import INVALID_DRAWS_LISTED, invalid_draws, refusal_kind

values = st.floats(allow_nan=True, allow_infinity=True) | st.integers()


@given(values, values, st.sampled_from([">", ">=", "<", "<=", "!="]))
def test_runs_refused_for_one_reason_count_as_one_kind(a: float, b: float, op: str) -> None:
    def message(x: float) -> str:
        return f"entry_velocity = {x!r} m/s must be {op} 0 (channel 2 = {x!r})"

    assert refusal_kind(message(a)) == refusal_kind(message(b))
    kind = refusal_kind(message(a))
    assert f"must be {op} 0" in kind and kind.count("<drawn>") == 2


def test_the_summary_counts_every_invalid_draw_and_lists_the_first() -> None:
    n = INVALID_DRAWS_LISTED + 5
    runs = np.arange(100, 100 + 2 * n)
    errors = np.array([f"x = {-i}.5 must be > 0" if i % 2 else "" for i in range(2 * n)],
                      dtype=object)
    d = invalid_draws(runs, errors, errors != "")
    assert d["count"] == n and d["reasons"] == {"x = <drawn> must be > 0": n}
    assert [e["run"] for e in d["first"]] == list(range(101, 101 + 2 * INVALID_DRAWS_LISTED, 2))
    assert d["first"][0]["reason"] == "x = -1.5 must be > 0"
