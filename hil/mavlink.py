"""MAVLink 2 codec over pymavlink's ``common`` dialect: framing, signing, allow-lists.

pymavlink's own parser skips a whole claimed frame when a checksum fails, so
one corrupt length byte can swallow the valid packets behind it. The
:class:`Framer` here resynchronises byte by byte instead: it looks for the
MAVLink 2 start byte, takes the frame length from the header, and lets
pymavlink's ``decode`` check the CRC (with the message's CRC_EXTRA) and the
signature. A frame that fails moves the scan on by one byte, so a valid packet
after garbage is always found. Every rejected byte or packet is counted in
:class:`LinkStats` by reason; nothing raises.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

MAV = mavlink2
HEADER_LEN = 10
CHECKSUM_LEN = 2
SIGNATURE_LEN = 13
START_V2 = 0xFD
IFLAG_SIGNED = 0x01

#: HIL_SENSOR.fields_updated: the accelerometer's x axis carries a valid sample.
UPDATED_XACC = mavlink2.HIL_SENSOR_UPDATED_XACC
#: HIL_SENSOR.fields_updated bit 30 (unassigned in HIL_SENSOR_UPDATED_FLAGS): the
#: sensor reports its own full-scale (saturation) flag for this sample.
UPDATED_XACC_SATURATED = 1 << 30

#: The flight computer's default identity (component MAV_COMP_ID_PARACHUTE).
FC_SYSTEM_ID = 1
FC_COMPONENT_ID = mavlink2.MAV_COMP_ID_PARACHUTE
#: The simulator's default identity.
SIM_SYSTEM_ID = 200
SIM_COMPONENT_ID = 1
#: The usual ground-station system id (MAVProxy, QGroundControl).
GCS_SYSTEM_ID = 255

#: 1 January 2015 in Unix seconds: the epoch of MAVLink 2 signing timestamps.
_SIGNING_EPOCH_S = 1420070400


class MavlinkConfigError(ValueError):
    """A bad key file or codec setting (the CLI exits 2)."""


def load_signing_key(path: str | Path) -> bytes:
    """A 32-byte MAVLink 2 signing key from a file.

    The file holds either the 32 raw bytes or 64 hexadecimal characters
    (whitespace ignored). Anything else is refused: a passphrase would be
    hashed differently by different tools, so it is not guessed at.

    Raises
    ------
    MavlinkConfigError
        Unreadable file, or neither form.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise MavlinkConfigError(f"--signing-key {p}: cannot read: {exc.strerror or exc}"
                                 ) from None
    if len(data) == 32:
        return data
    text = b"".join(data.split())
    if len(text) == 64:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    raise MavlinkConfigError(
        f"--signing-key {p}: a key file holds 32 raw bytes or 64 hex characters; this one "
        f"has {len(data)} bytes that are neither")


@dataclass
class LinkStats:
    """What one link received and sent, and what it refused (by reason)."""

    packets_in: int = 0
    packets_out: int = 0
    bytes_in: int = 0
    bytes_out: int = 0
    junk_bytes: int = 0
    crc_errors: int = 0
    truncated: int = 0
    unsigned_rejected: int = 0
    bad_signature: int = 0
    unknown_id: int = 0
    id_not_allowed: int = 0
    system_not_allowed: int = 0
    sequence_gaps: int = 0
    packets_lost: int = 0
    reordered: int = 0
    not_for_us: int = 0
    #: correctly signed packets refused for their signing timestamp: not newer than the
    #: last one of their stream on any link of this process (a replay), or a new stream
    #: more than a minute behind this end's clock
    replayed: int = 0

    def rejected(self) -> int:
        """Packets and stray bytes refused for any reason (junk bytes count once each)."""
        return (self.junk_bytes + self.crc_errors + self.truncated + self.unsigned_rejected
                + self.bad_signature + self.replayed + self.unknown_id + self.id_not_allowed
                + self.system_not_allowed)

    def as_dict(self) -> dict[str, int]:
        """JSON-ready counters."""
        return asdict(self)


@dataclass
class AllowList:
    """Accepted message ids and source systems (``None``: any)."""

    message_ids: frozenset[int] | None = None
    systems: frozenset[int] | None = None


class SigningState:
    """The MAVLink 2 signing state of one key, shared by every link of one process.

    pymavlink keeps a signing state per ``MAVLink`` object: the newest timestamp
    seen of each stream (link id, system, component) and this end's own clock.
    Each link with its own state would accept, as new, a signed packet that
    another link had already accepted (a capture from the ground link replayed
    onto the sensor link). One state per key makes a packet usable once, on
    whichever link it arrives first; outgoing timestamps, shared too, rise
    across all links. The link id of what each link signs is its own
    (:attr:`Codec.link_id`).

    Parameters
    ----------
    key : bytes
        The 32-byte secret key.
    """

    def __init__(self, key: bytes) -> None:
        if len(key) != 32:
            raise MavlinkConfigError("a signing key is 32 bytes")
        s = mavlink2.MAVLinkSigning()
        s.secret_key = key
        s.sign_outgoing = True
        s.timestamp = signing_timestamp()
        # refuse unsigned packets (pymavlink counts them in reject_count)
        s.allow_unsigned_callback = _refuse_unsigned
        self.key = key
        self.pymavlink_state = s


def new_mavlink(system_id: int, component_id: int) -> Any:
    """A pymavlink ``MAVLink`` object for packing (no file: bytes are returned)."""
    mav = mavlink2.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    return mav


@dataclass
class Codec:
    """Pack and unpack MAVLink 2 for one endpoint identity.

    Parameters
    ----------
    system_id, component_id : int
        This endpoint's identity (the source of what it packs).
    signing_key : bytes, optional
        Sign everything sent, and accept only packets signed with this key (with a
        signing state of this codec's own, unless ``signing`` is given).
    link_id : int
        Signing link id of what this codec signs.
    signing : SigningState, optional
        A signing state shared with the process's other links (its key is the
        codec's key): what one link accepted, no other link accepts again.
    """

    system_id: int
    component_id: int
    signing_key: bytes | None = None
    link_id: int = 0
    signing: SigningState | None = None
    _mav: Any = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name, v in (("system id", self.system_id), ("component id", self.component_id)):
            if not 1 <= v <= 255:
                raise MavlinkConfigError(f"{name} {v} is out of range; allowed [1, 255]")
        if not 0 <= self.link_id <= 255:
            raise MavlinkConfigError(f"signing link id {self.link_id} is out of range; "
                                     "allowed [0, 255]")
        self._mav = new_mavlink(self.system_id, self.component_id)
        if self.signing is not None:
            if self.signing_key is not None and self.signing_key != self.signing.key:
                raise MavlinkConfigError("a codec's signing key and its shared signing "
                                         "state's key differ")
            self.signing_key = self.signing.key
        elif self.signing_key is not None:
            self.signing = SigningState(self.signing_key)
        if self.signing is not None:
            self._mav.signing = self.signing.pymavlink_state

    @property
    def mav(self) -> Any:
        """The pymavlink ``MAVLink`` object (its ``*_encode`` methods build messages)."""
        return self._mav

    def pack(self, msg: Any) -> bytes:
        """The wire bytes of a message (sequence number advanced, signed if keyed)."""
        if self.signing is not None:
            # the state is shared: each link signs with its own link id
            self._mav.signing.link_id = self.link_id
        buf = msg.pack(self._mav)
        self._mav.seq = (self._mav.seq + 1) % 256
        return bytes(buf)

    def decode(self, frame: bytearray) -> Any:
        """pymavlink's decode of one whole frame (raises ``MAVError``)."""
        return self._mav.decode(frame)


def _refuse_unsigned(_mav: Any, _msg_id: int) -> bool:
    return False


def signing_timestamp(now_s: float | None = None) -> int:
    """The MAVLink 2 signing clock: 10 us units since 1 January 2015."""
    t = time.time() if now_s is None else now_s
    return int((t - _SIGNING_EPOCH_S) * 100_000)


class Framer:
    """Split a byte stream (or one datagram) into MAVLink 2 messages, counting the rest.

    Parameters
    ----------
    codec : Codec
        Checks CRC and signature.
    stats : LinkStats
        Counters to update.
    allow : AllowList
        Accepted message ids and source systems.
    """

    def __init__(self, codec: Codec, stats: LinkStats, allow: AllowList | None = None) -> None:
        self.codec = codec
        self.stats = stats
        self.allow = allow or AllowList()
        self._buf = bytearray()
        self._last_seq: dict[tuple[int, int], int] = {}

    def feed(self, data: bytes, end_of_datagram: bool = False) -> list[Any]:
        """Messages completed by ``data``, in order.

        Parameters
        ----------
        data : bytes
            Received bytes.
        end_of_datagram : bool
            The bytes were a whole datagram: a partial frame left at its end is
            truncated (counted and dropped) rather than kept for the next one.
        """
        self.stats.bytes_in += len(data)
        buf = self._buf
        buf += data
        out: list[Any] = []
        pos = 0
        n = len(buf)
        cut_short = False
        while True:
            start = buf.find(START_V2, pos)
            if start < 0:
                self.stats.junk_bytes += n - pos
                pos = n
                break
            if start > pos:
                self.stats.junk_bytes += start - pos
                pos = start
            if n - pos < HEADER_LEN + CHECKSUM_LEN:
                break
            payload_len = buf[pos + 1]
            incompat = buf[pos + 2]
            if incompat & ~IFLAG_SIGNED:
                self.stats.junk_bytes += 1
                pos += 1
                continue
            total = HEADER_LEN + payload_len + CHECKSUM_LEN + (
                SIGNATURE_LEN if incompat & IFLAG_SIGNED else 0)
            if n - pos < total:
                if end_of_datagram:
                    # nothing more is coming: a truncated packet or a false start byte;
                    # look one byte on (a whole packet may follow inside it)
                    if not cut_short:
                        self.stats.truncated += 1
                        cut_short = True
                    else:
                        self.stats.junk_bytes += 1
                    pos += 1
                    continue
                break
            frame = bytearray(buf[pos:pos + total])
            msg = self._decode(frame)
            if msg is None:
                pos += 1  # resynchronise one byte on: a valid frame may start inside
                continue
            pos += total
            if msg is not False:
                out.append(msg)
        if end_of_datagram and pos < n:
            if not cut_short:
                self.stats.truncated += 1
            pos = n
        del buf[:pos]
        return out

    def _decode(self, frame: bytearray) -> Any:
        """The message, ``False`` for a whole frame refused, ``None`` to resync."""
        st = self.stats
        key = self.codec.signing_key
        if key is not None and frame[2] & IFLAG_SIGNED and (
                hashlib.sha256(key + frame[:-6]).digest()[:6] != frame[-6:]):
            # checked before pymavlink sees it: pymavlink records a stream's timestamp
            # before it verifies the signature, so a forged packet could lock out the
            # genuine sender's older timestamps
            if crc_ok(frame):
                st.bad_signature += 1
                return False
            st.crc_errors += 1
            return None
        try:
            msg = self.codec.decode(frame)
        except mavlink2.MAVError as exc:
            text = str(exc.message if hasattr(exc, "message") else exc)
            if "signature" in text.lower():
                # the CRC held, so this was a whole frame: refuse it, do not resync inside
                if not frame[2] & IFLAG_SIGNED:
                    st.unsigned_rejected += 1
                elif key is not None:
                    # the signature itself was checked above: pymavlink refused its
                    # timestamp (not newer than its stream's last, on any link)
                    st.replayed += 1
                else:
                    st.bad_signature += 1
                return False
            st.crc_errors += 1
            return None
        if isinstance(msg, mavlink2.MAVLink_unknown) or msg.get_type() == "UNKNOWN":
            st.unknown_id += 1
            return False
        if self.allow.message_ids is not None and msg.get_msgId() not in self.allow.message_ids:
            st.id_not_allowed += 1
            return False
        src = msg.get_srcSystem()
        if self.allow.systems is not None and src not in self.allow.systems:
            st.system_not_allowed += 1
            return False
        key = (src, msg.get_srcComponent())
        seq = msg.get_seq()
        last = self._last_seq.get(key)
        if last is not None:
            ahead = (seq - last) % 256
            if ahead >= 128:
                # behind the newest: a reordered packet (it was counted lost; it was not)
                st.reordered += 1
                st.packets_lost = max(0, st.packets_lost - 1)
                st.packets_in += 1
                return msg
            if ahead > 1:
                st.sequence_gaps += 1
                st.packets_lost += ahead - 1
        self._last_seq[key] = seq
        st.packets_in += 1
        return msg


def message_fields(msg: Any) -> dict[str, Any]:
    """A message's fields (no header), for exact comparison."""
    d = msg.to_dict()
    d.pop("mavpackettype", None)
    return d


def ids_of(names: Iterable[str]) -> frozenset[int]:
    """Message ids of MAVLink message names (``"HIL_SENSOR"`` ...)."""
    out = set()
    for n in names:
        out.add(getattr(mavlink2, f"MAVLINK_MSG_ID_{n}"))
    return frozenset(out)


def crc_ok(frame: bytes | bytearray) -> bool:
    """A whole MAVLink 2 frame's X.25 checksum holds (with its message's CRC_EXTRA); False
    for a message id this dialect does not know. Checks the CRC only, not a signature:
    the C checksum (fastcrc) in a few microseconds, where a decode costs tens."""
    msg_id = frame[7] | (frame[8] << 8) | (frame[9] << 16)
    cls = mavlink2.mavlink_map.get(msg_id)
    if cls is None:
        return False
    end = HEADER_LEN + frame[1]
    if len(frame) < end + CHECKSUM_LEN:
        return False
    crc = mavlink2.x25crc(bytes(frame[1:end]) + bytes([cls.crc_extra]))
    return crc.crc == (frame[end] | (frame[end + 1] << 8))
