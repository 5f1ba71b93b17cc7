"""Byte transports behind pymavlink-style connection strings.

``udpin:HOST:PORT``  bind and listen; replies go to the sender of the last datagram
                     that held a packet passing every check (:meth:`Link.adopt_source`)
``udpout:HOST:PORT`` send to HOST:PORT; replies arrive on the same socket
``tcp:HOST:PORT``    connect;  ``tcpin:HOST:PORT``  listen and accept one peer
``DEVICE[:BAUD]`` or ``DEVICE,BAUD`` or ``serial:DEVICE[:BAUD]``  a serial device
(a tty or one end of a pty pair), raw 8N1, no flow control
``pty:PATH``         create a pty pair, keep the master end, and link PATH to the
other end so a second process can open it as a serial device

Only loopback and serial devices are used by the tests. A link is
non-blocking; :meth:`Link.recv` waits at most ``timeout_s``. A bad URL is a
:class:`LinkError` naming what is wrong.
"""

from __future__ import annotations

import contextlib
import errno
import os
import select
import socket
import termios
import time
import tty
from dataclasses import dataclass
from pathlib import Path

#: Baud rates the serial link accepts (those termios names on Linux).
BAUD_RATES = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600,
              1000000, 1152000, 1500000, 2000000, 3000000, 4000000)
DEFAULT_BAUD = 921600


class LinkError(ValueError):
    """A bad link URL, or a link that cannot be opened (the CLI exits 2)."""


@dataclass(frozen=True)
class LinkSpec:
    """A parsed connection string."""

    kind: str  # udpin, udpout, tcp, tcpin, serial, pty
    host: str = ""
    port: int = 0
    path: str = ""
    baud: int = 0

    @property
    def datagram(self) -> bool:
        """True for UDP (each read is one whole datagram)."""
        return self.kind in ("udpin", "udpout")


def parse_link(url: str, option: str = "--link") -> LinkSpec:
    """Parse a connection string.

    Raises
    ------
    LinkError
        Naming the option, the URL and what is wrong with it.
    """
    text = url.strip()
    if not text:
        raise LinkError(f"{option}: empty link URL")
    scheme, sep, rest = text.partition(":")
    if sep and scheme in ("udpin", "udpout", "udp", "tcp", "tcpin"):
        kind = "udpin" if scheme == "udp" else scheme
        host, sep2, port_text = rest.rpartition(":")
        if not sep2 or not host:
            raise LinkError(f"{option} {url}: expected {scheme}:HOST:PORT")
        try:
            port = int(port_text)
        except ValueError:
            raise LinkError(f"{option} {url}: port {port_text!r} is not a number") from None
        if not (0 <= port <= 65535) or (port == 0 and kind in ("udpout", "tcp")):
            raise LinkError(f"{option} {url}: port {port} is out of range; allowed "
                            f"[{'1' if kind in ('udpout', 'tcp') else '0'}, 65535]")
        return LinkSpec(kind, host=host, port=port)
    if sep and scheme == "pty":
        if not rest:
            raise LinkError(f"{option} {url}: expected pty:PATH")
        return LinkSpec("pty", path=rest)
    if sep and scheme == "serial":
        text = rest
    elif sep and not text.startswith("/") and scheme not in ("COM",):
        raise LinkError(f"{option} {url}: unknown link kind {scheme!r}; use udpin:, udpout:, "
                        "tcp:, tcpin:, pty: or a serial device path")
    for cut in (",", ":"):
        device, sep3, baud_text = text.rpartition(cut)
        if sep3 and device and baud_text.isdigit():
            baud = int(baud_text)
            if baud not in BAUD_RATES:
                raise LinkError(f"{option} {url}: baud {baud} is not supported; allowed "
                                + ", ".join(str(b) for b in BAUD_RATES))
            return LinkSpec("serial", path=device, baud=baud)
    if not text.startswith("/"):
        raise LinkError(f"{option} {url}: not a link URL (udpin:HOST:PORT, udpout:HOST:PORT, "
                        "tcp:HOST:PORT, tcpin:HOST:PORT, /dev/DEVICE[:BAUD], pty:PATH)")
    return LinkSpec("serial", path=text, baud=DEFAULT_BAUD)


class Link:
    """One open transport. ``send`` never blocks for long; ``recv`` waits at most its timeout."""

    def __init__(self, spec: LinkSpec, name: str = "link") -> None:
        self.spec = spec
        self.name = name
        self.datagram = spec.datagram
        self._sock: socket.socket | None = None
        self._listen: socket.socket | None = None
        self._fd: int | None = None
        self._peer: tuple[str, int] | None = None
        #: udpin: the sender of the last datagram read (a candidate peer, not yet trusted)
        self._source: tuple[str, int] | None = None
        self._pty_link: Path | None = None
        self.send_failures = 0
        self.eof = False
        self._open()

    # ---------------------------------------------------------------- open
    def _open(self) -> None:
        s = self.spec
        try:
            if s.kind == "udpin":
                sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                # no SO_REUSEADDR: on Linux it lets a second process bind the same UDP
                # port and take the traffic; a port in use must be refused
                self._bind(sock)
                sock.setblocking(False)
                self._sock = sock
            elif s.kind == "udpout":
                sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                sock.setblocking(False)
                self._sock = sock
                self._peer = (socket.gethostbyname(s.host), s.port)
            elif s.kind == "tcp":
                sock = socket.create_connection((s.host, s.port), timeout=5.0)
                sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                sock.setblocking(False)
                self._sock = sock
            elif s.kind == "tcpin":
                ls = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                # SO_REUSEADDR on TCP only skips TIME_WAIT; Linux still refuses a second
                # listener on the port
                ls.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                self._bind(ls)
                ls.listen(1)
                ls.setblocking(False)
                self._listen = ls
            elif s.kind == "serial":
                fd = os.open(s.path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
                try:
                    _configure_tty(fd, s.baud)
                except (termios.error, OSError) as exc:
                    os.close(fd)
                    raise LinkError(f"{self.name} {s.path}: not a serial device ({exc})"
                                    ) from None
                self._fd = fd
            elif s.kind == "pty":
                master, slave = os.openpty()
                tty.setraw(slave)
                slave_name = os.ttyname(slave)
                link = Path(s.path)
                if link.exists() or link.is_symlink():
                    problem = ("exists and is not a link" if not link.is_symlink() else
                               "is in use (it points to a live pseudo-terminal of another "
                               "process)" if link.exists() else "")
                    if problem:
                        os.close(master)
                        os.close(slave)
                        raise LinkError(f"{self.name} pty:{s.path}: {problem}")
                    link.unlink()  # a dangling link: a crashed process's, reclaimed
                link.symlink_to(slave_name)
                self._pty_link = link
                os.set_blocking(master, False)
                self._fd = master
                self._pty_slave = slave  # kept open so the master never sees a hangup
            else:  # pragma: no cover - parse_link guards
                raise LinkError(f"unknown link kind {s.kind}")
        except socket.gaierror as exc:
            raise LinkError(f"{self.name} {self.url}: unknown host ({exc})") from None
        except OSError as exc:
            raise LinkError(f"{self.name} {self.url}: cannot open: {exc.strerror or exc}"
                            ) from None

    def _bind(self, sock: socket.socket) -> None:
        """Bind to the spec's address; a port in use is refused, naming it."""
        try:
            sock.bind((self.spec.host, self.spec.port))
        except OSError as exc:
            sock.close()
            if exc.errno == errno.EADDRINUSE:
                raise LinkError(f"{self.name} {self.url}: port {self.spec.port} is in use "
                                "(another chute fsw or simulator?); refusing to share it"
                                ) from None
            raise

    @property
    def url(self) -> str:
        """The link's connection string."""
        s = self.spec
        if s.kind in ("serial",):
            return f"{s.path}:{s.baud}"
        if s.kind == "pty":
            return f"pty:{s.path}"
        return f"{s.kind}:{s.host}:{s.port}"

    def local_port(self) -> int:
        """The bound port of a socket link (0 if none)."""
        sock = self._sock or self._listen
        return sock.getsockname()[1] if sock is not None else 0

    def fileno(self) -> int:
        """The descriptor ``select`` waits on (-1 for a client whose peer closed)."""
        if self.eof:
            return -1
        if self._sock is not None:
            return self._sock.fileno()
        if self._listen is not None:
            return self._listen.fileno()
        assert self._fd is not None
        return self._fd

    def awaiting_peer(self) -> bool:
        """A tcpin link with no connection yet (readable means: accept)."""
        return self._listen is not None and self._sock is None

    def has_peer(self) -> bool:
        """Whether a send can reach anyone: a listening link only once its peer is known.

        A ``tcpin`` link has a peer once it has accepted a connection, a ``udpin`` link
        once its reader adopted the sender of a datagram (:meth:`adopt_source`); every
        other kind always has one.
        """
        if self._listen is not None:
            return self._sock is not None
        if self.spec.kind == "udpin":
            return self._peer is not None
        return not self.eof

    def adopt_source(self) -> None:
        """A ``udpin`` link answers the sender of the last datagram read from now on.

        Called by the reader once that datagram held a packet that passed every
        check (CRC, signature and its timestamp, allow-list): a datagram of junk, an
        unsigned packet or a refused system's can never redirect the replies. A
        no-op for every other kind of link (their peer is fixed).
        """
        if self.spec.kind == "udpin" and self._source is not None:
            self._peer = self._source

    # ---------------------------------------------------------------- I/O
    def send(self, data: bytes) -> bool:
        """Send bytes; False (counted) if there is no peer yet or the OS refused."""
        try:
            if self._sock is not None:
                if self.datagram:
                    if self._peer is None:
                        self.send_failures += 1
                        return False
                    self._sock.sendto(data, self._peer)
                else:
                    self._sock.sendall(data)
                return True
            if self._fd is not None:
                # a serial line that nobody drains must not stall the caller's clock:
                # what cannot be written within 20 ms is dropped (the framer on the far
                # side resynchronises past a partial packet)
                view = memoryview(data)
                deadline = time.monotonic() + 0.02
                while view:
                    try:
                        n = os.write(self._fd, view)
                    except BlockingIOError:
                        left = deadline - time.monotonic()
                        if left <= 0:
                            self.send_failures += 1
                            return False
                        select.select([], [self._fd], [], left)
                        continue
                    view = view[n:]
                return True
        except OSError as exc:
            if exc.errno in (errno.ECONNREFUSED, errno.ENOBUFS, errno.EAGAIN, errno.EPIPE,
                             errno.ECONNRESET, errno.EIO):
                self.send_failures += 1
                return False
            raise
        self.send_failures += 1  # tcpin with no peer yet
        return False

    def recv(self, timeout_s: float) -> bytes | None:
        """One datagram (UDP) or the bytes available (stream), or None after the timeout."""
        if self._listen is not None and self._sock is None:
            r, _, _ = select.select([self._listen], [], [], max(timeout_s, 0.0))
            if not r:
                return None
            conn, _ = self._listen.accept()
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            conn.setblocking(False)
            self._sock = conn
            return b""
        if timeout_s <= 0.0:
            return self.recv_nowait()
        # wait first: a reply is rarely there the moment its request left, and a read
        # that finds nothing costs a system call and an exception
        r, _, _ = select.select([self.fileno()], [], [], timeout_s)
        if not r:
            return None
        return self.recv_nowait()

    def recv_nowait(self) -> bytes | None:
        """What is already there, without waiting."""
        try:
            if self._sock is not None:
                if self.datagram:
                    data, addr = self._sock.recvfrom(65536)
                    self._source = addr
                    return data
                data = self._sock.recv(65536)
                if not data:
                    # the peer closed: a listening link waits for the next one
                    self._sock.close()
                    self._sock = None
                    if self._listen is None:
                        self.eof = True
                    return None
                return data
            if self._fd is not None:
                return os.read(self._fd, 65536)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError as exc:
            if exc.errno in (errno.ECONNREFUSED, errno.EIO, errno.ECONNRESET):
                return None
            raise
        return None

    def close(self) -> None:
        """Close the transport (and remove a pty's link)."""
        for s in (self._sock, self._listen):
            if s is not None:
                s.close()
        if self._fd is not None:
            os.close(self._fd)
            if self._pty_link is not None:
                os.close(self._pty_slave)
        if self._pty_link is not None:
            with contextlib.suppress(OSError):
                self._pty_link.unlink()
        self._sock = self._listen = None
        self._fd = None

    def __enter__(self) -> Link:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _configure_tty(fd: int, baud: int) -> None:
    tty.setraw(fd)
    attrs = termios.tcgetattr(fd)
    speed = getattr(termios, f"B{baud}")
    attrs[4] = speed  # ispeed
    attrs[5] = speed  # ospeed
    attrs[2] &= ~(termios.CSTOPB | termios.PARENB | getattr(termios, "CRTSCTS", 0))
    attrs[2] |= termios.CLOCAL | termios.CREAD | termios.CS8
    termios.tcsetattr(fd, termios.TCSANOW, attrs)


def open_link(url: str, name: str = "--link") -> Link:
    """Parse and open a connection string (:class:`LinkError` on any problem)."""
    return Link(parse_link(url, name), name)
