"""The campaign kernel's speed against another revision of the code, measured in one run.

A refactor that must not slow the kernel is checked here: the same campaign
(``kaplan-demo``, its first ``--runs`` runs) is flown by this checkout and by
``--base`` (any git revision, checked out into a temporary worktree), each in a
process of its own, alternated ``--rounds`` times so that load on the machine
falls on both alike. Each process warms its kernel first (a cold cache compiles
it, outside the timing), then times :func:`sim.campaign.runner.compute_chunk`
over the runs (all cores). Printed: each round's runs/s and ns per trajectory-tick
per core of both, the best of each, their ratio (head / base; above 1 is slower),
whether the two results tables are identical, and the machine's reference loop.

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
import hashlib, json, os, sys, time
import pyarrow as pa
from sim.campaign.runner import compute_chunk
from sim.campaign.spec import load_campaign

runs = int(sys.argv[1])
spec = load_campaign("kaplan-demo", runs=runs)
compute_chunk(spec, 0, min(8, runs))  # load or compile the kernel, outside the timing
start = time.perf_counter()
table, _ = compute_chunk(spec, 0, runs)
seconds = time.perf_counter() - start
rates = 100.0  # the demo's sample rate: ticks are end_time_s * rate + 1
ticks = sum(round(t * rates) + 1 for t in table.column("end_time_s").to_pylist())
sink = pa.BufferOutputStream()
with pa.ipc.new_stream(sink, table.schema) as w:
    w.write_table(table)
print(json.dumps({"seconds": seconds, "runs": runs, "ticks": ticks,
                  "digest": hashlib.sha256(sink.getvalue().to_pybytes()).hexdigest()}))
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
        same = best["head"]["digest"] == best["base"]["digest"]
        print(f"best: head {best['head']['runs'] / best['head']['seconds']:.1f} runs/s, base "
              f"{best['base']['runs'] / best['base']['seconds']:.1f} runs/s; head / base time "
              f"{ratio:.3f} ({'slower' if ratio > 1 else 'not slower'}); results tables "
              f"{'identical' if same else 'DIFFER'}")
        print(describe())
        return 0 if same else 1
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=ROOT,
                       check=False, capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    raise SystemExit(main())
