"""Compile the project's scalar functions with numba, call tree and all.

The physics core (and the flight software's ``step``) are plain Python
functions that call each other through module globals. ``numba.njit`` cannot
call a plain Python function, so :func:`compile_function` clones each function
with a globals dict in which every project function it calls is replaced by
its own compiled clone, recursively, then compiles the clone. The source stays
plain Python (``flightsw`` keeps importing only the standard library) and the
interpreted and compiled runs execute the same code.
"""

from __future__ import annotations

import types
from typing import Any

_PROJECT_PREFIXES = ("sim.", "flightsw.")
_cache: dict[Any, Any] = {}


def _is_project_function(obj: object) -> bool:
    return isinstance(obj, types.FunctionType) and (obj.__module__ or "").startswith(
        _PROJECT_PREFIXES
    )


#: Callees with more bytecode than this are compiled as separate functions rather
#: than inlined: inlining ``flightsw.step`` (about 9 kB) into the closed loop
#: doubled the compile time (23 s -> 40 s) and ran slower (13.5 ms -> 14 ms per
#: nominal run); the small physics helpers gain from inlining.
INLINE_MAX_BYTECODE = 2000


def compile_function(fn: types.FunctionType, _inline: bool = False,
                     parallel: bool = False) -> Any:
    """Return ``numba.njit`` of ``fn`` with its project callees compiled too.

    Parameters
    ----------
    fn : function
        A numba-compatible project function (e.g. :func:`sim.dynamics.rk4_step`).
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
    # callees are inlined at numba-IR level: a call boundary would incref and
    # decref every array in the params NamedTuple, which measured as ~90% of a
    # compiled RK4 step (benchmarks/rk4_throughput.py)
    if _inline:
        compiled = numba.njit(clone, inline="always")
    else:
        compiled = numba.njit(clone, parallel=parallel)
    _cache[key] = compiled
    return compiled
