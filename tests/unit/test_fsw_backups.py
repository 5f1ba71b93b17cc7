"""The backup choices (parameter ``backup_kind``, issue 30): each deploys at its own
boundary tick and not one tick before, with its event and reason; the peak timer runs only
once the peak has passed; the sensed-velocity backup waits while saturated and keeps the
entry timer as the fail-safe of a silent sensor; the entry timer alone is unchanged
(10 Hz ticks, fswkit.SMALL)."""

from __future__ import annotations

import pytest
from fswkit import Driver, entered, peaked

from flightsw import BackupKind, DeployReason, EventId, Mode, ParameterError, build_params

SAT3 = (True, True, True)


def test_the_peak_timer_deploys_its_delay_after_the_held_peak() -> None:
    d = peaked(backup_kind="peak_timer", backup_after_peak_s=1.5)
    peak_tick = d.state.peak.peak_tick
    d.feed([80.0] * (peak_tick + 14 - d.tick))  # above the ratio's 50 m/s^2
    assert not d.out.deploy
    out = d.feed([80.0])
    assert out.deploy and out.deploy_reason == DeployReason.BACKUP_TIMER
    assert d.ticks_of(EventId.DEPLOY_BACKUP_TIMER) == [peak_tick + 15]


def test_the_peak_timer_does_not_run_before_the_peak_has_passed() -> None:
    d = entered(backup_kind="peak_timer", backup_after_peak_s=0.2, backup_delay_s=3.0)
    (entry,) = d.ticks_of(EventId.ENTRY_DETECTED)
    d.feed([20.0] * (entry + 29 - d.tick))  # no peak: only the entry timer, 30 ticks
    assert not d.out.deploy and d.state.mode == Mode.ENTRY_DETECTED
    out = d.feed([20.0])
    assert out.deploy and d.ticks_of(EventId.DEPLOY_BACKUP_TIMER) == [entry + 30]


def test_the_entry_timer_kind_ignores_the_other_backups() -> None:
    d = peaked(backup_after_peak_s=0.2, backup_velocity_loss_fraction=0.01,
               expected_entry_velocity_mps=100.0)
    d.feed([80.0] * 50)
    assert not d.out.deploy and d.state.mode == Mode.PEAK_PASSED


def velocity_driver(**changes: object) -> Driver:
    # V_E 100 m/s, fraction 0.5: deploy at 50 m/s of sensed loss, 2 m/s a tick at 20 m/s^2
    return entered(backup_kind="sensed_velocity", expected_entry_velocity_mps=100.0,
                   backup_velocity_loss_fraction=0.5, **changes)


def test_the_sensed_velocity_backup_deploys_when_the_loss_reaches_its_fraction() -> None:
    d = velocity_driver()
    while not d.out.deploy:
        before = d.state.peak.velocity_loss_mps
        assert before < 50.0
        d.feed([20.0])
    assert d.state.peak.velocity_loss_mps >= 50.0 > before
    assert d.out.deploy_reason == DeployReason.BACKUP_VELOCITY
    assert d.ticks_of(EventId.DEPLOY_BACKUP_VELOCITY) == [d.tick]
    assert d.ticks_of(EventId.DEPLOY_BACKUP_TIMER) == []


def test_the_sensed_velocity_backup_waits_while_saturated() -> None:
    d = velocity_driver()
    d.feed([20.0] * 20)
    d.feed([150.0] * 5, saturated=SAT3)  # the loss passes 50 m/s while saturated
    assert d.state.peak.velocity_loss_mps >= 50.0 and not d.out.deploy
    out = d.feed([20.0])
    assert out.deploy and out.deploy_reason == DeployReason.BACKUP_VELOCITY


def test_a_silent_sensor_falls_back_to_the_entry_timer() -> None:
    d = velocity_driver(backup_delay_s=3.0)
    (entry,) = d.ticks_of(EventId.ENTRY_DETECTED)
    d.feed([20.0] * 40, valid=(False, False, False))
    assert d.out.deploy and d.out.deploy_reason == DeployReason.BACKUP_TIMER
    assert d.ticks_of(EventId.DEPLOY_BACKUP_TIMER) == [entry + 30]
    assert d.state.peak.velocity_loss_mps < 50.0


@pytest.mark.parametrize("bad", [{"backup_kind": "velocity"},
                                 {"backup_velocity_loss_fraction": 0.0},
                                 {"backup_velocity_loss_fraction": 1.0},
                                 {"backup_after_peak_s": 0.0}])
def test_bad_backup_parameters_are_refused_by_name(bad: dict) -> None:
    with pytest.raises(ParameterError) as info:
        build_params(bad)
    (key,) = bad
    assert key in str(info.value)


def test_the_parameters_compile_to_ticks_and_metres_per_second() -> None:
    p = build_params({"backup_kind": "sensed_velocity", "expected_entry_velocity_mps": 5600.0,
                      "backup_velocity_loss_fraction": 0.96, "backup_after_peak_s": 12.34,
                      "sample_rate_hz": 100.0})
    assert p.backup_kind == BackupKind.SENSED_VELOCITY
    assert p.backup_velocity_loss_mps == pytest.approx(5376.0, rel=1e-15)
    assert p.backup_after_peak_ticks == 1234
