"""MAVLink framing, signing, allow-lists, link URLs, key files and the .tlog format."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hil.flight_computer import single_precision_value
from hil.links import LinkError, parse_link
from hil.mavlink import (
    MAV,
    AllowList,
    Codec,
    Framer,
    LinkStats,
    MavlinkConfigError,
    ids_of,
    load_signing_key,
)
from hil.tlog import TlogError, TlogReadResult, TlogWriter, read_tlog

KEY = bytes(range(32))


def hil_sensor(t: int, x: float = 12.5, channel: int = 0) -> object:
    return MAV.MAVLink_hil_sensor_message(t, x, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, channel)


def framer(key: bytes | None = None, allow: AllowList | None = None) -> tuple[Framer, LinkStats]:
    stats = LinkStats()
    return Framer(Codec(1, 161, key), stats, allow), stats


def test_packets_split_from_one_datagram_in_order() -> None:
    tx = Codec(200, 1)
    data = b"".join(tx.pack(hil_sensor(10_000 * i, float(i))) for i in range(5))
    f, stats = framer()
    msgs = f.feed(data, end_of_datagram=True)
    assert [m.xacc for m in msgs] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert stats.packets_in == 5 and stats.rejected() == 0


def test_a_valid_packet_after_garbage_and_a_corrupt_frame_is_found() -> None:
    tx = Codec(200, 1)
    good = tx.pack(hil_sensor(20_000, 7.0))
    bad = bytearray(tx.pack(hil_sensor(10_000, 3.0)))
    bad[20] ^= 0xFF  # payload byte: the CRC fails
    # a false start byte claiming a long frame that would swallow the good packet
    data = b"\x01\x02" + bytes(bad) + b"\xfd\xff\x00" + good
    f, stats = framer()
    msgs = f.feed(data, end_of_datagram=True)
    assert [m.xacc for m in msgs] == [7.0]
    assert stats.crc_errors >= 1 and stats.junk_bytes >= 2


def test_a_stream_split_at_every_byte_gives_the_same_messages() -> None:
    tx = Codec(200, 1)
    data = b"".join(tx.pack(hil_sensor(10_000 * i, float(i))) for i in range(3))
    f, _ = framer()
    msgs = []
    for i in range(len(data)):
        msgs += f.feed(data[i:i + 1])
    assert [m.xacc for m in msgs] == [0.0, 1.0, 2.0]


def test_truncated_datagram_is_counted_and_dropped() -> None:
    pkt = Codec(200, 1).pack(hil_sensor(1))
    f, stats = framer()
    assert f.feed(pkt[:-3], end_of_datagram=True) == []
    assert stats.truncated == 1
    assert len(f.feed(pkt, end_of_datagram=True)) == 1


def test_unknown_message_id_is_counted() -> None:
    pkt = bytearray(Codec(200, 1).pack(hil_sensor(1)))
    pkt[7] = 0x55  # message id low byte -> an id the dialect does not have
    pkt[8] = 0xAA
    f, stats = framer()
    assert f.feed(bytes(pkt), end_of_datagram=True) == []
    assert stats.unknown_id + stats.crc_errors == 1


def test_allow_list_drops_other_ids_and_systems() -> None:
    allow = AllowList(ids_of(["HIL_SENSOR"]), frozenset({200}))
    f, stats = framer(allow=allow)
    hb = MAV.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)
    data = Codec(200, 1).pack(hb) + Codec(99, 1).pack(hil_sensor(1)) + Codec(200, 1).pack(
        hil_sensor(2))
    msgs = f.feed(data, end_of_datagram=True)
    assert [m.time_usec for m in msgs] == [2]
    assert stats.id_not_allowed == 1 and stats.system_not_allowed == 1


def test_signing_rejects_unsigned_and_wrongly_signed_packets() -> None:
    f, stats = framer(key=KEY)
    signed = Codec(200, 1, KEY).pack(hil_sensor(3))
    unsigned = Codec(200, 1).pack(hil_sensor(1))
    wrong = Codec(200, 1, bytes(32)).pack(hil_sensor(2))
    msgs = f.feed(unsigned + wrong + signed, end_of_datagram=True)
    assert [m.time_usec for m in msgs] == [3]
    assert stats.unsigned_rejected == 1 and stats.bad_signature == 1


def test_sequence_gaps_and_reordering_are_counted() -> None:
    tx = Codec(200, 1)
    pkts = [tx.pack(hil_sensor(i)) for i in range(10)]
    f, stats = framer()
    order = [0, 1, 2, 5, 4, 6, 9]  # 3 lost, 4 behind 5, 7 and 8 lost
    for i in order:
        f.feed(pkts[i], end_of_datagram=True)
    assert stats.packets_in == len(order)
    assert stats.reordered == 1
    assert stats.sequence_gaps == 2
    assert stats.packets_lost == 3  # 3, 7 and 8 (4 counted lost, then found)


@given(st.lists(st.one_of(st.binary(max_size=40), st.integers(0, 9)), max_size=30))
def test_property_framer_never_raises_and_finds_every_intact_packet(parts: list) -> None:
    tx = Codec(200, 1)
    data = b""
    expected = []
    for p in parts:
        if isinstance(p, int):
            data += tx.pack(hil_sensor(p, float(p)))
            expected.append(float(p))
        else:
            # junk that cannot hold a start byte, so every packet stays intact
            data += p.replace(b"\xfd", b"\x00")
    f, _ = framer()
    assert [m.xacc for m in f.feed(data, end_of_datagram=True)] == expected


@given(st.binary(max_size=300))
def test_property_framer_survives_any_bytes(junk: bytes) -> None:
    f, stats = framer()
    f.feed(junk, end_of_datagram=True)
    assert stats.packets_in + stats.rejected() >= 1 or not junk
    good = Codec(200, 1).pack(hil_sensor(5))
    assert len(f.feed(good, end_of_datagram=True)) == 1


@pytest.mark.parametrize(("url", "kind"), [
    ("udpin:127.0.0.1:14560", "udpin"), ("udpout:127.0.0.1:14550", "udpout"),
    ("tcp:127.0.0.1:5760", "tcp"), ("tcpin:0.0.0.0:5760", "tcpin"),
    ("/dev/ttyUSB0:921600", "serial"), ("/dev/ttyACM0,115200", "serial"),
    ("/dev/ttyS0", "serial"), ("pty:/tmp/x", "pty"),
])
def test_link_urls_parse(url: str, kind: str) -> None:
    assert parse_link(url).kind == kind


@pytest.mark.parametrize(("url", "words"), [
    ("udpin:127.0.0.1", "HOST:PORT"), ("udpout:localhost:http", "not a number"),
    ("udpout:127.0.0.1:70000", "out of range"), ("/dev/ttyUSB0:12345", "baud 12345"),
    ("bogus:1:2", "unknown link kind"), ("", "empty"), ("COM3", "not a link URL"),
])
def test_bad_link_urls_name_the_problem(url: str, words: str) -> None:
    with pytest.raises(LinkError, match=words):
        parse_link(url)


def test_key_files(tmp_path: Path) -> None:
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    hexed = tmp_path / "hex.key"
    hexed.write_text(KEY.hex() + "\n")
    assert load_signing_key(raw) == KEY == load_signing_key(hexed)
    bad = tmp_path / "bad.key"
    bad.write_text("my passphrase")
    with pytest.raises(MavlinkConfigError, match="32 raw bytes or 64 hex"):
        load_signing_key(bad)
    with pytest.raises(MavlinkConfigError, match="cannot read"):
        load_signing_key(tmp_path / "missing.key")


def test_tlog_round_trip_and_truncation(tmp_path: Path) -> None:
    path = tmp_path / "a.tlog"
    w = TlogWriter(path)
    tx = Codec(200, 1)
    for i in range(4):
        w.write(1_000_000 + i, tx.pack(hil_sensor(i)))
    w.close()
    data = path.read_bytes()
    # MAVProxy layout: 8-byte big-endian microseconds, then the packet
    assert int.from_bytes(data[:8], "big") == 1_000_000 and data[8] == 0xFD
    assert [r.message.time_usec for r in read_tlog(path)] == [0, 1, 2, 3]
    path.write_bytes(data[:-5])
    res = TlogReadResult()
    assert len(list(read_tlog(path, res))) == 3
    assert res.truncated and "trailing bytes" in res.notes[0]


def test_unusable_tlogs_are_errors(tmp_path: Path) -> None:
    with pytest.raises(TlogError, match="cannot read"):
        list(read_tlog(tmp_path / "missing.tlog"))
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(bytes(random.Random(1).randrange(256) for _ in range(100)).replace(
        b"\xfd", b"\x00"))
    with pytest.raises(TlogError, match="not a MAVLink 2"):
        list(read_tlog(junk))
    with pytest.raises(TlogError, match="directory"):
        TlogWriter(tmp_path / "no" / "such.tlog")


@given(st.floats(allow_nan=False, allow_infinity=False, width=32))
def test_property_single_precision_value_round_trips_the_wire(x: float) -> None:
    import struct

    y = single_precision_value(x)
    assert struct.pack("<f", y) == struct.pack("<f", x)
    assert len(repr(y)) <= max(len(repr(x)), 16)


def test_single_precision_value_gives_the_decimal_meant() -> None:
    import struct

    wire = struct.unpack("<f", struct.pack("<f", 0.12))[0]
    assert wire != 0.12 and single_precision_value(wire) == 0.12
