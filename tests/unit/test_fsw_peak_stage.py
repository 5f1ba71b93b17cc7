"""The peak stage's less common paths: spikes above the held peak after it, the
saturation floor, and events that land on the same tick (10 Hz, fswkit.SMALL)."""

from __future__ import annotations

import math

import pytest
from fswkit import Driver, small_params

from flightsw import EventId, Fault, Inputs, Mode, event_ids, telemetry

SAT3 = (True, True, True)


def peaked(persistence_s: float = 0.3) -> Driver:
    """Entry, a held peak of 100 m/s^2 over a 3-tick window, then peak passed."""
    d = Driver(small_params(peak_persistence_s=persistence_s, deploy_ratio=0.05))
    d.feed([20.0, 20.0, 20.0, 100.0, 100.0, 100.0, 100.0, 80.0, 80.0])
    assert d.state.mode == Mode.PEAK_PASSED and d.state.peak.held_peak_mps2 == 100.0
    return d


@pytest.mark.parametrize("width", [1, 2])
def test_a_raw_spike_shorter_than_the_window_after_the_peak_is_rejected(width: int) -> None:
    d = peaked()
    d.state = d.state._replace(faults=1 << Fault.SIGN)
    d.feed([115.0] * width)  # above 100 * (1 + 0.1): an excursion
    assert not d.ticks_of(EventId.SPIKE_REJECTED)
    d.feed([80.0])  # it ended before the 3-tick window: a spike
    assert d.ticks_of(EventId.SPIKE_REJECTED) == [d.tick]
    assert d.state.faults == (1 << Fault.SIGN) | (1 << Fault.SPIKE)
    assert d.state.peak.spikes_rejected == 1 and telemetry(d.state, d.params).spikes_rejected == 1
    d.feed([115.0, 80.0])
    assert d.state.peak.spikes_rejected == 2 and len(d.ticks_of(EventId.SPIKE_REJECTED)) == 2


def test_an_excursion_as_long_as_the_window_is_no_spike() -> None:
    d = peaked()
    d.feed([115.0] * 3 + [80.0])
    assert not d.ticks_of(EventId.SPIKE_REJECTED) and d.state.peak.spikes_rejected == 0
    assert d.state.peak.held_peak_mps2 == 115.0  # sustained: a new held peak


def test_at_the_hysteresis_line_is_no_excursion() -> None:
    d = peaked()
    d.feed([110.0, 80.0])  # exactly 100 * (1 + 0.1): not above
    assert not d.ticks_of(EventId.SPIKE_REJECTED)
    d.feed([110.01, 80.0])
    assert d.ticks_of(EventId.SPIKE_REJECTED) == [d.tick]


def test_before_the_peak_a_short_spike_is_not_reported() -> None:
    d = Driver(small_params(peak_persistence_s=0.3))
    d.feed([20.0, 20.0, 20.0, 60.0, 60.0, 60.0, 90.0, 60.0])
    assert d.state.mode == Mode.ENTRY_DETECTED and not d.ticks_of(EventId.SPIKE_REJECTED)


def test_the_saturation_floor_is_the_lowest_full_scale_reading_of_a_sustained_run() -> None:
    d = Driver(small_params(peak_persistence_s=0.2))  # two ticks
    d.feed([20.0, 20.0, 20.0])  # entry
    d.feed([150.0], saturated=SAT3)  # the tick after entry, already saturated
    assert d.state.peak.sat_floor_mps2 == 0.0  # one tick is not sustained
    # the lowest reading among saturated channels in service; an unsaturated one is not
    # full scale and does not count
    d.feed_inputs([Inputs(d.tick + 1, (160.0, 90.0, 170.0), (True,) * 3,
                          (True, False, True))])
    assert d.state.peak.sat_floor_mps2 == 150.0  # the run's minimum, over both ticks
    assert d.ticks_of(EventId.PEAK_FROM_SATURATION) == [d.tick]
    assert d.state.faults & (1 << Fault.SATURATED_PEAK)
    d.feed([170.0, 170.0], saturated=SAT3)
    assert d.state.peak.sat_floor_mps2 == 150.0  # a floor only rises
    assert len(d.ticks_of(EventId.PEAK_FROM_SATURATION)) == 1  # reported once


def test_a_new_saturation_run_starts_its_own_minimum() -> None:
    d = Driver(small_params(peak_persistence_s=0.2))
    d.feed([20.0, 20.0, 20.0])
    d.feed([150.0, 150.0], saturated=SAT3)
    assert d.state.peak.sat_floor_mps2 == 150.0
    d.feed([60.0])  # a valid sample ends the run
    d.feed([180.0, 190.0], saturated=SAT3)  # a higher run: its own minimum, 180
    assert d.state.peak.sat_floor_mps2 == 180.0


def test_a_gap_does_not_break_a_saturation_run() -> None:
    d = Driver(small_params(peak_persistence_s=0.2))
    d.feed([20.0, 20.0, 20.0])
    d.feed([150.0], saturated=SAT3)
    d.feed([math.nan])  # no data at all
    d.feed([150.0], saturated=SAT3)
    assert d.state.peak.sat_floor_mps2 == 150.0  # two saturated ticks in one run


def test_a_voted_out_channel_at_full_scale_is_no_floor() -> None:
    d = Driver(small_params(peak_persistence_s=0.2))
    for k in range(3):  # channel 0 voted out
        d.feed_inputs([Inputs(k, (90.0 + k, 20.0 + k, 20.0 + k), (True,) * 3, (False,) * 3)])
    d.tick = 2
    assert d.state.channels.in_service == (False, True, True)
    d.feed([25.0, 25.5, 26.0])
    for _ in range(2):
        d.tick += 1
        d.feed_inputs([Inputs(d.tick, (120.0, 150.0, 150.0), (True,) * 3, (True, True, True))])
    assert d.state.peak.sat_floor_mps2 == 150.0  # not the out-of-service 120


def test_events_on_the_same_tick_are_all_reported() -> None:
    d = Driver(small_params())
    d.feed([5.0])
    d.feed([math.nan])  # data lost
    d.feed([150.0], saturated=SAT3)  # resumes saturated: both events
    assert {EventId.DATA_RESUMED, EventId.SATURATION_START} <= set(event_ids(d.out.events))
    d.feed([math.nan])  # saturated, then nothing: both events
    assert {EventId.DATA_INVALID, EventId.SATURATION_END} <= set(event_ids(d.out.events))


def test_no_tick_reports_a_bit_that_is_no_event() -> None:
    d = Driver(small_params())
    for x in [0.0, 20.0, 20.0, 20.0, 60.0, 100.0, 100.0, 80.0, 80.0, math.nan, 40.0, 40.0]:
        out = d.feed([x])
        assert out.events == sum(1 << e for e in event_ids(out.events)), x
    assert d.state.mode == Mode.DEPLOY_COMMANDED


def test_a_sign_fault_adds_to_the_faults_already_latched() -> None:
    d = Driver(small_params())
    d.feed([5000.0])  # invalid data first
    d.feed([-20.0] * 3)
    assert d.state.faults == (1 << Fault.INVALID_DATA) | (1 << Fault.SIGN)


def test_entry_starts_the_peak_record_afresh() -> None:
    d = Driver(small_params())
    d.feed([20.0, 20.0, 20.0])
    pk = d.state.peak
    assert (pk.held_peak_mps2, pk.count, pk.rise_seen, pk.peak_velocity_loss_mps) == (
        0.0, 0, False, 0.0)
    assert telemetry(d.state, d.params).peak_velocity_loss_mps == 0.0


@pytest.mark.parametrize(("changes", "fault", "event"), [
    ({"peak_window_min_s": 0.5}, Fault.TIME_WINDOW, EventId.PEAK_OUTSIDE_TIME_WINDOW),
    ({"peak_velocity_loss_max_fraction": 1e-6}, Fault.VELOCITY_WINDOW,
     EventId.PEAK_OUTSIDE_VELOCITY_WINDOW),
    ({"min_peak_mps2": 150.0}, Fault.PEAK_IMPLAUSIBLE, EventId.PEAK_IMPLAUSIBLE),
])
def test_peak_faults_add_to_those_already_latched(changes: dict, fault: Fault,
                                                  event: EventId) -> None:
    d = Driver(small_params(**changes))
    d.feed([20.0, 20.0, 20.0])
    d.state = d.state._replace(faults=1 << Fault.SIGN)
    d.feed([60.0, 100.0, 100.0, 80.0, 80.0])
    assert d.state.faults == (1 << Fault.SIGN) | (1 << fault)
    assert d.ticks_of(event) == [d.tick]  # the event came with the fault, once


def test_a_late_arm_fault_adds_to_those_already_latched() -> None:
    d = Driver(small_params())
    d.feed([100.0, 100.0, 100.0])  # armed at the peak: entry at the top
    d.state = d.state._replace(faults=1 << Fault.SIGN)
    d.feed([100.0, 80.0, 80.0])
    assert d.state.mode == Mode.PEAK_PASSED
    assert d.state.faults == (1 << Fault.SIGN) | (1 << Fault.NO_RISE)


def test_saturation_faults_add_to_those_already_latched() -> None:
    d = Driver(small_params(peak_persistence_s=0.2))
    d.feed([20.0, 20.0, 20.0])
    d.state = d.state._replace(faults=1 << Fault.SIGN)
    d.feed([150.0, 150.0], saturated=SAT3)
    assert d.state.faults == ((1 << Fault.SIGN) | (1 << Fault.SATURATION)
                              | (1 << Fault.SATURATED_PEAK))


def test_an_unsaturated_channel_does_not_lower_the_full_scale_bound() -> None:
    d = Driver(small_params(peak_persistence_s=0.2))
    d.feed([20.0, 20.0, 20.0])
    for _ in range(2):
        d.tick += 1
        d.feed_inputs([Inputs(d.tick, (150.0, 160.0, 90.0), (True,) * 3,
                              (True, True, False))])
    assert d.state.peak.sat_floor_mps2 == 150.0


def test_a_rising_stream_holds_exactly_the_oldest_of_each_window() -> None:
    # a rising stream's window minimum is its oldest sample, so a ring that loses or
    # repeats any slot shows at once
    for ticks in range(1, 17):
        d = Driver(small_params(sample_rate_hz=16.0, peak_persistence_s=ticks / 16.0,
                                onset_time_s=1 / 16.0, backup_delay_s=1000.0))
        d.feed([20.0])
        for n in range(1, 50):
            d.feed([50.0 + 0.5 * n])
            want = 50.0 + 0.5 * (n - ticks + 1) if n >= ticks else 0.0
            assert d.state.peak.held_peak_mps2 == want, (ticks, n)


def test_the_deploy_threshold_is_a_fraction_of_the_saturation_floor_above_the_held_peak(
        ) -> None:
    # a peak clipped at full scale: the readings held are below what the sensor saw, so
    # the ratio is taken of the floor (the mutant `filtered <= factor * held_peak` of
    # issue 26, ignoring the floor, deployed late: at 50 instead of 75 m/s^2)
    d = Driver(small_params(peak_persistence_s=0.2, deploy_ratio=0.5))
    d.feed([20.0, 20.0, 20.0, 60.0, 60.0])  # entry, then a held 60
    d.feed([150.0, 150.0], saturated=SAT3)  # clipped for the whole window: floor 150
    d.feed([100.0, 100.0])  # the fall below 150 x 0.9 confirms the peak; held rises to 100
    assert d.state.mode == Mode.PEAK_PASSED
    assert (d.state.peak.held_peak_mps2, d.state.peak.sat_floor_mps2) == (100.0, 150.0)
    d.feed([76.0, 76.0, 76.0])  # above 0.5 x 150: no vote
    assert d.state.mode == Mode.PEAK_PASSED
    d.feed([74.0, 74.0])  # at or below 75: two of three votes
    assert d.state.mode == Mode.DEPLOY_COMMANDED
    assert d.ticks_of(EventId.DEPLOY_RATIO) == [d.tick]


@pytest.mark.parametrize("low", [0, 1, 2])
def test_the_saturation_bound_is_the_lowest_saturated_reading_whichever_channel_has_it(
        low: int) -> None:
    """Each channel's full-scale reading counts toward the bound, so the lowest sets it on
    whichever of the three channels it is."""
    d = Driver(small_params(peak_persistence_s=0.2))  # two ticks
    d.feed([20.0, 20.0, 20.0])  # entry
    readings = [180.0, 180.0, 180.0]
    readings[low] = 150.0
    for _ in range(2):
        d.feed_inputs([Inputs(d.tick + 1, tuple(readings), (True,) * 3, SAT3)])
    assert d.state.peak.sat_floor_mps2 == 150.0
    assert telemetry(d.state, d.params).peak_mps2 == 150.0
