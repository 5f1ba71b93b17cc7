"""Replay a .tlog: into a fresh flight computer (compare), or to a ground station (re-stream).

**Compare** (:func:`replay_compare`). The log holds, in the order the flight
computer handled them, every message it accepted and every message it sent.
The parameters come from the table the flight computer sent at boot, the
clock mode from its boot STATUSTEXT. A fresh :class:`FlightComputer` is fed
the logged inbound messages in order; in real-time logs it is stepped at the
ticks of the logged (non-lockstep) HIL_ACTUATOR_CONTROLS, which are the
flight computer's clock. Every output is compared with the logged one, field
by field and exactly; the first difference is reported. Nothing depends on
the host clock, so the result is the same at any speed.

Process-level messages that are not the core's are not compared: the boot
block (everything sent before the first message arrived) and the idle
HEARTBEATs before the first HIL_SENSOR.

**Re-stream** (:func:`restream`): send every logged packet to a link at
t0 + (stamp - stamp_0) / speed, absolute deadlines, so the pacing does not
drift and the host's scheduling does not accumulate.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flightsw.parameters import PARAMETERS_BY_ID, ParameterError
from hil.flight_computer import DEFAULT_MAX_ADVANCE_S, FlightComputer, single_precision_value
from hil.links import Link
from hil.mavlink import HEADER_LEN, MAV, message_fields
from hil.tlog import TlogError, TlogReadResult, TlogRecord, read_tlog

_BOOT = re.compile(r"chute fsw: (lockstep|real-time) clock, watchdog ([0-9.eE+-]+) s")
_MAX_ADVANCE = re.compile(r"max advance ([0-9.eE+-]+) s")
_STATUSTEXT_ID = MAV.MAVLINK_MSG_ID_STATUSTEXT
_HIL_SENSOR_ID = MAV.MAVLINK_MSG_ID_HIL_SENSOR
_HEARTBEAT_ID = MAV.MAVLINK_MSG_ID_HEARTBEAT
_ACTUATOR_ID = MAV.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS


@dataclass(frozen=True)
class Statustext:
    """One STATUSTEXT, its MAVLink 2 chunks joined: where it ended in the log."""

    record: int
    stamp_us: int
    severity: int
    text: str


def statustexts(records: list[TlogRecord]) -> list[Statustext]:
    """The log's STATUSTEXTs, chunked ones (one id, chunk_seq 0.., a short chunk
    ends it) reassembled, in the order they completed."""
    out: list[Statustext] = []
    chunks: dict[tuple[int, int, int], list[str]] = {}
    for i, r in enumerate(records):
        if r.msg_id != _STATUSTEXT_ID:
            continue
        m = r.message
        key = (m.get_srcSystem(), m.get_srcComponent())
        text = _text(m.text)
        if m.id == 0:
            out.append(Statustext(i, r.stamp_us, int(m.severity), text))
            continue
        ck = (key[0], key[1], int(m.id))
        chunks.setdefault(ck, []).append(text)
        if len(text) < 50:
            out.append(Statustext(i, r.stamp_us, int(m.severity), "".join(chunks.pop(ck))))
    return out


def sessions(records: list[TlogRecord], texts: list[Statustext] | None = None) -> list[int]:
    """The first record of each flight-computer session in a log: a boot STATUSTEXT
    ("chute fsw: ... clock") or a stamp that goes backwards (a writer never writes
    one) starts a new one. One entry for a log of one session."""
    texts = statustexts(records) if texts is None else texts
    starts = {0}
    boots = [t.record for t in texts if _BOOT.match(t.text)]
    # a boot text's chunks end a few records in; the session starts at its first chunk
    for b in boots[1:]:
        j = b
        while j > 0 and records[j - 1].msg_id == _STATUSTEXT_ID:
            j -= 1
        starts.add(j)
    for i in range(1, len(records)):
        if records[i].stamp_us < records[i - 1].stamp_us:
            starts.add(i)
    return sorted(starts)


@dataclass
class ReplayReport:
    """The outcome of a compare replay."""

    log: str
    records: int = 0
    inbound: int = 0
    outputs_compared: int = 0
    mode: str = "lockstep"
    #: the trigger's code the fresh flight computer flies (``python`` or ``c``)
    core: str = "python"
    deploy_tick: int | None = None
    first_difference: dict[str, Any] | None = None
    truncated: bool = False
    notes: list[str] = field(default_factory=list)

    @property
    def identical(self) -> bool:
        """No difference."""
        return self.first_difference is None

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        d = dict(self.__dict__)
        d["identical"] = self.identical
        return d


def _fc_identity(records: list[TlogRecord]) -> tuple[int, int]:
    for r in records:
        if r.msg_id == _ACTUATOR_ID or (r.msg_id == _HEARTBEAT_ID
                                        and r.message.type == MAV.MAV_TYPE_PARACHUTE):
            return r.source
    raise TlogError("the log holds no flight-computer output (no HIL_ACTUATOR_CONTROLS and no "
                    "parachute HEARTBEAT)")


def _text(raw: Any) -> str:
    return raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)


def replay_compare(path: str | Path, speed: float | None = None,
                   core: str = "python") -> ReplayReport:
    """Feed a log's inbound stream into a fresh flight computer and compare every output.

    Parameters
    ----------
    path : path
        The flight computer's .tlog.
    speed : float, optional
        Pace the feed by the log's stamps at this multiple of real time (the
        result does not depend on it); None runs as fast as possible.
    core : str
        The fresh flight computer's trigger code (``"python"`` or ``"c"``): a log the
        other core wrote replays identically (the two are bit-equal).
    """
    res = TlogReadResult()
    records = list(read_tlog(path, res))
    report = ReplayReport(str(path), records=len(records), truncated=res.truncated,
                          notes=list(res.notes), core=core)
    texts = statustexts(records)
    starts = sessions(records, texts)
    if len(starts) > 1:
        raise TlogError(f"{path}: holds {len(starts)} flight-computer sessions (starting at "
                        f"records {', '.join(map(str, starts))}: concatenated logs?); a fresh "
                        "flight computer replays one; split the file")
    fc_id = _fc_identity(records)

    out_flags = [r.source == fc_id for r in records]
    first_in = next((i for i, o in enumerate(out_flags) if not o), len(records))
    first_sensor = next((i for i, r in enumerate(records) if not out_flags[i]
                         and r.msg_id == _HIL_SENSOR_ID), len(records))
    values: dict[str, Any] = {}
    lockstep = True
    watchdog = 0.2
    max_advance = DEFAULT_MAX_ADVANCE_S  # logs from before the bound never jumped
    boot_params = 0
    for r in records[:first_in]:
        m = r.message
        if m.get_type() == "PARAM_VALUE":
            p = PARAMETERS_BY_ID.get(_text(m.param_id))
            if p is None:
                continue
            boot_params += 1
            v = float(m.param_value)
            values[p.name] = (p.choices[int(v)] if p.kind == "choice" else int(v)
                              if p.kind == "int" else single_precision_value(v))
    for t in texts:
        if t.record >= first_in:
            break
        hit = _BOOT.match(t.text)
        if hit:
            lockstep = hit.group(1) == "lockstep"
            watchdog = float(hit.group(2))
            adv = _MAX_ADVANCE.search(t.text)
            if adv:
                max_advance = float(adv.group(1))
    if boot_params == 0:
        report.notes.append("no boot parameter table in the log: replaying with the defaults")
    report.mode = "lockstep" if lockstep else "real_time"
    try:
        core = FlightComputer(values, lockstep=lockstep, system_id=fc_id[0],
                              component_id=fc_id[1], watchdog_s=watchdog,
                              max_advance_s=max_advance, core=core)
    except ParameterError as exc:
        raise TlogError(f"{path}: its boot parameters are not a valid set: {exc}") from None
    core.boot_messages()  # as the process did at start (it advances the STATUSTEXT ids)
    pending: list[Any] = []
    t_start = time.monotonic()
    stamp0 = records[0].stamp_us if records else 0
    # a real-time log steps at its logged clock ticks (lockstep logs need none)
    step_ticks = [] if lockstep else [
        (i, core.tick_of(r.message.time_usec)) for i, r in enumerate(records)
        if out_flags[i] and r.msg_id == _ACTUATOR_ID
        and not (r.message.flags & MAV.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP)]
    si = 0
    for i, r in enumerate(records):
        if speed is not None:
            delay = t_start + (r.stamp_us - stamp0) / 1e6 / speed - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        if not out_flags[i]:
            report.inbound += 1
            pending += [msg for _, msg in core.handle(r.message)]
            continue
        if i < first_in or (i < first_sensor and r.msg_id == _HEARTBEAT_ID):
            continue  # the process's boot block and idle heartbeats, not the core's
        while si < len(step_ticks) and step_ticks[si][0] < i:
            si += 1
        if not pending and not lockstep and si < len(step_ticks):
            pending += [msg for _, msg in core.clock_step(step_ticks[si][1])]
        report.outputs_compared += 1
        diff = _difference(r, pending.pop(0) if pending else None)
        if diff is not None:
            diff["tick"] = int(core.state.tick)
            diff["record"] = i
            report.first_difference = diff
            break
    else:
        if pending and not report.truncated:
            report.first_difference = {
                "tick": int(core.state.tick), "record": len(records), "field": "message",
                "logged": None, "replayed": pending[0].get_type()}
    report.deploy_tick = core.deploy_tick
    if report.first_difference is not None and res.damage:
        at = report.first_difference["record"]
        before = [(off, rec) for off, rec in res.damage if rec <= at]
        if before:
            # the missing bytes held an input or an output: what follows cannot be compared
            raise TlogError(
                f"{path}: the log is damaged at byte {before[0][0]} (before record "
                f"{before[0][1]}): {res.skipped_bytes} unreadable bytes in "
                f"{res.bad_records} stretch(es); the difference at record {at} (tick "
                f"{report.first_difference['tick']}) follows the damage and is not the "
                "flight software's")
    return report


def _difference(record: TlogRecord, replayed: Any) -> dict[str, Any] | None:
    """None if the replayed message is the logged one; else the first differing field.

    The wire bytes decide: the same message id and payload bytes are the same
    fields, exactly (the payload is what was sent; the header's sequence and ids
    are the process's, not the core's). Only a difference is decoded, to name
    its field.
    """
    if replayed is not None:
        buf = _packed(replayed)
        if (buf[7:10] == record.packet[7:10]
                and buf[HEADER_LEN:HEADER_LEN + buf[1]] == record.payload):
            return None
    return _field_difference(record.message, replayed)


def _field_difference(logged: Any, replayed: Any) -> dict[str, Any] | None:
    if replayed is None:
        return {"message": logged.get_type(), "field": "message", "logged": logged.get_type(),
                "replayed": None}
    if logged.get_type() != replayed.get_type():
        return {"message": logged.get_type(), "field": "message", "logged": logged.get_type(),
                "replayed": replayed.get_type()}
    a = message_fields(logged)
    # the replayed message never went through the wire: pack and decode it so both
    # sides carry the wire's types (float32 fields, trimmed strings)
    b = message_fields(_through_wire(replayed))
    for k in a:
        if a[k] != b.get(k):
            return {"message": logged.get_type(), "field": k, "logged": _jsonable(a[k]),
                    "replayed": _jsonable(b.get(k))}
    return None


_WIRE = MAV.MAVLink(None, srcSystem=1, srcComponent=1)


def _packed(msg: Any) -> bytes:
    return msg.pack(_WIRE)


def _through_wire(msg: Any) -> Any:
    return _WIRE.decode(bytearray(_packed(msg)))


def _jsonable(v: Any) -> Any:
    if isinstance(v, bytes):
        return v.decode("ascii", "replace")
    return v


@dataclass
class RestreamReport:
    """What a re-stream sent and how well it kept time."""

    packets: int = 0
    log_duration_s: float = 0.0
    wall_s: float = 0.0
    speed: float = 1.0
    max_late_ms: float = 0.0
    mean_late_ms: float = 0.0
    truncated: bool = False
    send_failures: int = 0
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return dict(self.__dict__)


def restream(path: str | Path, link: Link, speed: float) -> RestreamReport:
    """Send a log's packets to ``link`` paced by its stamps at ``speed`` times real time.

    ``packets`` counts what was handed to the link; ``send_failures`` how many of
    those the link could not send (no peer, the OS refused, a stream or serial line
    that did not drain), so a re-stream that lost packets on the sending side says so.
    """
    if not speed > 0:
        raise ValueError(f"--speed = {speed!r} must be positive")
    res = TlogReadResult()
    records = list(read_tlog(path, res))
    rep = RestreamReport(speed=speed, truncated=res.truncated, notes=list(res.notes))
    if not records:
        return rep
    while not link.has_peer() and not link.eof:
        # a listening link (tcpin, udpin) waits for its ground station: the clock starts
        # when there is someone to send to, not before; a re-stream answers whoever
        # asked first (it reads nothing more, so nobody can redirect it later)
        if link.recv(0.5) is not None:
            link.adopt_source()
    stamp0 = records[0].stamp_us
    failures0 = link.send_failures
    t0 = time.monotonic()
    late_total = 0.0
    i = 0
    n = len(records)
    while i < n:
        stamp = records[i].stamp_us
        j = i
        while j < n and records[j].stamp_us == stamp:
            j += 1
        deadline = t0 + (stamp - stamp0) / 1e6 / speed
        while True:
            delay = deadline - time.monotonic()
            if delay <= 0:
                break
            time.sleep(delay if delay < 0.002 else delay - 0.001)
        late = max(0.0, time.monotonic() - deadline)
        late_total += late * (j - i)
        rep.max_late_ms = max(rep.max_late_ms, late * 1e3)
        for r in records[i:j]:
            link.send(r.packet)
        rep.packets += j - i
        i = j
    rep.wall_s = time.monotonic() - t0
    rep.send_failures = link.send_failures - failures0
    rep.log_duration_s = (records[-1].stamp_us - stamp0) / 1e6
    rep.mean_late_ms = late_total / rep.packets * 1e3
    return rep


def severity_name(code: int) -> str:
    """A MAVLink ``MAV_SEVERITY`` code's name (``6`` is ``INFO``); ``code N`` if unknown."""
    entry = MAV.enums["MAV_SEVERITY"].get(code)
    return entry.name.removeprefix("MAV_SEVERITY_") if entry is not None else f"code {code}"


def tlog_summary(path: str | Path) -> dict[str, Any]:
    """Message counts, duration, gaps and the events (STATUSTEXT, reassembled) in order."""
    res = TlogReadResult()
    records = list(read_tlog(path, res))
    counts: dict[str, int] = {}
    last_seq: dict[tuple[int, int], int] = {}
    gaps = 0
    lost = 0
    stamp0 = records[0].stamp_us if records else 0
    texts = statustexts(records)
    # the severity by MAVLink's name, its code beside it
    events = [{"t_s": (t.stamp_us - stamp0) / 1e6, "severity": severity_name(t.severity),
               "severity_code": t.severity, "text": t.text} for t in texts]
    starts = sessions(records, texts)
    notes = list(res.notes)
    if len(starts) > 1:
        notes.append(f"holds {len(starts)} flight-computer sessions (starting at records "
                     f"{', '.join(map(str, starts))}): concatenated logs? the counts, gaps and "
                     "duration cover all of them")
    max_dt = 0.0
    prev = stamp0
    time_gaps: list[dict[str, float]] = []
    try:
        writer: tuple[int, int] | None = _fc_identity(records)
    except TlogError:
        writer = None
    for r in records:
        m = r.message
        t = m.get_type()
        counts[t] = counts.get(t, 0) + 1
        key = (m.get_srcSystem(), m.get_srcComponent())
        seq = m.get_seq()
        # the flight computer numbers each of its two links on its own: its packets
        # interleave two sequences in its log, so gaps are counted for the others only
        if key in last_seq and key != writer:
            ahead = (seq - last_seq[key]) % 256
            if 1 < ahead < 128:
                gaps += 1
                lost += ahead - 1
        last_seq[key] = seq
        dt = (r.stamp_us - prev) / 1e6
        if dt > 1.0:
            time_gaps.append({"at_s": (prev - stamp0) / 1e6, "gap_s": dt})
        max_dt = max(max_dt, dt)
        prev = r.stamp_us
    return {"log": str(path), "records": len(records), "truncated": res.truncated,
            "notes": notes, "sessions": len(starts), "session_starts": starts,
            "duration_s": (records[-1].stamp_us - stamp0) / 1e6 if records else 0.0,
            "counts": dict(sorted(counts.items())), "sequence_gaps": gaps,
            "packets_lost": lost, "time_gaps_over_1s": time_gaps,
            "largest_stamp_step_s": max_dt, "sources": sorted(f"{a}/{b}" for a, b in last_seq),
            "events": events}
