"""A measured accelerometer record as a sensor source: time and axial acceleration.

What ``chute run --accel-record`` and ``chute flown`` read (:func:`read_accel_record`):
CSV (``#`` comments allowed) or Parquet, columns ``time_s`` and ``axial_mps2``
(positive decelerating) and an optional ``replaced`` (0/1, a sample the record's
conversion filled in). Every problem is named, the first of each kind by line.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from sim.config import ConfigError, note_input

#: Problems listed one by one before the rest are counted (a bad file of 5,000 rows
#: says what is wrong without 5,000 lines)
LISTED = 12


class AccelRecord(NamedTuple):
    """A measured axial acceleration record.

    Attributes
    ----------
    time_s : numpy.ndarray
        Sample times, s, strictly increasing (the record's own clock).
    axial_mps2 : numpy.ndarray
        Axial specific force, m/s^2, positive decelerating.
    replaced : numpy.ndarray
        bool: a sample the record's conversion filled in (``replaced`` column; all
        False when the file has none).
    source : str
        The file it was read from.
    """

    time_s: np.ndarray
    axial_mps2: np.ndarray
    replaced: np.ndarray
    source: str


def read_accel_record(path: str | Path) -> AccelRecord:
    """Read a measured axial acceleration record.

    CSV (``#`` comments allowed) or Parquet, with columns ``time_s`` and ``axial_mps2``
    (positive decelerating) and an optional ``replaced`` (0/1: a sample the record's
    conversion filled in). Times strictly increase; at least two rows.

    Raises
    ------
    ConfigError
        Every problem found, the first of each kind by line.
    """
    p = Path(path)
    problems: list[str] = []
    wanted = {"time_s": True, "axial_mps2": True, "replaced": False}
    if p.suffix.lower() == ".parquet":
        cols, rows = _parquet_columns(p, wanted, problems)
    elif p.suffix.lower() == ".csv":
        header, rows = read_rows(p)
        cols = numeric_columns(p, header, rows, wanted, problems)
    else:
        raise ConfigError(f"{p}: an acceleration record is *.csv or *.parquet")
    if not problems and cols["time_s"].size < 2:
        problems.append(f"{p}: need at least two samples, found {cols['time_s'].size}")
    if not problems:
        check_increasing(p, cols["time_s"], rows, problems)
        if "replaced" in cols and not np.all((cols["replaced"] == 0) | (cols["replaced"] == 1)):
            problems.append(f"{p}: column replaced holds values other than 0 and 1")
    if problems:
        raise ConfigError(problems)
    replaced = cols["replaced"] == 1 if "replaced" in cols else np.zeros(cols["time_s"].size,
                                                                           bool)
    return AccelRecord(time_s=cols["time_s"], axial_mps2=cols["axial_mps2"], replaced=replaced,
                       source=str(p))


def _parquet_columns(p: Path, wanted: dict[str, bool], problems: list[str]
                     ) -> tuple[dict[str, np.ndarray], list[tuple[int, list[str]]]]:
    import pyarrow.parquet as pq

    if not p.is_file():
        raise ConfigError(f"{p}: no such file")
    try:
        table = pq.read_table(p)
    except Exception as exc:  # pyarrow raises several types for a damaged file
        raise ConfigError(f"{p}: not a readable Parquet file: {exc}") from None
    note_input(p, p.read_bytes())
    names = table.column_names
    missing = [n for n, req in wanted.items() if req and n not in names]
    if missing:
        problems.append(f"{p}: missing column(s) {', '.join(missing)}; it has "
                        f"{', '.join(names)}")
        return {}, []
    cols: dict[str, np.ndarray] = {}
    for n in wanted:
        if n not in names:
            continue
        try:
            cols[n] = np.asarray(table.column(n).to_numpy(zero_copy_only=False), dtype=float)
        except (TypeError, ValueError):
            problems.append(f"{p}: column {n} is not numeric")
            continue
        bad = np.flatnonzero(~np.isfinite(cols[n]))
        for k in bad[:LISTED]:
            problems.append(f"{p}: row {k + 1} {n} = {cols[n][k]} is not finite")
        if bad.size > LISTED:
            problems.append(f"{p}: and {bad.size - LISTED} more values not finite in {n}")
    rows = [(k + 1, []) for k in range(table.num_rows)]
    return cols, rows


def read_rows(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
    """Header and (line number, cells) of a CSV file with ``#`` comments."""
    if not path.is_file():
        raise ConfigError(f"{path}: no such file")
    try:
        data = path.read_bytes()
        text = data.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from None
    note_input(path, data)
    rows = [(n, r) for n, r in enumerate(csv.reader(io.StringIO(text, newline="")), start=1)
            if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise ConfigError(f"{path}: no header row")
    return [h.strip() for h in rows[0][1]], rows[1:]


def numeric_columns(path: Path, header: list[str], rows: list[tuple[int, list[str]]],
             wanted: dict[str, bool], problems: list[str]) -> dict[str, np.ndarray]:
    """The ``wanted`` columns (name -> required) as float arrays; problems appended, the
    first :data:`LISTED` named and the rest counted."""
    index = {name: i for i, name in enumerate(header)}
    missing = [n for n, req in wanted.items() if req and n not in index]
    if missing:
        problems.append(f"{path}: missing column(s) {', '.join(missing)}; the header is "
                        f"{','.join(header)}")
        return {}
    out = {n: np.empty(len(rows)) for n in wanted if n in index}
    bad: list[str] = []
    for k, (line, cells) in enumerate(rows):
        if len(cells) != len(header):
            bad.append(f"line {line} has {len(cells)} fields, the header {len(header)}")
            continue
        for name, col in out.items():
            cell = cells[index[name]].strip()
            try:
                v = float(cell)
            except ValueError:
                bad.append(f"line {line} {name}: {cell!r} is not a number")
                continue
            if not math.isfinite(v):
                bad.append(f"line {line} {name} = {cell} is not finite")
            col[k] = v
    problems.extend(f"{path}: {b}" for b in bad[:LISTED])
    if len(bad) > LISTED:
        problems.append(f"{path}: and {len(bad) - LISTED} more such problems")
    return out


def check_increasing(path: Path, t: np.ndarray, rows: list[tuple[int, list[str]]],
                problems: list[str]) -> None:
    bad = np.flatnonzero(~(np.diff(t) > 0.0))
    for k in bad[:LISTED]:
        problems.append(f"{path}: line {rows[k + 1][0]}: time {t[k + 1]:g} s does not come "
                        f"after {t[k]:g} s (times must increase)")
    if bad.size > LISTED:
        problems.append(f"{path}: and {bad.size - LISTED} more times out of order")
