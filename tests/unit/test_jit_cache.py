"""The on-disk compile cache: a warm process loads, an edited callee never does, an edit
outside the call tree keeps it.

Each test works on a copy of the ``sim`` and ``flightsw`` packages in a
temporary directory, run in fresh interpreters with that copy first on the
path and the cache in its own folder, so editing a callee is a real edit of
a real source file.
"""

from __future__ import annotations

import json
import os
import resource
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
from sim.jit import (cache_dir, cache_key, cache_notes, cache_problem, cache_stats,
                     call_tree_stamp, compile_function)
from sim.physics.vehicle import constant_cd_vehicle
case = EntryCase(load_atmosphere("J"), constant_cd_vehicle(31.4), 7000.0, -0.6, 9.0e4)
params, tables = case.plant()
step = compile_function(rk4_step)
state = step(TrajectoryState(6000.0, -0.6, 60e3, 0.0), 0.01, params, tables)
hits, misses = cache_stats(step)
print(json.dumps({"velocity": state.velocity_mps, "hits": hits, "misses": misses,
                  "key": cache_key(), "stamp": call_tree_stamp(rk4_step),
                  "dir": str(cache_dir()), "problem": cache_problem(),
                  "notes": cache_notes()}))
"""


@pytest.fixture()
def project_copy(tmp_path: Path) -> Path:
    src = tmp_path / "src"
    for pkg in ("sim", "flightsw", "configs"):
        shutil.copytree(ROOT / pkg, src / pkg,
                        ignore=shutil.ignore_patterns("__pycache__"))
    return src


def probe(src: Path, cache: Path, file_size_limit: int | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), CHUTE_CACHE_DIR=str(cache),
               CHUTE_CONFIGS=str(src / "configs"))
    env.pop("CHUTE_NO_CACHE", None)

    def limit() -> None:  # the OS refuses writes past this size, as a full disk does
        if file_size_limit is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (file_size_limit, file_size_limit))

    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True,
                         text=True, check=True, cwd=src, preexec_fn=limit)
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
    assert edited["stamp"] != cold["stamp"] and edited["key"] == cold["key"]
    assert (edited["hits"], edited["misses"]) == (0, 1)  # compiled again, not loaded
    again = probe(project_copy, cache)
    assert (again["hits"], again["misses"]) == (1, 0)
    assert again["velocity"] == edited["velocity"]


def test_a_stamp_that_does_not_match_is_never_loaded(project_copy: Path,
                                                      tmp_path: Path) -> None:
    """Code compiled from other sources, in the same directory under the same name, is
    never loaded: a comment-only edit of a file of the tree is a new stamp."""
    cache = tmp_path / "cache"
    cold = probe(project_copy, cache)
    dyn = project_copy / "sim" / "physics" / "dynamics.py"
    original = dyn.read_text()
    dyn.write_text(original + "\n# edited\n")
    moved = probe(project_copy, cache)
    assert moved["dir"] == cold["dir"] and moved["stamp"] != cold["stamp"]
    assert (moved["hits"], moved["misses"]) == (0, 1)
    # back to the first sources: the files now hold the edited tree's code, not theirs
    dyn.write_text(original)
    back = probe(project_copy, cache)
    assert back["stamp"] == cold["stamp"] and (back["hits"], back["misses"]) == (0, 1)


def test_an_edit_outside_the_call_tree_keeps_the_compiled_code(project_copy: Path,
                                                               tmp_path: Path) -> None:
    """Before issue 27 any edit under sim/ or flightsw/ recompiled everything (a cold
    start each time); files the tree does not read leave its code loadable."""
    cache = tmp_path / "cache"
    cold = probe(project_copy, cache)
    for rel in ("sim/campaign/sensitivity.py", "sim/campaign/design.py", "flightsw/design.py"):
        path = project_copy / rel
        path.write_text(path.read_text() + "\n# edited\n")
    warm = probe(project_copy, cache)
    assert warm["stamp"] == cold["stamp"] and (warm["hits"], warm["misses"]) == (1, 0)


CONSTANT_PROBE = """
import json
from sim.jit import cache_stats, compile_function
from sim.probe_user import scaled
f = compile_function(scaled)
value = f(2.0)
print(json.dumps({"value": value, "hits": cache_stats(f)[0], "misses": cache_stats(f)[1]}))
"""


def test_a_constant_imported_from_outside_the_tree_is_part_of_its_stamp(
        project_copy: Path, tmp_path: Path) -> None:
    """numba freezes a global's value into the code: a constant imported from a file the
    tree does not otherwise read is stamped by its value, so editing it recompiles."""
    (project_copy / "sim" / "probe_constants.py").write_text("GAIN = 3.0\n")
    (project_copy / "sim" / "probe_user.py").write_text(
        "from sim.probe_constants import GAIN\n\n\ndef scaled(x):\n    return GAIN * x\n")
    env = dict(os.environ, PYTHONPATH=str(project_copy), CHUTE_CACHE_DIR=str(tmp_path / "c"))
    env.pop("CHUTE_NO_CACHE", None)

    def run() -> dict:
        out = subprocess.run([sys.executable, "-c", CONSTANT_PROBE], env=env, check=True,
                             capture_output=True, text=True, cwd=project_copy)
        return json.loads(out.stdout.strip().splitlines()[-1])

    assert run() == {"value": 6.0, "hits": 0, "misses": 1}
    assert run() == {"value": 6.0, "hits": 1, "misses": 0}
    (project_copy / "sim" / "probe_constants.py").write_text("GAIN = 5.0\n")
    assert run() == {"value": 10.0, "hits": 0, "misses": 1}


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


def _flip_bit(data: bytes) -> bytes:
    out = bytearray(data)
    out[len(out) // 2] ^= 0x10
    return bytes(out)


DAMAGE = {
    "flipped-bit": _flip_bit,
    "truncated": lambda data: data[: len(data) // 2],
    "garbage": lambda data: b"not a pickle at all" * 10,
}


@pytest.fixture(scope="module")
def warm_cache(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict]:
    """One project copy and one compiled cache of it (each damage test damages a copy)."""
    base = tmp_path_factory.mktemp("warm")
    src = base / "src"
    for pkg in ("sim", "flightsw", "configs"):
        shutil.copytree(ROOT / pkg, src / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    cache = base / "cache"
    return src, cache, probe(src, cache)


@pytest.mark.parametrize(("which", "damage"), [("nbc", "flipped-bit"), ("nbc", "truncated"),
                                               ("nbi", "flipped-bit"), ("nbi", "garbage")])
def test_a_damaged_cache_file_is_discarded_and_compiled_again(
        warm_cache: tuple[Path, Path, dict], tmp_path: Path, which: str, damage: str) -> None:
    src, pristine, cold = warm_cache
    cache = tmp_path / "cache"
    shutil.copytree(pristine, cache)
    key_dir = cache / Path(cold["dir"]).name
    (victim,) = key_dir.glob(f"dynamics.rk4_step-*.{which}")
    victim.write_bytes(DAMAGE[damage](victim.read_bytes()))
    # before the fix a flipped bit loaded as "cached" (and changed a campaign's answer)
    # and a truncated or garbage file raised UnpicklingError in every later process
    hurt = probe(src, cache)
    assert (hurt["hits"], hurt["misses"]) == (0, 1), damage
    assert hurt["velocity"] == cold["velocity"]
    assert any("discarded" in n and victim.name in n for n in hurt["notes"]), hurt["notes"]
    healed = probe(src, cache)  # the recompiled code was stored again
    assert (healed["hits"], healed["misses"]) == (1, 0) and healed["notes"] == []
    assert healed["velocity"] == cold["velocity"]


def test_a_cache_that_cannot_be_written_runs_compiled_in_memory(
        warm_cache: tuple[Path, Path, dict], tmp_path: Path) -> None:
    src, _, cold = warm_cache
    # the directory can be made (an empty probe file fits) but no compiled code can be
    # saved in it: before the fix numba's save raised out of the first compiled call
    full = probe(src, tmp_path / "full", file_size_limit=1024)
    assert full["velocity"] == cold["velocity"] and full["hits"] == 0
    assert "could not save compiled code" in full["problem"], full["problem"]


def test_the_inliner_shares_a_scope_only_while_it_inlines() -> None:
    """sim.jit lets numba's inliner copy a project callee without copying its scope per
    block (issue 27: the closed loop's cold compile 293 -> 148 s); every other deep copy
    of numba IR still copies the scope, as numba's own passes expect."""
    import copy

    from numba.core import ir

    from sim.jit import compile_function
    from sim.physics.dynamics import rk4_step

    compile_function(rk4_step)  # installs the hooks
    loc = ir.Loc("f.py", 1)
    scope = ir.Scope(None, loc)
    block = ir.Block(scope, loc)
    var = scope.define("x", loc)
    block.append(ir.Assign(ir.Const(1.0, loc), var, loc))
    copied = copy.deepcopy(block)
    assert copied.scope is not scope and copied.scope == scope
    assert copied.body[0].target.scope is copied.scope
    assert "x" in copied.scope.localvars


def test_every_function_compiled_separately_exists_and_its_specialisations_follow_it() -> None:
    import importlib

    from sim.campaign.kernel import KERNELS, fly_run
    from sim.jit import SEPARATE, compiled_separately

    for name in SEPARATE:
        module, _, qualname = name.rpartition(".")
        if not module.startswith(("sim.", "flightsw.")) or module == "sim.borrowed_probe":
            continue
        fn = getattr(importlib.import_module(module), qualname)  # a rename would drop it
        assert compiled_separately(fn), name
    # the rotating kernel's per-run body is fly_run's specialisation: separate as fly_run is
    rotating = KERNELS[1].block.__globals__["fly_run"]
    assert rotating is not fly_run and rotating.__skeleton__ is fly_run
    assert compiled_separately(rotating)


def test_every_stand_in_returns_what_its_original_does_for_every_argument_it_is_given() -> None:
    """A stand-in is compiled in its original's place, so it must equal it wherever the
    callers reach: a ring's write into a 16-tuple at every index of the ring."""
    import importlib
    import random

    from sim.jit import STAND_INS, stand_in

    assert STAND_INS, "nothing registered"
    rng = random.Random(29)
    originals = {}
    for name, (replacement, why) in STAND_INS.items():
        module, _, qualname = name.rpartition(".")
        original = getattr(importlib.import_module(module), qualname)  # a rename would drop it
        assert stand_in(original) is replacement and why
        assert stand_in(replacement) is replacement  # the stand-in is not itself replaced
        originals[name] = original
    put = originals["flightsw.trigger._put16"]
    select = stand_in(put)
    for _ in range(50):
        buf = tuple(rng.uniform(-1e3, 1e3) for _ in range(16))
        for i in range(16):
            x = rng.uniform(-1e3, 1e3)
            assert put(buf, i, x) == select(buf, i, x), i
