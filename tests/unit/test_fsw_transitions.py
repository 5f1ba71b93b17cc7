"""One test per mode transition, at its guard's boundary: one tick before and
after, just above and just below each threshold (10 Hz ticks, see fswkit.SMALL)."""

from __future__ import annotations

import pytest
from fswkit import Driver, entered, peaked, small_params

from flightsw import TRANSITIONS, CommandId, CommandResult, DeployReason, EventId, Mode
from flightsw.trigger import _check_transition


def test_arm_from_safe_only() -> None:
    d = Driver(small_params(), arm_at=None)
    assert d.state.mode == Mode.SAFE
    assert d.command(CommandId.ARM).accepted
    assert d.state.mode == Mode.ARMED and d.ticks_of(EventId.ARMED) == [0]
    again = d.command(CommandId.ARM)
    assert not again.accepted and again.result == CommandResult.REJECTED_MODE


@pytest.mark.parametrize("mode", [Mode.ARMED, Mode.ENTRY_DETECTED, Mode.PEAK_PASSED])
def test_disarm_back_to_safe(mode: Mode) -> None:
    d = {Mode.ARMED: lambda: Driver(small_params()), Mode.ENTRY_DETECTED: entered,
         Mode.PEAK_PASSED: peaked}[mode]()
    assert d.state.mode == mode
    assert d.command(CommandId.DISARM).accepted
    assert d.state.mode == Mode.SAFE and d.ticks_of(EventId.DISARMED)


def test_disarm_rejected_when_safe() -> None:
    d = Driver(small_params(), arm_at=None)
    assert d.command(CommandId.DISARM).result == CommandResult.REJECTED_MODE


def test_entry_needs_strictly_above_threshold_for_n_ticks() -> None:
    d = Driver(small_params())
    d.feed([10.0] * 20)  # at the threshold, not above: never entry
    assert d.state.mode == Mode.ARMED
    d.feed([10.001, 10.001])  # one tick short of the 3-tick persistence
    assert d.state.mode == Mode.ARMED
    d.feed([10.001])
    assert d.state.mode == Mode.ENTRY_DETECTED
    assert d.ticks_of(EventId.ENTRY_DETECTED) == [d.tick]


def test_onset_persistence_restarts_on_a_contrary_sample() -> None:
    d = Driver(small_params())
    d.feed([20.0, 20.0, 5.0, 20.0, 20.0])
    assert d.state.mode == Mode.ARMED
    d.feed([20.0])
    assert d.state.mode == Mode.ENTRY_DETECTED


def test_peak_passed_at_the_hysteresis_boundary() -> None:
    d = entered()
    d.feed([60.0, 100.0, 100.0])  # held peak 100 (1-tick persistence)
    assert d.state.peak.held_peak_mps2 == 100.0
    d.feed([90.0] * 5)  # exactly peak (1 - 0.1): not below
    assert d.state.mode == Mode.ENTRY_DETECTED
    d.feed([89.999])  # one of the two confirm ticks
    assert d.state.mode == Mode.ENTRY_DETECTED
    d.feed([89.999])
    assert d.state.mode == Mode.PEAK_PASSED
    assert d.ticks_of(EventId.PEAK_PASSED) == [d.tick]


def test_peak_below_the_plausible_minimum_never_passes() -> None:
    d = entered()
    d.feed([49.9, 49.9, 10.0, 10.0, 10.0])  # peak 49.9 < min_peak 50
    assert d.state.mode == Mode.ENTRY_DETECTED
    assert d.ticks_of(EventId.PEAK_IMPLAUSIBLE)
    d2 = entered()
    d2.feed([50.0, 50.0, 10.0, 10.0])  # at the minimum: plausible
    assert d2.state.mode == Mode.PEAK_PASSED


def test_ratio_deploy_by_m_of_n_at_the_threshold() -> None:
    d = peaked()  # peak 100, ratio 0.5: threshold 50, vote 2 of 3
    d.feed([50.001, 50.001, 50.001])
    assert d.state.mode == Mode.PEAK_PASSED
    d.feed([50.0, 51.0])  # at the threshold counts; one vote of the last three
    assert d.state.mode == Mode.PEAK_PASSED
    out = d.feed([49.0])  # second vote
    assert out.deploy and out.deploy_reason == DeployReason.RATIO
    assert d.state.deploy_tick == d.tick and d.ticks_of(EventId.DEPLOY_RATIO) == [d.tick]


def test_aoa_bias_lowers_the_threshold() -> None:
    d = peaked(aoa_bias=0.1)  # threshold 0.5 * 0.9 * 100 = 45
    d.feed([45.001] * 5)
    assert d.state.mode == Mode.PEAK_PASSED
    d.feed([45.0, 45.0])
    assert d.state.mode == Mode.DEPLOY_COMMANDED


def test_a_negative_aoa_bias_raises_the_threshold() -> None:
    d = peaked(aoa_bias=-0.1)  # a body that reads high: threshold 0.5 * 1.1 * 100 = 55
    d.feed([55.001] * 5)
    assert d.state.mode == Mode.PEAK_PASSED
    d.feed([55.0, 55.0])
    assert d.state.mode == Mode.DEPLOY_COMMANDED


def test_the_threshold_factor_must_stay_below_one() -> None:
    from flightsw import ParameterError, build_params

    build_params({"deploy_ratio": 0.6, "aoa_bias": -0.5})  # 0.9: allowed
    with pytest.raises(ParameterError, match=r"'deploy_ratio' \* \(1 - 'aoa_bias'\) = 0.8 "):
        build_params({"deploy_ratio": 0.8, "aoa_bias": -0.25})
    with pytest.raises(ParameterError, match=r"aoa_bias.*out of range"):
        build_params({"aoa_bias": -0.6})


@pytest.mark.parametrize("after_peak", [False, True])
def test_backup_timer_from_entry_detection(after_peak: bool) -> None:
    d = peaked(backup_delay_s=2.0) if after_peak else entered(backup_delay_s=2.0)
    entry = d.ticks_of(EventId.ENTRY_DETECTED)[0]
    high = 100.0 if after_peak else 20.0  # never reaches the ratio threshold
    d.feed([high] * (entry + 19 - d.tick))
    assert d.tick == entry + 19 and not d.out.deploy
    out = d.feed([high])
    assert out.deploy and out.deploy_reason == DeployReason.BACKUP_TIMER
    assert d.ticks_of(EventId.DEPLOY_BACKUP_TIMER) == [entry + 20]


def test_arm_timeout_when_entry_is_never_detected() -> None:
    d = Driver(small_params(arm_timeout_s=5.0))  # armed at tick 0, 50 ticks
    d.feed([0.0] * 50)  # ticks 0..49
    assert d.state.mode == Mode.ARMED
    out = d.feed([0.0])
    assert out.deploy and out.deploy_reason == DeployReason.ARM_TIMEOUT and d.tick == 50


@pytest.mark.parametrize("mode", [Mode.ARMED, Mode.ENTRY_DETECTED, Mode.PEAK_PASSED])
def test_force_deploy_from_every_armed_mode(mode: Mode) -> None:
    d = {Mode.ARMED: lambda: Driver(small_params()), Mode.ENTRY_DETECTED: entered,
         Mode.PEAK_PASSED: peaked}[mode]()
    r = d.command(CommandId.FORCE_DEPLOY)
    assert r.accepted and d.state.mode == Mode.DEPLOY_COMMANDED
    assert d.state.deploy_reason == DeployReason.FORCED


def test_force_deploy_rejected_when_safe_or_inhibited() -> None:
    d = Driver(small_params(), arm_at=None)
    assert d.command(CommandId.FORCE_DEPLOY).result == CommandResult.REJECTED_MODE
    d = Driver(small_params())
    assert d.command(CommandId.INHIBIT).accepted
    assert d.command(CommandId.FORCE_DEPLOY).result == CommandResult.REJECTED_INHIBITED
    assert d.command(CommandId.RELEASE_INHIBIT).accepted
    assert d.command(CommandId.FORCE_DEPLOY).accepted


def test_inhibit_blocks_automatic_deploys_until_released() -> None:
    d = peaked()
    d.command(CommandId.INHIBIT)
    d.feed([10.0] * 5)
    assert d.state.mode == Mode.PEAK_PASSED
    d.command(CommandId.RELEASE_INHIBIT)
    d.feed([10.0])
    assert d.state.mode == Mode.DEPLOY_COMMANDED


def test_deploy_is_latched() -> None:
    d = peaked()
    d.feed([10.0, 10.0])
    assert d.state.mode == Mode.DEPLOY_COMMANDED
    for cmd in (CommandId.DISARM, CommandId.ARM, CommandId.FORCE_DEPLOY, CommandId.INHIBIT):
        assert not d.command(cmd).accepted
    d.feed([200.0, float("nan"), 0.0, -50.0] * 10)
    assert d.state.mode == Mode.DEPLOY_COMMANDED and len(d.ticks_of(EventId.DEPLOY_RATIO)) == 1


def test_every_transition_is_in_the_table_and_others_raise() -> None:
    codes = {(t.source, t.target, t.event) for t in TRANSITIONS}
    assert len(codes) == len(TRANSITIONS)
    assert not any(t.source == Mode.DEPLOY_COMMANDED for t in TRANSITIONS)
    with pytest.raises(RuntimeError, match=r"^flightsw: transition not in the table$"):
        _check_transition(Mode.SAFE, Mode.DEPLOY_COMMANDED, EventId.DEPLOY_RATIO)
    _check_transition(Mode.PEAK_PASSED, Mode.DEPLOY_COMMANDED, EventId.DEPLOY_RATIO)


def test_late_arm_without_a_rise_falls_back_to_the_timer() -> None:
    d = Driver(small_params(backup_delay_s=3.0))
    d.feed([100.0, 100.0, 100.0, 95.0, 80.0, 80.0])  # entry at 100: already falling
    assert d.state.mode == Mode.PEAK_PASSED and d.ticks_of(EventId.LATE_ARM_NO_RISE)
    d.feed([10.0] * 10)  # far below the ratio threshold: the ratio path is disabled
    assert d.state.mode == Mode.PEAK_PASSED
    d.feed([10.0] * 20)
    assert d.state.deploy_reason == DeployReason.BACKUP_TIMER
