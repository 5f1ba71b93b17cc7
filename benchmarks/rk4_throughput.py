"""RK4 step throughput of the physics core: interpreted against numba-compiled.

The baseline is the interpreted ``sim.physics.dynamics.rk4_step`` measured in the same
run; the script prints steps per second for both and their ratio. It also
checks that both paths end in the bit-identical state. Run:

    .venv/bin/python benchmarks/rk4_throughput.py [--steps N]
"""

from __future__ import annotations

import argparse
import math
import time

import numba

from sim.jit import compile_function
from sim.physics.dynamics import rk4_step
from sim.studies.paper import paper_case

_step = compile_function(rk4_step)


@numba.njit
def _run_compiled(state, dt, params, tables, n):
    for _ in range(n):
        state = _step(state, dt, params, tables)
    return state


def _run_interpreted(state, dt, params, tables, n):
    for _ in range(n):
        state = rk4_step(state, dt, params, tables)
    return state


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000, help="RK4 steps per timing (J -60 deg)")
    args = ap.parse_args()
    case = paper_case("J", -60.0)
    (params, tables), s0 = case.plant(), case.initial_state()
    _run_compiled(s0, 0.01, params, tables, 1)  # compile outside the timing
    t0 = time.perf_counter()
    a = _run_interpreted(s0, 0.01, params, tables, args.steps)
    t_py = time.perf_counter() - t0
    best = math.inf
    for _ in range(5):
        t0 = time.perf_counter()
        b = _run_compiled(s0, 0.01, params, tables, args.steps)
        best = min(best, time.perf_counter() - t0)
    print(f"interpreted: {args.steps / t_py:12.0f} steps/s (baseline)")
    print(f"compiled:    {args.steps / best:12.0f} steps/s")
    print(f"ratio compiled/interpreted: {t_py / best:.1f}x")
    print(f"bit-identical end state: {tuple(a) == tuple(b)}")


if __name__ == "__main__":
    main()
