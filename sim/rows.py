"""Nested NamedTuples of scalars as flat rows, and back, in compiled code.

A campaign block is structure-of-arrays: one float64 row and one int64 row
per run (:class:`RowLayout`), so the compiled kernel reads contiguous
arrays and builds each run's :class:`sim.closedloop.loop.FlightSetup` itself, where a
NamedTuple of scalars costs nothing, instead of unboxing a typed list of
Python objects (about 5 ms a run). The layout is derived once from the
NamedTuple classes' annotations, so a field added to any of them needs no
edit here.

Leaves and where they go:

* ``float`` -> the float64 row (bit-exact);
* ``int`` -> the int64 row (seeds and ticks below 2^63 exactly);
* ``bool`` -> the int64 row as 0 / 1;
* an ``IntEnum`` -> the int64 row as its value;
* ``tuple[X, Y, ...]`` of fixed length -> one leaf per element;
* a NamedTuple -> its fields, depth first.

:meth:`RowLayout.unpacker` returns a plain Python function, generated from the
layout, that numba compiles (``int()`` of an IntEnum and ``IntEnum(value)``
do not compile, so an enum is rebuilt by comparing against its members).
"""

from __future__ import annotations

import enum
import linecache
import typing
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:  # numpy is imported where rows are allocated: the flight computer's
    import numpy as np  # process writes its event rows with this module and no numpy


class Leaf(NamedTuple):
    """One scalar of a layout: its path from the root, its kind and its column."""

    path: tuple[str | int, ...]
    kind: Any  # float, int, bool or an IntEnum class
    column: int  # in the float row for floats, the int row otherwise


def _is_namedtuple(cls: Any) -> bool:
    return isinstance(cls, type) and issubclass(cls, tuple) and hasattr(cls, "_fields")


def _walk(cls: Any, path: tuple[str | int, ...], out: list[tuple[tuple, Any]]) -> None:
    if _is_namedtuple(cls):
        hints = typing.get_type_hints(cls)
        for name in cls._fields:
            _walk(hints[name], (*path, name), out)
        return
    if typing.get_origin(cls) is tuple:
        args = typing.get_args(cls)
        if not args or args[-1] is Ellipsis:
            raise TypeError(f"{'.'.join(map(str, path))}: a row leaf must be a fixed-length "
                            f"tuple, not {cls}")
        for i, a in enumerate(args):
            _walk(a, (*path, i), out)
        return
    if cls in (float, int, bool) or (isinstance(cls, type) and issubclass(cls, enum.IntEnum)):
        out.append((path, cls))
        return
    raise TypeError(f"{'.'.join(map(str, path))}: {cls} cannot live in a row (scalars only)")


class RowLayout:
    """The flat layout of a NamedTuple class of scalars (see the module docstring).

    Parameters
    ----------
    cls : type
        A NamedTuple class whose leaves are floats, ints, bools, IntEnums, fixed
        tuples of those, or NamedTuples of those.
    """

    def __init__(self, cls: type) -> None:
        self.cls = cls
        raw: list[tuple[tuple, Any]] = []
        _walk(cls, (), raw)
        leaves = []
        n_real = n_int = 0
        for path, kind in raw:
            if kind is float:
                leaves.append(Leaf(path, kind, n_real))
                n_real += 1
            else:
                leaves.append(Leaf(path, kind, n_int))
                n_int += 1
        self.leaves: tuple[Leaf, ...] = tuple(leaves)
        self.n_real = n_real
        self.n_int = n_int
        self._unpacker: Callable[..., Any] | None = None
        self._packer: Callable[..., Any] | None = None

    def pack(self, value: Any) -> tuple[list[float], list[int]]:
        """The float and int leaves of ``value`` (an instance of the layout's class).

        Driven by the class's annotations, not the values' runtime types, so a
        float field that holds an int still lands in the float row.
        """
        if self._packer is None:
            self._packer = self._generate_packer()
        return self._packer(value)

    def pack_many(self, values: list[Any]) -> tuple[np.ndarray, np.ndarray]:
        """Rows of many values: (float64 array (n, n_real), int64 array (n, n_int))."""
        import numpy as np

        reals = np.empty((len(values), self.n_real))
        ints = np.empty((len(values), self.n_int), dtype=np.int64)
        for i, v in enumerate(values):
            r, k = self.pack(v)
            reals[i] = r
            ints[i] = k
        return reals, ints

    def unpack(self, reals: np.ndarray, ints: np.ndarray) -> Any:
        """The value of one pair of rows (interpreted; the kernel compiles :meth:`unpacker`)."""
        return self.unpacker()(reals, ints)

    def unpacker(self) -> Callable[[np.ndarray, np.ndarray], Any]:
        """``f(reals_row, ints_row) -> value``, plain Python that numba compiles."""
        if self._unpacker is None:
            self._unpacker = self._generate()
        return self._unpacker

    def _generate(self) -> Callable[..., Any]:
        names: dict[str, Any] = {}

        def ref(obj: Any) -> str:
            key = f"_T{len(names)}"
            for k, v in names.items():
                if v is obj:
                    return k
            names[key] = obj
            return key

        by_path = {leaf.path: leaf for leaf in self.leaves}

        def expr(cls: Any, path: tuple) -> str:
            if _is_namedtuple(cls):
                hints = typing.get_type_hints(cls)
                return f"{ref(cls)}(" + ", ".join(
                    expr(hints[n], (*path, n)) for n in cls._fields) + ")"
            if typing.get_origin(cls) is tuple:
                return "(" + ", ".join(expr(a, (*path, i))
                                       for i, a in enumerate(typing.get_args(cls))) + ",)"
            leaf = by_path[path]
            if cls is float:
                return f"reals[{leaf.column}]"
            if cls is int:
                return f"ints[{leaf.column}]"
            if cls is bool:
                return f"ints[{leaf.column}] != 0"
            members = list(cls)
            text = f"{ref(cls)}.{members[-1].name}"
            for m in reversed(members[:-1]):
                text = (f"({ref(cls)}.{m.name} if ints[{leaf.column}] == {int(m.value)} "
                        f"else {text})")
            # a statement of its own: numba (on Python 3.11's bytecode) refuses some
            # conditional expressions among a call's arguments (UnsupportedBytecodeError;
            # a second enum leaf in Params tripped it)
            local = f"_e{len(enums)}"
            enums.append(f"{local} = {text}")
            return local

        enums: list[str] = []
        body = expr(self.cls, ())
        lines = "\n    ".join([*enums, f"return {body}"])
        return _define(f"unpack_{self.cls.__name__}", "reals, ints", lines, names,
                       self.cls, f"A {self.cls.__name__} from its float64 and int64 rows.")

    def _generate_packer(self) -> Callable[..., Any]:
        def access(path: tuple) -> str:
            return "value" + "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in path)

        reals = ", ".join(f"float({access(leaf.path)})" for leaf in self.leaves
                          if leaf.kind is float)
        ints = ", ".join(f"int({access(leaf.path)})" for leaf in self.leaves
                         if leaf.kind is not float)
        return _define(f"pack_{self.cls.__name__}", "value", f"return [{reals}], [{ints}]", {},
                       self.cls, f"The float and int leaves of a {self.cls.__name__}.")


def row_writer(cls: type, offset: int = 0) -> Callable[[np.ndarray, Any], None]:
    """``store(row, value)``: a NamedTuple of scalars (and fixed tuples of them) into one
    float64 row.

    Leaf j of ``cls`` (its fields in order, a fixed tuple's items in order) goes to
    column ``offset + j`` (ints are exact in float64 below 2^53: ticks, counters,
    bit masks; an IntEnum leaf is stored as its value). Plain Python that numba
    compiles; generated from the class, so the column order is never written twice.
    """
    found: list[tuple[tuple, Any]] = []
    _walk(cls, (), found)
    lines = []
    for j, (path, kind) in enumerate(found):
        ref = "value" + "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in path)
        # `+ 0`: an IntEnum's value (int() of an IntEnum does not compile); int leaves too,
        # since a field annotated int may hold IntEnum members (Telemetry.channel_health)
        tail = " + 0" if kind is int or (isinstance(kind, type)
                                         and issubclass(kind, enum.IntEnum)) else ""
        lines.append(f"row[{offset + j}] = {ref}{tail}")
    return _define(f"store_{cls.__name__}", "row, value", "\n    ".join(lines), {}, cls,
                   f"Write a {cls.__name__} into a float64 row, leaf j at column {offset} + j.")


def row_reader(cls: type, offset: int = 0) -> Callable[[Any], Any]:
    """``read(row) -> cls``: the inverse of :func:`row_writer` (plain Python, not compiled).

    Leaves are converted back to their annotated kind (float, bool, int or the
    IntEnum class).
    """
    def build(kind: Any, values: Any) -> Any:
        if _is_namedtuple(kind):
            hints = typing.get_type_hints(kind)
            return kind(*(build(hints[f], values) for f in kind._fields))
        if typing.get_origin(kind) is tuple:
            return tuple(build(a, values) for a in typing.get_args(kind))
        v = next(values)
        if kind is float:
            return float(v)
        if kind is bool:
            return bool(v)
        return kind(int(v))

    _walk(cls, (), [])  # refuse a class that cannot live in a row, now rather than per row
    return lambda row: build(cls, iter(list(row)[offset:]))


def row_columns(cls: type) -> tuple[str, ...]:
    """The column names of :func:`row_writer`'s leaves: a field's name, and a fixed
    tuple's items as the field's name with the item's index appended."""
    found: list[tuple[tuple, Any]] = []
    _walk(cls, (), found)
    return tuple("".join(str(p) for p in path) for path, _ in found)


def _define(name: str, args: str, body: str, names: dict[str, Any], cls: type,
            doc: str) -> Callable[..., Any]:
    """Compile one generated function; its source stays readable via ``linecache``."""
    source = f"def {name}({args}):\n    {body}\n"
    filename = f"<sim.rows {name} of {cls.__module__}.{cls.__qualname__}>"
    # the compile cache hashes a function's source text: keep the generated text findable
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    # __name__: a cached compiled function rebuilds its environment by importing it
    namespace: dict[str, Any] = {"__name__": __name__, **names}
    exec(compile(source, filename, "exec"), namespace)
    fn = namespace[name]
    fn.__module__ = __name__
    fn.__doc__ = doc + " (generated by sim.rows.RowLayout)"
    fn.generated_source = source  # type: ignore[attr-defined]
    return fn


