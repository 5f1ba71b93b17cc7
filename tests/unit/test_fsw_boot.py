"""The boot state and frame: nothing latched, no times, no counts, channels in service
by n_channels; and what a rejected frame reports (10 Hz, fswkit.SMALL)."""

from __future__ import annotations

import pytest
from fswkit import Driver, small_params

from flightsw import (
    ChannelHealth,
    CommandId,
    DeployReason,
    EventId,
    Inputs,
    Mode,
    event_ids,
    initial_state,
    telemetry,
)


@pytest.mark.parametrize("n", [1, 2, 3])
def test_the_boot_state_is_safe_and_empty(n: int) -> None:
    s = initial_state(small_params(n_channels=n))
    assert (s.mode, s.tick, s.inhibited, s.deploy_reason) == (Mode.SAFE, -1, False,
                                                              DeployReason.NONE)
    assert (s.deploy_tick, s.arm_tick, s.entry_tick, s.faults, s.frames_rejected) == (
        -1, -1, -1, 0, 0)
    ch = s.channels
    assert ch.in_service == tuple(i < n for i in range(3))
    assert ch.health == tuple(ChannelHealth.OK if i < n else ChannelHealth.UNUSED
                              for i in range(3))
    assert (ch.last_mps2, ch.same_ticks, ch.disagree_ticks, ch.stale, ch.invalid_count,
            ch.pair_disagree_ticks) == ((0.0,) * 3, (0,) * 3, (0,) * 3, (False,) * 3,
                                        (0,) * 3, 0)
    q = s.quality
    assert (q.raw_mps2, q.sample_ok, q.saturated, q.last_ok_tick, q.last_data_tick,
            q.invalid_samples, q.saturated_samples) == (0.0, False, False, -1, -1, 0, 0)
    f = s.filter
    assert (f.filtered_mps2, f.buf, f.pos, f.count) == (0.0, (0.0,) * 16, 0, 0)
    p = s.peak
    assert (p.buf, p.pos, p.count, p.held_peak_mps2, p.peak_tick, p.sat_floor_mps2,
            p.sat_run, p.sat_run_min_mps2, p.entry_level_mps2, p.rise_seen,
            p.excursion_count, p.velocity_loss_mps, p.peak_velocity_loss_mps,
            p.spikes_rejected) == ((0.0,) * 16, 0, 0, 0.0, -1, 0.0, 0, 0.0, 0.0, False, 0,
                                   0.0, 0.0, 0)
    lg = s.logic
    assert (lg.onset_count, lg.sign_count, lg.fall_count, lg.vote_bits) == (0, 0, 0, 0)


def test_the_first_sample_after_boot_is_no_data_event() -> None:
    d = Driver(small_params())
    d.feed([0.0])
    assert not d.ticks_of(EventId.DATA_RESUMED) and not d.ticks_of(EventId.DATA_INVALID)


def test_data_arriving_on_the_second_tick_has_resumed() -> None:
    d = Driver(small_params())
    d.feed([float("nan")])  # tick 0: nothing (reported as invalid data)
    assert d.ticks_of(EventId.DATA_INVALID) == [0]
    d.feed([1.0])  # tick 1
    assert d.ticks_of(EventId.DATA_RESUMED) == [1]


@pytest.mark.parametrize("deployed", [False, True])
def test_a_frame_out_of_order_reports_the_current_outputs(deployed: bool) -> None:
    d = Driver(small_params())
    d.feed([1.0, 1.0])
    if deployed:
        d.command(CommandId.FORCE_DEPLOY)
    before = d.state
    d.feed_inputs([Inputs(1, (5.0, 5.0, 5.0), (True,) * 3, (False,) * 3)])
    out = d.out
    assert event_ids(out.events) == [EventId.FRAME_OUT_OF_ORDER]
    assert out.deploy is deployed and out.mode == before.mode
    assert out.deploy_reason == (DeployReason.FORCED if deployed else DeployReason.NONE)
    assert d.state.frames_rejected == 1 and d.state.tick == before.tick


def test_channels_are_frozen_once_deployed() -> None:
    d = Driver(small_params())
    d.feed([1.0, 2.0])
    d.command(CommandId.FORCE_DEPLOY)
    for k in range(5):  # channel 2 far off for longer than the disagreement time
        d.tick += 1
        d.feed_inputs([Inputs(d.tick, (3.0 + k, 3.0 + k, 90.0), (True,) * 3, (False,) * 3)])
    assert d.state.channels.in_service == (True, True, True)
    assert d.state.channels.disagree_ticks == (0, 0, 0)


def test_the_fall_count_restarts_at_peak_passed() -> None:
    d = Driver(small_params())
    d.feed([20.0, 20.0, 20.0, 60.0, 100.0, 100.0, 80.0, 80.0])
    assert d.state.mode == Mode.PEAK_PASSED
    assert telemetry(d.state, d.params).fall_count == 0


def test_the_sign_fault_needs_more_than_the_onset_below_zero() -> None:
    d = Driver(small_params())
    d.feed([-10.0] * 5)  # exactly minus the onset: not past it
    assert not d.ticks_of(EventId.SIGN_FAULT)
    d.feed([-10.01] * 3)
    assert d.ticks_of(EventId.SIGN_FAULT) == [d.tick]
