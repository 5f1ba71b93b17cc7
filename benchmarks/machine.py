"""The machine's own reference costs, printed beside every benchmark's result.

A figure measured on one machine holds on another of the same kind only beside
what that machine costs for the simplest work of the same sort: a compiled
scalar loop of libm calls (what the kernels are made of) and the same loop
interpreted (what an uncompiled Python loop pays per iteration). Also here: a
``chute`` command timed in a process of its own (:func:`chute_process`).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time

from sim.jit import compile_function


def libm_loop(n: int) -> float:
    """n iterations of sin + exp (the reference loop)."""
    x = 0.1
    for _ in range(n):
        x = math.sin(x) * 1.0000001 + math.exp(-x) * 1e-3 + 0.1
    return x


libm_loop.__module__ = "sim.benchmark"  # compile_function compiles project functions only


def _best_of(fn, n: int, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn(n)
        best = min(best, time.perf_counter() - t)
    return best / n * 1e9


def compiled_libm_ns(n: int = 1_000_000, repeat: int = 5) -> float:
    """ns per iteration of the compiled reference loop (one core)."""
    compiled = compile_function(libm_loop)
    compiled(10)
    return _best_of(compiled, n, repeat)


def interpreted_libm_ns(n: int = 200_000, repeat: int = 3) -> float:
    """ns per iteration of the same loop interpreted (one core)."""
    return _best_of(libm_loop, n, repeat)


def describe() -> str:
    """One line: cores and both reference costs."""
    return (f"machine: {os.cpu_count() or 1} cores; reference libm loop (sin + exp) "
            f"compiled {compiled_libm_ns():.1f} ns/iteration, interpreted "
            f"{interpreted_libm_ns():.0f} ns/iteration (one core)")


def chute_process(argv: list[str], env: dict[str, str] | None = None,
                  ) -> tuple[float, int, str, int]:
    """Wall time (s), peak RSS (kB, this child's own rusage), stdout and exit code of one
    ``python -m chute.cli ARGV`` process."""
    t = time.perf_counter()
    with tempfile.TemporaryFile("w+") as stdout:
        proc = subprocess.Popen([sys.executable, "-m", "chute.cli", *argv], stdout=stdout,
                                stderr=subprocess.DEVNULL, env=env)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t
        stdout.seek(0)
        return wall, usage.ru_maxrss, stdout.read(), os.waitstatus_to_exitcode(status)
