"""Lockstep SIL over UDP loopback and tlog replay, against real time and the in-process run.

Measured in one process, same scenario (default nominal: 100 Hz, three
channels, flown to the end of its run after the deploy):

* in-process: ``sim.closedloop.flight.run`` (interpreted), the baseline;
* SIL: ``hil.sil.run_sil`` (``chute fsw`` as a child process, lockstep over
  UDP loopback, the flight computer writing a .tlog); the simulator's lockstep
  loop and the whole command, child start-up and shutdown included;
* replay: ``hil.replay.replay_compare`` of that log into a fresh flight
  computer, every output compared.

Prints each as a multiple of real time (flight seconds per wall second) and
as a ratio to the in-process run, the targets (SIL >= 50x real time, replay
>= 100x), and the serial bandwidth the stream needs at 100 Hz from the bytes
actually sent. Median of ``--repeats``.

Beside them, the machine's own reference costs, measured in the same run (a
result means little without them: the same code ran 89x on one machine and
20x on another where a loopback round trip costs 90 us):

* the bare round trip: one datagram of a tick's size to an echo process and
  back on UDP loopback (select, sendto, recvfrom on each side), the floor of
  any lockstep exchange;
* the in-process tick: the closed loop above per tick (plant, IMU, trigger);
* the SIL overhead per tick beyond those two, and its parts measured alone:
  the MAVLink encodes and decodes of one tick's messages (three HIL_SENSOR
  out, their decode, the reply's encode and decode), the flight computer's
  core around the trigger (frame assembly, the reply, telemetry), and the
  rest (system calls, select, the loops), by difference. Usage::

    python benchmarks/hil_throughput.py [--scenario nominal] [--repeats 3] [--cores python,c]

Each SIL figure is given for both trigger cores side by side (``chute fsw --core``):
the reference in Python and the C unit through ctypes.
"""

from __future__ import annotations

import argparse
import math
import select
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from hil.replay import replay_compare
from hil.sil import SilOptions, run_sil
from sim.closedloop.flight import run
from sim.closedloop.scenario import load_scenario

SIL_TARGET = 50.0
REPLAY_TARGET = 100.0


_ECHO = r"""
import select, socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
s.setblocking(False)
print(s.getsockname()[1], flush=True)
reply = b"r" * int(sys.argv[1])
while True:
    select.select([s], [], [], 10.0)
    try:
        data, addr = s.recvfrom(65536)
    except BlockingIOError:
        continue
    if data == b"stop":
        break
    s.sendto(reply, addr)
"""


def bare_round_trip_us(down_bytes: int, up_bytes: int, n: int = 3000) -> float:
    """Median loopback UDP round trip to an echo process, us: the lockstep floor."""
    child = subprocess.Popen([sys.executable, "-c", _ECHO, str(up_bytes)],
                             stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout is not None
        port = int(child.stdout.readline())
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setblocking(False)
        payload = b"d" * down_bytes
        times = []
        for _ in range(n):
            t = time.perf_counter()
            sock.sendto(payload, ("127.0.0.1", port))
            select.select([sock], [], [], 1.0)
            sock.recvfrom(65536)
            times.append(time.perf_counter() - t)
        sock.sendto(b"stop", ("127.0.0.1", port))
        sock.close()
    finally:
        child.wait(timeout=10)
    return statistics.median(times[n // 10:]) * 1e6


def per_tick_parts_us(log: Path, n_channels: int, core: str = "python") -> dict[str, float]:
    """One tick's parts measured alone from a SIL log's frames, us: the codec work of
    both sides and the flight computer's core (with and without the trigger step), the
    trigger being ``core``'s."""
    from flightsw.trigger import Inputs
    from hil.flight_computer import FlightComputer
    from hil.mavlink import (
        FC_COMPONENT_ID,
        FC_SYSTEM_ID,
        SIM_COMPONENT_ID,
        SIM_SYSTEM_ID,
        Codec,
        Framer,
        LinkStats,
    )
    from hil.simulator import sensor_frames
    from hil.tlog import read_tlog
    from sim.ccore import core_named

    records = list(read_tlog(log))
    fc = (FC_SYSTEM_ID, FC_COMPONENT_ID)
    sensors = [r for r in records if r.source != fc and r.message.get_type() == "HIL_SENSOR"]
    ticks = len(sensors) // n_channels
    datagrams = [b"".join(r.packet for r in sensors[k * n_channels:(k + 1) * n_channels])
                 for k in range(ticks)]
    sim_codec = Codec(SIM_SYSTEM_ID, SIM_COMPONENT_ID)
    fc_codec = Codec(FC_SYSTEM_ID, FC_COMPONENT_ID)

    def timed(f: Any) -> float:
        # the least of three passes: the part's own cost, not the machine's hiccups
        best = math.inf
        for _ in range(3):
            t = time.perf_counter()
            f()
            best = min(best, time.perf_counter() - t)
        return best / ticks * 1e6

    msgs = [r.message for r in sensors]
    firsts = msgs[::n_channels]
    out: dict[str, float] = {}
    out["encode the tick's sensor frames"] = timed(lambda: [
        [sim_codec.pack(m) for m in sensor_frames(m0.time_usec, (m0.xacc,) * n_channels,
                                                  (True,) * n_channels, (False,) * n_channels,
                                                  n_channels)] for m0 in firsts])
    framer = Framer(fc_codec, LinkStats())
    out["decode them (framer)"] = timed(lambda: [framer.feed(d, end_of_datagram=True)
                                                 for d in datagrams])
    decoded = [framer.feed(d, end_of_datagram=True) for d in datagrams]

    def handle_all() -> list[Any]:
        fc_core = FlightComputer({}, core=core)
        return [msg for frames in decoded for m in frames
                for dest, msg in fc_core.handle(m) if dest == "sim"]

    out["flight-computer core (incl. trigger)"] = timed(handle_all)
    replies = handle_all()
    params = FlightComputer({}).params
    inputs = [Inputs(k, tuple(m.xacc for m in fr) + (0.0,) * (3 - len(fr)),
                     (True,) * 3, (False,) * 3) for k, fr in enumerate(decoded)]

    trigger = core_named(core)

    def steps() -> None:
        st = trigger.initial_state(params)
        for i in inputs:
            st, _ = trigger.step(st, i, params)

    out["  of which the trigger step"] = timed(steps)
    out["encode the reply"] = timed(lambda: [fc_codec.pack(r) for r in replies])
    packed = [fc_codec.pack(r) for r in replies]
    back = Framer(sim_codec, LinkStats())
    out["decode the reply (framer)"] = timed(lambda: [back.feed(p, end_of_datagram=True)
                                                      for p in packed])
    return out


def measure(sc: Any, core: str, repeats: int, tmp: Path) -> dict[str, Any]:
    """The in-process run, SIL and replay of one scenario with the flight computer's
    trigger ``core``; medians of ``repeats``, and the per-tick parts."""
    inproc, sil_loop, sil_total, replay = [], [], [], []
    record: dict[str, Any] = {}
    ticks = 0
    for i in range(repeats):
        t = time.perf_counter()
        ref = run(sc)
        inproc.append(time.perf_counter() - t)
        ticks = ref.counters["ticks"]
        log = tmp / f"{core}{i}.tlog"
        t = time.perf_counter()
        result, record = run_sil(sc, SilOptions(tlog=log, fsw_core=core))
        sil_total.append(time.perf_counter() - t)
        sil_loop.append(record["simulator"]["wall_s"])
        if result.deploy_tick != ref.deploy_tick:
            raise SystemExit(f"FAIL: SIL ({core}) deployed at {result.deploy_tick}, in-process "
                             f"at {ref.deploy_tick}")
        t = time.perf_counter()
        rep = replay_compare(log, core=core)
        replay.append(time.perf_counter() - t)
        if not rep.identical:
            raise SystemExit(f"FAIL: replay ({core}) differs: {rep.first_difference}")
    med = statistics.median
    return {"ticks": ticks, "inproc": med(inproc), "sil_loop": med(sil_loop),
            "sil_total": med(sil_total), "replay": med(replay), "record": record,
            "parts": per_tick_parts_us(tmp / f"{core}0.tlog", sc.fsw.n_channels, core)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="nominal")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cores", default="python,c",
                    help="the flight computer's trigger cores to measure, side by side")
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    rate = sc.fsw.sample_rate_hz
    cores = args.cores.split(",")
    with tempfile.TemporaryDirectory() as tmp:
        got = {c: measure(sc, c, args.repeats, Path(tmp)) for c in cores}
    first = got[cores[0]]
    ticks = first["ticks"]
    flight_s = ticks / rate
    base = statistics.median([g["inproc"] for g in got.values()])
    print(f"scenario {args.scenario}: {ticks} ticks = {flight_s:.2f} s of flight at {rate:g} Hz; "
          f"median of {args.repeats}; flight-computer trigger core: " + " | ".join(cores))
    print(f"  in-process run     {base:7.3f} s  {flight_s / base:7.1f}x real time")
    ok = True
    for name, key in (("SIL lockstep loop", "sil_loop"), ("SIL whole command", "sil_total"),
                      ("replay + compare", "replay")):
        cells = [f"{g[key]:7.3f} s {flight_s / g[key]:6.1f}x real time"
                 for g in got.values()]
        print(f"  {name:<18} " + " | ".join(cells))
    for name, key, target in (("SIL (lockstep loop)", "sil_loop", SIL_TARGET),
                              ("replay", "replay", REPLAY_TARGET)):
        for core, g in got.items():
            x = flight_s / g[key]
            ok &= x >= target
            print(f"  target {name} [{core}]: >= {target:g}x real time: {x:.1f}x, "
                  f"{'met' if x >= target else 'NOT MET'}")
    record = first["record"]
    sim_link = record["simulator_link"]
    fc_link = record["flight_computer_links"]["sim"]
    down = sim_link["bytes_out"] / ticks
    up = fc_link["bytes_out"] / ticks
    rtt = bare_round_trip_us(round(down), round(up))
    tick_in = base / ticks * 1e6
    print(f"  this machine: bare UDP loopback round trip {rtt:.1f} us (a tick's {down:.0f} B "
          f"out, {up:.0f} B back, echo process); in-process tick {tick_in:.1f} us")
    for core, g in got.items():
        tick_sil = g["sil_loop"] / ticks * 1e6
        parts = g["parts"]
        print(f"  [{core}] SIL tick {tick_sil:.1f} us = round trip {rtt:.1f} + in-process tick "
              f"{tick_in:.1f} + overhead {tick_sil - rtt - tick_in:.1f} us; parts measured "
              "alone:")
        codec = sum(v for k, v in parts.items() if k.startswith(("encode", "decode")))
        core_extra = parts["flight-computer core (incl. trigger)"] - parts[
            "  of which the trigger step"]
        for k, v in parts.items():
            print(f"    {k:<40} {v:7.1f} us")
        print(f"    {'codec total':<40} {codec:7.1f} us;  core beyond the trigger "
              f"{core_extra:.1f} us;  rest (system calls, select, loops) "
              f"{tick_sil - rtt - tick_in - codec - core_extra:.1f} us")
        print(f"    replay tick {g['replay'] / ticks * 1e6:.1f} us (decode the inbound frames, "
              "the core, encode and compare each output)")
    # 8N1: ten bits on the line per byte
    print(f"  serial stream at {rate:g} Hz: simulator -> flight computer {down:.1f} B/tick = "
          f"{down * rate * 10 / 1000:.1f} kbit/s; back {up:.1f} B/tick = "
          f"{up * rate * 10 / 1000:.1f} kbit/s (8N1, unsigned; signing adds 13 B a packet)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
