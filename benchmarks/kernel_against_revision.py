"""The campaign kernel's speed against another revision of the code, measured in one run.

A refactor that must not slow the kernel is checked here: the same campaign
(``kaplan-demo``, its first ``--runs`` runs) is flown by this checkout and by
``--base`` (any git revision, checked out into a temporary worktree), each in a
process of its own, alternated ``--rounds`` times so that load on the machine
falls on both alike. Each process prepares the runs, warms its kernel (a cold
cache compiles it, outside the timing), then times the kernel,
:func:`sim.campaign.kernel.run_block` over the runs on all cores, best of three.
Printed: each round's runs/s and ns per trajectory-tick per core of both, the best
of each, their ratio (head / base; above 1 is slower), whether the two kernels'
outcomes are bit-identical, and the machine's reference loop.

Usage::

    python benchmarks/kernel_against_revision.py --base REV [--runs 400] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_TIMED = r"""
import hashlib, json, sys, time
import numpy as np
from sim.campaign.kernel import OUTCOME_COLUMNS, run_block
from sim.campaign.spec import load_campaign, run_scenario
from sim.closedloop.flight import prepare

runs = int(sys.argv[1])
spec = load_campaign("kaplan-demo", runs=runs)
flights = [prepare(run_scenario(spec, i)) for i in range(runs)]
run_block(flights[:2], parallel=True)  # load or compile the kernel, outside the timing
best = float("inf")
for _ in range(3):
    start = time.perf_counter()
    out, _ = run_block(flights, parallel=True)
    best = min(best, time.perf_counter() - start)
ticks = float(np.sum(out[:, OUTCOME_COLUMNS.index("last_tick")] + 1))
print(json.dumps({"seconds": best, "runs": runs, "ticks": ticks,
                  "digest": hashlib.sha256(out.tobytes()).hexdigest()}))
"""


def timed(tree: Path, runs: int) -> dict[str, float]:
    """One timed pass of ``tree``'s kernel in a new process."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", _TIMED, str(runs)], cwd=tree, env=env,
                         capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise SystemExit(f"{tree}: the timed pass failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", required=True, help="the git revision to compare against")
    ap.add_argument("--runs", type=int, default=400, help="runs per timed pass")
    ap.add_argument("--rounds", type=int, default=3, help="alternated passes of each")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from machine import describe

    tmp = Path(tempfile.mkdtemp(prefix="chute-base-"))
    base = tmp / "tree"
    try:
        subprocess.run(["git", "worktree", "add", "--detach", str(base), args.base], cwd=ROOT,
                       check=True, capture_output=True)
        cores = os.cpu_count() or 1
        results: dict[str, list[dict[str, float]]] = {"head": [], "base": []}
        for i in range(args.rounds):
            for name, tree in (("base", base), ("head", ROOT)):
                r = timed(tree, args.runs)
                results[name].append(r)
                print(f"round {i + 1} {name}: {r['runs'] / r['seconds']:.1f} runs/s, "
                      f"{r['seconds'] / r['ticks'] * cores * 1e9:.0f} ns per "
                      "trajectory-tick per core", flush=True)
        best = {k: min(v, key=lambda r: r["seconds"]) for k, v in results.items()}
        ratio = best["head"]["seconds"] / best["base"]["seconds"]
        same = all(r["digest"] == best["base"]["digest"] for v in results.values() for r in v)
        # the machine's own noise: how far a tree's two best passes of the same code differ
        spread = max((sorted(r["seconds"] for r in v)[1] / min(r["seconds"] for r in v) - 1.0)
                     if len(v) > 1 else 0.0 for v in results.values())
        verdict = ("slower" if ratio > 1.0 + spread
                   else "not slower (within the machine's spread)" if ratio > 1.0
                   else "not slower")
        print(f"best: head {best['head']['runs'] / best['head']['seconds']:.1f} runs/s, base "
              f"{best['base']['runs'] / best['base']['seconds']:.1f} runs/s; head / base time "
              f"{ratio:.3f}, {verdict}; the same code's two best passes differ by up to "
              f"{spread:.1%}; outcomes {'bit-identical' if same else 'DIFFER'}")
        print(describe())
        return 0 if same else 1
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT,
                       check=False, capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
