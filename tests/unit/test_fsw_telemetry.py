"""The telemetry frame through a flight: each field as the ground reads it (10 Hz ticks,
fswkit.SMALL)."""

from __future__ import annotations

import pytest
from fswkit import OK3, Driver, small_params

from flightsw import DeployReason, Inputs, Mode, telemetry


def frame(d: Driver):
    return telemetry(d.state, d.params)


def test_before_entry_the_entry_fields_read_minus_one() -> None:
    d = Driver(small_params())
    d.feed([0.0])
    f = frame(d)
    assert (f.mode, f.deploy, f.ticks_since_entry, f.peak_ticks_after_entry) == (
        Mode.ARMED, False, -1, -1)
    assert (f.peak_mps2, f.ratio, f.channels_in_service, f.vote_count) == (0.0, 0.0, 3, 0)


def test_an_entry_at_tick_zero_is_zero_ticks_ago() -> None:
    d = Driver(small_params(onset_time_s=0.1))  # one sample over the onset is entry
    d.feed([20.0])
    f = frame(d)
    assert d.state.entry_tick == 0 and f.mode == Mode.ENTRY_DETECTED
    assert (f.ticks_since_entry, f.peak_ticks_after_entry) == (0, 0)
    d.feed([20.0, 20.0])
    assert (frame(d).ticks_since_entry, frame(d).peak_ticks_after_entry) == (2, 1)


def test_the_peak_ratio_threshold_and_votes_through_a_deploy() -> None:
    d = Driver(small_params(deploy_vote_m=2, deploy_vote_n=3))
    d.feed([20.0, 20.0, 20.0, 60.0, 100.0, 100.0, 80.0, 80.0])  # entry at 2, peak at 4
    f = frame(d)
    assert f.mode == Mode.PEAK_PASSED and f.peak_mps2 == 100.0 and f.peak_tick == 4
    assert (f.ticks_since_entry, f.peak_ticks_after_entry) == (5, 2)
    assert f.ratio == 0.8 and f.threshold_mps2 == 50.0 and f.filtered_mps2 == 80.0
    assert f.raw_mps2 == 80.0 and f.vote_count == 0
    d.feed([40.0])
    assert frame(d).vote_count == 1 and frame(d).ratio == 0.4
    d.feed([40.0])
    f = frame(d)
    assert f.deploy and f.mode == Mode.DEPLOY_COMMANDED
    assert f.deploy_reason == DeployReason.RATIO and f.vote_count == 2


def test_a_held_peak_below_one_still_gives_a_ratio() -> None:
    d = Driver(small_params())
    d.feed([20.0, 20.0, 20.0, 0.5, 0.25])
    assert d.state.peak.held_peak_mps2 == 0.5
    assert frame(d).ratio == 0.5


@pytest.mark.parametrize("wild", [0, 1, 2])
def test_a_voted_out_channel_leaves_two_in_service(wild: int) -> None:
    d = Driver(small_params())
    for k in range(5):
        acc = [10.0, 10.0, 10.0]
        acc[wild] = 90.0
        d.feed_inputs([Inputs(k, tuple(acc), OK3, (False,) * 3)])
    assert not d.state.channels.in_service[wild]
    assert frame(d).channels_in_service == 2


def test_fault_names_read_a_mask_in_flag_order() -> None:
    from flightsw import Fault, fault_names

    assert fault_names(0) == []
    assert fault_names((1 << Fault.SPIKE) | (1 << Fault.SIGN)) == ["SIGN", "SPIKE"]
    assert fault_names(sum(1 << f for f in Fault)) == [f.name for f in Fault]


def test_the_readout_and_the_summary_are_the_frames_own_values_through_a_flight() -> None:
    """What a host reports of the trigger (each tick's readout; the end-of-flight
    summary) is its telemetry frame's, field by field, in every mode and through a
    saturation, an invalid stretch and a rejected frame."""
    from flightsw import Readout, Summary, readout, step, summary

    d = Driver(small_params(backup_delay_s=30.0))
    seen_modes = set()
    pulse = [5.0 * i for i in range(40)] + [200.0 - 4.0 * i for i in range(48)]
    for i, x in enumerate(pulse + [1.0] * 20):
        valid = (i % 17 != 5,) * 3
        sat = (20 <= i < 23,) * 3
        d.feed_inputs([Inputs(i, (x, x, x), valid, sat)])
        if i == 30:  # a frame out of order: counted, not stepped
            d.state, _ = step(d.state, Inputs(i, (x, x, x), OK3, (False,) * 3), d.params)
        f = frame(d)
        r = readout(d.state, d.params)
        assert isinstance(r, Readout) and r == (f.raw_mps2, f.filtered_mps2, f.peak_mps2,
                                                f.threshold_mps2, f.mode)
        s = summary(d.state, d.params)
        assert isinstance(s, Summary) and s == (
            f.deploy_reason, f.mode, f.faults, f.invalid_samples, f.saturated_samples,
            f.spikes_rejected, f.frames_rejected)
        seen_modes.add(f.mode)
    assert seen_modes >= {Mode.ARMED, Mode.ENTRY_DETECTED, Mode.PEAK_PASSED,
                          Mode.DEPLOY_COMMANDED}
    last = summary(d.state, d.params)
    assert last.deploy_reason == DeployReason.RATIO and last.final_mode == Mode.DEPLOY_COMMANDED
    assert last.frames_rejected == 1 and last.saturated_samples > 0 and last.invalid_samples > 0
