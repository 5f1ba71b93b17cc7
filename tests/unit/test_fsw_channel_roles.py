"""Channel management with each channel in each role: the checks, selection, health and
counters belong to the channel that earned them (10 Hz ticks, fswkit.SMALL: a 5-tick
stuck time, a 3-tick disagreement time, tolerance max(5 m/s^2, 10%), range +-3000)."""

from __future__ import annotations

import math

import pytest
from fswkit import Driver, small_params

from flightsw import ChannelHealth, EventId, Fault, Inputs, event_ids, telemetry

CHANNELS = [0, 1, 2]


def put(values: tuple[float, float, float], k: int, x: float) -> tuple[float, float, float]:
    v = list(values)
    v[k] = x
    return (v[0], v[1], v[2])


def flags(k: int, on: bool = True) -> tuple[bool, bool, bool]:
    return put((not on, not on, not on), k, on)  # type: ignore[arg-type,return-value]


def feed(d: Driver, acc, valid=(True, True, True), sat=(False, False, False)) -> None:
    d.tick += 1
    d.feed_inputs([Inputs(d.tick, acc, valid, sat)])


def others(k: int) -> list[int]:
    return [j for j in CHANNELS if j != k]


@pytest.mark.parametrize("k", CHANNELS)
@pytest.mark.parametrize("how", ["flag", "nan", "inf", "above", "below"])
def test_an_unusable_channel_is_counted_its_own_and_left_out(k: int, how: str) -> None:
    d = Driver(small_params())
    acc = put((10.0, 30.0, 50.0), k, {"flag": 40.0, "nan": math.nan, "inf": math.inf,
                                      "above": math.nextafter(3000.0, 4000.0),
                                      "below": math.nextafter(-3000.0, -4000.0)}[how])
    valid = flags(k, False) if how == "flag" else (True, True, True)
    feed(d, acc, valid)
    feed(d, acc, valid)
    rest = [acc[j] for j in others(k)]
    assert d.state.quality.raw_mps2 == 0.5 * (rest[0] + rest[1])  # the mean of the two
    assert d.state.channels.invalid_count == put((0, 0, 0), k, 2)
    assert telemetry(d.state, d.params).channel_health == put(
        (ChannelHealth.OK,) * 3, k, ChannelHealth.INVALID)


@pytest.mark.parametrize("k", CHANNELS)
@pytest.mark.parametrize("edge", [3000.0, -3000.0])
def test_the_range_ends_are_usable(k: int, edge: float) -> None:
    d = Driver(small_params())
    feed(d, put((10.0, 30.0, 50.0), k, edge))
    assert d.state.channels.invalid_count == (0, 0, 0)
    rest = sorted([10.0, 30.0, 50.0][j] for j in others(k))
    assert d.state.quality.raw_mps2 == (rest[1] if edge > 0 else rest[0])  # mid-value


@pytest.mark.parametrize("k", CHANNELS)
def test_only_one_usable_channel_is_read_alone(k: int) -> None:
    d = Driver(small_params())
    feed(d, (10.0, 30.0, 50.0), valid=flags(k))
    assert d.state.quality.raw_mps2 == (10.0, 30.0, 50.0)[k]
    assert d.state.channels.invalid_count == put((1, 1, 1), k, 0)


@pytest.mark.parametrize("k", CHANNELS)
def test_a_saturated_channel_stops_the_sample_and_is_counted(k: int) -> None:
    d = Driver(small_params())
    feed(d, (10.0, 10.0, 10.0))
    feed(d, (12.0, 12.0, 12.0), sat=flags(k))
    feed(d, (14.0, 14.0, 14.0), sat=flags(k))
    q = d.state.quality
    assert (q.saturated, q.sample_ok, q.saturated_samples, q.raw_mps2) == (True, False, 2, 10.0)
    assert telemetry(d.state, d.params).channel_health == put(
        (ChannelHealth.OK,) * 3, k, ChannelHealth.SATURATED)
    assert d.ticks_of(EventId.SATURATION_START) == [d.tick - 1]


@pytest.mark.parametrize("k", [0, 1])
def test_a_channel_repeating_while_the_other_moves_is_stale_then_recovers(k: int) -> None:
    d = Driver(small_params(n_channels=2))  # channel 2 unused: one other channel moves
    d.feed([0.0])  # a sign fault kept through (faults accumulate)
    d.state = d.state._replace(faults=1 << Fault.SIGN)
    for i in range(5):  # the same value repeated 5 times: the 5th repeat is stale
        feed(d, put((10.0 + i, 10.0 + i, 0.0), k, 7.0))
        assert d.state.channels.stale == (False, False, False), i
    feed(d, put((20.0, 20.0, 0.0), k, 7.0))
    assert d.state.channels.stale == put((False, False, False), k, True)
    assert d.ticks_of(EventId.CHANNEL_STALE) == [d.tick]
    assert d.state.faults == (1 << Fault.SIGN) | (1 << Fault.STALE)
    assert telemetry(d.state, d.params).channel_health[k] == ChannelHealth.STALE
    assert d.state.quality.raw_mps2 == 20.0  # the moving channel alone
    feed(d, put((21.0, 21.0, 0.0), k, 8.0))
    assert d.ticks_of(EventId.CHANNEL_RECOVERED) == [d.tick]
    assert telemetry(d.state, d.params).channel_health[k] == ChannelHealth.OK


def level(i: int) -> float:
    """A moving level (nothing repeats, so nothing goes stale); the 10% part of the
    tolerance stays below the 5 m/s^2 absolute part, so the tolerance is exactly 5."""
    return 20.0 + 0.5 * i


@pytest.mark.parametrize("k", CHANNELS)
def test_a_channel_beyond_tolerance_for_the_disagreement_time_is_voted_out(k: int) -> None:
    d = Driver(small_params())
    for i in range(5):  # exactly at the tolerance never counts
        x = level(i)
        feed(d, put((x, x, x), k, x + 5.0))
    assert d.state.channels.disagree_ticks == (0, 0, 0)
    d.state = d.state._replace(faults=1 << Fault.SIGN)
    for i in range(5, 8):
        x = level(i)
        feed(d, put((x, x, x), k, x + 5.25))
        assert d.state.channels.in_service[k] is (i < 7), i
    assert d.state.channels.in_service == put((True, True, True), k, False)
    assert d.ticks_of(EventId.CHANNEL_VOTED_OUT) == [d.tick]
    assert d.state.faults == (1 << Fault.SIGN) | (1 << Fault.VOTED_OUT)
    assert telemetry(d.state, d.params).channel_health[k] == ChannelHealth.VOTED_OUT
    x = level(8)
    feed(d, put((x, x + 2.0, x), k, x + 50.0))
    # the two left are averaged; the voted-out channel reads nothing
    assert d.state.quality.raw_mps2 == 0.5 * sum(put((x, x + 2.0, x), k, 0.0))


@pytest.mark.parametrize("k", CHANNELS)
def test_the_two_left_disagreeing_is_a_pair_fault_once(k: int) -> None:
    d = Driver(small_params())
    valid = flags(k, False)  # channel k invalid: the other two are a pair
    a, b = others(k)
    for i in range(4):  # exactly at the tolerance: no fault
        feed(d, put(put((0.0, 0.0, 0.0), a, level(i)), b, level(i) + 5.0), valid)
    assert not d.ticks_of(EventId.CHANNEL_PAIR_DISAGREE)
    d.state = d.state._replace(faults=1 << Fault.SIGN)
    for i in range(4, 9):
        feed(d, put(put((0.0, 0.0, 0.0), a, level(i)), b, level(i) + 6.0), valid)
    assert d.ticks_of(EventId.CHANNEL_PAIR_DISAGREE) == [d.tick - 2]  # at 3 ticks, once
    assert d.state.faults & (1 << Fault.SIGN) and d.state.faults & (1 << Fault.PAIR_DISAGREE)
    assert d.state.quality.raw_mps2 == level(8) + 3.0  # a pair is still averaged


def test_three_usable_channels_restart_the_pair_count() -> None:
    d = Driver(small_params())

    def pair_tick(i: int) -> None:  # channel 2 invalid; 0 and 1 disagree by 6
        feed(d, (level(i), level(i) + 6.0, 0.0), (True, True, False))

    pair_tick(0)
    pair_tick(1)
    x = level(2)
    feed(d, (x, x, x))  # all three agree: the pair count starts again
    pair_tick(3)
    pair_tick(4)
    assert not d.ticks_of(EventId.CHANNEL_PAIR_DISAGREE)
    pair_tick(5)
    assert d.ticks_of(EventId.CHANNEL_PAIR_DISAGREE) == [d.tick]


@pytest.mark.parametrize("n", [1, 2, 3])
def test_only_channels_in_use_have_health_and_invalid_counts(n: int) -> None:
    d = Driver(small_params(n_channels=n))
    feed(d, (10.0, 20.0, 30.0))
    health = telemetry(d.state, d.params).channel_health
    assert health == tuple(ChannelHealth.OK if i < n else ChannelHealth.UNUSED
                           for i in CHANNELS)
    feed(d, (math.nan,) * 3)
    assert d.state.channels.invalid_count == tuple(int(i < n) for i in CHANNELS)


def test_two_stuck_channels_beside_one_moving_are_both_stale() -> None:
    d = Driver(small_params())
    for i in range(6):  # all within tolerance of each other: nobody is voted out
        feed(d, (7.5 + 0.1 * i, 7.0, 8.0))
    assert d.state.channels.stale == (False, True, True)
    assert telemetry(d.state, d.params).channel_health == (
        ChannelHealth.OK, ChannelHealth.STALE, ChannelHealth.STALE)
    assert d.state.quality.raw_mps2 == 7.5 + 0.1 * 5


def test_an_invalid_sample_neither_breaks_nor_extends_a_repeat() -> None:
    d = Driver(small_params())
    for i, x in enumerate([7.0, 7.0, 7.0, math.nan, 7.0, 7.0]):
        feed(d, (6.0 + 0.1 * i, 8.0 + 0.1 * i, x), (True, True, not math.isnan(x)))
    assert d.state.channels.same_ticks[2] == 4 and not d.state.channels.stale[2]
    feed(d, (6.6, 8.6, 7.0))
    assert d.state.channels.stale[2]  # the fifth repeat, the gap not counted


@pytest.mark.parametrize("k", CHANNELS)
def test_a_channel_going_stale_is_reported_once(k: int) -> None:
    d = Driver(small_params())
    for i in range(10):  # stale from the sixth sample on, reported on that one only
        x = 7.5 + 0.1 * i
        feed(d, put((x, x + 0.2, x + 0.4), k, 7.0))
    assert d.ticks_of(EventId.CHANNEL_STALE) == [5]
    assert d.state.channels.stale == put((False, False, False), k, True)


def test_one_channel_recovering_as_another_goes_stale_reports_both() -> None:
    d = Driver(small_params())
    for i in range(10):  # channel 1 stuck from the start (stale at tick 5); channel 2
        # stuck from tick 5 (its fifth repeat at tick 10)
        feed(d, (7.5 + 0.1 * i, 7.0, 8.0 + 0.1 * min(i, 5)))
    assert d.state.channels.stale == (False, True, False)
    feed(d, (8.5, 7.3, 8.5))  # tick 10: channel 1 moves again as channel 2 goes stale
    assert d.state.channels.stale == (False, False, True)
    assert set(event_ids(d.out.events)) >= {EventId.CHANNEL_RECOVERED, EventId.CHANNEL_STALE}
