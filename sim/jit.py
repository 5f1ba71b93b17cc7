"""Compile the project's scalar functions with numba, call tree and all.

The physics core (and the flight software's ``step``) are plain Python
functions that call each other through module globals. ``numba.njit`` cannot
call a plain Python function, so :func:`compile_function` clones each function
with a globals dict in which every project function it calls is replaced by
its own compiled clone, recursively, then compiles the clone. The source stays
plain Python (``flightsw`` keeps importing only the standard library) and the
interpreted and compiled runs execute the same code.

Compiled code is cached on disk (:func:`cache_dir`, one directory per
:func:`cache_key`: numba's and llvmlite's versions, the Python version, the CPU's
name and features and every ``NUMBA_*`` setting). Each compiled function's code
is stamped with :func:`call_tree_stamp`: the source files of every function of
its call tree, of every project class it uses, this module's own, and the value
of every other global the tree reads (numba freezes those into the code, so a
constant imported from a file outside the tree is covered by its value). numba's
own cache key covers only the function's own file and bytecode, so an edited
callee could load stale code; here an edit to any file the tree reads is a new
stamp, so stale code can never load, and an edit outside it (the CLI, the
design, the summaries) leaves the compiled kernel loadable. ``CHUTE_CACHE_DIR``
moves the cache; ``CHUTE_NO_CACHE=1`` turns it off.

Every file is verified before it is used (:class:`_VerifiedCacheFile`): the
index carries the sha256 of its own contents and of each compiled-code file it
names, so a flipped bit, a truncated or a garbage file is discarded (and
recompiled, and noted: :func:`cache_notes`) instead of loaded or crashed on.
A cache that cannot be written (a full disk, a read-only directory) is a note
too (:func:`cache_problem`): the code runs compiled in memory. The digests
catch damage, not malice: the files are pickles, and loading a pickle runs
code, so only the user who runs chute may be able to write the directory.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import itertools
import marshal
import os
import sys
import threading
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
#: against 595 ns per trajectory-tick. The functions of :data:`SEPARATE` always
#: stay separate: the loop itself, the kernel's per-run body, and the helpers that
#: loop over an array (table searches, substeps), which keeps the cold compile of
#: the kernel at about 90 s (250 s with them inlined). Not inlining the array-taking
#: physics instead (LLVM then does not inline it) measured 1,020 ns per tick.
INLINE_MAX_BYTECODE = 20000

_LOOP_OVER_ARRAY = ("a loop over an array: a call of its own, so the closed loop's inlined "
                    "body has no loop that keeps numba from pruning the array's reference "
                    "counting (an atomic increment and decrement per use, per tick)")
_PRANGE_BODY = ("called in the campaign kernel's prange body: inlined there, numba's "
                "parallel array analysis fails on its NamedTuple unpacking (\"Dimension "
                "mismatch\"), so it stays its own compiled function (the loop inlined into it)")

#: The project functions compiled as calls of their own, never inlined, and why: the
#: one place the domain's numba workarounds live (a specialisation made with
#: :func:`rebound` follows its skeleton's entry). ``tests/unit/test_jit_cache.py``
#: checks that every name is a project function.
SEPARATE = {
    "sim.campaign.kernel.fly_run": "the kernel's per-run body: its private copies are "
    "allocated per run, not in the prange body, where numba may hoist an allocation out "
    "of the loop and share it",
    "sim.closedloop.flight.fly": _PRANGE_BODY,
    "sim.closedloop.flight.fly_globe": _PRANGE_BODY,
    "sim.physics.dynamics.interpolate_pairs": _LOOP_OVER_ARRAY,
    "sim.physics.atmosphere.layered_state": _LOOP_OVER_ARRAY + " (its table's row search)",
    "sim.physics.atmosphere.tabulated_state": _LOOP_OVER_ARRAY + " (its table's row search)",
    "sim.closedloop.threedof.rk4_steps": _LOOP_OVER_ARRAY + " (made only with substeps)",
}


def _put16_select(buf: tuple[float, ...], i: int, x: float) -> tuple[float, ...]:
    """``flightsw.trigger._put16`` as numba compiles it: one select per element."""
    return (
        x if i == 0 else buf[0], x if i == 1 else buf[1], x if i == 2 else buf[2],
        x if i == 3 else buf[3], x if i == 4 else buf[4], x if i == 5 else buf[5],
        x if i == 6 else buf[6], x if i == 7 else buf[7], x if i == 8 else buf[8],
        x if i == 9 else buf[9], x if i == 10 else buf[10], x if i == 11 else buf[11],
        x if i == 12 else buf[12], x if i == 13 else buf[13], x if i == 14 else buf[14],
        x if i == 15 else buf[15],
    )


#: Compiled stand-ins: a project function whose readable form numba cannot compile ->
#: the function compiled in its place, and why. A stand-in returns what the original does
#: for every argument its callers pass (``tests/unit/test_jit_cache.py`` checks each on
#: all of them), so ``flightsw`` keeps its readable form and the compiled runs stay
#: bit-identical to the interpreted ones.
STAND_INS: dict[str, tuple[types.FunctionType, str]] = {
    "flightsw.trigger._put16": (
        _put16_select, "a ring's write into a 16-tuple: numba slices a tuple only at "
        "constant bounds, and has no item assignment for an immutable tuple"),
}


def stand_in(obj: Any) -> Any:
    """The function compiled in place of ``obj`` (:data:`STAND_INS`), or ``obj`` itself."""
    if not isinstance(obj, types.FunctionType):
        return obj
    entry = STAND_INS.get(f"{obj.__module__}.{obj.__qualname__}")
    return obj if entry is None else entry[0]


def compiled_separately(fn: types.FunctionType) -> bool:
    """True if ``fn`` (or the skeleton it was :func:`rebound` from) is in :data:`SEPARATE`."""
    skeleton = getattr(fn, "__skeleton__", fn)
    return f"{skeleton.__module__}.{skeleton.__qualname__}" in SEPARATE


_inlining = threading.local()


def _share_scope_while_inlining() -> None:
    """Let numba's inliner copy a project callee's IR without copying its scope per block.

    numba inlines an ``inline="always"`` callee (``InlineWorker.inline_ir``) by deep-
    copying its IR twice, one block at a time; every variable in a block refers to the
    function's scope, which holds every variable of the function, so each block's copy
    copies the whole scope again: the cost grows as blocks x variables, and in the
    closed loop, whose callees arrive already inlined, it is most of the cold compile
    (docs/campaigns.md, "Where users wait"). The callee IR being inlined is built
    afresh for that one call site and dropped after it, so while a project callee is
    inlined its copies share its scope instead (``Scope.__deepcopy__`` returns the
    scope itself then, and only then). The code compiled is the same; the tests
    compare it with the interpreted code bit for bit. Applied only where numba has the
    methods it wraps, unchanged otherwise.
    """
    from numba.core import ir
    from numba.core.inline_closurecall import InlineWorker

    original = InlineWorker.inline_ir
    if getattr(original, "chute_shares_scope", False) or hasattr(ir.Scope, "__deepcopy__"):
        return

    def inline_ir(self: Any, caller_ir: Any, block: Any, i: int, callee_ir: Any,
                  callee_freevars: Any, arg_typs: Any = None) -> Any:
        func = getattr(getattr(callee_ir, "func_id", None), "func", None)
        if not _is_project_function(func) or arg_typs is not None:
            return original(self, caller_ir, block, i, callee_ir, callee_freevars, arg_typs)
        _inlining.active = True
        try:
            return original(self, caller_ir, block, i, callee_ir, callee_freevars, arg_typs)
        finally:
            _inlining.active = False

    def scope_deepcopy(scope: Any, memo: dict[int, Any]) -> Any:
        if getattr(_inlining, "active", False):
            return scope
        copied = ir.Scope.__new__(ir.Scope)  # the default deep copy, field by field
        memo[id(scope)] = copied
        for name, value in scope.__dict__.items():
            setattr(copied, name, copy.deepcopy(value, memo))
        return copied

    inline_ir.chute_shares_scope = True  # type: ignore[attr-defined]
    InlineWorker.inline_ir = inline_ir
    ir.Scope.__deepcopy__ = scope_deepcopy


def borrowed(array: Any) -> Any:
    """``array`` itself; compiled, a view of it that numba does not reference-count.

    numba reference-counts an array each time a compiled function binds it, and in
    the closed loop, whose stages are inlined into one body, that is every inlined
    call that takes the plant's tables: 32 increments and 108 decrements in the
    compiled tick, each an atomic instruction (docs/campaigns.md). The compiled
    counterpart returns the same data, shape and strides as a
    :class:`BorrowedArray`, whose layout has no reference count for numba to
    change. It is valid only while ``array`` itself is alive, so a function borrows
    its own arguments (which its caller holds) and never returns or stores the view.
    Interpreted, there is nothing to count: the array is returned as it is, so both
    paths read the same numbers.
    """
    return array


@cache
def _borrow_intrinsic() -> Any:
    """The compiled :func:`borrowed` (numba imported only when code is compiled)."""
    from numba import types as nbtypes
    from numba.core import cgutils
    from numba.extending import intrinsic, models, register_model

    class BorrowedArray(nbtypes.Array):
        """An array type whose data model holds no reference count (:func:`borrowed`)."""

        def __init__(self, dtype: Any, ndim: int, layout: str, readonly: bool = False,
                     aligned: bool = True) -> None:
            kind = "readonly borrowed array" if readonly else "borrowed array"
            super().__init__(dtype, ndim, layout, readonly=readonly, aligned=aligned,
                             name=f"{kind}({dtype}, {ndim}d, {layout})")

    @register_model(BorrowedArray)
    class BorrowedArrayModel(models.StructModel):
        """numba's array layout with the meminfo field an untracked pointer."""

        def __init__(self, dmm: Any, fe_type: Any) -> None:
            members = [
                ("meminfo", nbtypes.voidptr),
                ("parent", nbtypes.pyobject),
                ("nitems", nbtypes.intp),
                ("itemsize", nbtypes.intp),
                ("data", nbtypes.CPointer(fe_type.dtype)),
                ("shape", nbtypes.UniTuple(nbtypes.intp, fe_type.ndim)),
                ("strides", nbtypes.UniTuple(nbtypes.intp, fe_type.ndim)),
            ]
            super().__init__(dmm, fe_type, members)

    @intrinsic
    def borrow(typingctx: Any, array: Any) -> Any:
        if not isinstance(array, nbtypes.Array):
            return None
        if isinstance(array, BorrowedArray):
            return array(array), lambda context, builder, sig, args: args[0]
        view = BorrowedArray(array.dtype, array.ndim, array.layout,
                             readonly=not array.mutable, aligned=array.aligned)

        def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
            src = context.make_array(sig.args[0])(context, builder, value=args[0])
            dst = context.make_array(sig.return_type)(context, builder)
            dst.meminfo = cgutils.get_null_value(dst.meminfo.type)
            dst.parent = cgutils.get_null_value(dst.parent.type)
            for field in ("nitems", "itemsize", "data", "shape", "strides"):
                setattr(dst, field, getattr(src, field))
            return dst._getvalue()

        return view(array), codegen

    return borrow


def rebound(fn: types.FunctionType, name: str, names: dict[str, Any]) -> types.FunctionType:
    """``fn``'s code under another name, with the globals in ``names`` resolving to others.

    The one way a skeleton is specialised here (the closed loop's hooks, the campaign
    kernel's per-run flight, a compiled clone's callees): the code object is shared,
    not copied, so an edit to ``fn`` reaches every specialisation; only what the names
    resolve to differs. The new function's ``__skeleton__`` is ``fn`` (or ``fn``'s own
    skeleton), so it is compiled as its skeleton is (:func:`compiled_separately`).

    Parameters
    ----------
    fn : function
        The skeleton.
    name : str
        The new function's ``__name__`` and ``__qualname__`` (the compile cache keys on it).
    names : dict
        Global name -> the object it resolves to in the new function.
    """
    env = dict(fn.__globals__)
    env.update(names)
    out = types.FunctionType(fn.__code__, env, name, fn.__defaults__, fn.__closure__)
    out.__qualname__ = name
    out.__doc__ = fn.__doc__
    out.__annotations__ = dict(fn.__annotations__)
    out.__skeleton__ = getattr(fn, "__skeleton__", fn)  # type: ignore[attr-defined]
    return out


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

    _share_scope_while_inlining()
    key = (fn, _inline, parallel)
    if key in _cache:
        return _cache[key]
    env: dict[str, Any] = {}
    for name in fn.__code__.co_names:
        obj = stand_in(fn.__globals__.get(name))
        if obj is borrowed:
            env[name] = _borrow_intrinsic()
        elif _is_project_function(obj) and obj is not fn:
            small = (len(obj.__code__.co_code) <= INLINE_MAX_BYTECODE
                     and not compiled_separately(obj))
            env[name] = compile_function(obj, _inline=small)
    clone = rebound(fn, fn.__name__, env)
    clone.__qualname__ = fn.__qualname__
    # callees are inlined at numba-IR level (INLINE_MAX_BYTECODE): numba's calls pass
    # NamedTuples by value and reference-count every array argument, and LLVM did not
    # inline them itself (docs/campaigns.md)
    if _inline:
        compiled = numba.njit(clone, inline="always")
    else:
        # nogil: a compiled call leaves Python threads free to run beside it (the
        # design flies its truth corridor on every core); the code is the same
        compiled = numba.njit(clone, parallel=parallel, nogil=True)
        if caching_enabled():
            try:
                # what Dispatcher.enable_caching sets; the tag keeps parallel and serial apart
                compiled._cache = _keyed_cache(clone, f"{fn.__module__}.{fn.__qualname__}"
                                               + (".parallel" if parallel else ""),
                                               call_tree_stamp(fn))
            except OSError as exc:  # an unusable cache directory: compile in memory
                _note_problem(f"compile cache {cache_dir()} unusable: {exc}")
    _cache[key] = compiled
    return compiled


_cache_problems: list[str] = []
_cache_notes: list[str] = []


def cache_problem() -> str:
    """Why this process could not use the on-disk cache ("" if it could): the directory
    cannot be made or written, or a compiled function could not be saved in it."""
    return _cache_problems[0] if _cache_problems else ""


def cache_notes() -> list[str]:
    """The cache files this process found damaged and discarded (each recompiled)."""
    return list(_cache_notes)


def _note_problem(text: str) -> None:
    if not _cache_problems:
        _cache_problems.append(text)


def caching_enabled() -> bool:
    """False when ``CHUTE_NO_CACHE`` is set to anything but ``0`` or empty."""
    return os.environ.get("CHUTE_NO_CACHE", "") in ("", "0")


@cache
def cache_key() -> str:
    """The cache directory's key: numba, llvmlite, Python, the CPU and every ``NUMBA_*``
    environment setting (hex sha256); the sources are each function's
    :func:`call_tree_stamp`."""
    import llvmlite
    import llvmlite.binding as llvm
    import numba

    h = hashlib.sha256()
    features = llvm.get_host_cpu_features().flatten()
    # every NUMBA_* setting (optimisation level, CPU name, debug info, ...) can change the code
    numba_env = ";".join(f"{k}={v}" for k, v in sorted(os.environ.items())
                         if k.startswith("NUMBA_"))
    for part in (numba.__version__, llvmlite.__version__, sys.version, llvm.get_host_cpu_name(),
                 features, numba_env):
        h.update(part.encode())
        h.update(b"\0")
    return h.hexdigest()


def _project_module(obj: object) -> str | None:
    """The name of the project module a module, class or function comes from (None for
    the standard library's, numpy's, numba's)."""
    name = obj.__name__ if isinstance(obj, types.ModuleType) else getattr(obj, "__module__", "")
    return name if isinstance(name, str) and name.startswith(_PROJECT_PREFIXES) else None


def _code_objects(code: types.CodeType) -> list[types.CodeType]:
    """A code object and every code object nested in it (comprehensions, closures)."""
    out = [code]
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            out += _code_objects(const)
    return out


def _value_text(value: object) -> str:
    """A global's value as the stamp holds it: what numba would freeze into the code."""
    if isinstance(value, (bool, int, float, complex, str, bytes, tuple, frozenset)) or (
            value is None):
        return repr(value)
    if hasattr(value, "tobytes") and hasattr(value, "dtype"):  # a numpy array or scalar
        return f"{value.dtype}:{getattr(value, 'shape', ())}:{value.tobytes().hex()}"
    if callable(value):  # a library function (math.sin, np.empty, a numba intrinsic)
        return f"{getattr(value, '__module__', '')}.{getattr(value, '__qualname__', '')}"
    text = repr(value)
    # an object whose repr is its address is not a value numba can freeze: its type says
    # what it is without making every process's stamp new
    return type(value).__qualname__ if " at 0x" in text else text


def call_tree_stamp(fn: types.FunctionType) -> str:
    """What a compiled function's cached code is valid for (hex sha256).

    The traversal :func:`compile_function` makes: ``fn`` and every project function it
    calls, recursively. Hashed: the source file of the module of each (by module name),
    of each project class or module they name, and of this module; ``name=value`` of
    every other global they read (:func:`_value_text`); and :func:`cache_key`.
    """
    # module name -> its source file (a function's own file: a benchmark's functions
    # carry a project module name they were not imported under)
    modules: dict[str, str] = {__name__: __file__}
    values: set[str] = set()
    seen: set[types.FunctionType] = set()
    todo = [fn]
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        if os.path.isfile(f.__code__.co_filename):
            modules[f.__module__] = f.__code__.co_filename
        else:  # generated (sim.rows): its code itself, and the generator's file
            values.add(f"{f.__module__}.{f.__qualname__} code="
                       f"{hashlib.sha256(marshal.dumps(f.__code__)).hexdigest()}")
            if f.__module__ in sys.modules:
                modules.setdefault(f.__module__, sys.modules[f.__module__].__file__)
        for code in _code_objects(f.__code__):
            for name in code.co_names:
                if name not in f.__globals__:
                    continue  # an attribute's name, or a builtin
                obj = stand_in(f.__globals__[name])
                if _is_project_function(obj):
                    todo.append(obj)
                    continue
                module = _project_module(obj if isinstance(obj, (type, types.ModuleType))
                                         else type(obj))
                if module is not None and module in sys.modules:  # a project module,
                    modules.setdefault(module, sys.modules[module].__file__)  # class, instance
                if not isinstance(obj, (type, types.ModuleType)):
                    values.add(f"{f.__module__}.{name}={_value_text(obj)}")
    h = hashlib.sha256()
    for module, path in sorted(modules.items()):
        h.update(module.encode())
        h.update(b"\0")
        h.update(Path(path).read_bytes())
        h.update(b"\0")
    for text in sorted(values):
        h.update(text.encode())
        h.update(b"\0")
    h.update(cache_key().encode())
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
    (each numba, Python or CPU makes a new one; a stale one can never load)."""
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


def _verified_cache_file_class() -> type:
    """numba's index-and-data cache file, with every file verified before use (built on
    first use: numba is imported only by compiled runs)."""
    import pickle

    from numba.core.caching import IndexDataCacheFile

    class VerifiedCacheFile(IndexDataCacheFile):
        """The index holds ``(stamp, {key: (data file, sha256)})`` after the sha256 of
        that payload; a data file is read only if its digest matches. Anything that
        does not verify, or does not unpickle, is discarded (and recompiled)."""

        def _discard(self, path: str, why: str) -> None:
            _cache_notes.append(f"compile cache: discarded {os.path.basename(path)} ({why}); "
                                "compiled again")
            with contextlib.suppress(OSError):
                os.unlink(path)

        def _load_index(self) -> dict[Any, Any]:
            try:
                with open(self._index_path, "rb") as f:
                    raw = f.read()
            except FileNotFoundError:
                return {}
            except OSError as exc:
                self._discard(self._index_path, exc.strerror or str(exc))
                return {}
            try:
                version, body = _split_index(raw)
                if version != self._version:
                    return {}  # another numba's cache: not ours to read
                digest, payload = body[:32], body[32:]
                if hashlib.sha256(payload).digest() != digest:
                    raise ValueError("its digest does not match its contents")
                stamp, overloads = pickle.loads(payload)
            except Exception as exc:  # any damage: discard, compile again
                self._discard(self._index_path, f"damaged index: {exc}")
                return {}
            return overloads if stamp == self._source_stamp else {}

        def _save_index(self, overloads: dict[Any, Any]) -> None:
            payload = self._dump((self._source_stamp, overloads))
            with self._open_for_write(self._index_path) as f:
                pickle.dump(self._version, f, protocol=-1)
                f.write(hashlib.sha256(payload).digest())
                f.write(payload)

        def save(self, key: Any, data: Any) -> None:
            overloads = self._load_index()
            entry = overloads.get(key)
            if entry is None:
                used = {name for name, _ in overloads.values()}
                name = next(n for i in itertools.count(1)
                            if (n := self._data_name(i)) not in used)
            else:
                name = entry[0]
            blob = self._dump(data)
            # the data first: an index never names a file that is not (yet) whole
            with self._open_for_write(self._data_path(name)) as f:
                f.write(blob)
            overloads[key] = (name, hashlib.sha256(blob).hexdigest())
            self._save_index(overloads)

        def load(self, key: Any) -> Any:
            entry = self._load_index().get(key)
            if entry is None:
                return None
            name, digest = entry
            path = self._data_path(name)
            try:
                with open(path, "rb") as f:
                    blob = f.read()
            except OSError:
                return None  # removed since the index was written: compile again
            if hashlib.sha256(blob).hexdigest() != digest:
                self._discard(path, "its digest does not match the index")
                return None
            try:
                return pickle.loads(blob)
            except Exception as exc:  # verified yet unreadable: compile
                self._discard(path, f"cannot be read: {exc}")
                return None

    return VerifiedCacheFile


def _split_index(raw: bytes) -> tuple[Any, bytes]:
    """(numba version, the rest) of an index file's bytes."""
    import io
    import pickle

    f = io.BytesIO(raw)
    version = pickle.load(f)
    return version, raw[f.tell():]


def _keyed_cache(py_func: types.FunctionType, tag: str, stamp: str) -> Any:
    """A numba FunctionCache whose files live in :func:`cache_dir`, whose index stamp is
    the function's :func:`call_tree_stamp` (a different one never loads) and whose files
    are verified before use; a load or a save that fails never fails the caller."""
    from numba.core.caching import CompileResultCacheImpl, FunctionCache, _CacheLocator

    class KeyedLocator(_CacheLocator):
        def __init__(self, func: types.FunctionType) -> None:
            self._path = str(cache_dir())

        def get_cache_path(self) -> str:
            return self._path

        def get_source_stamp(self) -> str:
            return stamp

        def get_disambiguator(self) -> str:
            return hashlib.sha256(tag.encode()).hexdigest()[:12]

        @classmethod
        def from_function(cls, func: types.FunctionType, py_file: str) -> KeyedLocator:
            return cls(func)

    class KeyedImpl(CompileResultCacheImpl):
        _locator_classes = [KeyedLocator]  # noqa: RUF012 - numba's class attribute

    verified = _verified_cache_file_class()

    class KeyedCache(FunctionCache):
        _impl_class = KeyedImpl

        def __init__(self, func: types.FunctionType) -> None:
            super().__init__(func)
            self._cache_file = verified(cache_path=self._cache_path,
                                        filename_base=self._impl.filename_base,
                                        source_stamp=self._impl.locator.get_source_stamp())

        def load_overload(self, sig: Any, target_context: Any) -> Any:
            try:
                return super().load_overload(sig, target_context)
            except Exception as exc:  # a cache never fails a run
                _cache_notes.append(f"compile cache: could not load {self._name}: {exc}; "
                                    "compiled again")
                return None

        def save_overload(self, sig: Any, data: Any) -> None:
            try:
                super().save_overload(sig, data)
            except Exception as exc:  # a full disk: run compiled in memory
                text = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
                _note_problem(f"compile cache {cache_dir()}: could not save compiled code "
                              f"({text}); running it from memory")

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


def cache_totals() -> tuple[int, int]:
    """(loaded, compiled) signatures over every function :func:`compile_function` made in
    this process: those loaded from the on-disk cache and those compiled (a miss)."""
    loaded = compiled = 0
    for dispatcher in list(_cache.values()):
        stats = getattr(dispatcher, "stats", None)
        if stats is not None:
            loaded += sum(stats.cache_hits.values())
            compiled += sum(stats.cache_misses.values())
    return loaded, compiled
