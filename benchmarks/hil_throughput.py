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
actually sent. Median of ``--repeats``. Usage::

    python benchmarks/hil_throughput.py [--scenario nominal] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from hil.replay import replay_compare
from hil.sil import SilOptions, run_sil
from sim.closedloop.flight import run
from sim.closedloop.scenario import load_scenario

SIL_TARGET = 50.0
REPLAY_TARGET = 100.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="nominal")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    rate = sc.fsw.sample_rate_hz
    inproc, sil_loop, sil_total, replay = [], [], [], []
    record = None
    ticks = 0
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeats):
            t = time.perf_counter()
            ref = run(sc)
            inproc.append(time.perf_counter() - t)
            ticks = ref.counters["ticks"]
            log = Path(tmp) / f"run{i}.tlog"
            t = time.perf_counter()
            result, record = run_sil(sc, SilOptions(tlog=log))
            sil_total.append(time.perf_counter() - t)
            sil_loop.append(record["simulator"]["wall_s"])
            if result.deploy_tick != ref.deploy_tick:
                print(f"FAIL: SIL deployed at {result.deploy_tick}, in-process at "
                      f"{ref.deploy_tick}")
                return 1
            t = time.perf_counter()
            rep = replay_compare(log)
            replay.append(time.perf_counter() - t)
            if not rep.identical:
                print(f"FAIL: replay differs: {rep.first_difference}")
                return 1
    flight_s = ticks / rate
    med = statistics.median
    base = med(inproc)
    print(f"scenario {args.scenario}: {ticks} ticks = {flight_s:.2f} s of flight at {rate:g} Hz; "
          f"median of {args.repeats}")
    print(f"  in-process run     {base:7.3f} s  {flight_s / base:7.1f}x real time")
    rows = [("SIL lockstep loop", med(sil_loop)), ("SIL whole command", med(sil_total)),
            ("replay + compare", med(replay))]
    for name, wall in rows:
        print(f"  {name:<18} {wall:7.3f} s  {flight_s / wall:7.1f}x real time  "
              f"{wall / base:5.2f}x the in-process time")
    ok = True
    for name, wall, target in (("SIL (lockstep loop)", med(sil_loop), SIL_TARGET),
                               ("replay", med(replay), REPLAY_TARGET)):
        got = flight_s / wall
        verdict = "met" if got >= target else "NOT MET"
        ok &= got >= target
        print(f"  target {name}: >= {target:g}x real time: {got:.1f}x, {verdict}")
    assert record is not None
    sim_link = record["simulator_link"]
    fc_link = record["flight_computer_links"]["sim"]
    down = sim_link["bytes_out"] / ticks
    up = fc_link["bytes_out"] / ticks
    # 8N1: ten bits on the line per byte
    print(f"  serial stream at {rate:g} Hz: simulator -> flight computer {down:.1f} B/tick = "
          f"{down * rate * 10 / 1000:.1f} kbit/s; back {up:.1f} B/tick = "
          f"{up * rate * 10 / 1000:.1f} kbit/s (8N1, unsigned; signing adds 13 B a packet)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
