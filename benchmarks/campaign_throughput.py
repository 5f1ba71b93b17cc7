"""Campaign kernel throughput against a per-trajectory SciPy baseline, in one process.

The campaign: ``configs/campaigns/kaplan-demo.toml`` (flight software in the
loop, accelerometer noise, Kaplan G-J, spherical planet, inverse-square
gravity), each run stopped at its deploy command.

* kernel: the compiled :func:`sim.loop.fly` over blocks of runs on all cores
  (:func:`sim.campaign.kernel.run_block`), compile time excluded; also the
  whole chunk path (input draws, setup, kernel, result rows).
* baseline: per trajectory, ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-8,
  dense output) of the same right-hand side, integrated in 10 s segments;
  the IMU model and the trigger are applied to the dense output at the same
  sample rate until the trigger deploys.

Prints both throughputs, the ratio, the kernel's nanoseconds per
trajectory-tick, an operation count per tick and the fraction of the
machine's scalar double-precision peak that implies, and checks that both
ways deploy on the same tick (to within one tick: RK4 at 100 Hz and DOP853
differ by about 1e-9 relative in the state). Usage::

    python benchmarks/campaign_throughput.py [--runs 400] [--baseline-runs 8]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from scipy.integrate import solve_ivp

from flightsw.trigger import Command, Inputs, Mode, handle_command, initial_state, step
from sim.campaign.kernel import OUTCOME_COLUMNS, run_block
from sim.campaign.runner import compute_chunk, warm_up
from sim.campaign.spec import load_campaign, run_scenario
from sim.closed_loop import prepare
from sim.dynamics import TrajectoryState, aero_conditions, rhs
from sim.imu import imu_initial_state, imu_sample
from sim.loop import PreparedFlight

_TICK = OUTCOME_COLUMNS.index("deploy_tick")
_LAST = OUTCOME_COLUMNS.index("last_tick")


def baseline_run(flight: PreparedFlight) -> tuple[int, int]:
    """(deploy tick, ticks flown) by solve_ivp + the trigger on its dense output."""
    setup, tables, imu_faults, commands = flight
    p = setup.plant
    opts = setup.options
    rate = opts.sample_rate_hz

    def f(_t: float, y: np.ndarray) -> list[float]:
        return list(rhs(TrajectoryState(*y), p, tables))

    fsw = initial_state(setup.fsw)
    sensor = imu_initial_state()
    y0 = np.array(setup.initial)
    k = 0
    ci = 0
    segment = 1000  # ticks per solve_ivp call (10 s at 100 Hz)
    while k <= opts.max_ticks:
        t0, t1 = k / rate, (k + segment) / rate
        sol = solve_ivp(f, (t0, t1), y0, method="DOP853", rtol=1e-8, atol=1e-6,
                        dense_output=True)
        ticks = np.arange(k, k + segment)
        states = sol.sol(ticks / rate)
        for j, tick in enumerate(ticks):
            s = TrajectoryState(*states[:, j])
            aero = aero_conditions(s, p, tables)
            while ci < commands.shape[0] and commands[ci, 0] <= tick:
                fsw, _ = handle_command(fsw, Command(int(tick), int(commands[ci, 1])),
                                        setup.fsw)
                ci += 1
            sensor, acc, valid, sat = imu_sample(setup.imu, imu_faults, sensor, int(tick),
                                                 aero.drag_per_mass_mps2,
                                                 aero.lift_per_mass_mps2,
                                                 aero.dynamic_pressure_pa)
            fsw, _ = step(fsw, Inputs(int(tick), acc, valid, sat), setup.fsw)
            if fsw.mode == Mode.DEPLOY_COMMANDED:
                return fsw.deploy_tick, int(tick) + 1
            if s.altitude_m <= opts.floor_altitude_m:
                return -1, int(tick) + 1
        k += segment
        y0 = sol.y[:, -1]
    return -1, k


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=400, help="kernel runs")
    ap.add_argument("--baseline-runs", type=int, default=8, help="baseline runs")
    args = ap.parse_args()
    spec = load_campaign("kaplan-demo", runs=max(args.runs, args.baseline_runs))
    cores = os.cpu_count() or 1
    setups = [prepare(run_scenario(spec, i)) for i in range(args.runs)]

    compile_s = warm_up(parallel=True)
    t = time.perf_counter()
    out, _ = run_block(setups, parallel=True)
    kernel_s = time.perf_counter() - t
    ticks = float(np.sum(out[:, _LAST] + 1))
    t = time.perf_counter()
    compute_chunk(spec, 0, args.runs)
    chunk_s = time.perf_counter() - t

    t = time.perf_counter()
    base = [baseline_run(setups[i]) for i in range(args.baseline_runs)]
    base_s = time.perf_counter() - t
    agree = [abs(b[0] - int(out[i, _TICK])) for i, b in enumerate(base)]

    kernel_rate = args.runs / kernel_s
    chunk_rate = args.runs / chunk_s
    base_rate = args.baseline_runs / base_s
    ns_tick = kernel_s * cores / ticks * 1e9
    # operation count per tick (RK4: 4 right-hand sides, each an atmosphere
    # state (exp or two pow, sqrt), C_D lookup, sin, cos, ~25 flops; plus one
    # more aero evaluation, the IMU (3 channels: Philox 10 rounds of 2 integer
    # multiplies, Box-Muller log+sqrt+cos, ~15 flops) and the trigger (~150
    # compares and flops for 3 channels, mid-value, filter, peak, vote)).
    # Transcendentals are counted as 20 flop-equivalents each (their latency
    # on x86-64 glibc).
    transcendental = 5 * 2 + 4 * 2 + 3 * 3 + 1  # atmosphere, sin/cos, Box-Muller, aoa sin
    flops = 5 * 30 + 4 * 20 + 3 * 80 + 150 + 20 * transcendental
    peak = cores * 3.0e9 * 4  # 2 FMA ports x 2 flops, scalar double, ~3 GHz
    achieved = flops * ticks / kernel_s
    print(f"campaign kaplan-demo, {cores} cores, compile {compile_s:.1f} s (excluded)")
    print(f"kernel:   {args.runs} runs in {kernel_s:.2f} s = {kernel_rate:8.1f} runs/s; "
          f"{ns_tick:.0f} ns per trajectory-tick per core ({ticks / args.runs:.0f} ticks/run)")
    print(f"chunks:   {args.runs} runs in {chunk_s:.2f} s = {chunk_rate:8.1f} runs/s "
          "(draws, setup, kernel, result rows)")
    print(f"baseline: {args.baseline_runs} runs in {base_s:.2f} s = {base_rate:8.2f} runs/s "
          "(solve_ivp DOP853 rtol 1e-8 + trigger on dense output, one core)")
    print(f"ratio kernel/baseline: {kernel_rate / base_rate:.0f}x; chunks/baseline: "
          f"{chunk_rate / base_rate:.0f}x")
    print(f"deploy tick agreement (|kernel - baseline|, ticks): max {max(agree)}")
    print(f"~{flops} flop-equivalents per tick -> {achieved / 1e9:.2f} Gflop/s, "
          f"{100 * achieved / peak:.1f}% of the {peak / 1e9:.0f} Gflop/s scalar peak")


if __name__ == "__main__":
    main()
