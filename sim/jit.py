"""Compile the project's scalar functions with numba, call tree and all.

The physics core (and the flight software's ``step``) are plain Python
functions that call each other through module globals. ``numba.njit`` cannot
call a plain Python function, so :func:`compile_function` clones each function
with a globals dict in which every project function it calls is replaced by
its own compiled clone, recursively, then compiles the clone. The source stays
plain Python (``flightsw`` keeps importing only the standard library) and the
interpreted and compiled runs execute the same code.

Compiled code is cached on disk (:func:`cache_key`, :func:`cache_dir`) under
a key that covers every source file of the packages the call tree lives in
(``sim/``, ``flightsw/``), numba's and llvmlite's versions, the Python version
and the CPU (name and features). numba's own cache key covers only the
function's own file and bytecode, so an edited callee could load stale code;
here any edit to any file of those packages is a new key, so stale code can
never load (a conservative key: an edit to a module outside the compiled tree
also recompiles, once). ``CHUTE_CACHE_DIR`` moves the cache; ``CHUTE_NO_CACHE=1``
turns it off.
"""

from __future__ import annotations

import hashlib
import os
import sys
import types
from functools import cache
from pathlib import Path
from typing import Any

_PROJECT_PREFIXES = ("sim.", "flightsw.")
_cache: dict[Any, Any] = {}


def _is_project_function(obj: object) -> bool:
    return isinstance(obj, types.FunctionType) and (obj.__module__ or "").startswith(
        _PROJECT_PREFIXES
    )


#: Callees with more bytecode than this are compiled as separate functions rather
#: than inlined. Everything in the closed loop, ``flightsw.step`` (about 10 kB)
#: included, is inlined: a call that passes and returns the trigger's State
#: costs ~60 ns a tick, and with flat plant data inlining ran the kernel at 485
#: against 595 ns per trajectory-tick. Functions marked ``jit_inline = False``
#: always stay separate: the loop itself, the kernel's per-run body, and the
#: helpers that loop over an array (table searches, fault rows, substeps), which
#: keeps the cold compile of the kernel at about 90 s (250 s with them inlined).
#: Not inlining the array-taking physics instead (LLVM then does not inline it)
#: measured 1,020 ns per tick.
INLINE_MAX_BYTECODE = 20000


def compile_function(fn: types.FunctionType, _inline: bool = False,
                     parallel: bool = False) -> Any:
    """Return ``numba.njit`` of ``fn`` with its project callees compiled too.

    Parameters
    ----------
    fn : function
        A numba-compatible project function (e.g. :func:`sim.physics.dynamics.rk4_step`).
    parallel : bool
        Compile ``fn`` itself with ``parallel=True`` (its ``numba.prange`` loops
        run on all threads); callees are compiled serial.

    Returns
    -------
    numba dispatcher
        Compiled lazily on first call; cached per function.
    """
    import numba  # deferred: only compiled runs pay for the import

    key = (fn, _inline, parallel)
    if key in _cache:
        return _cache[key]
    env = dict(fn.__globals__)
    for name in fn.__code__.co_names:
        obj = env.get(name)
        if _is_project_function(obj) and obj is not fn:
            small = (len(obj.__code__.co_code) <= INLINE_MAX_BYTECODE
                     and getattr(obj, "jit_inline", True))
            env[name] = compile_function(obj, _inline=small)
    clone = types.FunctionType(fn.__code__, env, fn.__name__, fn.__defaults__, fn.__closure__)
    clone.__doc__ = fn.__doc__
    # callees are inlined at numba-IR level (INLINE_MAX_BYTECODE): numba's calls pass
    # NamedTuples by value and reference-count every array argument, and LLVM did not
    # inline them itself (docs/campaigns.md)
    if _inline:
        compiled = numba.njit(clone, inline="always")
    else:
        compiled = numba.njit(clone, parallel=parallel)
        if caching_enabled():
            try:
                # what Dispatcher.enable_caching sets; the tag keeps parallel and serial apart
                compiled._cache = _keyed_cache(clone, f"{fn.__module__}.{fn.__qualname__}"
                                               + (".parallel" if parallel else ""))
            except OSError as exc:  # an unusable cache directory: compile in memory
                if not _cache_problems:
                    _cache_problems.append(f"compile cache {cache_dir()} unusable: {exc}")
    _cache[key] = compiled
    return compiled


_cache_problems: list[str] = []


def cache_problem() -> str:
    """Why this process could not use the on-disk cache ("" if it could)."""
    return _cache_problems[0] if _cache_problems else ""


def caching_enabled() -> bool:
    """False when ``CHUTE_NO_CACHE`` is set to anything but ``0`` or empty."""
    return os.environ.get("CHUTE_NO_CACHE", "") in ("", "0")


def _package_dirs() -> list[Path]:
    import flightsw
    import sim

    return [Path(m.__file__).resolve().parent for m in (sim, flightsw)]


@cache
def cache_key() -> str:
    """The on-disk cache key: sources, numba, llvmlite, Python and the CPU (hex sha256).

    Every ``*.py`` file under the ``sim`` and ``flightsw`` package directories
    is hashed with its relative path, in sorted order, and so is every
    ``NUMBA_*`` environment setting.
    """
    import llvmlite
    import llvmlite.binding as llvm
    import numba

    h = hashlib.sha256()
    for d in _package_dirs():
        for path in sorted(d.rglob("*.py")):
            h.update(str(path.relative_to(d.parent)).encode())
            h.update(b"\0")
            h.update(path.read_bytes())
            h.update(b"\0")
    features = llvm.get_host_cpu_features().flatten()
    # every NUMBA_* setting (optimisation level, CPU name, debug info, ...) can change the code
    numba_env = ";".join(f"{k}={v}" for k, v in sorted(os.environ.items())
                         if k.startswith("NUMBA_"))
    for part in (numba.__version__, llvmlite.__version__, sys.version, llvm.get_host_cpu_name(),
                 features, numba_env):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def cache_dir() -> Path:
    """Where this key's compiled code lives: ``$CHUTE_CACHE_DIR`` (default
    ``~/.cache/chute/numba``) / the first 24 hex digits of :func:`cache_key`."""
    root = os.environ.get("CHUTE_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "chute", "numba")
    return Path(root) / cache_key()[:24]


#: Key directories kept beside the current one (older ones are removed).
KEEP_CACHE_KEYS = 8


def prune_cache() -> None:
    """Remove all but the :data:`KEEP_CACHE_KEYS` most recently used key directories
    (each edit of the sources makes a new one; a stale one can never load)."""
    import shutil

    here = cache_dir()
    root = here.parent
    try:
        others = sorted((p for p in root.iterdir() if p.is_dir() and p != here),
                        key=lambda p: p.stat().st_mtime, reverse=True)
    except OSError:
        return  # nothing there yet, or not ours to list
    for old in others[KEEP_CACHE_KEYS:]:
        shutil.rmtree(old, ignore_errors=True)


def _keyed_cache(py_func: types.FunctionType, tag: str) -> Any:
    """A numba FunctionCache whose files live in :func:`cache_dir` and whose index
    stamp is the full :func:`cache_key` (a different key never loads)."""
    from numba.core.caching import CompileResultCacheImpl, FunctionCache, _CacheLocator

    class KeyedLocator(_CacheLocator):
        def __init__(self, func: types.FunctionType) -> None:
            self._path = str(cache_dir())

        def get_cache_path(self) -> str:
            return self._path

        def get_source_stamp(self) -> str:
            return cache_key()

        def get_disambiguator(self) -> str:
            return hashlib.sha256(tag.encode()).hexdigest()[:12]

        @classmethod
        def from_function(cls, func: types.FunctionType, py_file: str) -> KeyedLocator:
            return cls(func)

    class KeyedImpl(CompileResultCacheImpl):
        _locator_classes = [KeyedLocator]  # noqa: RUF012 - numba's class attribute

    class KeyedCache(FunctionCache):
        _impl_class = KeyedImpl

    if not _pruned:
        # the directory must be writable before anything compiles: numba would
        # otherwise fail only when it saves, after the compile
        import tempfile

        path = cache_dir()
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
        _pruned.append(True)
        prune_cache()
    return KeyedCache(py_func)


_pruned: list[bool] = []


def cache_stats(dispatcher: Any) -> tuple[int, int]:
    """(hits, misses) of a compiled function's on-disk cache in this process."""
    st = dispatcher.stats
    return sum(st.cache_hits.values()), sum(st.cache_misses.values())
