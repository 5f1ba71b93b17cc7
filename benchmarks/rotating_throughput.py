"""The rotating-planet closed loop against the planar one, compiled, measured in one run.

Both are the closed loop the campaign kernel runs per trajectory (the on-board
trigger, three noisy channels, the oscillation), compiled with numba, on the
Pathfinder-class scenario with Pathfinder's published inertial entry state, the
designed parameter set, each run stopped after its deploy: the planar plant
(:func:`sim.closedloop.flight.fly`, the planar reading of the converted state) and
the rotating one (:func:`sim.closedloop.flight.fly_globe`, what the campaign kernel flies,
``[entry] model = "rotating"``). Printed: the machine's reference costs, each
loop's ms per run and ns per tick (one core, compile excluded, the best of
alternated blocks), their ratio
against the issue's target (rotating within 25 % of planar), and whether the
compiled rotating loop is bit-identical to the interpreted one.

Then the campaign kernel itself (:func:`sim.campaign.kernel.run_block`, parallel, on
every core): the first ``--campaign-runs`` runs of the Pathfinder-class campaign
with the designed set, flown planar and rotating (the same draws), runs per second
and ns per trajectory-tick of each, alternated blocks, the best of each, and their
ratio.

Usage::

    python benchmarks/rotating_throughput.py [--seconds 10] [--repeats 5]
        [--campaign-runs 64]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from sim.campaign.kernel import OUTCOME_COLUMNS, run_block
from sim.campaign.spec import load_campaign, run_scenario
from sim.closedloop.flight import (
    compiled_fly,
    compiled_fly_globe,
    flight_setup,
    fly_globe,
    prepare_flight,
)
from sim.closedloop.loop import EVENT_COLUMNS, HISTORY_COLUMNS
from sim.closedloop.scenario import load_scenario, parse_settings

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import describe

INERTIAL = ["entry.frame=inertial", "entry.velocity_mps=7264.2",
            "entry.flight_path_angle_deg=-14.0610", "entry.latitude_deg=22.6303",
            "entry.longitude_deg=338.1691", "entry.heading_deg=253.1479"]


def _args(model: str) -> tuple[tuple, int]:
    s = load_scenario("pathfinder_class", fsw="pathfinder_class_designed",
                      overrides=parse_settings([*INERTIAL, f"entry.model={model}"]))
    flight = prepare_flight(s)
    opts = flight_setup(flight.setup).options
    hist = np.zeros((0, len(HISTORY_COLUMNS)))
    log = np.zeros((opts.max_ticks + 2 + flight.commands.shape[0], len(EVENT_COLUMNS)))
    return (*flight, hist, log), opts.max_ticks


def _campaign_flights(model: str, runs: int) -> list:
    spec = load_campaign("pathfinder-class", runs=runs, fsw="pathfinder_class_designed",
                         overrides=parse_settings([f"entry.model={model}"]))
    return [prepare_flight(run_scenario(spec, i)) for i in range(runs)]


def _campaign(runs: int, repeats: int) -> None:
    """The campaign kernel over both models (module docstring)."""
    flights = {m: _campaign_flights(m, runs) for m in ("planar", "rotating")}
    last = OUTCOME_COLUMNS.index("last_tick")
    ticks = {}
    for m, f in flights.items():
        t0 = time.perf_counter()
        out, _ = run_block(f, parallel=True)
        ticks[m] = float(np.sum(out[:, last] + 1))
        print(f"campaign kernel, {m}: first block {time.perf_counter() - t0:.1f} s "
              "(compile or cache load included)")
    best = {m: float("inf") for m in flights}
    for _ in range(repeats):
        for m, f in flights.items():
            t0 = time.perf_counter()
            run_block(f, parallel=True)
            best[m] = min(best[m], time.perf_counter() - t0)
    for m in flights:
        print(f"campaign kernel, {m:>8}: {runs / best[m]:7.1f} runs/s, "
              f"{best[m] / ticks[m] * 1e9:6.0f} ns per trajectory-tick ({runs} runs, all "
              f"cores, best of {repeats} blocks)")
    ratio = (best["rotating"] / ticks["rotating"]) / (best["planar"] / ticks["planar"])
    print(f"campaign kernel rotating / planar: {best['planar'] / best['rotating']:.2f} of "
          f"the planar runs/s, {ratio:.2f}x per trajectory-tick (target <= 1.25x)")


def _time(fn, args: tuple, seconds: float) -> float:
    """Seconds per run over about ``seconds`` of runs."""
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        fn(*args)
        n += 1
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="timing per loop, s")
    ap.add_argument("--repeats", type=int, default=5, help="alternated blocks per loop")
    ap.add_argument("--campaign-runs", type=int, default=64,
                    help="campaign runs per kernel block (0: skip the campaign kernel)")
    a = ap.parse_args()
    print(describe())
    planar_args, _ = _args("planar")
    rotating_args, _ = _args("rotating")
    t0 = time.perf_counter()
    planar = compiled_fly()
    planar(*planar_args)
    print(f"compile planar loop: {time.perf_counter() - t0:.1f} s (0 when cached)")
    t0 = time.perf_counter()
    rotating = compiled_fly_globe()
    out = rotating(*rotating_args)
    print(f"compile rotating loop: {time.perf_counter() - t0:.1f} s (0 when cached)")
    ref = fly_globe(*rotating_args)
    same = all(x == y or (x != x and y != y) for x, y in zip(out, ref, strict=True))
    print(f"compiled rotating loop bit-identical to the interpreted one: {same}")
    loops = (("planar", planar, planar_args), ("rotating", rotating, rotating_args))
    ticks = [fn(*args).last_tick + 1 for _name, fn, args in loops]
    # alternated blocks, the best of each: a shared machine's load moves both alike
    best = [float("inf"), float("inf")]
    for _ in range(a.repeats):
        for i, (_name, fn, args) in enumerate(loops):
            best[i] = min(best[i], _time(fn, args, a.seconds / a.repeats))
    per_tick = [b / n for b, n in zip(best, ticks, strict=True)]
    for name, b, n, pt in zip([x[0] for x in loops], best, ticks, per_tick, strict=True):
        print(f"{name:>9}: {b * 1e3:8.2f} ms/run, {n} ticks, {pt * 1e9:7.0f} ns/tick "
              f"(one core, best of {a.repeats} blocks)")
    print(f"rotating / planar per tick: {per_tick[1] / per_tick[0]:.2f}x (target <= 1.25x)")
    if a.campaign_runs > 0:
        _campaign(a.campaign_runs, a.repeats)


if __name__ == "__main__":
    main()
