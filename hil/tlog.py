"""MAVProxy-compatible telemetry logs: an 8-byte big-endian microsecond stamp before each packet.

:class:`TlogWriter` writes each packet with one unbuffered ``write`` (stamp
and packet together), so a crash loses at most the packet being written; inside
:meth:`TlogWriter.batch` (the flight computer wraps each received datagram: one
tick's frames, its reply and its telemetry) the records are joined and written
with one ``write`` when the batch ends, so a crash loses at most the tick being
handled, and a tick costs one system call instead of five or more.
A write that fails (a full disk, an I/O error) never raises: the log is a
record of the flight, never a reason to stop flying it. The writer counts the
failed writes and the records they lost and keeps the error
(:attr:`TlogWriter.write_failures`, :attr:`TlogWriter.records_lost`,
:attr:`TlogWriter.error`); the flight computer raises an event and flies on.
An existing file is refused unless the caller asks to overwrite it: a log is
the only record of a flight.
:func:`read_tlog` yields whole records and stops at the last whole packet of a
truncated file, saying how many bytes it could not use. It reads regular
files only (a FIFO would block it for ever) and maps the file instead of
reading it whole, so a large file that is no log is refused at its first
record.
"""

from __future__ import annotations

import mmap
import os
import stat
import struct
from collections.abc import Iterator
from contextlib import contextmanager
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
    crc_ok,
)

_STAMP = struct.Struct(">Q")
START_V2_BYTE = bytes([START_V2])
#: decodes logged packets (a log is read, never answered: any identity will do)
_READER = Codec(255, 190)
#: The largest stamp the 8-byte big-endian field holds, us.
MAX_STAMP_US = 2**64 - 1


class TlogError(ValueError):
    """An unreadable or unusable telemetry log (the CLI exits 2)."""


class TlogWriter:
    """Append packets to a .tlog with their microsecond stamps.

    Parameters
    ----------
    path : path
        Created; its directory must exist.
    overwrite : bool
        Replace an existing file (without it, an existing file is refused).
    """

    def __init__(self, path: str | Path, overwrite: bool = False) -> None:
        self.path = Path(path)
        if problem := tlog_target_problem(self.path, overwrite):
            raise TlogError(f"--tlog {self.path}: {problem}")
        try:
            # unbuffered: every record reaches the OS in one write
            self._file = open(self.path, "wb" if overwrite else "xb", buffering=0)
        except FileExistsError:
            raise TlogError(f"--tlog {self.path}: {_EXISTS}") from None
        except OSError as exc:
            raise TlogError(f"--tlog {self.path}: cannot write: {exc.strerror or exc}"
                            ) from None
        self.records = 0
        #: writes the OS refused, the records they held, and the last error's text
        self.write_failures = 0
        self.records_lost = 0
        self.error = ""
        #: the last write failed (cleared by the next that succeeds)
        self.failing = False
        self._last_us = 0
        self._batch: list[bytes] | None = None

    def write(self, stamp_us: int, packet: bytes) -> None:
        """One record; stamps never go backwards (a smaller one is raised to the last)
        and never leave the 8-byte field (a larger one is held at 2^64 - 1 us, year
        586,912: only a forged sensor clock can get there)."""
        us = min(max(int(stamp_us), self._last_us), MAX_STAMP_US)
        self._last_us = us
        if self._batch is not None:
            self._batch.append(_STAMP.pack(us))
            self._batch.append(packet)
        else:
            self._write(_STAMP.pack(us) + packet, 1)
        self.records += 1

    def _write(self, data: bytes, records: int) -> None:
        """All of ``data`` (``records`` records) to the file, or the failure counted."""
        view = memoryview(data)
        try:
            while view:
                n = self._file.write(view)
                if not n:  # pragma: no cover - a regular file writes or raises
                    raise OSError("the file took no bytes")
                view = view[n:]
        except OSError as exc:
            self.write_failures += 1
            self.records_lost += records
            self.error = exc.strerror or str(exc)
            self.failing = True
        else:
            self.failing = False

    @contextmanager
    def batch(self) -> Iterator[None]:
        """Records written inside reach the OS together, in one ``write``, at the end
        (also when the block raises); nested batches join the outer one."""
        if self._batch is not None:
            yield
            return
        self._batch = []
        try:
            yield
        finally:
            parts, self._batch = self._batch, None
            if parts:
                self._write(b"".join(parts), len(parts) // 2)

    def close(self) -> None:
        """Flush to disk and close (a failure is counted, as a write's is)."""
        if not self._file.closed:
            try:
                os.fsync(self._file.fileno())
            except OSError as exc:
                self.write_failures += 1
                self.error = exc.strerror or str(exc)
            finally:
                self._file.close()

    def failure_report(self) -> dict[str, Any]:
        """What the log lost (JSON-ready; zeros and "" when nothing failed)."""
        return {"write_failures": self.write_failures, "records_lost": self.records_lost,
                "error": self.error}


_EXISTS = ("exists (a previous flight's log?); give another file name, remove it, or "
           "--overwrite-tlog to replace it")


def tlog_target_problem(path: Path, overwrite: bool = False) -> str:
    """Why a log cannot be written at ``path`` ("" if it can): a directory, a missing
    directory, something that is not a regular file (a FIFO would block the writer),
    or an existing file without ``overwrite``."""
    if path.is_dir():
        return "is a directory"
    if not path.parent.is_dir():
        return f"directory {path.parent} does not exist"
    try:
        st = path.stat()
    except FileNotFoundError:
        return ""
    except OSError as exc:
        return f"cannot use: {exc.strerror or exc}"
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file"
    return "" if overwrite else _EXISTS


class TlogRecord:
    """One logged packet; its message is decoded on first use (the header's source
    and id are read from the bytes), so a reader that needs only some messages (a
    replay compares the outputs by their bytes) decodes only those.

    Parameters
    ----------
    stamp_us : int
        The record's stamp, us.
    packet : bytes
        The whole MAVLink 2 packet, its CRC already checked.
    message : pymavlink message, optional
        Already decoded.
    """

    __slots__ = ("_message", "packet", "stamp_us")

    def __init__(self, stamp_us: int, packet: bytes, message: Any = None) -> None:
        self.stamp_us = stamp_us
        self.packet = packet
        self._message = message

    @property
    def message(self) -> Any:
        """The decoded pymavlink message."""
        if self._message is None:
            self._message = _READER.decode(bytearray(self.packet))
        return self._message

    @property
    def msg_id(self) -> int:
        """The message id, from the header."""
        p = self.packet
        return p[7] | (p[8] << 8) | (p[9] << 16)

    @property
    def source(self) -> tuple[int, int]:
        """(system, component) of the sender, from the header."""
        return self.packet[5], self.packet[6]

    @property
    def payload(self) -> bytes:
        """The payload bytes as sent (MAVLink 2 trims trailing zeros)."""
        return self.packet[HEADER_LEN:HEADER_LEN + self.packet[1]]


@dataclass
class TlogReadResult:
    """What a read left unused (filled in as the records are consumed)."""

    records: int = 0
    trailing_bytes: int = 0
    #: damaged stretches skipped (each one unreadable record or more)
    bad_records: int = 0
    #: bytes in them
    skipped_bytes: int = 0
    #: per damaged stretch: (byte offset, index of the next whole record)
    damage: list[tuple[int, int]] = field(default_factory=list)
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
        codec = Codec(255, 190)
    except MavlinkConfigError as exc:  # pragma: no cover - fixed ids
        raise TlogError(str(exc)) from None
    with _mapped(p) as data:
        yield from _records(p, data, res, codec)


@contextmanager
def _mapped(p: Path) -> Iterator[bytes | mmap.mmap]:
    """A regular file's bytes, mapped (empty bytes for an empty file)."""
    try:
        # O_NONBLOCK: opening a FIFO for reading would wait for a writer
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise TlogError(f"{p}: cannot read: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise TlogError(f"{p}: not a regular file (a FIFO, device or socket cannot be "
                            "a log)")
        if st.st_size == 0:
            yield b""
            return
        try:
            view = mmap.mmap(fd, 0, prot=mmap.PROT_READ)
        except (OSError, ValueError) as exc:
            raise TlogError(f"{p}: cannot read: {exc}") from None
        try:
            yield view
        finally:
            view.close()
    finally:
        os.close(fd)


#: A mapped log is searched, and its pages released behind the reader, this many bytes at
#: a time: a damaged stretch (a sparse gigabyte of zeros) never makes the whole file resident.
_WINDOW = 1 << 24


def _find_start(data: bytes | mmap.mmap, start: int) -> int:
    """The next MAVLink 2 start byte at or after ``start`` (-1: none), searched a window at
    a time with the pages already searched released (a mapped file's resident set stays
    one window)."""
    n = len(data)
    a = start
    while a < n:
        b = min(a + _WINDOW, n)
        i = data.find(START_V2_BYTE, a, b)
        if i >= 0:
            return i
        if isinstance(data, mmap.mmap):
            lo = a - a % mmap.PAGESIZE
            data.madvise(mmap.MADV_DONTNEED, lo, b - lo)
        a = b
    return -1


def _records(p: Path, data: bytes | mmap.mmap, res: TlogReadResult, codec: Codec
             ) -> Iterator[TlogRecord]:
    n = len(data)
    if n == 0:
        raise TlogError(f"{p}: empty file (no records)")
    pos = 0
    bad_from = -1  # start of the damaged stretch being skipped, or -1

    def skip() -> None:
        nonlocal bad_from
        if bad_from < 0:
            bad_from = pos
            res.bad_records += 1
            res.damage.append((pos, res.records))
        res.skipped_bytes += 1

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
            # the next place a record could start is 8 bytes before the next start byte:
            # every position before it is skipped, as one byte at a time would
            nxt = _find_start(data, start + 1)
            # (and no further than where fewer bytes than a record remain: the tail)
            to = min(n if nxt < 0 else nxt - 8, n - (8 + HEADER_LEN + CHECKSUM_LEN) + 1)
            skip()
            res.skipped_bytes += to - pos - 1
            pos = to
            continue
        plen = data[start + 1]
        total = HEADER_LEN + plen + CHECKSUM_LEN + (
            SIGNATURE_LEN if data[start + 2] & IFLAG_SIGNED else 0)
        if start + total > n:
            res.trailing_bytes = n - pos
            res.notes.append(f"ends inside a record: {n - pos} trailing bytes not replayed")
            break
        packet = data[start:start + total]
        msg = None
        if not crc_ok(packet):
            try:  # an id this dialect does not know cannot be CRC-checked: pymavlink's say
                msg = codec.decode(bytearray(packet))
            except mavlink2.MAVError:
                skip()
                pos += 1
                continue
        bad_from = -1
        res.records += 1
        yield TlogRecord(stamp, bytes(packet), msg)
        pos = start + total
    if res.records == 0:
        raise TlogError(f"{p}: no whole MAVLink 2 record" + (
            f" ({n} bytes, all inside the first record)" if res.truncated else ""))
    if res.bad_records:
        res.notes.append(f"{res.bad_records} damaged stretch(es) skipped ({res.skipped_bytes} "
                         "bytes that are no whole record), at byte "
                         + ", ".join(str(off) for off, _ in res.damage[:5])
                         + (" ..." if len(res.damage) > 5 else ""))


#: The export's leading columns (then one ``MESSAGE.field`` column per decoded field).
EXPORT_COLUMNS = ("record", "stamp_us", "time_s", "msg_type", "msg_id", "system_id",
                  "component_id", "seq")


def tlog_table(path: str | Path, result: TlogReadResult | None = None) -> dict[str, list[Any]]:
    """Every record of a log as a table row: the record's index and stamp (us, and s
    since the first record), the message's type, id, sender and sequence, then its
    decoded fields as ``MESSAGE.field`` columns (empty in the other messages' rows).
    Array fields (HIL_ACTUATOR_CONTROLS.controls) are written as JSON lists and text
    fields (STATUSTEXT.text) as text, NUL padding dropped.

    Raises
    ------
    TlogError
        As :func:`read_tlog`.
    """
    import json

    rows: list[dict[str, Any]] = []
    columns: dict[str, None] = dict.fromkeys(EXPORT_COLUMNS)
    t0: int | None = None
    for i, rec in enumerate(read_tlog(path, result)):
        m = rec.message
        t0 = rec.stamp_us if t0 is None else t0
        kind = m.get_type()
        row: dict[str, Any] = {
            "record": i, "stamp_us": rec.stamp_us, "time_s": (rec.stamp_us - t0) / 1e6,
            "msg_type": kind, "msg_id": rec.msg_id, "system_id": rec.source[0],
            "component_id": rec.source[1], "seq": int(m.get_seq())}
        for name in m.get_fieldnames():
            value = getattr(m, name)
            if isinstance(value, bytes):
                value = value.split(b"\x00", 1)[0].decode("ascii", "replace")
            elif isinstance(value, str):
                value = value.split("\x00", 1)[0]
            elif isinstance(value, (list, tuple)):
                value = json.dumps(list(value))
            key = f"{kind}.{name}"
            columns.setdefault(key, None)
            row[key] = value
        rows.append(row)
    table: dict[str, list[Any]] = {c: [] for c in columns}
    for row in rows:
        for c in columns:
            table[c].append(row.get(c))
    # a column holds one type: numbers stay numbers, anything mixed with text is text
    for c, values in table.items():
        kinds = {type(v) for v in values if v is not None}
        if str in kinds and len(kinds) > 1:
            table[c] = [None if v is None else str(v) for v in values]
        elif kinds == {int, float}:
            table[c] = [None if v is None else float(v) for v in values]
    return table
