"""Issue 16, the flight-computer side: clock jumps, any uint64 stamp, ports in use, damaged
and concatenated logs (each test fails on the code before the fix)."""

from __future__ import annotations

import json
import math
import socket
from pathlib import Path

import pytest
from hilkit import FcThread, arm, of_type, sensor
from hypothesis import given, settings
from hypothesis import strategies as st

from chute.cli import main
from flightsw.parameters import ParameterError
from flightsw.trigger import Mode
from hil.flight_computer import FlightComputer
from hil.links import LinkError, open_link
from hil.mavlink import MAV, Codec
from hil.tlog import MAX_STAMP_US, TlogWriter, read_tlog

PERIOD_US = 10_000  # 100 Hz


def step_all(core: FlightComputer, t_us: int, x: float, valid: bool = True) -> list:
    out: list = []
    for c in range(3):
        out += core.handle(sensor(t_us, x, c, valid))
    return out


def armed_core(**kw: object) -> FlightComputer:
    core = FlightComputer({"arm_timeout_s": 30.0}, **kw)  # type: ignore[arg-type]
    step_all(core, 0, 0.0)
    core.handle(arm())
    step_all(core, PERIOD_US, 0.0)
    assert core.state.mode == Mode.ARMED
    return core


@pytest.mark.parametrize("x, valid", [(0.0, True), (math.nan, True), (math.nan, False)])
def test_a_frame_stamped_far_ahead_cannot_fast_forward_the_trigger(x: float,
                                                                   valid: bool) -> None:
    core = armed_core()
    tick = core.state.tick
    # one set of frames an hour ahead: before the fix the trigger jumped there and the
    # 30 s arm timeout deployed it before entry
    out = step_all(core, 3600 * 1_000_000, x, valid)
    assert core.state.tick == tick and core.state.mode == Mode.ARMED
    assert core.deploy_tick is None
    assert core.counters.clock_jumps_refused == 3
    jumps = [e for e in core.fc_events if e["name"] == "CLOCK_JUMP"]
    assert len(jumps) == 1 and "refused" in jumps[0]["message"]
    assert of_type(out, "STATUSTEXT")  # the ground hears it once, not once a frame
    assert of_type(out, "HIL_ACTUATOR_CONTROLS") == []
    # the genuine next frames still step
    out = step_all(core, 2 * PERIOD_US, 0.0)
    assert core.state.tick == tick + 1 and of_type(out, "HIL_ACTUATOR_CONTROLS")


def test_the_bound_is_a_parameter_and_a_dropped_frame_is_within_it() -> None:
    core = armed_core(max_advance_s=0.05)  # 5 ticks
    step_all(core, 6 * PERIOD_US, 0.0)  # 5 ticks on: allowed
    assert core.state.tick == 6
    step_all(core, 12 * PERIOD_US, 0.0)  # 6 ticks on: refused
    assert core.state.tick == 6 and core.counters.clock_jumps_refused == 3
    for bad in (0.0, -1.0, math.inf, math.nan, 3601.0):
        with pytest.raises(ParameterError, match="max_advance_s"):
            FlightComputer({}, max_advance_s=bad)


def test_real_time_keeps_its_own_clock() -> None:
    core = FlightComputer({}, lockstep=False)
    core.handle(sensor(3600 * 1_000_000, 1.0, 0))  # a stamp far ahead: only the sample counts
    core.clock_step(0)
    core.clock_step(1)
    assert core.state.tick == 1 and core.counters.clock_jumps_refused == 0


@settings(max_examples=60, deadline=None)
@given(start=st.integers(0, 2**64 - 1 - 400 * PERIOD_US))
def test_any_uint64_sensor_clock_steps_and_every_output_packs(start: int) -> None:
    # a UNIX-epoch stamp, or the last microseconds of the uint64 range: before the fix
    # time_boot_ms (a uint32) overflowed struct.pack and the process exited 1
    core = FlightComputer({})
    codec = Codec(1, 161)
    for k in range(0, 40):
        for _, msg in step_all(core, start + k * PERIOD_US, 0.0):
            codec.pack(msg)
            if msg.get_type() == "NAMED_VALUE_FLOAT":
                assert 0 <= msg.time_boot_ms < 2**32
    assert core.counters.steps == 40 and core.counters.clock_jumps_refused == 0
    assert core.first_time_usec == start


def test_time_boot_ms_is_the_sensor_clocks_milliseconds_modulo_2_32() -> None:
    core = FlightComputer({})
    assert core.time_boot_ms(123) == 1230
    epoch_tick = 1_765_000_000 * 100  # a UNIX-epoch clock at 100 Hz
    assert core.time_boot_ms(epoch_tick) == (epoch_tick * 10) % 2**32
    top = (2**64 - 1) // PERIOD_US
    assert core.time_boot_ms(top) == (top * 10) % 2**32


def test_the_process_logs_a_top_of_range_sensor_clock_as_elapsed_time(tmp_path: Path) -> None:
    # the log's lockstep stamp is the wall base plus the sensor time since the first
    # sample: before the fix base + time_usec overflowed the 8-byte stamp (exit 1)
    path = tmp_path / "top.tlog"
    tlog = TlogWriter(path)
    fc = FcThread(tlog=tlog)
    sim = Codec(200, 1)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(5.0)
    start = 2**64 - 1 - 100 * PERIOD_US
    try:
        for k in range(20):
            frames = [MAV.MAVLink_hil_sensor_message(start + k * PERIOD_US, 1.0, 0, 0, 0, 0, 0,
                                                     0, 0, 0, 0, 0, 0, 0, 1, c)
                      for c in range(3)]
            sock.sendto(b"".join(sim.pack(m) for m in frames), ("127.0.0.1", fc.port))
            reply = Codec(1, 161).decode(bytearray(sock.recv(4096)))
            assert reply.get_type() == "HIL_ACTUATOR_CONTROLS"
            assert reply.time_usec == start + k * PERIOD_US
    finally:
        sock.close()
        report = fc.close()
    assert report["counters"]["steps"] == 20
    stamps = [r.stamp_us for r in read_tlog(path)]
    assert stamps == sorted(stamps) and stamps[-1] - stamps[0] == 19 * PERIOD_US


def test_a_tlog_stamp_beyond_uint64_is_held_at_the_top(tmp_path: Path) -> None:
    w = TlogWriter(tmp_path / "a.tlog")
    pkt = Codec(1, 1).pack(MAV.MAVLink_heartbeat_message(0, 0, 0, 0, 0, 3))
    w.write(2**70, pkt)
    w.write(5, pkt)  # never backwards
    w.close()
    assert [r.stamp_us for r in read_tlog(tmp_path / "a.tlog")] == [MAX_STAMP_US] * 2


def test_a_udp_port_in_use_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    first = open_link("udpin:127.0.0.1:0")
    port = first.local_port()
    try:
        with pytest.raises(LinkError, match="in use"):
            open_link(f"udpin:127.0.0.1:{port}")
        assert main(["fsw", "--link", f"udpin:127.0.0.1:{port}", "--max-run-s", "1"]) == 2
        assert "in use" in capsys.readouterr().err
        # the first still gets the traffic
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.sendto(b"x", ("127.0.0.1", port))
        s.close()
        assert first.recv(1.0) == b"x"
    finally:
        first.close()


def test_a_pty_link_in_use_is_refused_and_a_stale_one_reclaimed(tmp_path: Path) -> None:
    path = tmp_path / "fc.pty"
    live = open_link(f"pty:{path}")
    try:
        with pytest.raises(LinkError, match="in use"):
            open_link(f"pty:{path}")
        assert path.is_symlink()
    finally:
        live.close()
    path.symlink_to(tmp_path / "gone")  # a crashed process's dangling link
    again = open_link(f"pty:{path}")
    again.close()


# ------------------------------------------------------------------- logs


def _log(tmp_path: Path, name: str = "a.tlog", ticks: int = 60) -> Path:
    """A short lockstep log, written as the flight-computer process writes it."""
    path = tmp_path / name
    core = FlightComputer({})
    sim, fc = Codec(200, 1), Codec(1, 161)
    w = TlogWriter(path)
    stamp = 1_000_000
    for _, m in core.boot_messages():
        w.write(stamp, fc.pack(m))
    for k in range(ticks):
        frames = [sensor(k * PERIOD_US, 1.0 + k, c) for c in range(3)]
        with w.batch():
            for m in frames:
                w.write(stamp + k * PERIOD_US, sim.pack(m))
            for m in frames:
                for _, out in core.handle(m):
                    w.write(stamp + k * PERIOD_US, fc.pack(out))
    w.close()
    return path


def test_a_flipped_byte_is_log_damage_not_a_flight_software_difference(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _log(tmp_path)
    assert main(["replay", str(path), "--json"]) == 0
    capsys.readouterr()
    data = bytearray(path.read_bytes())
    records = list(read_tlog(path))
    # a byte inside the payload of an inbound frame half-way through
    offset = sum(8 + len(r.packet) for r in records[:len(records) // 2]) + 8 + 14
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))
    assert main(["replay", str(path)]) == 2
    err = capsys.readouterr().err
    assert "damaged at byte" in err and "not the flight software's" in err
    assert main(["tlog", "summary", str(path), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    # one damaged stretch, however many bytes the scan skipped
    assert any(n.startswith("1 damaged stretch") for n in s["notes"]), s["notes"]


def test_an_empty_log_is_exit_2_for_summary_and_replay(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "empty.tlog"
    path.write_bytes(b"")
    assert main(["tlog", "summary", str(path)]) == 2
    assert main(["replay", str(path)]) == 2
    assert capsys.readouterr().err.count("empty file") == 2


def test_concatenated_logs_are_named_as_sessions(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    a, b = _log(tmp_path, "a.tlog", 30), _log(tmp_path, "b.tlog", 30)
    both = tmp_path / "both.tlog"
    both.write_bytes(a.read_bytes() + b.read_bytes())
    assert main(["tlog", "summary", str(a), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["sessions"] == 1
    assert main(["tlog", "summary", str(both), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["sessions"] == 2 and any("2 flight-computer sessions" in n for n in s["notes"])
    assert main(["replay", str(both)]) == 2
    assert "2 flight-computer sessions" in capsys.readouterr().err
