"""Software-in-the-loop, .tlog replay and the HIL CLI, end to end on loopback.

The SIL oracle is the in-process run: ``chute sil --json`` must report every
field of ``chute run --json`` identically (deploy tick, conditions, events,
faults, counters), noise and faults included.
"""

from __future__ import annotations

import json
import os
import random
import socket
import struct
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from hilkit import FcThread

from chute.cli import main
from hil.endpoint import Endpoint
from hil.link_faults import flip_one_deploy_output
from hil.links import open_link
from hil.mavlink import MAV, Codec
from hil.sil import SIM_ACCEPTS
from hil.simulator import SimOptions, simulate
from hil.tlog import read_tlog
from sim.closedloop.flight import run
from sim.closedloop.scenario import load_scenario


def cli_json(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, Any]:
    code = main(list(argv))
    out = capsys.readouterr().out
    return code, strict_json(out) if out.strip().startswith("{") else out


def strict_json(text: str) -> Any:
    """RFC 8259 JSON: NaN and Infinity (which json.loads accepts) fail the test."""
    def refuse(constant: str) -> Any:
        raise AssertionError(f"--json printed {constant}, which is not JSON")

    return json.loads(text, parse_constant=refuse)


@pytest.mark.parametrize("scenario", ["nominal", "F2", "F6", "F11", "F12"])
def test_sil_reports_exactly_what_chute_run_reports(capsys: pytest.CaptureFixture[str],
                                                     scenario: str) -> None:
    code_run, ref = cli_json(capsys, "run", "--scenario", scenario, "--json")
    code_sil, got = cli_json(capsys, "sil", "--scenario", scenario, "--json")
    record = got.pop("sil")
    assert code_sil == code_run
    assert got == ref
    assert record["simulator"]["resends"] == 0
    assert record["flight_computer"]["steps"] == ref["counters"]["ticks"] - record[
        "simulator"]["dropped_by_scenario"]


ALL_SCENARIOS = sorted(p.stem for p in (Path(__file__).resolve().parents[2] / "configs" /
                                       "scenarios").glob("*.toml"))


@pytest.mark.slow
@pytest.mark.parametrize("scenario", [s for s in ALL_SCENARIOS
                                      if s not in ("nominal", "F2", "F6", "F11", "F12")])
def test_sil_equals_chute_run_for_every_scenario(capsys: pytest.CaptureFixture[str],
                                                 scenario: str) -> None:
    code_run, ref = cli_json(capsys, "run", "--scenario", scenario, "--json")
    code_sil, got = cli_json(capsys, "sil", "--scenario", scenario, "--json")
    got.pop("sil")
    assert (code_sil, got) == (code_run, ref)


@pytest.fixture(scope="module")
def f6_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("tlog") / "f6.tlog"
    assert main(["sil", "--scenario", "F6", "--tlog", str(path), "--json"]) == 0
    return path


def test_replay_of_a_sil_log_is_identical_at_any_speed(capsys: pytest.CaptureFixture[str],
                                                       f6_log: Path) -> None:
    code, rep = cli_json(capsys, "replay", str(f6_log), "--json")
    assert code == 0 and rep["identical"] and rep["first_difference"] is None
    assert rep["deploy_tick"] == run(load_scenario("F6")).deploy_tick
    assert rep["outputs_compared"] > 7000
    code, paced = cli_json(capsys, "replay", str(f6_log), "--speed", "400", "--json")
    assert code == 0 and paced == rep


def test_replay_reports_the_first_difference_and_exits_1(
        capsys: pytest.CaptureFixture[str], f6_log: Path, tmp_path: Path) -> None:
    bad = tmp_path / "tampered.tlog"
    tick = flip_one_deploy_output(f6_log, bad, 3000)
    code, rep = cli_json(capsys, "replay", str(bad), "--json")
    assert code == 1 and not rep["identical"]
    d = rep["first_difference"]
    assert d["message"] == "HIL_ACTUATOR_CONTROLS" and d["field"] == "controls"
    assert d["tick"] == tick
    code, text = cli_json(capsys, "replay", str(bad))
    assert code == 1 and f"FIRST DIFFERENCE at tick {tick}" in text


def test_truncated_log_replays_to_its_last_whole_packet(capsys: pytest.CaptureFixture[str],
                                                         f6_log: Path, tmp_path: Path) -> None:
    data = f6_log.read_bytes()
    cut = tmp_path / "cut.tlog"
    cut.write_bytes(data[: len(data) // 2 + 7])
    code, rep = cli_json(capsys, "replay", str(cut), "--json")
    assert code == 0 and rep["identical"] and rep["truncated"]
    assert any("trailing bytes" in n for n in rep["notes"])


def test_tlog_summary(capsys: pytest.CaptureFixture[str], f6_log: Path) -> None:
    code, s = cli_json(capsys, "tlog", "summary", str(f6_log), "--json")
    assert code == 0
    ticks = run(load_scenario("F6")).counters["ticks"]
    assert s["counts"]["HIL_ACTUATOR_CONTROLS"] == ticks
    assert s["counts"]["HIL_SENSOR"] == 3 * ticks
    assert s["sequence_gaps"] == 0
    assert abs(s["duration_s"] - (ticks - 1) / 100) < 0.02
    texts = [e["text"] for e in s["events"]]
    assert texts[0].startswith("chute fsw: lockstep clock")
    assert any(t.startswith("DEPLOY at tick 5415") for t in texts)


def _drain(sock: socket.socket, sent: threading.Event, take: Any) -> threading.Thread:
    """Read ``sock`` on a thread until the re-stream has returned and the link is quiet."""
    sock.settimeout(0.5)

    def listen() -> None:
        # a quiet half second is not the end: on a loaded machine the replay can take
        # longer than that to start sending; listen until it has returned and gone quiet
        while True:
            try:
                data = take()
            except TimeoutError:
                if sent.is_set():
                    return
                continue
            except OSError:
                return
            if not data:
                return  # a stream's end of file (a re-stream sends no empty datagram)

    t = threading.Thread(target=listen, daemon=True)
    t.start()
    return t


def _udp_drops(sock: socket.socket) -> int:
    """Datagrams the kernel dropped at ``sock`` for want of buffer (``/proc/net/udp``)."""
    inode = str(os.fstat(sock.fileno()).st_ino)
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        cols = line.split()
        if cols[9] == inode:
            return int(cols[-1])
    raise AssertionError("the test's socket is not in /proc/net/udp")


def test_restream_is_paced_by_the_log_stamps(capsys: pytest.CaptureFixture[str],
                                             f6_log: Path) -> None:
    # over TCP, so that a receiver descheduled on a loaded machine loses nothing and the
    # whole byte stream can be compared; the datagram framing is the next test's
    ls = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    ls.bind(("127.0.0.1", 0))
    ls.listen(1)
    chunks: list[bytes] = []
    sent = threading.Event()
    accepted: list[socket.socket] = []

    def take() -> bytes:
        if not accepted:
            accepted.append(ls.accept()[0])
            accepted[0].settimeout(0.5)
        data = accepted[0].recv(1 << 20)
        chunks.append(data)
        return data

    t = _drain(ls, sent, take)
    code, rep = cli_json(capsys, "replay", str(f6_log), "--to",
                         f"tcp:127.0.0.1:{ls.getsockname()[1]}", "--speed", "50", "--json")
    sent.set()
    t.join(timeout=10)
    for s in (*accepted, ls):
        s.close()
    records = list(read_tlog(f6_log))
    assert code == 0 and rep["packets"] == len(records) and rep["send_failures"] == 0
    assert b"".join(chunks) == b"".join(r.packet for r in records)  # every packet, in order
    # 74 s of log at 50x: about 1.5 s of wall time, never faster than the stamps allow
    assert rep["wall_s"] >= rep["log_duration_s"] / 50


def test_restream_over_udp_sends_one_datagram_per_packet(capsys: pytest.CaptureFixture[str],
                                                         f6_log: Path) -> None:
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    rx.bind(("127.0.0.1", 0))
    got: list[bytes] = []
    sent = threading.Event()

    def take() -> bytes:
        got.append(rx.recv(65536))
        return got[-1]

    t = _drain(rx, sent, take)
    code, rep = cli_json(capsys, "replay", str(f6_log), "--to",
                         f"udpout:127.0.0.1:{rx.getsockname()[1]}", "--speed", "50", "--json")
    sent.set()
    t.join(timeout=10)
    # loopback UDP has no flow control: a receiver thread starved of the GIL for a few
    # milliseconds loses datagrams in the kernel, which counts them; every packet sent is
    # either received whole, as one datagram in log order, or counted there
    dropped = _udp_drops(rx)
    rx.close()
    packets = [r.packet for r in read_tlog(f6_log)]
    assert code == 0 and rep["packets"] == len(packets) and rep["send_failures"] == 0
    assert len(got) + dropped == len(packets)
    assert dropped < len(packets) // 10
    pos = 0
    for datagram in got:
        pos = packets.index(datagram, pos) + 1  # ValueError: not a whole packet, or reordered


def test_restream_counts_the_packets_its_link_could_not_send(
        capsys: pytest.CaptureFixture[str], f6_log: Path) -> None:
    # a ground station that hangs up once the first packets arrive: every send after its
    # reset is refused (hanging up before any arrive can reset the link while it opens)
    ls = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    ls.bind(("127.0.0.1", 0))
    ls.listen(1)

    def hang_up() -> None:
        peer, _ = ls.accept()
        peer.recv(1)
        peer.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        peer.close()  # linger 0: a reset, not an orderly close

    t = threading.Thread(target=hang_up, daemon=True)
    t.start()
    url = f"tcp:127.0.0.1:{ls.getsockname()[1]}"
    code, rep = cli_json(capsys, "replay", str(f6_log), "--to", url, "--speed", "100",
                         "--json")
    t.join(timeout=5)
    ls.close()
    assert code == 0 and rep["packets"] == sum(1 for _ in read_tlog(f6_log))
    assert 0 < rep["send_failures"] < rep["packets"]


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_restream_to_a_listening_link_waits_for_its_ground_station(
        capsys: pytest.CaptureFixture[str], f6_log: Path) -> None:
    port = _free_port()
    chunks: list[bytes] = []

    def ground_station() -> None:
        # connects late, as a ground station started after the replay would
        deadline = time.monotonic() + 30
        while True:
            try:
                conn = socket.create_connection(("127.0.0.1", port), timeout=1)
                break
            except OSError:
                if time.monotonic() > deadline:
                    return
                time.sleep(0.2)
        with conn:
            conn.settimeout(30)
            while data := conn.recv(1 << 20):
                chunks.append(data)

    t = threading.Thread(target=ground_station, daemon=True)
    t.start()
    code = main(["replay", str(f6_log), "--to", f"tcpin:127.0.0.1:{port}", "--speed", "200",
                 "--json"])
    t.join(timeout=30)
    printed = capsys.readouterr()
    rep = strict_json(printed.out)
    assert f"waits for a peer on tcpin:127.0.0.1:{port}" in printed.err
    records = list(read_tlog(f6_log))
    assert code == 0 and rep["packets"] == len(records) and rep["send_failures"] == 0
    assert b"".join(chunks) == b"".join(r.packet for r in records)


def test_telemetry_link_faults_change_nothing_but_the_ground_gaps(
        capsys: pytest.CaptureFixture[str]) -> None:
    ref = cli_json(capsys, "run", "--json")[1]
    code, got = cli_json(capsys, "sil", "--telemetry-faults",
                         "p_good_to_bad=0.05,p_bad_to_good=0.3,loss_in_bad=0.9,reorder=0.1",
                         "--json")
    record = got.pop("sil")
    assert code == 0
    assert got == ref  # F14: decisions never depend on the telemetry link
    ground, relay = record["ground"], record["telemetry_link"]
    assert relay["dropped"] > 0 and relay["reordered"] > 0
    assert ground["sequence_gaps"] > 0 and ground["packets_lost"] > 0
    assert ground["packets"] < record["flight_computer_links"]["gcs"]["packets_out"]


def test_signed_sil_and_the_refusal_of_unsigned_frames(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    key = tmp_path / "link.key"
    key.write_bytes(bytes(range(32)))
    ref = cli_json(capsys, "run", "--json")[1]
    code, got = cli_json(capsys, "sil", "--signing-key", str(key), "--json")
    record = got.pop("sil")
    assert code == 0 and got == ref
    assert record["flight_computer_links"]["sim"]["unsigned_rejected"] == 0
    # a flight computer with a key ignores an unsigned simulator entirely
    fc = FcThread(key=bytes(range(32)))
    link = open_link(f"udpout:127.0.0.1:{fc.port}")
    ep = Endpoint(link, Codec(200, 1), None)
    ep.send([MAV.MAVLink_hil_sensor_message(0, 1.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, c)
             for c in range(3)])
    assert ep.receive(0.3) is None
    link.close()
    report = fc.close()
    assert report["links"]["sim"]["unsigned_rejected"] == 3
    assert report["counters"]["frames"] == 0


class FuzzingEndpoint(Endpoint):
    """Before every real send: random bytes, truncated and corrupted copies, unknown ids."""

    def __init__(self, *a: Any, seed: int = 5, **k: Any) -> None:
        super().__init__(*a, **k)
        self.rng = random.Random(seed)
        self.injected = 0

    def send_packets(self, packets: list[bytes]) -> None:
        rng = self.rng
        for pkt in packets:
            choice = rng.randrange(6)
            if choice == 0:
                junk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 80)))
            elif choice == 1:
                junk = pkt[: rng.randrange(1, len(pkt))]
            elif choice == 2:
                b = bytearray(pkt)
                b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
                junk = bytes(b)
            elif choice == 3:
                b = bytearray(pkt)
                b[7], b[8] = 0x34, 0x12  # an id outside the dialect
                junk = bytes(b)
            else:
                continue
            self.link.send(junk)  # its own datagram, or glued to the next one
            self.injected += 1
        super().send_packets(packets)


def test_fuzzed_link_deploys_on_the_same_tick_and_counts_the_bad_input() -> None:
    scenario = load_scenario("nominal")
    ref = run(scenario)
    fc = FcThread(values=scenario.fsw_values)
    link = open_link(f"udpout:127.0.0.1:{fc.port}")
    ep = FuzzingEndpoint(link, Codec(200, 1), None)
    from hil.mavlink import AllowList

    ep.framer.allow = AllowList(SIM_ACCEPTS, frozenset({1}))
    result = simulate(scenario, ep, SimOptions(reply_timeout_s=0.05))
    link.close()
    report = fc.close()
    assert result.outcome.deploy_tick == ref.deploy_tick
    assert report["deploy_tick"] == ref.deploy_tick
    sim_stats = report["links"]["sim"]
    assert ep.injected > 1000
    assert sim_stats["crc_errors"] + sim_stats["junk_bytes"] + sim_stats["unknown_id"] > 1000
    assert report["counters"]["steps"] == ref.counters["ticks"]


@pytest.mark.parametrize(("argv", "words"), [
    (["fsw", "--link", "udpin:127.0.0.1"], "HOST:PORT"),
    (["fsw", "--link", "udpin:127.0.0.1:0", "--gcs", "nowhere"], "--gcs"),
    (["fsw"], "give --link"),
    (["fsw", "--link", "udpin:127.0.0.1:0", "--signing-key", "/nonexistent.key"], "cannot read"),
    (["sil", "--telemetry-faults", "loss=2"], "KEY=VALUE"),
    (["sil", "--gcs", "udpout:127.0.0.1"], "HOST:PORT"),
    (["replay", "/nonexistent.tlog"], "cannot read"),
    (["tlog", "summary", "/nonexistent.tlog"], "cannot read"),
    (["simulate", "--link", "bogus:1:2"], "unknown link kind"),
    (["fsw", "--link", "/dev/null:115200"], "not a serial device"),
])
def test_bad_input_is_a_clear_error_exit_2(capsys: pytest.CaptureFixture[str],
                                           argv: list[str], words: str) -> None:
    assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_invalid_params_file_names_every_bad_key(capsys: pytest.CaptureFixture[str],
                                                 tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("deploy_ratio = 12\nonset_time_s = -1\nno_such = 1\n")
    assert main(["fsw", "--link", "udpin:127.0.0.1:0", "--params", str(bad)]) == 2
    err = capsys.readouterr().err
    for key in ("deploy_ratio", "onset_time_s", "no_such"):
        assert key in err


def test_a_wrong_key_file_is_refused(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    k = tmp_path / "short.key"
    k.write_bytes(b"abc")
    assert main(["sil", "--signing-key", str(k)]) == 2
    assert "32 raw bytes or 64 hex" in capsys.readouterr().err


def test_tlog_that_is_not_a_tlog(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    p = tmp_path / "x.tlog"
    p.write_bytes(b"\x00" * 100)
    assert main(["replay", str(p)]) == 2
    assert "not a MAVLink 2 telemetry log" in capsys.readouterr().err


@pytest.mark.parametrize("transport", ["udp", "tcp"])
def test_chute_simulate_flies_against_a_separate_flight_computer(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, transport: str) -> None:
    ref = run(load_scenario("F2"))
    scenario = load_scenario("F2")
    if transport == "udp":
        fc = FcThread(values=scenario.fsw_values)
        url = f"udpout:127.0.0.1:{fc.port}"
    else:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        fc = FcThread(values=scenario.fsw_values, link=f"tcpin:127.0.0.1:{port}")
        url = f"tcp:127.0.0.1:{port}"
    ground = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    ground.bind(("127.0.0.1", 0))
    ground.setblocking(False)
    log = tmp_path / "sim.tlog"
    try:
        code, d = cli_json(capsys, "simulate", "--scenario", "F2", "--link", url, "--gcs",
                           f"udpout:127.0.0.1:{ground.getsockname()[1]}", "--tlog", str(log),
                           "--json")
    finally:
        report = fc.close()
    truth = b""
    while True:
        try:
            truth += ground.recv(65536)
        except BlockingIOError:
            break
    ground.close()
    assert code == 0 and d["deploy_tick"] == ref.deploy_tick == report["deploy_tick"]
    assert d["deploy_velocity_mps"] == ref.deploy_velocity_mps
    assert b"TRUE_V" in truth and b"TRUE_ALT" in truth
    counts = {}
    for r in read_tlog(log):
        counts[r.message.get_type()] = counts.get(r.message.get_type(), 0) + 1
    assert counts["HIL_SENSOR"] == 3 * ref.counters["ticks"]
    assert counts["HIL_ACTUATOR_CONTROLS"] == ref.counters["ticks"]


@pytest.mark.slow
@pytest.mark.parametrize("case", ["F14", "F15", "F11-link"])
def test_link_fault_scenarios_pass_their_oracles(capsys: pytest.CaptureFixture[str],
                                                 case: str) -> None:
    assert main(["scenario", case, "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res[0]["id"] == case and res[0]["passed"]
    assert len(res[0]["checks"]) >= 3


def test_real_time_watchdog_covers_a_sensor_that_never_speaks(
        capsys: pytest.CaptureFixture[str]) -> None:
    code, rep = cli_json(capsys, "fsw", "--link", "udpin:127.0.0.1:0", "--gcs",
                         "udpout:127.0.0.1:9", "--real-time", "--clock-from-boot",
                         "--watchdog-s", "0.1", "--max-run-s", "0.5", "--json")
    assert code == 0 and rep["mode"] == "real_time"
    c = rep["counters"]
    # every tick of the computer's clock from boot is stepped or counted as slipped, those
    # before its first step included (how many there are depends on the host: on a loaded
    # one the loop overruns its 0.5 s and the clock slips; this test used to bound both,
    # and failed on a loaded machine)
    assert c["steps"] >= 1 and c["steps"] + c["slipped_ticks"] == rep["last_tick"] + 1
    assert rep["last_tick"] >= 10  # the 0.1 s watchdog's ticks at least
    # the silent sensor trips the watchdog once; a loaded host may add cycle slips
    names = [e["name"] for e in rep["fc_events"]]
    assert [n for n in names if n != "CYCLE_SLIP"] == ["SENSOR_WATCHDOG"]
    assert names.count("CYCLE_SLIP") == c["cycle_slips"]
    assert rep["invalid_samples"] == rep["counters"]["steps"]
