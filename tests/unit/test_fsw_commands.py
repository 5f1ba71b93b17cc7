"""Ground commands: every refusal named with its result and nothing changed; arming
forgets decisions and keeps sensor facts (10 Hz ticks, fswkit.SMALL)."""

from __future__ import annotations

import math

import pytest
from fswkit import OK3, Driver, small_params

from flightsw import (
    Command,
    CommandId,
    CommandResult,
    EventId,
    Inputs,
    Mode,
    event_ids,
    handle_command,
    telemetry,
)

NO3 = (False, False, False)


def safe() -> Driver:
    return Driver(small_params(), arm_at=None)


def armed() -> Driver:
    return Driver(small_params())


def inhibited() -> Driver:
    d = armed()
    d.command(CommandId.INHIBIT)
    return d


def deployed() -> Driver:
    d = armed()
    d.command(CommandId.FORCE_DEPLOY)
    return d


@pytest.mark.parametrize(("start", "cmd", "result"), [
    (armed, CommandId.ARM, CommandResult.REJECTED_MODE),
    (safe, CommandId.DISARM, CommandResult.REJECTED_MODE),
    (deployed, CommandId.DISARM, CommandResult.REJECTED_MODE),
    (safe, CommandId.FORCE_DEPLOY, CommandResult.REJECTED_MODE),
    (inhibited, CommandId.FORCE_DEPLOY, CommandResult.REJECTED_INHIBITED),
    (deployed, CommandId.INHIBIT, CommandResult.REJECTED_MODE),
    (inhibited, CommandId.INHIBIT, CommandResult.REJECTED_NO_CHANGE),
    (armed, CommandId.RELEASE_INHIBIT, CommandResult.REJECTED_NO_CHANGE),
    (armed, 99, CommandResult.REJECTED_UNKNOWN),
], ids=lambda v: getattr(v, "__name__", None) or getattr(v, "name", str(v)))
def test_a_refused_command_says_why_and_changes_nothing(start, cmd: int,
                                                        result: CommandResult) -> None:
    d = start()
    before = d.state
    after, r = handle_command(before, Command(d.tick + 1, int(cmd)), d.params)
    assert after == before
    assert (r.command, r.accepted, r.result) == (cmd, False, result)
    assert event_ids(r.events) == [EventId.COMMAND_REJECTED]


def test_inhibit_and_release_each_report_their_event() -> None:
    d = armed()
    r = d.command(CommandId.INHIBIT)
    assert (r.command, r.accepted, r.result) == (CommandId.INHIBIT, True, CommandResult.ACCEPTED)
    assert event_ids(r.events) == [EventId.INHIBITED] and d.state.inhibited is True
    # inhibiting is not deploying: no reason, no time, the arm time kept
    assert (d.state.deploy_reason, d.state.deploy_tick, d.state.arm_tick) == (0, -1, 0)
    r = d.command(CommandId.RELEASE_INHIBIT)
    assert r.accepted and event_ids(r.events) == [EventId.INHIBIT_RELEASED]
    assert d.state.inhibited is False and d.state.mode == Mode.ARMED


def test_the_arm_timeout_counts_from_arming_through_an_inhibit() -> None:
    d = Driver(small_params(arm_timeout_s=5.0))  # armed at tick 0: expires at tick 50
    d.feed([0.0] * 10)
    d.command(CommandId.INHIBIT)
    d.feed([0.0] * 10)
    d.command(CommandId.RELEASE_INHIBIT)
    d.feed([0.0] * 30)
    assert d.state.mode == Mode.ARMED and d.tick == 49
    out = d.feed([0.0])
    assert out.deploy and d.state.deploy_tick == 50


def test_accepted_arm_and_force_deploy_responses() -> None:
    d = safe()
    r = d.command(CommandId.ARM, 3)
    assert (r.command, r.accepted, r.result) == (CommandId.ARM, True, CommandResult.ACCEPTED)
    assert event_ids(r.events) == [EventId.ARMED] and d.state.arm_tick == 3
    r = d.command(CommandId.FORCE_DEPLOY, 7)
    assert (r.command, r.accepted, r.result) == (CommandId.FORCE_DEPLOY, True,
                                                 CommandResult.ACCEPTED)
    assert (d.state.deploy_tick, d.state.arm_tick) == (7, 3)


def rearm(d: Driver) -> None:
    d.command(CommandId.DISARM)
    d.command(CommandId.ARM)
    assert d.state.mode == Mode.ARMED


def wild(d: Driver, n: int, channels: int = 3) -> None:
    for _ in range(n):
        d.tick += 1
        acc = (10.0, 10.0, 90.0) if channels == 3 else (10.0, 90.0, 0.0)
        d.feed_inputs([Inputs(d.tick, acc, OK3, NO3)])


@pytest.mark.parametrize("k", [0, 1, 2])
def test_arming_restarts_the_disagreement_count(k: int) -> None:
    d = armed()  # disagreement over 3 ticks votes a channel out

    def wild_k(n: int) -> None:
        for _ in range(n):
            d.tick += 1
            acc = [10.0 + d.tick, 10.0 + d.tick, 10.0 + d.tick]
            acc[k] += 80.0
            d.feed_inputs([Inputs(d.tick, tuple(acc), OK3, NO3)])

    wild_k(2)
    rearm(d)
    assert (d.state.deploy_tick, d.state.entry_tick) == (-1, -1)
    wild_k(2)
    assert d.state.channels.in_service == (True, True, True)
    wild_k(1)
    assert d.state.channels.in_service[k] is False


def test_a_rearm_after_entry_leaves_no_entry_time_behind() -> None:
    d = armed()
    d.feed([20.0, 20.0, 20.0])
    assert d.state.entry_tick == 2
    rearm(d)
    assert (d.state.entry_tick, d.state.deploy_tick, d.state.mode) == (-1, -1, Mode.ARMED)


def test_arming_restarts_the_pair_disagreement_count() -> None:
    d = Driver(small_params(n_channels=2))
    wild(d, 2, channels=2)
    rearm(d)
    wild(d, 2, channels=2)
    assert not d.ticks_of(EventId.CHANNEL_PAIR_DISAGREE)
    wild(d, 1, channels=2)
    assert d.ticks_of(EventId.CHANNEL_PAIR_DISAGREE) == [d.tick]


def test_good_data_across_a_rearm_is_no_data_event() -> None:
    d = armed()
    d.feed([1.0, 1.0])
    rearm(d)
    d.feed([1.0, 1.0])
    assert not d.ticks_of(EventId.DATA_RESUMED) and not d.ticks_of(EventId.DATA_INVALID)
    assert telemetry(d.state, d.params).raw_mps2 == 1.0


def test_data_lost_before_arming_resumes_after_it() -> None:
    d = armed()
    d.feed([1.0])
    d.feed([math.nan])  # every channel invalid: no data
    rearm(d)
    assert telemetry(d.state, d.params).raw_mps2 == 0.0  # nothing read since arming
    d.feed([1.0])
    assert d.ticks_of(EventId.DATA_RESUMED) == [d.tick]


def test_saturation_before_arming_ends_after_it() -> None:
    d = armed()
    d.feed([150.0], saturated=(True, True, True))
    rearm(d)
    d.feed([1.0])
    assert d.ticks_of(EventId.SATURATION_END) == [d.tick]


def test_inhibit_and_release_while_armed_keep_every_latch() -> None:
    # only ARM re-arms: an inhibit cycle must not clear faults or restore a voted-out
    # channel (it did: every accepted command that left the mode ARMED re-armed)
    d = armed()
    d.feed([-20.0] * 3)  # a sign fault
    wild(d, 3)  # channel 2 voted out
    faults, in_service = d.state.faults, d.state.channels.in_service
    assert faults & (1 << 0) and in_service == (True, True, False)
    d.command(CommandId.INHIBIT)
    d.command(CommandId.RELEASE_INHIBIT)
    assert d.state.faults == faults and d.state.channels.in_service == in_service
    assert d.state.arm_tick == 0


@pytest.mark.parametrize(("start", "cmd", "mode", "inhibit"), [
    (safe, CommandId.ARM, Mode.ARMED, False),
    (armed, CommandId.DISARM, Mode.SAFE, False),
    (armed, CommandId.INHIBIT, Mode.ARMED, True),
    (inhibited, CommandId.RELEASE_INHIBIT, Mode.ARMED, False),
    (inhibited, CommandId.DISARM, Mode.SAFE, True),
    (armed, CommandId.FORCE_DEPLOY, Mode.DEPLOY_COMMANDED, False),
], ids=lambda v: getattr(v, "__name__", None) or getattr(v, "name", str(v)))
def test_every_accepted_command_echoes_its_id_and_keeps_the_deploy_latch_as_it_should(
        start, cmd: CommandId, mode: Mode, inhibit: bool) -> None:
    """The response names the command it answers; only a forced deploy sets the deploy
    latch (reason and tick), every other command leaves it unset."""
    from flightsw import DeployReason

    d = start()
    resp = d.command(cmd, tick=7)
    assert resp.accepted and resp.command == int(cmd) and resp.result == CommandResult.ACCEPTED
    assert d.state.mode == mode and d.state.inhibited is inhibit
    forced = cmd == CommandId.FORCE_DEPLOY
    assert d.state.deploy_reason == (DeployReason.FORCED if forced else DeployReason.NONE)
    assert d.state.deploy_tick == (7 if forced else -1)
