"""One MAVLink endpoint on one link: framing in, packing out, and the log of both.

Shared by the flight-computer process, the simulator and the ground monitor.
Every accepted packet in and every packet out goes to the .tlog (if any) with
the endpoint's clock stamp, in the order the endpoint handled them, which is
what replay walks.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from hil.links import Link
from hil.mavlink import AllowList, Codec, Framer, LinkStats
from hil.tlog import TlogWriter


class Endpoint:
    """A link with its codec, framer, counters and log.

    Parameters
    ----------
    link : Link
        The open transport.
    codec : Codec
        Identity and signing of this end.
    allow : AllowList, optional
        Accepted message ids and source systems.
    tlog : TlogWriter, optional
        Shared log of every message in both directions.
    clock_us : callable, optional
        The stamp for log records, us.
    """

    def __init__(self, link: Link, codec: Codec, allow: AllowList | None = None,
                 tlog: TlogWriter | None = None,
                 clock_us: Callable[[], int] | None = None) -> None:
        self.link = link
        self.codec = codec
        self.stats = LinkStats()
        self.framer = Framer(codec, self.stats, allow)
        self.tlog = tlog
        self.clock_us = clock_us or (lambda: 0)

    def send(self, messages: list[Any]) -> None:
        """Pack, log and send messages, in one datagram on UDP."""
        if not messages:
            return
        packets = [self.pack(m) for m in messages]
        self.send_packets(packets)

    def pack(self, msg: Any) -> bytes:
        """Pack one message and log it (not sent yet: :meth:`send_packets`)."""
        pkt = self.codec.pack(msg)
        if self.tlog is not None:
            self.tlog.write(self.clock_us(), pkt)
        return pkt

    def send_packets(self, packets: list[bytes]) -> None:
        """Send packed messages, in one datagram on UDP."""
        if not packets:
            return
        data = b"".join(packets)
        if self.link.send(data):
            self.stats.packets_out += len(packets)
            self.stats.bytes_out += len(data)

    def receive(self, timeout_s: float) -> list[Any] | None:
        """Messages from one read (None if nothing arrived in time)."""
        data = self.link.recv(timeout_s)
        if data is None:
            return None
        return self.accept(data)

    def accept(self, data: bytes) -> list[Any]:
        """Messages in received bytes (logged as they are accepted); a listening UDP link
        answers the sender of a datagram only once it held a packet that passed every
        check (:meth:`hil.links.Link.adopt_source`)."""
        msgs = self.framer.feed(data, end_of_datagram=self.link.datagram)
        if msgs:
            self.link.adopt_source()
        if self.tlog is not None and msgs:
            stamp = self.clock_us()
            for m in msgs:
                self.tlog.write(stamp, bytes(m.get_msgbuf()))
        return msgs
