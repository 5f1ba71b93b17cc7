"""A measured accelerometer record as a sensor source: time and axial acceleration.

What ``chute run --accel-record`` and ``chute flown`` read (:func:`read_accel_record`):
CSV (``#`` comments allowed) or Parquet, columns ``time_s`` and ``axial_mps2``
(positive decelerating) and an optional ``replaced`` (0/1, a sample the record's
conversion filled in). Every problem is named, the first of each kind by line.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from sim.config import ConfigError, note_input
from sim.csv_input import LISTED, check_increasing, numeric_columns, read_csv_rows

#: How a record is read at the trigger's rate (:func:`held_sample`), as results state it
HOLD_METHOD = ("zero-order hold at the trigger's rate: each tick reads the newest sample at or "
               "before it, on every channel; NaN (an invalid sample) before the first sample "
               "and after the last one's interval")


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


def record_end_s(time_s: np.ndarray) -> float:
    """Where a record stops being read: its last sample's time plus the median spacing, s
    (the last sample holds for one interval, as every other does)."""
    return float(time_s[-1] + np.median(np.diff(time_s))) if time_s.size > 1 else float(
        time_s[-1])


def held_sample(time_s: np.ndarray, values: np.ndarray, t: float, end_s: float) -> float:
    """A record read as a computer polling its sensor reads it (:data:`HOLD_METHOD`).

    Parameters
    ----------
    time_s, values : numpy.ndarray
        The sample times (s, strictly increasing) and values.
    t : float
        The reading's time, s, on the record's clock.
    end_s : float
        The end of the record's span, s (:func:`record_end_s`, computed once).

    Returns
    -------
    float
        The newest sample at or before ``t``; NaN before the first sample or after
        ``end_s``. Nothing from the future is read, so a deploy tick is the one a
        flight computer on that sensor would have commanded (up to one sample
        interval later than with an interpolated reading).
    """
    k = int(np.searchsorted(time_s, t, side="right")) - 1
    if k < 0 or t > end_s:
        return math.nan
    return float(values[k])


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
        header, rows = read_csv_rows(p)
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
