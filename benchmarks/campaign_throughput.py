"""Campaign engine throughput against its baselines, measured in one run, ratios printed.

The campaign: ``configs/campaigns/kaplan-demo.toml`` (flight software in the
loop, three noisy accelerometer channels, angle-of-attack dispersions, Kaplan
G-J, spherical planet, inverse-square gravity), each run stopped at its deploy
command. Printed, each beside its target (issue 13):

* the machine's own reference costs: a compiled scalar loop of libm calls
  (ns per iteration per core) and the lean script below;
* kernel: the compiled :func:`sim.closedloop.flight.fly` over blocks of runs on all cores
  (:func:`sim.campaign.kernel.run_block`), compile excluded: runs/s and ns per
  trajectory-tick per core (target <= 100 ns);
* the lean per-trajectory script (``benchmarks/lean_scipy.py``: solve_ivp
  DOP853 to V < 0.08 V_E and the 12% rule on 100 Hz samples, no IMU or flight
  software), one core: kernel / lean (target >= 20x);
* the same-work baseline: per trajectory ``solve_ivp`` (DOP853, rtol 1e-8,
  dense output) of the project's right-hand side with the IMU and the trigger
  applied to its 100 Hz samples, one core: kernel / same-work (target >= 300x),
  and the deploy ticks of both compared;
* reference counting (issue 27): the same runs on one core through the kernel's
  ``fly`` (arrays reached through ``sim.jit.borrowed`` views) and through a copy
  of it whose arrays numba reference-counts, alternated, ns per tick, their
  ratio, and whether the outcomes are bit-identical;
* a per-tick breakdown: RK4 step, IMU sample and trigger step, each compiled in
  a loop of its own;
* with ``--command-runs N``: the whole ``chute campaign kaplan-demo --runs N``
  in a new process (its wall time, runs/s; target >= 15x the lean rate) and its
  peak RSS;
* warm start: a 50-run campaign in a new process once the cache is warm, wall
  time including interpreter start (target <= 8 s).

Usage::

    python benchmarks/campaign_throughput.py [--runs 400] [--baseline-runs 4]
        [--lean-runs 40] [--command-runs 0]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from flightsw.trigger import (
    Command,
    CommandId,
    Inputs,
    Mode,
    handle_command,
    initial_state,
    step,
)
from sim.campaign.kernel import OUTCOME_COLUMNS, fly_run, pack_block, run_block
from sim.campaign.runner import warm_up
from sim.campaign.spec import load_campaign, run_scenario
from sim.closedloop.flight import fly, prepare
from sim.closedloop.loop import HISTORY_COLUMNS, PreparedFlight
from sim.jit import compile_function, rebound
from sim.physics.dynamics import TrajectoryState, aero_conditions, rhs, rk4_step
from sim.sensors.imu import imu_initial_state, imu_sample

sys.path.insert(0, str(Path(__file__).resolve().parent))
from lean_scipy import lean_rate
from machine import chute_process, compiled_libm_ns

_TICK = OUTCOME_COLUMNS.index("deploy_tick")
_LAST = OUTCOME_COLUMNS.index("last_tick")


def same_work_run(flight: PreparedFlight) -> tuple[int, int]:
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


# ---- per-tick breakdown: each stage compiled alone in a loop of its own -----------------

def _rk4_loop(state: TrajectoryState, params, tables, n: int) -> TrajectoryState:
    for _ in range(n):
        state = rk4_step(state, 0.01, params, tables)
    return state


def _imu_loop(p, faults, n: int) -> float:
    s = imu_initial_state()
    acc = 0.0
    for k in range(n):
        s, x, _, _ = imu_sample(p, faults, s, k, 500.0 + k, 0.0, 3000.0)
        acc += x[0]
    return acc


def _step_loop(st, p, n: int) -> float:
    acc = 0.0
    st, _ = handle_command(st, Command(0, CommandId.ARM), p)
    for k in range(1, n):
        x = 1.0 + 0.2 * k if k < n // 2 else 1.0 + 0.2 * (n - k)
        st, _ = step(st, Inputs(k, (x, x + 0.1, x - 0.1), (True, True, True),
                                (False, False, False)), p)
        acc += st.filter.filtered_mps2
    return acc


for _f in (_rk4_loop, _imu_loop, _step_loop):
    _f.__module__ = "sim.benchmark"  # compile_function compiles project functions only


# ---- the kernel's reference counting: the same fly with the arrays counted ------------

def _counted(array):
    """What ``sim.jit.borrowed`` was before: the array itself, compiled too."""
    return array


_counted.__module__ = "sim.benchmark"


def _clone(fn, name: str, **globals_):
    # its own compile-cache entry beside the kernel's, compiled separately as fn is
    return rebound(fn, name, globals_)


def _counted_fly_run():
    """:func:`sim.campaign.kernel.fly_run` over a ``fly`` whose arrays numba counts."""
    counted_fly = _clone(fly, "fly_counted", borrowed=_counted)
    return _clone(fly_run, "fly_run_counted", fly=counted_fly)


def _one_core_ns(run_fn, block, ticks: float, repeat: int = 3) -> tuple[float, np.ndarray]:
    """Best ns per trajectory-tick of compiled ``run_fn`` over a block, one core."""
    outcomes = np.zeros((block.reals.shape[0], len(OUTCOME_COLUMNS)))
    empty = np.zeros((0, len(HISTORY_COLUMNS)))
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        for i in range(block.reals.shape[0]):
            run_fn(block.reals[i], block.ints[i], block.spans[i], block.tables, block.faults,
                   block.commands, outcomes[i], empty)
        best = min(best, time.perf_counter() - t)
    return best / ticks * 1e9, outcomes


def _ns_per_iteration(fn, args: tuple, n: int, repeat: int = 5) -> float:
    compiled = compile_function(fn)
    compiled(*args[:-1], 10)
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        compiled(*args[:-1], n)
        best = min(best, time.perf_counter() - t)
    return best / n * 1e9


def _campaign_process(runs: int, out: Path, env: dict[str, str]) -> tuple[float, dict, int]:
    """Wall time, --json summary and peak RSS (kB) of one `chute campaign` process."""
    wall, rss, text, code = chute_process(["campaign", "kaplan-demo", "--runs", str(runs),
                                           "--out", str(out), "--json", "--quiet"], env)
    if code != 0:
        raise RuntimeError(f"chute campaign exited {code}")
    return wall, json.loads(text), rss


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=400, help="kernel runs")
    ap.add_argument("--baseline-runs", type=int, default=4, help="same-work baseline runs")
    ap.add_argument("--lean-runs", type=int, default=40, help="lean script trajectories")
    ap.add_argument("--command-runs", type=int, default=0,
                    help="also time a whole `chute campaign --runs N` (0: skip)")
    args = ap.parse_args()
    cores = os.cpu_count() or 1
    spec = load_campaign("kaplan-demo", runs=max(args.runs, args.baseline_runs, args.lean_runs))
    flights = [prepare(run_scenario(spec, i)) for i in range(args.runs)]

    compile_s = warm_up(parallel=True)
    libm_ns = compiled_libm_ns()
    best = math.inf
    for _ in range(3):
        t = time.perf_counter()
        out, _ = run_block(flights, parallel=True)
        best = min(best, time.perf_counter() - t)
    kernel_s = best
    ticks = float(np.sum(out[:, _LAST] + 1))
    kernel_rate = args.runs / kernel_s
    ns_tick = kernel_s * cores / ticks * 1e9

    # the same runs on one core through fly with and without the borrowed views,
    # alternated so that both see the same machine
    block = pack_block(flights)
    view_run = compile_function(fly_run)
    counted_run = compile_function(_counted_fly_run())
    t = time.perf_counter()
    _one_core_ns(counted_run, pack_block(flights[:1]), 1.0, repeat=1)
    counted_compile_s = time.perf_counter() - t
    view_ns = counted_ns = math.inf
    for _ in range(2):
        ns, view_out = _one_core_ns(view_run, block, ticks)
        view_ns = min(view_ns, ns)
        ns, counted_out = _one_core_ns(counted_run, block, ticks)
        counted_ns = min(counted_ns, ns)
    same_bits = view_out.tobytes() == counted_out.tobytes() == out.tobytes()

    lean, _ = lean_rate(spec, args.lean_runs)
    t = time.perf_counter()
    base = [same_work_run(flights[i]) for i in range(args.baseline_runs)]
    base_rate = args.baseline_runs / (time.perf_counter() - t)
    agree = max(abs(b[0] - int(out[i, _TICK])) for i, b in enumerate(base))

    su = flights[0]
    n = 20_000
    rk4_ns = _ns_per_iteration(_rk4_loop, (su.setup.initial, su.setup.plant, su.tables, n), n)
    imu_ns = _ns_per_iteration(_imu_loop, (su.setup.imu, su.imu_faults, n), n)
    step_ns = _ns_per_iteration(_step_loop, (initial_state(su.setup.fsw), su.setup.fsw, n), n)

    print(f"machine: {cores} cores; reference compiled libm loop (sin + exp) "
          f"{libm_ns:.1f} ns/iteration/core; lean solve_ivp script {lean:.1f} traj/s/core")
    print(f"kernel compile {compile_s:.1f} s (excluded; on-disk cache warm if ~0)")
    print(f"kernel:    {args.runs} runs in {kernel_s:.2f} s = {kernel_rate:8.1f} runs/s; "
          f"{ns_tick:.0f} ns per trajectory-tick per core ({ticks / args.runs:.0f} ticks/run)"
          f"  [target <= 100 ns]")
    print(f"lean:      {lean:8.1f} traj/s (one core)   kernel/lean = "
          f"{kernel_rate / lean:.1f}x  [target >= 20x]")
    print(f"same-work: {base_rate:8.2f} runs/s (one core) kernel/same-work = "
          f"{kernel_rate / base_rate:.0f}x  [target >= 300x]; deploy ticks differ by at most "
          f"{agree}")
    print(f"per tick, each stage compiled alone: RK4 step {rk4_ns:.0f} ns, IMU sample "
          f"(3 channels) {imu_ns:.0f} ns, trigger step {step_ns:.0f} ns; the loop's "
          f"{ns_tick:.0f} ns leaves {ns_tick - rk4_ns - imu_ns - step_ns:.0f} ns for the rest "
          "(tick aerodynamics, truth peak, commands, deploy and end checks)")
    print(f"the kernel costs {ns_tick / libm_ns:.1f} reference libm iterations per tick")
    print(f"reference counting, one core, same runs: {view_ns:.0f} ns per trajectory-tick "
          f"with the arrays borrowed (the kernel) against {counted_ns:.0f} ns with numba "
          f"counting them = {counted_ns / view_ns:.2f}x; outcomes bit-identical: {same_bits} "
          f"(counted variant compiled in {counted_compile_s:.1f} s)")

    env = dict(os.environ)
    with tempfile.TemporaryDirectory(prefix="chute-bench-") as tmp:
        wall, summary, _ = _campaign_process(50, Path(tmp) / "warm", env)
        print(f"warm start: 50-run campaign in a new process {wall:.2f} s wall incl. interpreter"
              f" start (compile {summary['compile_seconds']:.2f} s, kernel "
              f"{summary['compile_cache']})  [target <= 8 s]")
        if args.command_runs:
            wall, summary, rss = _campaign_process(args.command_runs, Path(tmp) / "cmd", env)
            rate = args.command_runs / wall
            print(f"command:   chute campaign --runs {args.command_runs}: {wall:.1f} s wall = "
                  f"{rate:.1f} runs/s = {rate / lean:.1f}x lean  [target >= 15x]; peak RSS "
                  f"{rss / 1024:.0f} MB; kernel {summary['runs_per_second']:.1f} runs/s")


if __name__ == "__main__":
    main()
