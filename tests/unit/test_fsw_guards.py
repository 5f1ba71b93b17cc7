"""Guards that decide when or whether the parachute opens, each at its boundary: the
timers while the accelerometers are saturated, the vote and persistence windows at their
widths, the peak's time window, and the latches that arming clears (10 Hz ticks unless
a test says otherwise, see fswkit.SMALL)."""

from __future__ import annotations

import pytest
from fswkit import Driver, entered, peaked, small_params

from flightsw import CommandId, DeployReason, EventId, Fault, Mode

SAT3 = (True, True, True)


def entry_tick(d: Driver) -> int:
    return d.ticks_of(EventId.ENTRY_DETECTED)[0]


@pytest.mark.parametrize("after_peak", [False, True])
def test_backup_timer_waits_while_saturated(after_peak: bool) -> None:
    d = peaked(backup_delay_s=2.0) if after_peak else entered(backup_delay_s=2.0)
    e = entry_tick(d)
    level = 100.0 if after_peak else 20.0  # never below the ratio threshold
    d.feed([level] * (e + 19 - d.tick))
    d.feed([150.0] * 5, saturated=SAT3)  # the timer expires at e + 20, at full scale
    assert d.state.mode != Mode.DEPLOY_COMMANDED and not d.out.deploy
    out = d.feed([level])  # the first unsaturated sample
    assert out.deploy and out.deploy_reason == DeployReason.BACKUP_TIMER
    assert d.ticks_of(EventId.DEPLOY_BACKUP_TIMER) == [e + 25]


def test_arm_timeout_waits_while_saturated() -> None:
    d = Driver(small_params(arm_timeout_s=5.0))  # armed at tick 0: expires at tick 50
    d.feed([0.0] * 50)
    d.feed([150.0] * 3, saturated=SAT3)  # ticks 50..52 at full scale
    assert d.state.mode == Mode.ARMED
    out = d.feed([0.0])
    assert out.deploy and out.deploy_reason == DeployReason.ARM_TIMEOUT and d.tick == 53


def test_the_vote_counts_only_the_last_n_samples() -> None:
    d = peaked(deploy_vote_m=2, deploy_vote_n=3)  # threshold 50
    d.feed([49.0, 51.0, 51.0, 49.0])  # the first vote has left the three-sample window
    assert d.state.mode == Mode.PEAK_PASSED
    out = d.feed([49.0])
    assert out.deploy and out.deploy_reason == DeployReason.RATIO


@pytest.mark.parametrize(("gap", "deploys"), [(14, True), (15, False)])
def test_the_widest_vote_window_holds_sixteen_samples(gap: int, deploys: bool) -> None:
    d = peaked(deploy_vote_m=2, deploy_vote_n=16)
    d.feed([49.0] + [51.0] * gap + [49.0])
    assert d.out.deploy is deploys
    assert d.state.mode == (Mode.DEPLOY_COMMANDED if deploys else Mode.PEAK_PASSED)


def test_a_spike_shorter_than_the_persistence_window_is_not_the_peak() -> None:
    d = entered(peak_persistence_s=0.3)  # three ticks
    d.feed([200.0, 200.0])  # right after entry: nothing is sustained yet
    assert d.state.peak.held_peak_mps2 == 0.0
    d.feed([60.0])
    assert d.state.peak.held_peak_mps2 == 60.0
    d.feed([60.0] * 2)
    d.feed([200.0, 200.0, 60.0])
    assert d.state.peak.held_peak_mps2 == 60.0
    d.feed([200.0, 200.0])
    assert d.state.peak.held_peak_mps2 == 60.0
    d.feed([200.0])  # the third sample in a row: now sustained
    assert d.state.peak.held_peak_mps2 == 200.0 and d.state.peak.peak_tick == d.tick


def test_the_widest_persistence_window_holds_sixteen_samples() -> None:
    d = entered(sample_rate_hz=16.0, peak_persistence_s=1.0)
    assert d.params.peak_persistence_ticks == 16
    d.feed([60.0] * 16)
    assert d.state.peak.held_peak_mps2 == 60.0
    d.feed([200.0] * 15 + [60.0])
    assert d.state.peak.held_peak_mps2 == 60.0
    d.feed([200.0] * 15)
    assert d.state.peak.held_peak_mps2 == 60.0
    d.feed([200.0])
    assert d.state.peak.held_peak_mps2 == 200.0


@pytest.mark.parametrize(("window", "outside"), [
    ({"peak_window_min_s": 0.2}, False),  # the peak is held 2 ticks after entry
    ({"peak_window_min_s": 0.3}, True),
    ({"peak_window_max_s": 0.2}, False),
    ({"peak_window_max_s": 0.1}, True),
])
def test_a_peak_outside_its_time_window_is_a_latched_fault(window: dict[str, float],
                                                           outside: bool) -> None:
    d = peaked(**window)
    assert d.state.peak.peak_tick - entry_tick(d) == 2
    passed = d.ticks_of(EventId.PEAK_PASSED)
    assert d.ticks_of(EventId.PEAK_OUTSIDE_TIME_WINDOW) == (passed if outside else [])
    assert bool(d.state.faults & (1 << Fault.TIME_WINDOW)) is outside
    d.feed([40.0, 40.0])  # a plausibility fault reports; it does not stop the ratio deploy
    assert d.out.deploy and d.out.deploy_reason == DeployReason.RATIO


def test_arming_clears_latched_faults_and_they_latch_again() -> None:
    d = Driver(small_params())
    d.feed([-20.0] * 3)  # sustained negative deceleration: sign fault
    d.feed([0.0, 5000.0])  # an implausible sample too: invalid data
    faults = d.state.faults
    assert faults == (1 << Fault.SIGN) | (1 << Fault.INVALID_DATA)
    d.command(CommandId.DISARM)
    assert d.state.faults == faults  # disarming keeps the record
    d.command(CommandId.ARM)
    assert d.state.mode == Mode.ARMED and d.state.faults == 0
    d.feed([-20.0] * 2)
    assert d.state.faults == 0
    d.feed([-20.0])
    assert d.state.faults == 1 << Fault.SIGN and len(d.ticks_of(EventId.SIGN_FAULT)) == 2


def test_saturation_restarts_the_persistence_window() -> None:
    d = entered(peak_persistence_s=0.3)
    d.feed([60.0] * 3)
    d.feed([200.0])
    d.feed([250.0], saturated=SAT3)  # one full-scale tick: not a sustained bound either
    d.feed([200.0, 200.0])  # three high samples, but not three in a row of usable data
    assert d.state.peak.held_peak_mps2 == 60.0
    d.feed([200.0])
    assert d.state.peak.held_peak_mps2 == 200.0
