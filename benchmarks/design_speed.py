"""Where a user waits around the kernel (issue 27): the design, its verification, the
sensitivity summary, each beside its baseline measured in the same run.

Printed, each beside its target:

* the machine's reference costs (``benchmarks/machine.py``);
* the design's ratio scan (rules 5 and 6: every run's crossing states over the
  120-ratio grid and the cycle-mean reading factor at each), for the same runs,
  by the vectorised and compiled scan :func:`sim.campaign.design.crossing_states`
  with :func:`sim.sensors.imu.cycle_mean_factors` and by the interpreted
  per-run, per-ratio scan the design made before (:func:`crossing_state` and
  :meth:`AoaModel.cycle_mean_reading` for each ratio): the ratio, and both give
  the same values to the bit;
* the whole design in-process (``design``), and its truth flights on every core
  (:func:`fly_corridor`) against one core;
* ``chute fsw design --mission pathfinder-class --runs N`` in a new process
  (design, verification of the designed and the starting sets, sensitivity):
  wall time and peak RSS [target <= 20 s at 1000 runs, warm compile cache];
* with ``--qualify-runs M``: ``chute campaign pathfinder-class --runs M`` of the
  designed file (design plus a 10^4-run qualification, target <= 60 s);
* the sensitivity of a ``--sensitivity-runs`` results table (default 2,000):
  ``chute campaign summary DIR --sensitivity`` in a new process [target <= 5 s],
  and in-process the bootstrap by one factorisation per resample against the
  per-input refits (``method="refitted"``, timed over a tenth of the resamples
  and scaled), with their largest difference.

Usage::

    python benchmarks/design_speed.py [--runs 1000] [--scan-runs 10]
        [--qualify-runs 0] [--sensitivity-runs 2000]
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
import pyarrow.parquet as pq

from sim.campaign.design import (
    RATIO_GRID,
    crossing_state,
    crossing_states,
    design,
    fly_corridor,
    fly_truth,
)
from sim.campaign.results import ResultStore
from sim.campaign.sensitivity import BOOTSTRAP_RESAMPLES, sensitivity_from_table
from sim.campaign.spec import load_campaign, run_scenario
from sim.jit import compile_function
from sim.physics.heating import hyperflo_reference
from sim.sensors.imu import cycle_mean_factors

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import chute_process, describe

MISSION = "pathfinder-class"


def _process(argv: list[str]) -> tuple[float, int, str]:
    """Wall time (s), peak RSS (kB) and stdout of one ``chute`` process (exit 0 or 1)."""
    wall, rss, text, code = chute_process(argv)
    if code not in (0, 1):
        raise RuntimeError(f"chute {' '.join(argv)} exited {code}")
    return wall, rss, text


def scan_speed(runs: int) -> tuple[float, float, int]:
    """(interpreted s, vectorised s, values compared) of one pass of the ratio scan over
    ``runs`` corridor runs: each grid ratio's crossing and the reading factor there."""
    spec = load_campaign(MISSION, runs=runs)
    truths = [fly_truth(run_scenario(spec, i)) for i in range(runs)]
    heat = hyperflo_reference()
    exponent = spec.baseline.qualification.heating_exponent
    grid = np.array(RATIO_GRID)
    factors = compile_function(cycle_mean_factors)
    factors(truths[0].aoa_params, grid, 256)  # compiled before the clock starts
    t = time.perf_counter()
    fast = []
    for run in truths:
        cols, hit = crossing_states(run, grid, heat, exponent)
        q = np.where(hit, cols["dynamic_pressure_pa"], run.peak_q_pa * grid)
        fast.append((cols, factors(run.aoa_params, q, 256)))
    fast_s = time.perf_counter() - t
    t = time.perf_counter()
    slow = []
    for run in truths:
        aoa = run.scenario.aoa
        states, f = [], []
        for r in RATIO_GRID:
            s = crossing_state(run, r, heat, exponent)
            states.append(s)
            f.append(aoa.cycle_mean_reading(s["dynamic_pressure_pa"] if s else run.peak_q_pa * r))
        slow.append((states, f))
    slow_s = time.perf_counter() - t
    compared = 0
    for (cols, f_fast), (states, f_slow) in zip(fast, slow, strict=True):
        if f_fast.tolist() != f_slow:
            raise AssertionError("the compiled reading factors differ from the interpreted")
        for g, s in enumerate(states):
            got = {k: float(v[g]) for k, v in cols.items()}
            if s is None:
                if not math.isnan(got["time_s"]):
                    raise AssertionError("a crossing found where the scalar search found none")
                continue
            if got != s:
                raise AssertionError(f"ratio {RATIO_GRID[g]}: {got} != {s}")
            compared += len(s)
    return slow_s, fast_s, compared


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="design corridor runs")
    ap.add_argument("--scan-runs", type=int, default=10,
                    help="runs the interpreted scan is timed over")
    ap.add_argument("--qualify-runs", type=int, default=0,
                    help="also qualify the designed file over this many runs (0: skip)")
    ap.add_argument("--sensitivity-runs", type=int, default=2000,
                    help="results table the sensitivity is timed on (0: skip)")
    args = ap.parse_args()
    print(describe())

    design(load_campaign(MISSION, runs=3))  # every compiled stage loaded or compiled
    slow_s, fast_s, compared = scan_speed(args.scan_runs)
    per = len(RATIO_GRID) * args.scan_runs
    print(f"ratio scan, one pass over {args.scan_runs} runs x {len(RATIO_GRID)} ratios: "
          f"interpreted {slow_s / per * 1e6:.0f} us per run-ratio, vectorised "
          f"{fast_s / per * 1e6:.1f} us: {slow_s / fast_s:.0f}x; {compared} values equal to "
          "the bit")

    spec = load_campaign(MISSION, runs=args.runs)
    t = time.perf_counter()
    fly_corridor(spec, threads=1)
    serial_s = time.perf_counter() - t
    t = time.perf_counter()
    fly_corridor(spec)
    truth_s = time.perf_counter() - t
    t = time.perf_counter()
    design(spec)
    design_s = time.perf_counter() - t
    print(f"design in-process, {args.runs} runs: {design_s:.1f} s; its truth flights "
          f"{truth_s:.1f} s on {os.cpu_count()} cores against {serial_s:.1f} s on one "
          f"({serial_s / args.runs * 1e3:.1f} ms per run)")

    with tempfile.TemporaryDirectory(prefix="chute-bench-") as tmp:
        out = Path(tmp) / "designed.toml"
        wall, rss, text = _process(["fsw", "design", "--mission", MISSION, "--runs",
                                    str(args.runs), "--out", str(out), "--json",
                                    "--preliminary"])
        rep = json.loads(text)
        print(f"chute fsw design --runs {args.runs} (new process, warm cache): {wall:.1f} s "
              f"wall, peak RSS {rss / 1e6:.2f} GB, P(success) "
              f"{rep['verification']['success_probability']:.4f}  [target <= 20 s at 1000 "
              "runs]")
        if args.qualify_runs and out.is_file():
            q_wall, q_rss, _ = _process(["campaign", MISSION, "--runs", str(args.qualify_runs),
                                         "--fsw", str(out), "--out", str(Path(tmp) / "q"),
                                         "--json", "--quiet"])
            print(f"qualification, chute campaign --runs {args.qualify_runs} of the designed "
                  f"file: {q_wall:.1f} s, peak RSS {q_rss / 1e6:.2f} GB; design plus "
                  f"qualification {wall + q_wall:.1f} s  [target <= 60 s]")
        if args.sensitivity_runs:
            results = Path(tmp) / "sens"
            _process(["campaign", MISSION, "--runs", str(args.sensitivity_runs), "--out",
                      str(results), "--json", "--quiet"])
            s_wall, _, _ = _process(["campaign", "summary", str(results), "--sensitivity",
                                     "--json"])
            table = pq.read_table(ResultStore(results).results_path)
            t = time.perf_counter()
            fast = sensitivity_from_table(table)
            f_s = time.perf_counter() - t
            tenth = max(1, BOOTSTRAP_RESAMPLES // 10)
            t = time.perf_counter()
            ref = sensitivity_from_table(table, resamples=tenth, method="refitted")
            r_s = (time.perf_counter() - t) * (BOOTSTRAP_RESAMPLES + 1) / (tenth + 1)
            quick = sensitivity_from_table(table, resamples=tenth)
            worst = max(abs(a["share"] - b["share"])
                        for o in ref["outputs"]
                        for a, b in zip(ref["outputs"][o]["ranking"],
                                        quick["outputs"][o]["ranking"], strict=True))
            inputs = len(fast["outputs"]["deploy_velocity_mps"]["ranking"])
            print(f"sensitivity of {args.sensitivity_runs} runs x {inputs} inputs, "
                  f"{BOOTSTRAP_RESAMPLES} resamples: chute campaign summary --sensitivity "
                  f"{s_wall:.1f} s wall (new process)  [target <= 5 s]; in-process "
                  f"factored {f_s:.2f} s against refitted {r_s:.1f} s (scaled from "
                  f"{tenth}): {r_s / f_s:.0f}x; largest share difference {worst:.1e}")


if __name__ == "__main__":
    main()
