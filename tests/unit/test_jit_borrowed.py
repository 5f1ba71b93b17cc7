"""``sim.jit.borrowed``: the array itself interpreted, a view numba does not
reference-count compiled, reading and writing the same memory.

The probe functions below follow the closed loop's shape (an inlined stage that
takes the array, called in branches of a loop, calling another inlined stage in a
branch): the shape in which numba's reference-count pruning leaves increments in
the loop. They are marked as project functions so that ``compile_function``
inlines them as it inlines the loop's stages.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from sim.jit import SEPARATE, borrowed, compile_function

_PROBE_MODULE = "sim.borrowed_probe"


def _inner(a: np.ndarray, i: int, x: float) -> float:
    if x > 1.5:
        return a[i] * x
    return a[0] - x


def _stage(a: np.ndarray, i: int, x: float) -> float:
    y = _inner(a, i, x)
    if y > 3.0:
        y = _inner(a, 0, y)
    return y


def _loop(a: np.ndarray, n: int) -> float:
    t = 0.0
    k = 0
    while k < n:
        if k % 3 == 0:
            t += _stage(a, k % a.shape[0], 1.0)
        elif t > 10.0:
            t -= _stage(a, 1, 2.0)
            if t < 0.0:
                break
        k += 1
    return t


def _separate(a: np.ndarray) -> float:
    total = 0.0
    for v in a:
        total += v
    return total


for _f in (_inner, _stage, _loop, _separate):
    _f.__module__ = _PROBE_MODULE


@pytest.fixture(autouse=True)
def _separate_is_compiled_separately(monkeypatch: pytest.MonkeyPatch) -> None:
    # as the project's array loops are (sim.jit.SEPARATE), for this module's tests only
    monkeypatch.setitem(SEPARATE, f"{_PROBE_MODULE}._separate", "a probe: a loop over an array")


def through_view(a: np.ndarray, n: int) -> float:
    return _loop(borrowed(a), n)


def counted(a: np.ndarray, n: int) -> float:
    return _loop(a, n)


def write_rows(out: np.ndarray, value: float) -> float:
    view = borrowed(out)
    for i in range(view.shape[0]):
        for j in range(view.shape[1]):
            view[i, j] = value * (i + 1) + j
    return _separate(view[0])


def _refcount_calls(dispatcher: object, name: str) -> tuple[int, int]:
    """NRT_incref and NRT_decref calls in the compiled body of ``name`` (not its
    Python wrapper, which unboxes the argument)."""
    ir = next(iter(dispatcher.inspect_llvm().values()))  # type: ignore[attr-defined]
    bodies = [b for b in re.split(r"\n(?=define )", ir) if b.startswith("define")]
    # the compiled function itself: _ZN<module><name>B..., not _ZN7cpython... or cfunc.
    body = next(b for b in bodies
                if re.match(rf"define [^@]*@_ZN(?!7cpython)\d+\w+?\d+{name}B", b))
    return body.count("call void @NRT_incref"), body.count("call void @NRT_decref")


def test_interpreted_it_is_the_array_itself() -> None:
    a = np.arange(4.0)
    assert borrowed(a) is a


@pytest.fixture(autouse=True)
def _no_disk_cache(monkeypatch: pytest.MonkeyPatch) -> None:
    # inspect_llvm needs code compiled in this process, not loaded from the cache
    monkeypatch.setenv("CHUTE_NO_CACHE", "1")


@pytest.mark.parametrize("n", [0, 1, 7, 100, 1001])
def test_compiled_reads_the_same_numbers_as_the_array(n: int) -> None:
    a = np.array([0.5, 2.25, -1.0, 3.75, 1e-3])
    expected = through_view(a, n)  # interpreted
    assert compile_function(through_view)(a, n) == expected
    assert compile_function(counted)(a, n) == expected


def test_writes_through_the_view_land_in_the_callers_array() -> None:
    out = np.zeros((3, 4))
    total = compile_function(write_rows)(out, 2.0)
    expected = np.zeros((3, 4))
    assert write_rows(expected, 2.0) == total  # interpreted, on its own array
    np.testing.assert_array_equal(out, expected)
    assert total == 2.0 + 3.0 + 4.0 + 5.0  # a separately compiled callee read the view


def test_the_view_has_no_reference_count_where_the_array_has_them() -> None:
    a = np.arange(5.0)
    plain = compile_function(counted)
    view = compile_function(through_view)
    plain(a, 10)
    view(a, 10)
    plain_inc, plain_dec = _refcount_calls(plain, "counted")
    view_inc, view_dec = _refcount_calls(view, "through_view")
    assert plain_inc > 0 and plain_dec > 0  # the probe's shape keeps counts numba cannot prune
    assert (view_inc, view_dec) == (0, 0)
