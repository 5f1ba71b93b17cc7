"""Issue 26, the flight-computer side: a signed packet replayed across links, a datagram
that redirects a listening link, PARAM_SET of the wrong type, a clock changed mid-stream,
channels stamped apart within one tick, a log that cannot be written, FIFOs, sparse and
record-less logs, an existing log (each test fails on the code before its fix)."""

from __future__ import annotations

import errno
import json
import os
import resource
import signal
import socket
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from hilkit import FcThread, arm, of_type, param_set, sensor, text_of

from chute.cli import main
from flightsw.parameters import PARAMETERS_BY_ID
from flightsw.trigger import Mode
from hil.endpoint import Endpoint
from hil.flight_computer import PARAM_ERROR_TYPE_MISMATCH, FlightComputer
from hil.links import open_link
from hil.mavlink import MAV, UPDATED_XACC, AllowList, Codec, Framer, LinkStats, SigningState
from hil.sil import SIM_ACCEPTS, free_udp_port, write_params_toml
from hil.simulator import SimOptions, simulate
from sim.closedloop.flight import run
from sim.closedloop.scenario import load_scenario

KEY = bytes(range(32))
PERIOD_US = 10_000  # 100 Hz


def _inhibit_command(p1: float = 0.0) -> Any:
    return MAV.MAVLink_command_long_message(1, 161, MAV.MAV_CMD_DO_PARACHUTE, 0, p1, 0, 0, 0,
                                            0, 0, 0)


def test_a_signed_packet_one_link_accepted_is_a_replay_on_another() -> None:
    shared = SigningState(KEY)
    stats = {"gcs": LinkStats(), "sim": LinkStats()}
    rx = {"gcs": Framer(Codec(1, 161, link_id=1, signing=shared), stats["gcs"]),
          "sim": Framer(Codec(1, 161, link_id=0, signing=shared), stats["sim"])}
    ground = Codec(255, 190, KEY)
    captured = ground.pack(_inhibit_command())
    assert len(rx["gcs"].feed(captured, end_of_datagram=True)) == 1
    # the same bytes on the other link: before the fix each link kept its own timestamps,
    # so this was a new stream there and was accepted
    assert rx["sim"].feed(captured, end_of_datagram=True) == []
    assert stats["sim"].replayed == 1 and stats["sim"].rejected() == 1
    # and on its own link, as before
    assert rx["gcs"].feed(captured, end_of_datagram=True) == []
    assert stats["gcs"].replayed == 1
    # a fresh packet of the same sender is good on either link
    assert len(rx["sim"].feed(ground.pack(_inhibit_command()), end_of_datagram=True)) == 1


def test_links_sharing_a_state_sign_with_their_own_link_ids() -> None:
    shared = SigningState(KEY)
    a, b = Codec(1, 161, link_id=0, signing=shared), Codec(1, 161, link_id=1, signing=shared)
    hb = MAV.MAVLink_heartbeat_message(0, 0, 0, 0, 0, 3)
    pa, pb, pa2 = a.pack(hb), b.pack(hb), a.pack(hb)
    assert (pa[-13], pb[-13], pa2[-13]) == (0, 1, 0)

    def stamp(p: bytes) -> int:
        return int.from_bytes(p[-12:-6], "little")

    assert stamp(pa) < stamp(pb) < stamp(pa2)  # one clock, rising across the links
    rx = Framer(Codec(200, 1, KEY), LinkStats())
    assert len(rx.feed(pa + pb + pa2, end_of_datagram=True)) == 3


class _Peer:
    """A UDP socket that speaks MAVLink to one port."""

    def __init__(self, port: int, system: int, component: int, key: bytes | None) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(10.0)
        self.addr = ("127.0.0.1", port)
        self.codec = Codec(system, component, key)
        self.framer = Framer(Codec(system, component, key), LinkStats())

    def send(self, *msgs: Any) -> bytes:
        data = b"".join(self.codec.pack(m) for m in msgs)
        self.sock.sendto(data, self.addr)
        return data

    def wait_for(self, kind: str) -> Any:
        while True:
            for m in self.framer.feed(self.sock.recv(65536), end_of_datagram=True):
                if m.get_type() == kind:
                    return m

    def close(self) -> None:
        self.sock.close()


def _frames(k: int) -> list[Any]:
    return [MAV.MAVLink_hil_sensor_message(k * PERIOD_US, 0.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                                           0, UPDATED_XACC, c) for c in range(3)]


def test_a_ground_command_replayed_onto_the_sensor_link_cannot_inhibit_the_trigger() -> None:
    fc = FcThread(key=KEY)
    sim = _Peer(fc.port, 200, 1, KEY)
    ground = _Peer(fc.gcs_link.local_port(), 255, 190, KEY)
    attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    read = MAV.MAVLink_param_request_read_message(1, 161, b"FSW_RATE_HZ", -1)
    try:
        def step(k: int) -> None:
            sim.send(*_frames(k))
            sim.wait_for("HIL_ACTUATOR_CONTROLS")

        # the operator inhibits and later releases; the INHIBIT's bytes are captured
        captured = ground.send(_inhibit_command(float(MAV.PARACHUTE_DISABLE)), read)
        ground.wait_for("PARAM_VALUE")  # the command is queued for the next step
        step(0)
        assert ground.wait_for("COMMAND_ACK").result == MAV.MAV_RESULT_ACCEPTED
        ground.send(_inhibit_command(float(MAV.PARACHUTE_ENABLE)), read)
        ground.wait_for("PARAM_VALUE")
        step(1)
        assert ground.wait_for("COMMAND_ACK").result == MAV.MAV_RESULT_ACCEPTED
        # the attacker, with no key, replays the captured INHIBIT onto the sensor port
        attacker.sendto(captured, ("127.0.0.1", fc.port))
        step(2)
        step(3)
    finally:
        for s in (sim, ground):
            s.close()
        attacker.close()
        report = fc.close()
    assert not fc.core.state.inhibited
    sim_link = report["links"]["sim"]
    assert sim_link["replayed"] + sim_link["system_not_allowed"] >= 1
    assert report["counters"]["commands_accepted"] == 2


@pytest.mark.parametrize("system, accepted", [(200, True), (255, False)])
def test_the_sensor_link_takes_commands_only_from_the_simulator(system: int,
                                                                accepted: bool) -> None:
    fc = FcThread()  # unsigned: only the role decides
    sim = _Peer(fc.port, 200, 1, None)
    other = _Peer(fc.port, system, 190, None)
    try:
        other.send(MAV.MAVLink_command_long_message(1, 161, MAV.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                                    1.0, 0, 0, 0, 0, 0, 0))
        for k in range(2):
            sim.send(*_frames(k))
            sim.wait_for("HIL_ACTUATOR_CONTROLS")
    finally:
        sim.close()
        other.close()
        report = fc.close()
    assert (fc.core.state.mode == Mode.ARMED) is accepted
    assert report["links"]["sim"]["system_not_allowed"] == (0 if accepted else 1)


def test_the_ground_link_takes_packets_only_from_the_ground_station() -> None:
    fc = FcThread()
    sim_on_gcs = _Peer(fc.gcs_link.local_port(), 200, 1, None)
    sim = _Peer(fc.port, 200, 1, None)
    try:
        sim_on_gcs.send(param_set(b"FSW_RATIO", 0.3, system=200))
        sim.send(*_frames(0))
        sim.wait_for("HIL_ACTUATOR_CONTROLS")
        sim.send(*_frames(1))
        sim.wait_for("HIL_ACTUATOR_CONTROLS")
    finally:
        sim.close()
        sim_on_gcs.close()
        report = fc.close()
    assert fc.core.values.get("deploy_ratio", 0.12) == 0.12
    assert report["links"]["gcs"]["system_not_allowed"] == 1


def test_a_listening_link_answers_only_a_sender_whose_packet_passed_every_check() -> None:
    link = open_link("udpin:127.0.0.1:0")
    ep = Endpoint(link, Codec(1, 161, KEY), AllowList(None, frozenset({200})))
    port = link.local_port()
    socks = {name: socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
             for name in ("sim", "junk", "unsigned", "refused")}
    for s in socks.values():
        s.bind(("127.0.0.1", 0))
        s.settimeout(5.0)
    hb = MAV.MAVLink_heartbeat_message(0, 0, 0, 0, 0, 3)
    try:
        socks["sim"].sendto(Codec(200, 1, KEY).pack(hb), ("127.0.0.1", port))
        assert len(ep.receive(5.0)) == 1
        for name, data in (("junk", b"x"), ("unsigned", Codec(200, 1).pack(hb)),
                           ("refused", Codec(99, 1, KEY).pack(hb))):
            socks[name].sendto(data, ("127.0.0.1", port))
            assert ep.receive(5.0) == [], name
            # before the fix the reply went to whoever sent last
            ep.send([hb])
            assert socks["sim"].recv(4096), name
        for name in ("junk", "unsigned", "refused"):
            socks[name].settimeout(0.0)
            with pytest.raises(BlockingIOError):
                socks[name].recv(4096)
    finally:
        for s in socks.values():
            s.close()
        link.close()
    assert ep.stats.junk_bytes == 1 and ep.stats.unsigned_rejected == 1
    assert ep.stats.system_not_allowed == 1


def _ground_set(core: FlightComputer, pid: bytes, value: float, kind: int) -> list:
    return core.handle(param_set(pid, value, kind=kind))


def test_a_parameter_set_with_another_type_is_refused_not_reinterpreted() -> None:
    core = FlightComputer({})
    # FSW_BACKUP_S (REAL32) sent as an INT32 of 40, bytewise: the float bits of 40
    bytewise_40 = float.fromhex("0x1.4p-145")  # 40 * 2^-149, the subnormal 5.6e-44
    out = _ground_set(core, b"FSW_BACKUP_S", bytewise_40, MAV.MAV_PARAM_TYPE_INT32)
    (err,) = of_type(out, "PARAM_ERROR")
    assert err.error == PARAM_ERROR_TYPE_MISMATCH
    assert err.param_id == "FSW_BACKUP_S" and (err.target_system, err.target_component) == (
        255, 1)
    assert "backup_delay_s" not in core.values
    assert core.params.backup_delay_ticks == FlightComputer({}).params.backup_delay_ticks
    assert core.counters.params_refused == 1 and core.counters.params_set == 0
    assert "sent as INT32, the parameter is REAL32" in text_of(out)
    (kept,) = of_type(out, "PARAM_VALUE")
    assert kept.param_value == PARAMETERS_BY_ID["FSW_BACKUP_S"].default
    # an integer parameter sent as REAL32 is refused the same way
    out = _ground_set(core, b"FSW_VOTE_N", 7.0, MAV.MAV_PARAM_TYPE_REAL32)
    assert of_type(out, "PARAM_ERROR")[0].error == PARAM_ERROR_TYPE_MISMATCH
    assert "deploy_vote_n" not in core.values
    # the right type is accepted
    out = _ground_set(core, b"FSW_BACKUP_S", 40.0, MAV.MAV_PARAM_TYPE_REAL32)
    assert core.values["backup_delay_s"] == 40.0 and of_type(out, "PARAM_ERROR") == []


def _step_all(core: FlightComputer, t_us: int, x: float = 0.0) -> list:
    out: list = []
    for c in range(3):
        out += core.handle(sensor(t_us, x, c))
    return out


def test_the_sample_rate_cannot_change_once_the_stream_has_begun() -> None:
    core = FlightComputer({})
    out = _ground_set(core, b"FSW_RATE_HZ", 50.0, MAV.MAV_PARAM_TYPE_REAL32)
    assert core.rate_hz == 50.0 and of_type(out, "PARAM_ERROR") == []  # before: allowed
    core = FlightComputer({})
    _step_all(core, 0)
    _step_all(core, PERIOD_US)
    out = _ground_set(core, b"FSW_RATE_HZ", 1.0, MAV.MAV_PARAM_TYPE_REAL32)
    assert of_type(out, "PARAM_ERROR")[0].error == MAV.MAV_PARAM_ERROR_PERMISSION_DENIED
    assert core.rate_hz == 100.0 and "cannot change" in text_of(out)
    # before the fix every later frame rounded to a passed tick: the computer wedged
    for k in range(2, 12):
        assert of_type(_step_all(core, k * PERIOD_US), "HIL_ACTUATOR_CONTROLS"), k
    assert core.counters.steps == 12 and core.counters.stale_frames == 0


def test_channels_stamped_apart_within_one_tick_are_one_sample() -> None:
    core = FlightComputer({})
    core.handle(arm())
    for k in range(20):
        out: list = []
        for c in range(3):
            out += core.handle(sensor(k * PERIOD_US + c, 0.0, c))  # t, t+1, t+2 us
        (reply,) = of_type(out, "HIL_ACTUATOR_CONTROLS")
        assert reply.time_usec == k * PERIOD_US + 2  # the newest stamp of the set
    assert core.counters.steps == 20 and core.state.tick == 19
    assert core.state.mode == Mode.ARMED
    # a re-send of the stepped tick is answered again, not stepped twice
    out = core.handle(sensor(19 * PERIOD_US, 0.0, 0))
    assert of_type(out, "HIL_ACTUATOR_CONTROLS") and core.counters.steps == 20
    assert core.counters.duplicate_frames == 1



def _limited_fsw_process(port: int, tlog: Path, values_file: Path, limit_bytes: int
                         ) -> subprocess.Popen[str]:
    """``chute fsw`` in a child that may write at most ``limit_bytes`` to any file (the OS
    refuses the rest, as a full disk does: EFBIG here, ENOSPC there)."""
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    return subprocess.Popen(
        [sys.executable, "-m", "chute", "fsw", "--link", f"udpin:127.0.0.1:{port}", "--gcs",
         "udpout:127.0.0.1:9", "--params", str(values_file), "--tlog", str(tlog), "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        preexec_fn=limit)


def test_a_log_that_cannot_be_written_never_stops_the_flight_computer(tmp_path: Path) -> None:
    scenario = load_scenario("nominal")
    ref = run(scenario)
    params = tmp_path / "fsw.toml"
    write_params_toml(scenario.fsw_values, params)
    port = free_udp_port()
    tlog = tmp_path / "full.tlog"
    child = _limited_fsw_process(port, tlog, params, 16 * 1024)
    link = open_link(f"udpout:127.0.0.1:{port}")
    try:
        ep = Endpoint(link, Codec(200, 1), AllowList(SIM_ACCEPTS, frozenset({1})))
        # before the fix the child died of the first refused write (OSError out of
        # run_flight_computer) and this lockstep flight lost its flight computer
        result = simulate(scenario, ep, SimOptions(reply_timeout_s=0.2, max_resends=50))
    finally:
        link.close()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=60)
    assert child.returncode == 0, err
    report = json.loads(out)
    assert result.outcome.deploy_tick == ref.deploy_tick == report["deploy_tick"]
    failures = report["tlog_failures"]
    assert failures["write_failures"] > 0 and failures["records_lost"] > 0
    assert failures["error"] == os.strerror(errno.EFBIG)
    assert report["counters"]["log_write_failures"] == 1  # one event for the run of failures
    (event,) = [e for e in report["fc_events"] if e["name"] == "LOG_WRITE_FAILED"]
    assert "flying on" in event["message"]
    assert "write(s) failed" in err and "the flight went on" in err
    assert 0 < tlog.stat().st_size <= 16 * 1024



def _cli(argv: list[str], timeout_s: float = 120.0) -> subprocess.CompletedProcess[str]:
    """The console command in a child, with a timeout: a hang fails instead of stalling."""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    return subprocess.run([sys.executable, "-m", "chute", *argv], capture_output=True,
                          text=True, timeout=timeout_s, env=env)


@pytest.mark.parametrize("argv", [["tlog", "summary", "{log}"],
                                  ["tlog", "export", "{log}", "--out", "{out}"],
                                  ["replay", "{log}"]])
def test_a_fifo_is_refused_as_a_log_instead_of_hanging(tmp_path: Path, argv: list[str]) -> None:
    fifo = tmp_path / "log.tlog"
    os.mkfifo(fifo)
    out = tmp_path / "x.csv"
    r = _cli([a.format(log=fifo, out=out) for a in argv], timeout_s=60)
    assert r.returncode == 2 and "not a regular file" in r.stderr
    assert not out.exists()


@pytest.mark.parametrize("option", ["--history", "--plot"])
def test_an_output_that_is_a_fifo_is_refused_before_the_run(tmp_path: Path,
                                                            option: str) -> None:
    fifo = tmp_path / ("out.csv" if option == "--history" else "out.png")
    os.mkfifo(fifo)
    r = _cli(["run", option, str(fifo)], timeout_s=60)
    assert r.returncode == 2 and f"{option} {fifo}: is not a regular file" in r.stderr


def _record(stamp: int) -> bytes:
    return struct.pack(">Q", stamp) + Codec(200, 1).pack(
        MAV.MAVLink_heartbeat_message(0, 0, 0, 0, 0, 3))


#: Runs the console command and reports its own peak resident set: VmHWM of its memory
#: map, which starts afresh at exec (ru_maxrss does not: it carries the forking
#: process's peak, gigabytes for a test process that compiled the kernel).
PEAK_RSS = """
import sys
from chute.cli import main
try:
    code = main(sys.argv[1:])
finally:
    hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM:")][0]
    print("PEAK_KB", int(hwm.split()[1]), file=sys.stderr)
sys.exit(code)
"""


def _peak_rss_mb(argv: list[str]) -> tuple[int, float, str]:
    """Run the console command in a child; its exit code, its own peak resident set (MB),
    its stderr."""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    r = subprocess.run([sys.executable, "-c", PEAK_RSS, *argv], capture_output=True,
                       text=True, env=env, timeout=300)
    peak = [line for line in r.stderr.splitlines() if line.startswith("PEAK_KB")]
    assert peak, r.stderr
    return r.returncode, int(peak[-1].split()[1]) / 1024, r.stderr


def test_a_sparse_gigabyte_is_refused_at_its_first_record(tmp_path: Path) -> None:
    zeros = tmp_path / "zeros.tlog"
    with zeros.open("wb") as f:
        f.truncate(1 << 30)  # sparse: no disk used
    code, rss_mb, err = _peak_rss_mb(["tlog", "summary", str(zeros)])
    assert code == 2 and "not a MAVLink 2 telemetry log" in err
    # before the fix the whole gigabyte was read first (1,051 MB resident)
    assert rss_mb < 300


def test_a_damaged_gigabyte_between_records_is_skipped_in_bounded_memory(tmp_path: Path
                                                                         ) -> None:
    log = tmp_path / "gap.tlog"
    first, last = _record(1), _record(2)
    with log.open("wb") as f:
        f.write(first)
        f.truncate(len(first) + (1 << 30))
        f.seek(0, 2)
        f.write(last)
    code, rss_mb, err = _peak_rss_mb(["tlog", "summary", str(log)])
    assert code == 0, err
    assert rss_mb < 300  # the damaged stretch's pages are released as it is searched


@pytest.mark.parametrize("content", [b"", struct.pack(">Q", 7), _record(1)[:-1]],
                         ids=["empty", "stamp-only", "cut-first-record"])
@pytest.mark.parametrize("argv", [["tlog", "summary"], ["tlog", "export"], ["replay"]])
def test_a_log_without_one_whole_record_is_refused_by_every_reader(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes,
        argv: list[str]) -> None:
    log = tmp_path / "short.tlog"
    log.write_bytes(content)
    out = tmp_path / "rows.csv"
    extra = ["--out", str(out)] if argv[-1] == "export" else []
    assert main([*argv, str(log), *extra]) == 2
    err = capsys.readouterr().err
    assert ("empty file" if content == b"" else "no whole MAVLink 2 record") in err
    assert not out.exists()


def test_an_existing_log_is_refused_unless_asked_to_overwrite(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "flight.tlog"
    log.write_bytes(b"a previous flight")
    for argv in (["fsw", "--link", "udpin:127.0.0.1:0", "--max-run-s", "0.2"], ["sil"],
                 ["simulate", "--link", "udpout:127.0.0.1:9"]):
        assert main([*argv, "--tlog", str(log)]) == 2, argv
        assert "exists (a previous flight's log?)" in capsys.readouterr().err
        assert log.read_bytes() == b"a previous flight"
    assert main(["fsw", "--link", "udpin:127.0.0.1:0", "--max-run-s", "0.2", "--tlog", str(log),
                 "--overwrite-tlog"]) == 0
    assert log.read_bytes() != b"a previous flight" and log.stat().st_size > 0


def test_every_tick_of_the_real_time_clock_is_stepped_or_counted_as_slipped() -> None:
    core = FlightComputer({}, lockstep=False)
    core.clock_step(3)  # the loop first stepped 3 ticks after its clock started
    core.clock_step(4)
    core.clock_step(9)
    c = core.counters
    assert (c.steps, c.cycle_slips, c.slipped_ticks) == (3, 2, 3 + 4)
    assert c.steps + c.slipped_ticks == core.state.tick + 1
    assert [e["name"] for e in core.fc_events] == ["CYCLE_SLIP", "CYCLE_SLIP"]


def test_the_real_time_oracle_widens_only_by_what_the_host_took() -> None:
    from flightsw.parameters import build_params
    from hil.link_faults import real_time_checks

    params = build_params({})  # a 5-sample vote window, a 5-sample filter

    def report(sample: int, fc: int, events: list[dict]) -> dict:
        return {"deploy_tick": fc, "deploy_sample_tick": sample, "fc_events": events}

    def passed(rep: dict, plant: int) -> list[bool]:
        return [c.passed for c in real_time_checks(rep, plant, 5423, params)]

    # the clock's phase alone (its tick two off, its sample on time) is no failure
    assert passed(report(5423, 5421, []), 5424) == [True, True]
    # a decision three samples off with nothing lost fails; with two samples of its
    # window lost (two late ticks) it is within bounds, with two outside the window not
    assert passed(report(5426, 5426, []), 5427) == [False, True]
    late = [{"tick": t, "name": "LATE_FRAME"} for t in (5420, 5424)]
    assert passed(report(5426, 5426, late), 5427) == [True, True]
    far = [{"tick": t, "name": "LATE_FRAME"} for t in (5300, 5310)]
    assert passed(report(5426, 5426, far), 5427) == [False, True]
    # the plant cannot act before the sample; late by a stall of the deciding step only
    assert passed(report(5423, 5423, []), 5422)[1] is False
    assert passed(report(5423, 5423, []), 5428)[1] is False
    slip = [{"tick": 5423, "name": "CYCLE_SLIP", "ticks": 3}]
    assert passed(report(5423, 5423, slip), 5428) == [True, True]
