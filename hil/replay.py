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

from flightsw.parameters import PARAMETERS_BY_ID
from hil.flight_computer import FlightComputer, single_precision_value
from hil.links import Link
from hil.mavlink import MAV, message_fields
from hil.tlog import TlogError, TlogReadResult, TlogRecord, read_tlog

_BOOT = re.compile(r"chute fsw: (lockstep|real-time) clock, watchdog ([0-9.eE+-]+) s")


@dataclass
class ReplayReport:
    """The outcome of a compare replay."""

    log: str
    records: int = 0
    inbound: int = 0
    outputs_compared: int = 0
    mode: str = "lockstep"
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
        m = r.message
        t = m.get_type()
        if t == "HIL_ACTUATOR_CONTROLS" or (t == "HEARTBEAT" and m.type == MAV.MAV_TYPE_PARACHUTE):
            return m.get_srcSystem(), m.get_srcComponent()
    raise TlogError("the log holds no flight-computer output (no HIL_ACTUATOR_CONTROLS and no "
                    "parachute HEARTBEAT)")


def _text(raw: Any) -> str:
    return raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)


def replay_compare(path: str | Path, speed: float | None = None) -> ReplayReport:
    """Feed a log's inbound stream into a fresh flight computer and compare every output.

    Parameters
    ----------
    path : path
        The flight computer's .tlog.
    speed : float, optional
        Pace the feed by the log's stamps at this multiple of real time (the
        result does not depend on it); None runs as fast as possible.
    """
    res = TlogReadResult()
    records = list(read_tlog(path, res))
    report = ReplayReport(str(path), records=len(records), truncated=res.truncated,
                          notes=list(res.notes))
    if res.bad_records:
        report.notes.append(f"{res.bad_records} unreadable record(s) skipped")
    fc_id = _fc_identity(records)

    def outbound(r: TlogRecord) -> bool:
        return (r.message.get_srcSystem(), r.message.get_srcComponent()) == fc_id

    first_in = next((i for i, r in enumerate(records) if not outbound(r)), len(records))
    first_sensor = next((i for i, r in enumerate(records) if not outbound(r)
                         and r.message.get_type() == "HIL_SENSOR"), len(records))
    values: dict[str, Any] = {}
    lockstep = True
    watchdog = 0.2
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
        elif m.get_type() == "STATUSTEXT":
            hit = _BOOT.search(_text(m.text))
            if hit:
                lockstep = hit.group(1) == "lockstep"
                watchdog = float(hit.group(2))
    if boot_params == 0:
        report.notes.append("no boot parameter table in the log: replaying with the defaults")
    report.mode = "lockstep" if lockstep else "real_time"
    core = FlightComputer(values, lockstep=lockstep, system_id=fc_id[0],
                          component_id=fc_id[1], watchdog_s=watchdog)
    core.boot_messages()  # as the process did at start (it advances the STATUSTEXT ids)
    pending: list[Any] = []
    t_start = time.monotonic()
    stamp0 = records[0].stamp_us if records else 0
    step_ticks = [(i, core.tick_of(r.message.time_usec)) for i, r in enumerate(records)
                  if outbound(r) and r.message.get_type() == "HIL_ACTUATOR_CONTROLS"
                  and not (r.message.flags & MAV.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP)]
    si = 0
    for i, r in enumerate(records):
        if speed is not None:
            delay = t_start + (r.stamp_us - stamp0) / 1e6 / speed - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        m = r.message
        if not outbound(r):
            report.inbound += 1
            pending += [msg for _, msg in core.handle(m)]
            continue
        if i < first_in or (i < first_sensor and m.get_type() == "HEARTBEAT"):
            continue  # the process's boot block and idle heartbeats, not the core's
        while si < len(step_ticks) and step_ticks[si][0] < i:
            si += 1
        if not pending and not lockstep and si < len(step_ticks):
            pending += [msg for _, msg in core.clock_step(step_ticks[si][1])]
        report.outputs_compared += 1
        diff = _difference(m, pending.pop(0) if pending else None)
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
    return report


def _difference(logged: Any, replayed: Any) -> dict[str, Any] | None:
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


def _through_wire(msg: Any) -> Any:
    return _WIRE.decode(bytearray(msg.pack(_WIRE)))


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
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return dict(self.__dict__)


def restream(path: str | Path, link: Link, speed: float) -> RestreamReport:
    """Send a log's packets to ``link`` paced by its stamps at ``speed`` times real time."""
    if not speed > 0:
        raise ValueError(f"--speed = {speed!r} must be positive")
    res = TlogReadResult()
    records = list(read_tlog(path, res))
    rep = RestreamReport(speed=speed, truncated=res.truncated, notes=list(res.notes))
    if not records:
        return rep
    stamp0 = records[0].stamp_us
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
    rep.log_duration_s = (records[-1].stamp_us - stamp0) / 1e6
    rep.mean_late_ms = late_total / rep.packets * 1e3
    return rep


def tlog_summary(path: str | Path) -> dict[str, Any]:
    """Message counts, duration, gaps and the events (STATUSTEXT, reassembled) in order."""
    res = TlogReadResult()
    records = list(read_tlog(path, res))
    counts: dict[str, int] = {}
    last_seq: dict[tuple[int, int], int] = {}
    gaps = 0
    lost = 0
    events: list[dict[str, Any]] = []
    chunks: dict[tuple[int, int, int], list[str]] = {}
    stamp0 = records[0].stamp_us if records else 0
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
        if t == "STATUSTEXT":
            text = _text(m.text)
            when = (r.stamp_us - stamp0) / 1e6
            if m.id == 0:
                events.append({"t_s": when, "severity": int(m.severity), "text": text})
                continue
            ck = (key[0], key[1], int(m.id))
            chunks.setdefault(ck, []).append(text)
            if len(text) < 50:
                events.append({"t_s": when, "severity": int(m.severity),
                               "text": "".join(chunks.pop(ck))})
    return {"log": str(path), "records": len(records), "truncated": res.truncated,
            "notes": res.notes,
            "duration_s": (records[-1].stamp_us - stamp0) / 1e6 if records else 0.0,
            "counts": dict(sorted(counts.items())), "sequence_gaps": gaps,
            "packets_lost": lost, "time_gaps_over_1s": time_gaps,
            "largest_stamp_step_s": max_dt, "sources": sorted(f"{a}/{b}" for a, b in last_seq),
            "events": events}
