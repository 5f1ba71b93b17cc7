"""The trigger's resource bounds and its time per tick, the C unit beside the reference.

Measured on the differential test's stream (``tests/differential/diffkit.py``:
random cases of every filter, 1-3 channels, every fault kind; ``--frames``, default
200,000), in one run:

* the C unit's state and parameter sizes (``sizeof``), and its worst-case stack per
  call from GCC's own frame sizes and call graph (``sim.ccore.stack_bound``);
* time per tick of each core: the worst frame and the mean, each frame's cost the
  least of several steps from the same state (so a preemption does not count):
  the C unit natively (its test driver, ``clock_gettime``), the C unit through
  ctypes (what ``chute fsw --core c`` pays per call) and the reference interpreted
  (``flightsw.trigger.step``, what ``chute fsw`` runs);
* instructions per tick of the C unit by valgrind's callgrind (x86-64, as built): the
  mean over the stream, and the slowest frame's own count (the stream replayed to just
  before it and to it, the difference);
* the ratio of the cores.

Beside them, the machine's reference costs (``benchmarks/machine.py``): a compiled and
an interpreted libm loop. Usage::

    python benchmarks/c_trigger.py [--frames 200000]
"""

from __future__ import annotations

import argparse
import math
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "benchmarks"), str(ROOT / "tests"),
                str(ROOT / "tests" / "differential")]

import diffkit  # noqa: E402
import machine  # noqa: E402

from flightsw import Command  # noqa: E402
from sim import ccore  # noqa: E402

REPEATS = 5


def per_frame_ns(core: ccore.Core, stream: list, repeats: int = REPEATS) -> tuple[float, float]:
    """(worst, mean) ns of one step of ``core`` over the stream's frames."""
    clock = time.perf_counter_ns
    worst = total = 0.0
    n = 0
    state = params = None
    for rec in stream:
        if rec[0] == "params":
            params = rec[1]
            state = core.initial_state(params)
        elif rec[0] == "command":
            state, _ = core.handle_command(state, Command(rec[1], rec[2]), params)
        else:
            best = math.inf
            for _ in range(repeats):
                t = clock()
                core.step(state, rec[1], params)
                best = min(best, clock() - t)
            worst = max(worst, best)
            total += best
            n += 1
            state, _ = core.step(state, rec[1], params)
    return worst, total / n


def native_ns(data: bytes) -> tuple[float, float, int]:
    """(worst, mean) ns of ``trigger_step_values`` in the driver, and the slowest
    frame's record index."""
    _, done = diffkit.driver_rows(ccore.build("driver"), data, ("--time",))
    m = re.search(rb"worst_ns ([\d.]+) mean_ns ([\d.]+) worst_record (\d+)", done.stderr)
    if done.returncode != 0 or m is None:
        raise SystemExit(f"driver --time failed: {done.stderr!r}")
    return float(m.group(1)), float(m.group(2)), int(m.group(3))


def callgrind_ir(data: bytes, tmp: Path) -> int:
    """Instructions of ``trigger_step_values`` and its callees, by callgrind."""
    out = tmp / "callgrind.out"
    driver = ccore.build("driver")
    done = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
                           str(driver)], input=data, capture_output=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"callgrind failed: {done.stderr[-500:]!r}")
    ann = subprocess.run(["callgrind_annotate", "--inclusive=yes", str(out)],
                         capture_output=True, text=True, check=False).stdout
    return next((int(line.split()[0].replace(",", "")) for line in ann.splitlines()
                 if "trigger_step_values" in line), 0)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200_000)
    args = ap.parse_args()
    lib = ccore.library()
    stream = diffkit.random_stream(args.frames)
    frames = diffkit.frames_in(stream)
    data = diffkit.encode(stream)
    print(f"stream: {frames} frames in {len(stream)} records (tests/differential/diffkit.py, "
          f"seed {diffkit.SEED})")
    bound, path = ccore.stack_bound()
    print(f"  C state {lib.trigger_sizeof(0)} B, parameters {lib.trigger_sizeof(1)} B, "
          f"inputs {lib.trigger_sizeof(2)} B, telemetry frame {lib.trigger_sizeof(6)} B")
    print(f"  C worst-case stack per trigger_step_values call: {bound} B ({' -> '.join(path)}); "
          f"trigger_command_values {ccore.stack_bound('trigger_command_values')[0]} B, "
          f"trigger_telemetry_values {ccore.stack_bound('trigger_telemetry_values')[0]} B")
    c_worst, c_mean, worst_record = native_ns(data)
    ct_worst, ct_mean = per_frame_ns(ccore.CORE_C, stream)
    py_worst, py_mean = per_frame_ns(ccore.CORE_PYTHON, stream)
    print("  time per tick (each frame the least of "
          f"{REPEATS} steps from its state)      worst        mean")
    for name, w, m in (("C, native (driver)", c_worst, c_mean),
                       ("C through ctypes (chute fsw --core c)", ct_worst, ct_mean),
                       ("Python reference (chute fsw)", py_worst, py_mean)):
        print(f"    {name:<45} {w / 1000:8.2f} us {m / 1000:8.3f} us")
    print(f"  reference / C native: worst {py_worst / c_worst:.0f}x, mean "
          f"{py_mean / c_mean:.0f}x; reference / C through ctypes: mean "
          f"{py_mean / ct_mean:.1f}x")
    if shutil.which("valgrind") and shutil.which("callgrind_annotate"):
        with tempfile.TemporaryDirectory() as tmp:
            ir = callgrind_ir(data, Path(tmp))
            # the slowest frame's own instructions: the stream to it, less the stream to
            # just before it
            upto = diffkit.encode(stream[:worst_record + 1])
            before = diffkit.encode(stream[:worst_record])
            ir_to = callgrind_ir(upto, Path(tmp))
            ir_before = callgrind_ir(before, Path(tmp))
        print(f"  C instructions per tick (callgrind, x86-64 -O2): mean {ir / frames:.0f}; the "
              f"slowest frame (record {worst_record}) {ir_to - ir_before}")
    else:
        print("  (valgrind not installed: no instruction counts)")
    # keep the reference honest: the stream's reference rows are the C rows
    want = diffkit.reference_rows(stream)
    got, _ = diffkit.driver_rows(ccore.build("driver"), data)
    diff = diffkit.first_difference(stream, want, got)
    print("  the C rows equal the reference's bit for bit" if not diff else f"  DIFFER: {diff}")
    print(f"  this machine: {machine.describe()}")
    return 0 if not diff else 1


if __name__ == "__main__":
    raise SystemExit(main())
