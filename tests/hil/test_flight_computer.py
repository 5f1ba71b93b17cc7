"""The flight-computer core: lockstep stepping, commands, parameters, telemetry, real time."""

from __future__ import annotations

import pytest
from hilkit import arm, command, of_type, param_set, sensor, text_of, wire

from flightsw.parameters import PARAMETERS
from flightsw.trigger import Mode
from hil.flight_computer import FlightComputer
from hil.mavlink import MAV


def fc(**values: object) -> FlightComputer:
    return FlightComputer(dict(values))


def step_all(core: FlightComputer, tick: int, x: float, n: int = 3) -> list:
    out: list = []
    for c in range(n):
        out += core.handle(sensor(tick * 10_000, x, c))
    return out


def test_steps_only_when_every_channel_of_a_time_has_arrived() -> None:
    core = fc()
    assert core.handle(sensor(0, 1.0, 0)) == []
    assert core.handle(sensor(0, 1.0, 1)) == []
    out = core.handle(sensor(0, 1.0, 2))
    replies = of_type(out, "HIL_ACTUATOR_CONTROLS")
    assert len(replies) == 1 and replies[0].time_usec == 0
    assert replies[0].flags == MAV.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
    assert core.counters.steps == 1 and core.state.tick == 0


def test_a_repeated_frame_gets_the_same_reply_and_no_second_step() -> None:
    core = fc()
    first = of_type(step_all(core, 0, 1.0), "HIL_ACTUATOR_CONTROLS")[0]
    again = of_type(core.handle(sensor(0, 1.0, 1)), "HIL_ACTUATOR_CONTROLS")[0]
    assert again is first
    assert core.counters.steps == 1 and core.counters.duplicate_frames == 1
    assert core.handle(sensor(0, 1.0, 3)) == []  # channel 3 is not in use
    assert core.counters.unused_channel_frames == 1


def test_an_older_frame_is_stale() -> None:
    core = fc()
    step_all(core, 5, 1.0)
    assert core.handle(sensor(40_000, 1.0, 0)) == []
    assert core.counters.stale_frames == 1


def test_jittered_times_map_to_their_nearest_tick() -> None:
    core = fc()
    for c in range(3):
        core.handle(sensor(10_000 * 7 + 1_900, 1.0, c))  # +19% of a period
    assert core.state.tick == 7


def test_arm_waits_for_the_next_step_and_then_is_acknowledged() -> None:
    core = fc()
    assert core.handle(arm()) == []
    assert core.state.mode == Mode.SAFE
    out = step_all(core, 3, 0.0)
    acks = of_type(out, "COMMAND_ACK")
    assert len(acks) == 1 and acks[0].result == MAV.MAV_RESULT_ACCEPTED
    assert acks[0].target_system == 255
    assert core.state.mode == Mode.ARMED and core.state.arm_tick == 3
    assert "armed at tick 3" in text_of(out)
    hb = core.heartbeat()
    assert hb.base_mode & MAV.MAV_MODE_FLAG_SAFETY_ARMED and hb.custom_mode == Mode.ARMED


def test_a_retransmitted_command_is_answered_again_not_applied_twice() -> None:
    core = fc()
    core.handle(arm())
    step_all(core, 0, 0.0)
    again = core.handle(command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, confirmation=1))
    assert [m.result for m in of_type(again, "COMMAND_ACK")] == [MAV.MAV_RESULT_ACCEPTED]
    out = step_all(core, 1, 0.0)
    assert of_type(out, "COMMAND_ACK") == [] and core.counters.commands_accepted == 1
    # a fresh ARM (confirmation 0) is a new command: rejected, not safe any more
    core.handle(arm())
    out = step_all(core, 2, 0.0)
    assert [m.result for m in of_type(out, "COMMAND_ACK")] == [
        MAV.MAV_RESULT_TEMPORARILY_REJECTED]


def test_a_broadcast_release_is_denied_and_a_stranger_is_ignored() -> None:
    core = fc()
    core.handle(arm())
    step_all(core, 0, 0.0)
    out = core.handle(command(MAV.MAV_CMD_DO_PARACHUTE, MAV.PARACHUTE_RELEASE, target=(0, 0)))
    assert [m.result for m in of_type(out, "COMMAND_ACK")] == [MAV.MAV_RESULT_DENIED]
    assert core.handle(command(MAV.MAV_CMD_DO_PARACHUTE, MAV.PARACHUTE_RELEASE,
                               target=(7, 161))) == []
    step_all(core, 1, 0.0)
    assert core.state.mode == Mode.ARMED
    core.handle(command(MAV.MAV_CMD_DO_PARACHUTE, MAV.PARACHUTE_RELEASE))
    out = step_all(core, 2, 0.0)
    assert core.state.mode == Mode.DEPLOY_COMMANDED and core.deploy_tick == 2
    assert of_type(out, "HIL_ACTUATOR_CONTROLS")[0].controls[0] == 1.0


def test_parachute_disable_inhibits_and_unknown_commands_are_unsupported() -> None:
    core = fc()
    core.handle(command(MAV.MAV_CMD_DO_PARACHUTE, MAV.PARACHUTE_DISABLE))
    step_all(core, 0, 0.0)
    assert core.state.inhibited
    out = core.handle(command(MAV.MAV_CMD_NAV_TAKEOFF, 0.0))
    assert [m.result for m in of_type(out, "COMMAND_ACK")] == [MAV.MAV_RESULT_UNSUPPORTED]


def test_parameter_protocol() -> None:
    core = fc()
    listed = core.handle(wire(MAV.MAVLink_param_request_list_message(1, 161), system=255))
    values = of_type(listed, "PARAM_VALUE")
    assert len(values) == len(PARAMETERS) == values[0].param_count
    by_id = {v.param_id: v for v in values}
    assert by_id["FSW_RATIO"].param_value == core.values.get("deploy_ratio", 0.12) or abs(
        by_id["FSW_RATIO"].param_value - 0.12) < 1e-7
    assert by_id["FSW_FILT_KIND"].param_type == MAV.MAV_PARAM_TYPE_INT32
    read = core.handle(wire(MAV.MAVLink_param_request_read_message(1, 161, b"FSW_VOTE_M", -1),
                            system=255))
    assert of_type(read, "PARAM_VALUE")[0].param_value == 3.0

    def set_(pid: bytes, value: float) -> list:
        return core.handle(param_set(pid, value))

    out = set_(b"FSW_RATIO", 0.15)
    assert core.values["deploy_ratio"] == 0.15  # the REAL32 0.1500000059... read as meant
    assert abs(of_type(out, "PARAM_VALUE")[0].param_value - 0.15) < 1e-7
    out = set_(b"FSW_RATIO", 12.0)  # a percentage: refused, value unchanged, said why
    assert core.values["deploy_ratio"] == 0.15 and core.counters.params_refused == 1
    assert "percentage" in text_of(out)
    set_(b"FSW_FILT_KIND", 1.0)
    assert core.values["filter_kind"] == "boxcar"
    core.handle(arm())
    step_all(core, 0, 0.0)
    out = set_(b"FSW_RATIO", 0.10)
    assert core.values["deploy_ratio"] == 0.15
    assert "refused after arming" in text_of(out)


def test_long_event_texts_are_chunked_statustext() -> None:
    core = fc()
    out = core._statustext(MAV.MAV_SEVERITY_INFO, "x" * 120)
    chunks = [m for _, m in out]
    assert [len(m.text) for m in chunks] == [50, 50, 20]
    assert len({m.id for m in chunks}) == 1 and [m.chunk_seq for m in chunks] == [0, 1, 2]
    exact = [m for _, m in core._statustext(MAV.MAV_SEVERITY_INFO, "y" * 100)]
    assert [len(m.text) for m in exact] == [50, 50, 0]


def test_telemetry_at_10_hz_and_heartbeat_at_1_hz_on_the_lockstep_clock() -> None:
    core = fc()
    named = heartbeats = 0
    for k in range(200):
        out = step_all(core, k, 0.0)
        named += len(of_type(out, "NAMED_VALUE_FLOAT"))
        heartbeats += len(of_type(out, "HEARTBEAT"))
    assert named == 20 * 8 and heartbeats == 2


def test_real_time_watchdog_and_backup_timer_on_the_flight_computer_clock() -> None:
    core = FlightComputer({"backup_delay_s": 1.0}, lockstep=False, watchdog_s=0.2)
    core.handle(arm())
    core.clock_step(0)
    tick = 1
    for tick in range(1, 40):  # rising deceleration: entry is detected
        for c in range(3):
            core.handle(sensor(tick * 10_000, 10.0 * tick, c))
        core.clock_step(tick)
    assert core.state.mode == Mode.ENTRY_DETECTED
    entry = core.state.entry_tick
    texts = ""
    for t in range(tick + 1, entry + 101):  # the sensor goes silent
        texts += text_of(core.clock_step(t))
    assert core.counters.watchdog_trips == 1
    assert "sensor watchdog" in texts
    assert core.state.mode == Mode.DEPLOY_COMMANDED
    assert core.state.deploy_tick == entry + 100  # 1 s of flight-computer ticks


def test_real_time_cycle_slips_and_late_frames_are_counted() -> None:
    core = FlightComputer({}, lockstep=False)
    core.clock_step(0)
    out = core.clock_step(4)
    assert core.counters.cycle_slips == 1 and core.counters.slipped_ticks == 3
    assert "cycle slip" in text_of(out)
    core.handle(sensor(50_000, 1.0, 0))
    core.handle(sensor(60_000, 1.0, 0))  # the first was never used
    assert core.counters.late_frames == 1
    core.handle(sensor(55_000, 1.0, 0))
    assert core.counters.stale_frames == 1


def _small_core() -> FlightComputer:
    """A core on fswkit's 10 Hz set, so each mode is a few samples away."""
    from fswkit import SMALL

    return FlightComputer(dict(SMALL))


def _feed(core: FlightComputer, values: list[float]) -> list:
    out: list = []
    for x in values:
        tick = core.state.tick + 1
        for c in range(3):
            out += core.handle(sensor(core.time_usec_of(tick), x, c))
    return out


def _param_set(core: FlightComputer, pid: bytes, value: float) -> list:
    return core.handle(param_set(pid, value))


# the samples that take a core armed at its first tick into each mode
TO_MODE = {Mode.ARMED: [0.0], Mode.ENTRY_DETECTED: [20.0] * 3,
           Mode.PEAK_PASSED: [20.0] * 3 + [60.0, 100.0, 100.0, 80.0, 80.0],
           Mode.DEPLOY_COMMANDED: [20.0] * 3 + [60.0, 100.0, 100.0, 80.0, 80.0, 40.0, 40.0]}


@pytest.mark.parametrize("mode", list(TO_MODE), ids=lambda m: m.name)
def test_param_set_is_refused_in_every_mode_after_arming(mode: Mode) -> None:
    core = _small_core()
    core.handle(arm())
    _feed(core, TO_MODE[mode])
    assert core.state.mode == mode
    out = _param_set(core, b"FSW_RATIO", 0.3)
    assert core.values["deploy_ratio"] == 0.5 and core.params.deploy_ratio == 0.5
    assert core.counters.params_refused == 1 and core.counters.params_set == 0
    assert abs(of_type(out, "PARAM_VALUE")[0].param_value - 0.5) < 1e-7  # the value kept
    assert "refused after arming" in text_of(out)


def test_param_set_is_accepted_again_once_disarmed() -> None:
    core = _small_core()
    core.handle(arm())
    _feed(core, TO_MODE[Mode.ENTRY_DETECTED])
    core.handle(command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0.0))
    _feed(core, [0.0])
    assert core.state.mode == Mode.SAFE
    out = _param_set(core, b"FSW_RATIO", 0.3)
    assert core.params.deploy_ratio == pytest.approx(0.3, rel=1e-7)
    assert core.counters.params_set == 1 and core.counters.params_refused == 0
    assert abs(of_type(out, "PARAM_VALUE")[0].param_value - 0.3) < 1e-7


def test_the_report_carries_the_triggers_summary_and_rows_in_the_closed_loops_layout() -> None:
    """What ``chute sil`` merges: the summary by the flight outcome's names, the event log
    row by row as the closed loop writes it, the readout by the history's names."""
    from flightsw.trigger import Readout, Summary, event_ids, readout, summary
    from sim.closedloop.eventlog import EVENT_COLUMNS

    core = _small_core()
    core.record_readout = True
    core.handle(arm())
    _feed(core, [0.0, 20.0, 20.0, 20.0] + [100.0] * 4 + [80.0, 40.0, 5.0, 5.0, 5.0, 5.0])
    assert core.state.mode == Mode.DEPLOY_COMMANDED
    rep = core.report()
    assert {k: rep[k] for k in Summary._fields} == summary(core.state, core.params)._asdict()
    rows = rep["event_log"]
    assert rows and all(len(r) == len(EVENT_COLUMNS) for r in rows)
    assert all(isinstance(x, float) for r in rows for x in r)
    names = [e.name for r in rows for e in event_ids(int(r[1]))]
    assert names[-1] == "DEPLOY_RATIO" and "ENTRY_DETECTED" in names
    assert all(r[0] == r[2] for r in rows)  # the frame's tick is the event's own
    assert tuple(rep["readout"]) == ("tick", *Readout._fields)
    last = {k: v[-1] for k, v in rep["readout"].items()}
    assert last == {"tick": float(core.state.tick),
                    **{k: float(v) for k, v in readout(core.state, core.params)._asdict().items()}}
