"""The on-disk compile cache: a warm process loads, an edited callee never does.

Each test works on a copy of the ``sim`` and ``flightsw`` packages in a
temporary directory, run in fresh interpreters with that copy first on the
path and the cache in its own folder, so editing a callee is a real edit of
a real source file.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# rk4_step's call tree spans files: physics/dynamics.py calls physics/atmosphere.py (inlined)
PROBE = """
import json, sys
from sim.physics.atmosphere import load_atmosphere
from sim.physics.dynamics import TrajectoryState, rk4_step
from sim.physics.entry import EntryCase
from sim.jit import cache_dir, cache_key, cache_problem, cache_stats, compile_function
from sim.physics.vehicle import constant_cd_vehicle
case = EntryCase(load_atmosphere("J"), constant_cd_vehicle(31.4), 7000.0, -0.6, 9.0e4)
params, tables = case.plant()
step = compile_function(rk4_step)
state = step(TrajectoryState(6000.0, -0.6, 60e3, 0.0), 0.01, params, tables)
hits, misses = cache_stats(step)
print(json.dumps({"velocity": state.velocity_mps, "hits": hits, "misses": misses,
                  "key": cache_key(), "dir": str(cache_dir()), "problem": cache_problem()}))
"""


@pytest.fixture()
def project_copy(tmp_path: Path) -> Path:
    src = tmp_path / "src"
    for pkg in ("sim", "flightsw", "configs"):
        shutil.copytree(ROOT / pkg, src / pkg,
                        ignore=shutil.ignore_patterns("__pycache__"))
    return src


def probe(src: Path, cache: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), CHUTE_CACHE_DIR=str(cache),
               CHUTE_CONFIGS=str(src / "configs"))
    env.pop("CHUTE_NO_CACHE", None)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                         text=True, check=True, cwd=src)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_second_process_loads_and_an_edited_callee_never_loads_stale(
        project_copy: Path, tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    cold = probe(project_copy, cache)
    assert (cold["hits"], cold["misses"]) == (0, 1)
    warm = probe(project_copy, cache)
    assert (warm["hits"], warm["misses"]) == (1, 0)
    assert warm["velocity"] == cold["velocity"]

    # edit a callee in another file than the compiled function's: the speed of
    # sound doubles, so Mach halves and the C_D lookup, drag and V all change
    atm = project_copy / "sim" / "physics" / "atmosphere.py"
    text = atm.read_text()
    line = "    sound_speed = math.sqrt(model.gamma * r_gas * temperature)\n"
    assert line in text
    atm.write_text(text.replace(line, line + "    sound_speed = 2.0 * sound_speed\n"))
    edited = probe(project_copy, cache)
    assert edited["key"] != cold["key"]
    assert (edited["hits"], edited["misses"]) == (0, 1)  # compiled again, not loaded
    again = probe(project_copy, cache)
    assert (again["hits"], again["misses"]) == (1, 0)
    assert again["velocity"] == edited["velocity"]


def test_a_stamp_that_does_not_match_is_never_loaded(project_copy: Path,
                                                      tmp_path: Path) -> None:
    """Even files put by hand under the right directory load only with the full key."""
    cache = tmp_path / "cache"
    cold = probe(project_copy, cache)
    # a comment-only edit changes the key: a new directory, the old one left alone
    dyn = project_copy / "sim" / "physics" / "dynamics.py"
    dyn.write_text(dyn.read_text() + "\n# edited\n")
    moved = probe(project_copy, cache)
    assert moved["dir"] != cold["dir"] and (moved["hits"], moved["misses"]) == (0, 1)
    # copy the old key's files into the new key's directory: the index stamp
    # (the full key) does not match, so numba ignores them and compiles
    shutil.rmtree(moved["dir"])
    shutil.copytree(cold["dir"], moved["dir"])
    forged = probe(project_copy, cache)
    assert (forged["hits"], forged["misses"]) == (0, 1)


def test_an_unusable_cache_directory_compiles_in_memory(project_copy: Path,
                                                        tmp_path: Path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    cold = probe(project_copy, tmp_path / "fresh")
    out = probe(project_copy, blocker / "cache")  # cannot be created under a file
    assert out["problem"].startswith("compile cache ") and "unusable" in out["problem"]
    assert out["hits"] == 0  # compiled in memory, nothing loaded
    assert out["velocity"] == cold["velocity"]
    assert cold["problem"] == ""


def test_cache_off_by_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    from sim.jit import caching_enabled

    monkeypatch.setenv("CHUTE_NO_CACHE", "1")
    assert not caching_enabled()
    monkeypatch.setenv("CHUTE_NO_CACHE", "0")
    assert caching_enabled()
