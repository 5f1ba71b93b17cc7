"""The flight computer's ground interface message by message: who it answers, what each
parameter read and write returns, and every command's acknowledgement."""

from __future__ import annotations

import pytest
from hilkit import arm, command, of_type, param_set, sensor, text_of, wire

from flightsw.parameters import PARAMETERS
from hil.flight_computer import (
    PARAM_ERROR_PERMISSION_DENIED,
    PARAM_ERROR_TYPE_MISMATCH,
    TO_GCS,
    TO_SIM,
    FlightComputer,
)
from hil.mavlink import MAV

BY_NAME = {p.name: p for p in PARAMETERS}


def core() -> FlightComputer:
    return FlightComputer({})


def step(fc: FlightComputer, tick: int) -> list:
    out: list = []
    for c in range(3):
        out += fc.handle(sensor(fc.time_usec_of(tick), 0.0, c))
    return out


def read(fc: FlightComputer, pid: bytes = b"", index: int = -1, target=(1, 161)) -> list:
    return fc.handle(wire(MAV.MAVLink_param_request_read_message(*target, pid, index),
                          system=255))


def set_(fc: FlightComputer, pid: bytes, value: float, target=(1, 161)) -> list:
    return fc.handle(param_set(pid, value, target))


def warnings(out: list) -> list:
    return [m for m in of_type(out, "STATUSTEXT") if m.severity == MAV.MAV_SEVERITY_WARNING]


def test_reads_by_index_cover_the_table_and_refuse_past_its_end() -> None:
    fc = core()
    last = len(PARAMETERS) - 1
    for i in (0, last):
        (v,) = of_type(read(fc, index=i), "PARAM_VALUE")
        assert (v.param_id, v.param_index, v.param_count) == (PARAMETERS[i].param_id, i,
                                                              len(PARAMETERS))
    out = read(fc, index=last + 1)
    assert of_type(out, "PARAM_VALUE") == []
    assert [m.text for m in warnings(out)] == [f"no parameter with index {last + 1}"]
    out = read(fc, pid=b"FSW_NOPE")
    assert [m.text for m in warnings(out)] == ["no parameter FSW_NOPE"]


def test_each_parameter_kind_has_its_wire_type() -> None:
    fc = core()
    for name, kind in (("deploy_ratio", MAV.MAV_PARAM_TYPE_REAL32),
                       ("deploy_vote_m", MAV.MAV_PARAM_TYPE_INT32),
                       ("filter_kind", MAV.MAV_PARAM_TYPE_INT32)):
        (v,) = of_type(read(fc, pid=BY_NAME[name].param_id.encode()), "PARAM_VALUE")
        assert v.param_type == kind, name
    (v,) = of_type(read(fc, pid=b"FSW_FILT_KIND"), "PARAM_VALUE")
    assert v.param_value == 3.0  # the default "median" is choice 3


@pytest.mark.parametrize("target", [(1, 0), (1, 161)])
def test_the_parameter_protocol_answers_its_system_on_its_or_any_component(target) -> None:
    fc = core()
    assert of_type(read(fc, pid=b"FSW_RATIO", target=target), "PARAM_VALUE")
    assert of_type(set_(fc, b"FSW_RATIO", 0.2, target=target), "PARAM_VALUE")
    listed = fc.handle(wire(MAV.MAVLink_param_request_list_message(*target), system=255))
    assert len(of_type(listed, "PARAM_VALUE")) == len(PARAMETERS)


@pytest.mark.parametrize("target", [(1, 7), (2, 161), (2, 0), (0, 0)])
def test_the_parameter_protocol_ignores_other_addresses(target) -> None:
    fc = core()
    assert read(fc, pid=b"FSW_RATIO", target=target) == []
    assert set_(fc, b"FSW_RATIO", 0.2, target=target) == []
    assert fc.handle(wire(MAV.MAVLink_param_request_list_message(*target), system=255)) == []
    assert fc.values.get("deploy_ratio", 0.12) == 0.12 and fc.counters.params_refused == 0


def test_parameter_writes_by_kind() -> None:
    fc = core()
    set_(fc, b"FSW_FILT_KIND", 0.0)
    assert fc.values["filter_kind"] == "none" and fc.params.filter_kind == 0
    set_(fc, b"FSW_FILT_KIND", 3.0)
    assert fc.values["filter_kind"] == "median"
    set_(fc, b"FSW_VOTE_N", 7.0)
    assert fc.values["deploy_vote_n"] == 7 and isinstance(fc.values["deploy_vote_n"], int)
    assert fc.params.deploy_vote_n == 7
    assert fc.counters.params_set == 3 and fc.counters.params_refused == 0
    for pid, value in ((b"FSW_FILT_KIND", 4.0), (b"FSW_FILT_KIND", -1.0),
                       (b"FSW_FILT_KIND", 1.5), (b"FSW_VOTE_N", 6.5), (b"FSW_NOPE", 1.0)):
        out = set_(fc, pid, value)
        assert warnings(out), (pid, value)
    assert fc.counters.params_refused == 5 and fc.counters.params_set == 3
    assert fc.values["filter_kind"] == "median" and fc.values["deploy_vote_n"] == 7
    assert "PARAM_SET: no parameter FSW_NOPE" in text_of(out)


def test_commands_for_another_system_are_counted_and_ignored() -> None:
    fc = core()
    for _ in range(2):
        assert fc.handle(command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, target=(9, 161))) == []
    assert fc.counters.commands_not_for_us == 2
    step(fc, 0)
    assert fc.state.mode == 0  # still safe


def test_every_acknowledgement_names_the_command_and_its_sender() -> None:
    fc = core()
    msg = wire(MAV.MAVLink_command_long_message(1, 161, MAV.MAV_CMD_NAV_TAKEOFF, 0, 0.0, 0,
                                                0, 0, 0, 0, 0), system=255, component=190)
    (ack,) = of_type(fc.handle(msg), "COMMAND_ACK")
    assert (ack.command, ack.result, ack.progress, ack.result_param2) == (
        MAV.MAV_CMD_NAV_TAKEOFF, MAV.MAV_RESULT_UNSUPPORTED, 0, 0)
    assert (ack.target_system, ack.target_component) == (255, 190)
    (ack,) = of_type(fc.handle(command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 7.0)),
                     "COMMAND_ACK")  # no such arm value
    assert ack.result == MAV.MAV_RESULT_DENIED
    assert fc.counters.commands_denied == 2 and fc.counters.commands_accepted == 0


def test_an_arm_for_the_broadcast_component_is_denied_with_a_warning() -> None:
    fc = core()
    out = fc.handle(command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, target=(1, 0)))
    assert [a.result for a in of_type(out, "COMMAND_ACK")] == [MAV.MAV_RESULT_DENIED]
    assert [m.severity for m in of_type(out, "STATUSTEXT")] == [MAV.MAV_SEVERITY_WARNING]
    assert "denied: not addressed to 1/161" in text_of(out)
    step(fc, 0)
    assert fc.state.mode == 0


def test_queued_commands_are_each_acknowledged_at_the_step() -> None:
    fc = core()
    fc.handle(arm())
    fc.handle(command(MAV.MAV_CMD_DO_PARACHUTE, MAV.PARACHUTE_DISABLE))
    # a retransmission of a command still waiting for its step gets no second answer
    assert fc.handle(command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, confirmation=1)) == []
    acks = of_type(step(fc, 0), "COMMAND_ACK")
    assert [(a.command, a.result) for a in acks] == [
        (MAV.MAV_CMD_COMPONENT_ARM_DISARM, MAV.MAV_RESULT_ACCEPTED),
        (MAV.MAV_CMD_DO_PARACHUTE, MAV.MAV_RESULT_ACCEPTED)]
    assert fc.counters.commands_accepted == 2 and fc.state.inhibited
    # refused by the trigger: arming again is "not now", a release while inhibited "no"
    fc.handle(arm())
    fc.handle(command(MAV.MAV_CMD_DO_PARACHUTE, MAV.PARACHUTE_RELEASE))
    acks = of_type(step(fc, 1), "COMMAND_ACK")
    assert [a.result for a in acks] == [MAV.MAV_RESULT_TEMPORARILY_REJECTED,
                                        MAV.MAV_RESULT_DENIED]
    assert fc.counters.commands_denied == 2 and fc.counters.commands_accepted == 2


def test_a_new_command_replaces_the_remembered_answer() -> None:
    fc = core()
    fc.handle(arm())
    step(fc, 0)
    fc.handle(command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1.0))  # sent afresh, not a retry
    # its retry before the step waits for the new answer, not the old "accepted"
    assert fc.handle(command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, confirmation=1)) == []
    (ack,) = of_type(step(fc, 1), "COMMAND_ACK")
    assert ack.result == MAV.MAV_RESULT_TEMPORARILY_REJECTED  # already armed
    again = fc.handle(command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, confirmation=1))
    assert [m.result for m in of_type(again, "COMMAND_ACK")] == [
        MAV.MAV_RESULT_TEMPORARILY_REJECTED]


def test_a_param_set_of_another_type_is_answered_with_param_error() -> None:
    fc = core()
    out = fc.handle(param_set(b"FSW_BACKUP_S", 40.0, kind=MAV.MAV_PARAM_TYPE_INT32), TO_GCS)
    # the reason is a STATUSTEXT in MAVLink 2 chunks (it is over 50 characters)
    assert [(dest, m.get_type()) for dest, m in out[:3]] == [
        (TO_GCS, "PARAM_ERROR"), (TO_GCS, "PARAM_VALUE"), (TO_GCS, "STATUSTEXT")]
    assert {m.get_type() for _, m in out[2:]} == {"STATUSTEXT"}
    err = out[0][1]
    index = PARAMETERS.index(BY_NAME["backup_delay_s"])
    assert (err.target_system, err.target_component, err.param_id, err.param_index,
            err.error) == (255, 1, "FSW_BACKUP_S", index, PARAM_ERROR_TYPE_MISMATCH)
    assert out[1][1].param_index == index and out[1][1].param_value == 25.0
    assert text_of(out) == ("PARAM_SET FSW_BACKUP_S: sent as INT32, the parameter is REAL32; "
                            "refused, not reinterpreted")
    assert fc.counters.params_refused == 1 and "backup_delay_s" not in fc.values


def test_the_rate_is_refused_from_the_first_frame_received() -> None:
    fc = core()
    fc.handle(sensor(0, 1.0, 0))  # one channel of three: received, nothing stepped yet
    out = fc.handle(param_set(b"FSW_RATE_HZ", 50.0), TO_GCS)
    assert [m.get_type() for _, m in out[:3]] == ["PARAM_ERROR", "PARAM_VALUE", "STATUSTEXT"]
    assert [d for d, m in out if m.get_type() != "STATUSTEXT"] == [TO_GCS, TO_GCS]
    err = out[0][1]
    assert (err.param_id, err.error) == ("FSW_RATE_HZ", PARAM_ERROR_PERMISSION_DENIED)
    assert text_of(out) == ("PARAM_SET FSW_RATE_HZ: the sensor clock's rate cannot change "
                            "once the sensor stream has begun (restart the flight computer "
                            "with the new rate)")
    assert fc.rate_hz == 100.0


@pytest.mark.parametrize("source", [TO_SIM, TO_GCS])
def test_every_answer_goes_to_the_link_its_request_came_on(source: str) -> None:
    fc = core()
    reqs = [wire(MAV.MAVLink_param_request_read_message(1, 161, b"FSW_RATIO", -1), system=255),
            wire(MAV.MAVLink_param_request_list_message(1, 161), system=255),
            param_set(b"FSW_RATIO", 0.2), param_set(b"FSW_RATIO", 12.0),
            param_set(b"FSW_VOTE_N", 2.0, kind=MAV.MAV_PARAM_TYPE_REAL32),
            command(MAV.MAV_CMD_NAV_TAKEOFF, 0.0),
            command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, target=(1, 0)),
            command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 7.0)]
    for msg in reqs:
        out = fc.handle(msg, source)
        assert out and {d for d, m in out if m.get_type() != "STATUSTEXT"} == {source}, msg
    # a queued command is acknowledged at the step that applies it, on its own link, not
    # the sensor link whose frame triggered the step
    assert fc.handle(command(MAV.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), source) == []
    acks = [(d, m) for d, m in step(fc, 0) if m.get_type() == "COMMAND_ACK"]
    assert [(d, m.result) for d, m in acks] == [(source, MAV.MAV_RESULT_ACCEPTED)]
