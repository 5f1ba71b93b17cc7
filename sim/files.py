"""Output files written whole or not at all: every file the project writes goes
through :func:`write_atomic` (a temporary file beside the target, fsync, rename,
fsync of the directory), so an interrupted or failed run leaves no half file."""

from __future__ import annotations

import functools
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any


@functools.cache
def source_digest() -> str:
    """sha256 (hex) of the code that computes a flight: every ``*.py`` file of the ``sim``
    and ``flightsw`` packages and the C trigger's sources (``flightsw/c``), with its path
    relative to the package's parent, in sorted order, read once per process (the code
    this process runs). What a campaign's hash folds in, so an edit of that code is
    never mixed with results of the old one (the compile cache keys on each function's
    own call tree: ``sim.jit.call_tree_stamp``)."""
    import hashlib

    import flightsw
    import sim

    h = hashlib.sha256()
    for pkg in (sim, flightsw):
        d = Path(pkg.__file__).resolve().parent
        for path in sorted([*d.rglob("*.py"), *d.rglob("*.c"), *d.rglob("*.h")]):
            h.update(str(path.relative_to(d.parent)).encode())
            h.update(b"\0")
            h.update(path.read_bytes())
            h.update(b"\0")
    return h.hexdigest()


class OutputWriteError(OSError):
    """An output file could not be written (the message names the file and why)."""


def fsync_dir(path: Path) -> None:
    """fsync a directory so a rename in it survives a crash (best effort)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, write: Callable[[Path], Any],
                 error: type[OutputWriteError] = OutputWriteError) -> None:
    """Call ``write(tmp_path)``, fsync, then rename onto ``path`` (no half files).

    Raises
    ------
    OutputWriteError
        (or the given subclass ``error``) If writing fails (e.g. the disk is
        full); the temporary file is removed.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        write(tmp)
        with tmp.open("rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        fsync_dir(path.parent)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise error(f"cannot write {path}: {exc.strerror or exc}") from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_json_atomic(path: Path, data: Any,
                      error: type[OutputWriteError] = OutputWriteError) -> None:
    """Write ``data`` as indented, key-sorted JSON atomically (:func:`write_atomic`)."""
    text = json.dumps(data, indent=2, sort_keys=True, default=str) + "\n"
    write_atomic(path, lambda p: p.write_text(text), error)


def save_figure_atomic(fig: Any, path: Path, dpi: int = 120) -> None:
    """Save a matplotlib figure as PNG atomically (:func:`write_atomic`)."""
    write_atomic(path, lambda p: fig.savefig(p, dpi=dpi, format="png", bbox_inches="tight"))


#: The table formats :func:`write_table_atomic` writes, by file suffix.
TABLE_SUFFIXES = (".csv", ".parquet")


def table_format_problem(path: Path) -> str:
    """Why ``path`` cannot take a table (its suffix), or ``""``."""
    if Path(path).suffix.lower() not in TABLE_SUFFIXES:
        return (f"unknown table format '{Path(path).suffix or '(no suffix)'}'; name the file "
                f"{' or '.join('*' + s for s in TABLE_SUFFIXES)}")
    return ""


def write_table_atomic(path: Path, columns: dict[str, Any],
                       error: type[OutputWriteError] = OutputWriteError) -> None:
    """Write equal-length columns as CSV or Parquet (by suffix) atomically.

    Numbers keep every bit: CSV cells are Python's shortest round-trip ``repr``
    of each double (NaN as empty); Parquet stores the columns' own types.

    Parameters
    ----------
    path : Path
        ``*.csv`` or ``*.parquet`` (:data:`TABLE_SUFFIXES`).
    columns : dict
        Column name -> sequence (numpy array or list of numbers or strings).
    """
    import pyarrow as pa

    path = Path(path)
    if problem := table_format_problem(path):
        raise ValueError(problem)
    table = pa.table({k: pa.array(list(v) if not hasattr(v, "dtype") else v)
                      for k, v in columns.items()})
    if path.suffix.lower() == ".parquet":
        import pyarrow.parquet as pq

        write_atomic(path, lambda p: pq.write_table(table, p), error)
        return

    def cell(x: Any) -> str:
        if x is None or (isinstance(x, float) and x != x):
            return ""
        return repr(x) if isinstance(x, float) else str(x)

    def write(p: Path) -> None:
        import csv

        names = list(columns)
        with p.open("w", encoding="utf-8", newline="") as fh:
            out = csv.writer(fh, lineterminator="\n")
            out.writerow(names)
            for row in zip(*(table.column(n).to_pylist() for n in names), strict=True):
                out.writerow([cell(x) for x in row])

    write_atomic(path, write, error)
