"""Telemetry-link faults (fault scenario F14) and a ground monitor, on loopback.

:class:`ImpairedRelay` forwards UDP datagrams from the flight computer to the
ground through a seeded Gilbert-Elliott channel (bursty loss: a good state
that loses nothing and a bad state that loses most, with the switching
probabilities setting the burst length) and reorders by holding a datagram
back behind the next one. :class:`GroundMonitor` is the ground station that
counts what arrives: packets, sequence gaps and lost packets per source (from
the MAVLink sequence numbers) and the STATUSTEXT events.
"""

from __future__ import annotations

import random
import select
import socket
import threading
from dataclasses import dataclass
from typing import Any

from hil.mavlink import GCS_SYSTEM_ID, Codec, Framer, LinkStats


@dataclass(frozen=True)
class Impairment:
    """Bursty loss and reordering of a datagram link.

    Attributes
    ----------
    p_good_to_bad, p_bad_to_good : float
        Per-datagram state switching probabilities (mean burst 1 / p_bad_to_good).
    loss_in_bad : float
        Loss probability in the bad state (nothing is lost in the good state).
    reorder : float
        Probability that a datagram is held back and sent after the next one.
    seed : int
        The channel's random stream (the impairment is reproducible).
    """

    p_good_to_bad: float = 0.02
    p_bad_to_good: float = 0.2
    loss_in_bad: float = 0.8
    reorder: float = 0.05
    seed: int = 14

    def __post_init__(self) -> None:
        for name in ("p_good_to_bad", "p_bad_to_good", "loss_in_bad", "reorder"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"telemetry fault {name} = {v!r} is out of range; allowed "
                                 "[0, 1]")


def parse_impairment(text: str) -> Impairment:
    """``key=value,...`` over the fields of :class:`Impairment` (empty: the defaults)."""
    values: dict[str, Any] = {}
    fields = Impairment.__dataclass_fields__
    for part in filter(None, (p.strip() for p in text.split(","))):
        key, sep, raw = part.partition("=")
        if not sep or key not in fields:
            raise ValueError(f"--telemetry-faults: {part!r} is not KEY=VALUE with KEY one of "
                             + ", ".join(fields))
        try:
            values[key] = int(raw) if key == "seed" else float(raw)
        except ValueError:
            raise ValueError(f"--telemetry-faults: {key} = {raw!r} is not a number") from None
    return Impairment(**values)


class ImpairedRelay:
    """A loopback UDP relay with :class:`Impairment` (a thread)."""

    def __init__(self, destination: tuple[str, int], impairment: Impairment) -> None:
        self.destination = destination
        self.impairment = impairment
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self.port = int(self._sock.getsockname()[1])
        self._rng = random.Random(impairment.seed)
        self._bad = False
        self._held: bytes | None = None
        self.received = 0
        self.forwarded = 0
        self.dropped = 0
        self.reordered = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="impaired-relay", daemon=True)

    def start(self) -> None:
        """Start relaying."""
        self._thread.start()

    def _run(self) -> None:
        imp = self.impairment
        rng = self._rng
        while not self._stop.is_set():
            r, _, _ = select.select([self._sock], [], [], 0.05)
            if not r:
                continue
            data, _ = self._sock.recvfrom(65536)
            self.received += 1
            self._bad = (rng.random() >= imp.p_bad_to_good) if self._bad else (
                rng.random() < imp.p_good_to_bad)
            if self._bad and rng.random() < imp.loss_in_bad:
                self.dropped += 1
                continue
            if self._held is None and rng.random() < imp.reorder:
                self._held = data
                continue
            self._send(data)
            if self._held is not None:
                self._send(self._held)
                self._held = None
                self.reordered += 1

    def _send(self, data: bytes) -> None:
        try:
            self._sock.sendto(data, self.destination)
            self.forwarded += 1
        except OSError:
            self.dropped += 1

    def stop(self) -> None:
        """Stop (a datagram still held back is flushed)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        if self._held is not None:
            self._send(self._held)
            self._held = None
        self._sock.close()

    def summary(self) -> dict[str, int]:
        """What the relay did to the datagrams."""
        return {"datagrams_in": self.received, "forwarded": self.forwarded,
                "dropped": self.dropped, "reordered": self.reordered}


class GroundMonitor:
    """A ground station on a loopback UDP port that counts what arrives (a thread)."""

    def __init__(self, signing_key: bytes | None = None) -> None:
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self.port = int(self._sock.getsockname()[1])
        self.stats = LinkStats()
        self._framer = Framer(Codec(GCS_SYSTEM_ID, 190, signing_key), self.stats)
        self.counts: dict[str, int] = {}
        self.statustext: list[tuple[int, str]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="ground-monitor", daemon=True)

    def start(self) -> None:
        """Start listening."""
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            r, _, _ = select.select([self._sock], [], [], 0.05)
            if not r:
                continue
            data, _ = self._sock.recvfrom(65536)
            for m in self._framer.feed(data, end_of_datagram=True):
                t = m.get_type()
                self.counts[t] = self.counts.get(t, 0) + 1
                if t == "STATUSTEXT":
                    text = m.text if isinstance(m.text, str) else m.text.decode("ascii",
                                                                                "replace")
                    self.statustext.append((int(m.severity), text))

    def stop(self) -> None:
        """Stop listening."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self._sock.close()

    def summary(self) -> dict[str, Any]:
        """Counts by message type, sequence gaps, packets lost, STATUSTEXT chunks received."""
        return {"packets": self.stats.packets_in, "by_type": dict(sorted(self.counts.items())),
                "sequence_gaps": self.stats.sequence_gaps,
                "packets_lost": self.stats.packets_lost,
                "statustext_received": len(self.statustext)}
