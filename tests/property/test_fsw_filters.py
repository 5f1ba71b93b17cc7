"""The trigger's filter against its definition (hypothesis): every kind at every window
length, over streams long enough to wrap the ring several times."""

from __future__ import annotations

import math
import statistics

import pytest
from fswkit import Driver, examples, small_params
from hypothesis import given, settings
from hypothesis import strategies as st

from flightsw.parameters import FILTER_MAX

# ties matter to a rank-counting median: mix a few repeated values into the stream
readings = st.one_of(st.sampled_from([0.0, 1.0, 2.0, 2.0]), st.floats(-100.0, 400.0))


def armed_only(**changes: object) -> Driver:
    """Armed, with an onset no sample reaches: the filter runs and nothing else moves."""
    return Driver(small_params(onset_threshold_mps2=1000.0, min_peak_mps2=2000.0,
                               arm_timeout_s=1.0e4, **changes))


@settings(max_examples=examples(200))
@given(st.sampled_from(["none", "boxcar", "median"]), st.integers(1, FILTER_MAX),
       st.lists(readings, min_size=1, max_size=40))
def test_a_window_filter_is_its_statistic_over_the_newest_samples(
        kind: str, length: int, xs: list[float]) -> None:
    d = armed_only(filter_kind=kind, filter_length=length)
    for n, x in enumerate(xs, start=1):
        d.feed([x])
        window = xs[max(0, n - length):n]
        if kind == "none":
            want = x
        elif kind == "boxcar":
            want = sum(reversed(window)) / len(window)  # newest first, as summed on board
        else:
            want = statistics.median(window)
        assert d.state.filter.filtered_mps2 == want, (n, window)


@settings(max_examples=examples(100))
@given(st.floats(0.01, 2.0), st.lists(readings, min_size=1, max_size=40))
def test_the_first_order_filter_is_its_difference_equation(tau: float,
                                                           xs: list[float]) -> None:
    d = armed_only(filter_kind="first_order", filter_time_constant_s=tau)
    # alpha = 1 - exp(-dt / tau), dt = 0.1 s, to rounding; then the board's own alpha
    assert d.params.filter_alpha == pytest.approx(1.0 - math.exp(-0.1 / tau), rel=1e-14)
    alpha = d.params.filter_alpha
    y = 0.0
    for n, x in enumerate(xs):
        d.feed([x])
        y = x if n == 0 else y + alpha * (x - y)
        assert d.state.filter.filtered_mps2 == y


def stream(n: int, seed: int) -> list[float]:
    """A fixed stream with repeats and distinct values (a small LCG; no hypothesis draw,
    so every window length below is certain to be exercised)."""
    out, x = [], seed
    for _ in range(n):
        x = (1103515245 * x + 12345) % 2**31
        out.append(float(x % 7) if x % 5 == 0 else (x % 100_000) / 250.0)
    return out


@pytest.mark.parametrize("kind", ["boxcar", "median"])
@pytest.mark.parametrize("length", range(1, FILTER_MAX + 1))
def test_every_window_length_keeps_exactly_its_newest_samples(kind: str, length: int) -> None:
    xs = stream(3 * 16 + 5, seed=length)  # wraps the ring several times
    d = armed_only(filter_kind=kind, filter_length=length)
    for n, x in enumerate(xs, start=1):
        d.feed([x])
        window = xs[max(0, n - length):n]
        want = (sum(reversed(window)) / len(window) if kind == "boxcar"
                else statistics.median(window))
        assert d.state.filter.filtered_mps2 == want, (n, window)


@pytest.mark.parametrize("ticks", range(1, 17))
def test_every_persistence_window_holds_exactly_its_newest_samples(ticks: int) -> None:
    # 16 Hz so that 1..16 ticks are 1/16..1 s; held peak = running max of window minima
    d = Driver(small_params(sample_rate_hz=16.0, peak_persistence_s=ticks / 16.0,
                            onset_time_s=1 / 16.0, backup_delay_s=1000.0, deploy_ratio=1e-3))
    assert d.params.peak_persistence_ticks == ticks
    d.feed([20.0])  # entry
    xs = [50.0 + v for v in stream(3 * 16 + 5, seed=ticks)]
    best = 0.0
    for n, x in enumerate(xs, start=1):
        d.feed([x])
        if n >= ticks:
            best = max(best, min(xs[n - ticks:n]))
        assert d.state.peak.held_peak_mps2 == best, (n, ticks)
