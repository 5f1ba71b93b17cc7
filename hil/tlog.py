"""MAVProxy-compatible telemetry logs: an 8-byte big-endian microsecond stamp before each packet.

:class:`TlogWriter` writes each packet with one unbuffered ``write`` (stamp
and packet together), so a crash loses at most the packet being written.
:func:`read_tlog` yields whole records and stops at the last whole packet of a
truncated file, saying how many bytes it could not use.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from hil.mavlink import (
    CHECKSUM_LEN,
    HEADER_LEN,
    IFLAG_SIGNED,
    SIGNATURE_LEN,
    START_V2,
    Codec,
    MavlinkConfigError,
)

_STAMP = struct.Struct(">Q")


class TlogError(ValueError):
    """An unreadable or unusable telemetry log (the CLI exits 2)."""


class TlogWriter:
    """Append packets to a .tlog with their microsecond stamps.

    Parameters
    ----------
    path : path
        Created (truncated if it exists); its directory must exist.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise TlogError(f"--tlog {self.path}: is a directory")
        if not self.path.parent.is_dir():
            raise TlogError(f"--tlog {self.path}: directory {self.path.parent} does not exist")
        try:
            # unbuffered: every record reaches the OS in one write
            self._file = open(self.path, "wb", buffering=0)
        except OSError as exc:
            raise TlogError(f"--tlog {self.path}: cannot write: {exc.strerror or exc}"
                            ) from None
        self.records = 0
        self._last_us = 0

    def write(self, stamp_us: int, packet: bytes) -> None:
        """One record; stamps never go backwards (a smaller one is raised to the last)."""
        us = max(int(stamp_us), self._last_us)
        self._last_us = us
        self._file.write(_STAMP.pack(us) + packet)
        self.records += 1

    def close(self) -> None:
        """Flush to disk and close."""
        if not self._file.closed:
            os.fsync(self._file.fileno())
            self._file.close()


@dataclass
class TlogRecord:
    """One logged packet."""

    stamp_us: int
    packet: bytes
    message: Any  # the decoded pymavlink message


@dataclass
class TlogReadResult:
    """What a read left unused (filled in as the records are consumed)."""

    records: int = 0
    trailing_bytes: int = 0
    bad_records: int = 0
    notes: list[str] = field(default_factory=list)

    @property
    def truncated(self) -> bool:
        """True if the file ended inside a record."""
        return self.trailing_bytes > 0


def read_tlog(path: str | Path, result: TlogReadResult | None = None) -> Iterator[TlogRecord]:
    """The whole records of a .tlog, in file order.

    Signatures are not checked here (the log is the flight computer's own
    record); a record whose CRC fails is counted and skipped by scanning to
    the next plausible stamp.

    Raises
    ------
    TlogError
        The file cannot be read, or holds no MAVLink 2 record at all.
    """
    p = Path(path)
    res = result if result is not None else TlogReadResult()
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise TlogError(f"{p}: cannot read: {exc.strerror or exc}") from None
    try:
        codec = Codec(255, 190)
    except MavlinkConfigError as exc:  # pragma: no cover - fixed ids
        raise TlogError(str(exc)) from None
    n = len(data)
    pos = 0
    while pos < n:
        if n - pos < 8 + HEADER_LEN + CHECKSUM_LEN:
            res.trailing_bytes = n - pos
            res.notes.append(f"ends inside a record: {n - pos} trailing bytes not replayed")
            break
        stamp = _STAMP.unpack_from(data, pos)[0]
        start = pos + 8
        if data[start] != START_V2:
            if res.records == 0 and pos == 0:
                raise TlogError(f"{p}: not a MAVLink 2 telemetry log (first record does "
                                "not start with 0xFD after its 8-byte stamp)")
            res.bad_records += 1
            pos += 1
            continue
        plen = data[start + 1]
        total = HEADER_LEN + plen + CHECKSUM_LEN + (
            SIGNATURE_LEN if data[start + 2] & IFLAG_SIGNED else 0)
        if start + total > n:
            res.trailing_bytes = n - pos
            res.notes.append(f"ends inside a record: {n - pos} trailing bytes not replayed")
            break
        packet = data[start:start + total]
        try:
            msg = codec.decode(bytearray(packet))
        except mavlink2.MAVError:
            res.bad_records += 1
            pos += 1
            continue
        res.records += 1
        yield TlogRecord(stamp, bytes(packet), msg)
        pos = start + total
    if res.records == 0 and n > 0 and not res.truncated:
        raise TlogError(f"{p}: no whole MAVLink 2 record")
