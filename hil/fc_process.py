"""The flight-computer process (``chute fsw --link URL``): links, clock, log, shutdown.

Lockstep: wait on both links; each HIL_SENSOR set is stepped as it completes,
and the log's stamps are the lockstep clock (the time of the last sensor
frame since the first, on a base of the wall time at start). Before the first frame a
HEARTBEAT goes to the ground once a wall-clock second, so a ground station
sees the flight computer while the simulator starts.

Real time: the flight computer's monotonic clock sets the ticks, t0 at the
first received sensor frame (or at start with ``start_clock_at_boot``);
each tick's deadline is absolute (t0 + k / rate, never accumulated), so a late
wake-up is a cycle slip rather than a drift. Stamps are wall time.

SIGINT or SIGTERM ends the loop cleanly: the log is synced and closed and the
report (``--json``) printed.
"""

from __future__ import annotations

import contextlib
import select
import signal
import time
from dataclasses import dataclass
from typing import Any

from hil.endpoint import Endpoint
from hil.flight_computer import TO_GCS, TO_SIM, TO_SOURCE, FlightComputer
from hil.links import Link
from hil.mavlink import (
    GCS_SYSTEM_ID,
    SIM_SYSTEM_ID,
    AllowList,
    Codec,
    SigningState,
    ids_of,
)
from hil.tlog import TlogWriter

#: Messages the flight computer accepts on each link, by the link's role (everything else
#: is counted and dropped): the sensor link carries the simulator's frames, the scenario's
#: commands and its parameter reads; the ground link the ground station's commands and
#: the parameter protocol.
SIM_LINK_MESSAGES = ids_of(("HIL_SENSOR", "HEARTBEAT", "COMMAND_LONG", "PARAM_REQUEST_READ"))
GCS_LINK_MESSAGES = ids_of(("HEARTBEAT", "COMMAND_LONG", "PARAM_REQUEST_LIST",
                            "PARAM_REQUEST_READ", "PARAM_SET"))


@dataclass
class FcOptions:
    """How the flight-computer process runs.

    ``sim_systems`` and ``gcs_systems`` are the source systems each link's role
    admits: the sensor link takes packets only from the simulator, the ground link
    only from the ground station. ``allowed_systems``, when given, replaces both
    (``--allow-system``: the same sources on both links, as before the roles).
    """

    real_time: bool = False
    sim_systems: frozenset[int] = frozenset({SIM_SYSTEM_ID})
    gcs_systems: frozenset[int] = frozenset({GCS_SYSTEM_ID})
    allowed_systems: frozenset[int] | None = None
    signing_key: bytes | None = None
    start_clock_at_boot: bool = False
    speed: float = 1.0  # real time: the clock runs this many times faster than the wall
    max_run_s: float = 0.0  # 0: until a signal


class _Stop:
    def __init__(self) -> None:
        self.requested = False

    def __call__(self, *_: object) -> None:
        self.requested = True


def run_flight_computer(core: FlightComputer, sim_link: Link, gcs_link: Link | None,
                        options: FcOptions, tlog: TlogWriter | None = None,
                        stop: Any = None) -> dict[str, Any]:
    """Serve the flight computer until stopped; return its report.

    Parameters
    ----------
    core : FlightComputer
        The trigger behind MAVLink (its system and component ids are the links').
    sim_link, gcs_link : Link
        Sensor side and ground side.
    options : FcOptions
        Clock mode, allow-list, signing.
    tlog : TlogWriter, optional
        Log of every message in both directions.
    stop : object with ``requested``, optional
        Polled; SIGINT and SIGTERM set it when none is given.
    """
    if stop is None:
        stop = _Stop()
        signal.signal(signal.SIGINT, stop)
        signal.signal(signal.SIGTERM, stop)
    base_us = int(time.time() * 1e6)
    clock = {"us": 0}

    def lockstep_stamp() -> int:
        # the sensor clock's time since its first stepped sample, on the wall base: a
        # sensor clock of any uint64 (a UNIX-epoch stamp) keeps the stamp in range
        return base_us + clock["us"]

    def wall_stamp() -> int:
        return int(time.time() * 1e6)

    stamp = wall_stamp if options.real_time else lockstep_stamp
    both = options.allowed_systems
    allow_sim = AllowList(SIM_LINK_MESSAGES, both if both is not None else options.sim_systems)
    allow_gcs = AllowList(GCS_LINK_MESSAGES, both if both is not None else options.gcs_systems)
    # one signing state for both links: a signed packet one link accepted is a replay
    # on the other
    signing = SigningState(options.signing_key) if options.signing_key is not None else None
    # the links speak as the core's identity (system and component of the trigger)
    sim = Endpoint(sim_link, Codec(core.system_id, core.component_id, link_id=0,
                                   signing=signing), allow_sim, tlog, stamp)
    gcs = None
    if gcs_link is not None:
        gcs = Endpoint(gcs_link, Codec(core.system_id, core.component_id, link_id=1,
                                       signing=signing), allow_gcs, tlog, stamp)
    endpoints = [e for e in (sim, gcs) if e is not None]

    def dispatch(source: Endpoint, out: list[tuple[str, Any]]) -> None:
        # packed and logged in the core's order (what replay compares), then sent as
        # one datagram per link
        to_sim: list[bytes] = []
        to_gcs: list[bytes] = []
        for dest, msg in out:
            # TO_SOURCE is what the core answers a caller that named no link
            ep = sim if dest == TO_SIM or (dest == TO_SOURCE and source is sim) else gcs
            if ep is None:
                continue
            (to_sim if ep is sim else to_gcs).append(ep.pack(msg))
        sim.send_packets(to_sim)
        if gcs is not None:
            gcs.send_packets(to_gcs)

    batch = tlog.batch if tlog is not None else contextlib.nullcontext
    log_failure_told = False

    def check_log() -> None:
        # a log that cannot be written is told once per run of failures, and never stops
        # the loop (TlogWriter counts what it lost)
        nonlocal log_failure_told
        if tlog is None:
            return
        if tlog.failing and not log_failure_told:
            log_failure_told = True
            dispatch(sim, core.log_failed(tlog.error, tlog.records_lost))
        elif not tlog.failing:
            log_failure_told = False

    dispatch(sim, [(TO_GCS, m) for _, m in core.boot_messages()])
    check_log()
    started = time.monotonic()
    last_idle_hb = -1.0
    t0: float | None = started if options.start_clock_at_boot else None
    next_tick = 0
    rate = core.rate_hz * options.speed  # ticks per wall-clock second
    seen_sensor = False
    while not stop.requested:
        now = time.monotonic()
        if options.max_run_s > 0 and now - started >= options.max_run_s:
            break
        if options.real_time and t0 is not None:
            deadline = t0 + next_tick / rate
            timeout = max(0.0, deadline - now)
        else:
            timeout = 0.2
        if not seen_sensor and gcs is not None and now - last_idle_hb >= 1.0:
            last_idle_hb = now
            gcs.send([core.heartbeat()])
        # rebuilt every pass: a tcpin link's descriptor changes when its peer comes or goes
        by_fd = {e.link.fileno(): e for e in endpoints if e.link.fileno() >= 0}
        fds = list(by_fd)
        try:
            ready, _, _ = select.select(fds, [], [], timeout)
        except InterruptedError:  # pragma: no cover - signals restart select on 3.11
            continue
        with batch():  # one tick's log records in one write
            for fd in ready:
                ep = by_fd[fd]
                if ep.link.awaiting_peer():
                    ep.link.recv(0.0)  # accept the connection
                    continue
                data = ep.link.recv_nowait()
                if data is None:
                    continue
                out: list[tuple[str, Any]] = []
                for msg in ep.accept(data):
                    if msg.get_type() == "HIL_SENSOR":
                        seen_sensor = True
                        if t0 is None and options.real_time:
                            t0 = time.monotonic()
                    out += core.handle(msg, TO_SIM if ep is sim else TO_GCS)
                    if not options.real_time and core.first_time_usec >= 0:
                        clock["us"] = max(clock["us"],
                                          core.clock_time_usec - core.first_time_usec)
                # a datagram's answers (one tick's reply and telemetry) leave together
                dispatch(ep, out)
            if options.real_time and t0 is not None:
                now = time.monotonic()
                if now >= t0 + next_tick / rate:
                    tick = int((now - t0) * rate)
                    dispatch(sim, core.clock_step(tick))
                    next_tick = tick + 1
        check_log()
    report = core.report()
    report["links"] = {"sim": sim.stats.as_dict(), **(
        {"gcs": gcs.stats.as_dict()} if gcs is not None else {})}
    report["mode"] = "real_time" if options.real_time else "lockstep"
    if tlog is not None:
        tlog.close()
        report["tlog_records"] = tlog.records
        report["tlog_failures"] = tlog.failure_report()
    return report
