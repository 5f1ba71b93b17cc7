"""Channel management, filtering, saturation and the expected-window check."""

from __future__ import annotations

import math

import pytest
from fswkit import OK3, Driver, small_params

from flightsw import ChannelHealth, EventId, Inputs, Mode


def frames(start: int, values: list[tuple[float, float, float]],
           valid=OK3, sat=(False, False, False)) -> list[Inputs]:
    return [Inputs(start + i, v, valid, sat) for i, v in enumerate(values)]


def test_mid_value_select_ignores_one_wild_channel_and_votes_it_out() -> None:
    d = Driver(small_params())  # disagreement for 3 ticks votes out
    d.feed_inputs(frames(0, [(20.0, 20.0, -20.0)] * 2))
    assert d.state.channels.in_service == (True, True, True)
    d.feed_inputs(frames(2, [(20.0, 20.0, -20.0)]))
    assert d.state.channels.in_service == (True, True, False)
    assert d.ticks_of(EventId.CHANNEL_VOTED_OUT) == [2]
    assert d.state.mode == Mode.ENTRY_DETECTED  # the mid-value was 20 throughout
    assert d.state.channels.health[2] == ChannelHealth.VOTED_OUT


def test_vote_out_is_latched_until_arming() -> None:
    d = Driver(small_params())
    d.feed_inputs(frames(0, [(0.0, 0.0, 500.0)] * 3))
    assert not d.state.channels.in_service[2]
    d.feed_inputs(frames(3, [(0.0, 0.0, 0.0)] * 5))  # agrees again: still out
    assert not d.state.channels.in_service[2]
    from flightsw import CommandId
    d.command(CommandId.DISARM, 8)
    d.command(CommandId.ARM, 8)
    assert d.state.channels.in_service == (True, True, True)


def test_stuck_channel_is_stale_while_others_move_and_recovers() -> None:
    d = Driver(small_params())  # stuck after 5 repeated ticks
    moving = [(float(i), float(i) + 0.5, 7.0) for i in range(8)]
    d.feed_inputs(frames(0, moving))
    assert d.state.channels.stale == (False, False, True)
    assert d.ticks_of(EventId.CHANNEL_STALE) == [5]
    d.feed_inputs(frames(8, [(8.0, 8.5, 8.2)]))
    assert d.state.channels.stale == (False, False, False)
    assert d.ticks_of(EventId.CHANNEL_RECOVERED) == [8]


def test_all_channels_repeating_is_not_stuck() -> None:
    d = Driver(small_params())
    for f in frames(0, [(0.0, 0.0, 0.0)] * 30):  # at no tick, the stuck time's included
        d.feed_inputs([f])
        assert d.state.channels.stale == (False, False, False), f.tick
    assert not d.ticks_of(EventId.CHANNEL_STALE)


def test_median_filter_removes_a_short_spike() -> None:
    d = Driver(small_params(filter_kind="median", filter_length=5))
    d.feed([0.0, 0.0, 0.0, 500.0, 500.0, 0.0, 0.0, 0.0])
    assert d.state.mode == Mode.ARMED and d.state.filter.filtered_mps2 == 0.0


@pytest.mark.parametrize("kind,length", [("boxcar", 4), ("median", 3), ("first_order", 1)])
def test_filters_track_a_constant(kind: str, length: int) -> None:
    d = Driver(small_params(filter_kind=kind, filter_length=length, filter_time_constant_s=0.2))
    d.feed([5.0] * 40)
    assert d.state.filter.filtered_mps2 == pytest.approx(5.0, rel=1e-9)


def test_saturated_samples_never_become_a_trusted_peak() -> None:
    d = Driver(small_params(peak_persistence_s=0.3))
    d.feed([20.0, 20.0, 20.0, 60.0, 60.0, 60.0])  # entry, then 60 held for the 3-tick window
    d.feed([80.0] * 5, saturated=(True, True, True))  # full scale at 80
    assert d.state.peak.held_peak_mps2 == 60.0  # the trusted peak is from valid samples only
    assert d.state.peak.sat_floor_mps2 == 80.0  # saturation is a lower bound of the true peak
    assert d.ticks_of(EventId.SATURATION_START) and d.ticks_of(EventId.PEAK_FROM_SATURATION)


def test_no_deploy_while_saturated() -> None:
    d = Driver(small_params())
    d.feed([20.0, 20.0, 20.0, 100.0, 100.0, 80.0, 80.0])
    assert d.state.mode == Mode.PEAK_PASSED
    d.feed([1.0] * 10, saturated=(False, False, True))
    assert d.state.mode == Mode.PEAK_PASSED
    d.feed([1.0, 1.0])
    assert d.state.mode == Mode.DEPLOY_COMMANDED


def test_invalid_samples_are_counted_not_raised() -> None:
    d = Driver(small_params())
    d.feed_inputs(frames(0, [(math.nan, math.inf, 1e9)] * 4))
    d.feed_inputs(frames(4, [(1.0, 1.0, 1.0)] * 4, valid=(False, False, False)))
    assert d.state.quality.invalid_samples == 8
    assert d.ticks_of(EventId.DATA_INVALID) == [0]


def test_out_of_order_frame_is_ignored() -> None:
    d = Driver(small_params())
    d.feed([1.0, 2.0])
    before = d.state
    d.feed_inputs([Inputs(1, (50.0,) * 3, OK3, (False,) * 3)])
    assert d.state.frames_rejected == 1 and d.state._replace(frames_rejected=0) == before


def test_velocity_window_reports_a_common_scale_error() -> None:
    # a peak whose sensed velocity loss exceeds the plausible maximum
    # held at tick 3, after 200 m/s^2 x 0.1 s = 20 m/s of sensed loss; plausible at most 5
    d = Driver(small_params(expected_entry_velocity_mps=10.0,
                            peak_velocity_loss_max_fraction=0.5))
    d.feed([20.0] * 3 + [200.0] * 4 + [100.0] * 3)
    assert d.state.mode == Mode.PEAK_PASSED
    assert d.ticks_of(EventId.PEAK_OUTSIDE_VELOCITY_WINDOW)
    ok = Driver(small_params(expected_entry_velocity_mps=1000.0))
    ok.feed([20.0] * 3 + [200.0] * 4 + [100.0] * 3)
    assert not ok.ticks_of(EventId.PEAK_OUTSIDE_VELOCITY_WINDOW)


def test_sign_fault_on_sustained_negative_deceleration() -> None:
    d = Driver(small_params())
    d.feed([-20.0] * 2)
    assert not d.ticks_of(EventId.SIGN_FAULT)
    d.feed([-20.0])
    assert d.ticks_of(EventId.SIGN_FAULT) == [2] and d.state.mode == Mode.ARMED


def test_velocity_loss_integrates_each_sample_over_its_own_ticks() -> None:
    d = Driver(small_params())  # 10 Hz: each sample covers 0.1 s
    d.feed([20.0, 20.0, 20.0])  # entry detected at tick 2
    d.feed([60.0, 60.0])
    assert d.state.peak.velocity_loss_mps == pytest.approx(2 * 60.0 * 0.1)
    d.feed([80.0] * 10, saturated=(True, True, True))  # lower bound 80 per saturated tick
    assert d.state.peak.velocity_loss_mps == pytest.approx(12.0 + 10 * 80.0 * 0.1)
    d.feed_inputs(frames(d.tick + 3, [(50.0, 50.0, 50.0)]))  # two frames missing
    assert d.state.peak.velocity_loss_mps == pytest.approx(92.0 + 3 * 50.0 * 0.1)
