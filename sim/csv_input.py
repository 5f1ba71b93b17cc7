"""Tabular inputs: the one CSV reader every input table goes through.

A CSV input (an atmosphere profile, an accelerometer record, a flown entry's
reconstruction) is UTF-8, ``#`` lines are comments, the first other line is the
header. Reading notes the file's bytes for the results hash
(:func:`sim.config.note_input`); every problem is named, the first :data:`LISTED`
of a kind by line and the rest counted, and raised at once as a
:class:`sim.config.ConfigError` by the caller.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from sim.config import ConfigError, note_input

#: Problems listed one by one before the rest are counted (a bad file of 5,000 rows
#: says what is wrong without 5,000 lines)
LISTED = 12


def read_csv_rows(path: Path) -> tuple[list[str], list[tuple[int, list[str]]]]:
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
    first :data:`LISTED` named and the rest counted. A cell that is not a number (or a
    row of the wrong length) reads NaN, so that later checks can name the rest."""
    index = {name: i for i, name in enumerate(header)}
    missing = [n for n, req in wanted.items() if req and n not in index]
    if missing:
        problems.append(f"{path}: missing column(s) {', '.join(missing)}; the header is "
                        f"{','.join(header)}")
        return {}
    out = {n: np.full(len(rows), math.nan) for n in wanted if n in index}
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
                     problems: list[str], what: str = "time", unit: str = "s") -> None:
    """Append a problem for each row whose ``what`` does not exceed the row before."""
    bad = np.flatnonzero(~(np.diff(t) > 0.0))
    for k in bad[:LISTED]:
        problems.append(f"{path}: line {rows[k + 1][0]}: {what} {t[k + 1]:g} {unit} does not "
                        f"come after {t[k]:g} {unit} ({what}s must be strictly increasing)")
    if bad.size > LISTED:
        problems.append(f"{path}: and {bad.size - LISTED} more {what}s out of order")
