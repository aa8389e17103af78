"""Byte transports for NMEA 0183 lines: UDP, TCP client and server, serial (pyserial).

Addresses are URL-like::

    udp://127.0.0.1:10110            send to that port; accept datagrams from it only
                                     (``?accept=any`` accepts every sender); bound to the
                                     interface that routes to the peer (loopback for a
                                     loopback peer), or to ``?bind=HOST:PORT``
    udp-listen://127.0.0.1:10110     bind that port; accept datagrams from any sender
                                     (``?accept=HOST[:PORT],...`` restricts them); send to
                                     ``?send=HOST:PORT[,HOST:PORT]``, or without it to the
                                     first peer heard, fixed from then on
    tcp://127.0.0.1:10110            TCP client, reconnects by itself every second; a peer
                                     silent for the pilot's sensor timeout is dropped and
                                     reconnected (a link that hangs without closing)
    tcp-listen://127.0.0.1:10110     TCP server, any number of clients, lines to all of them
    serial:///dev/ttyUSB0?baud=4800  serial port (4800 baud for NMEA 0183, 38400 for HS);
                                     reopened every second after the device went away
    signalk://127.0.0.1:3000         a Signal K server's WebSocket delta stream in (token
                                     from ``?token-file=PATH`` or ``SIGNALK_TOKEN``), the
                                     sentences out to a separate gear link
                                     (:mod:`coursekeeper.helm.signalk`)

A listen address with an empty host (``tcp-listen://:10110``) binds the loopback interface; give
``0.0.0.0`` (or ``::``) explicitly to listen on every interface.  IPv6 literals go in brackets
(``udp://[::1]:10110``).

Every transport is non-blocking: :meth:`Transport.poll` drains what the kernel holds (up to
:data:`MAX_READ` bytes a call) and returns the complete lines, :meth:`Transport.send` never
blocks and never raises on a network error (it counts it: the loop must keep steering),
:meth:`Transport.filenos` gives what to ``select`` on, :attr:`Transport.link` says in words
what state the link is in (``connected to ...``, ``cannot connect to ...: connection refused
(retrying every 1 s)``); :attr:`Transport.stats` counts bytes, errors, refused datagrams,
connects and reopen attempts.  Timers (reconnect, reopen) run on the ``clock`` given.
"""
from __future__ import annotations

import errno
import os
import select
import socket
import time
from typing import Any, Sequence
from urllib.parse import parse_qs, urlsplit

from ..errors import ConfigError
from .link import RETRY_S, Address, Clock, Transport

SCHEMES = ("udp", "udp-listen", "tcp", "tcp-listen", "serial", "signalk")
SYNTAX = ("udp://HOST:PORT[?accept=any], udp-listen://[HOST]:PORT[?send=HOST:PORT], "
          "tcp://HOST:PORT, tcp-listen://[HOST]:PORT, serial:///dev/DEVICE[?baud=4800], "
          "signalk://HOST:PORT[?token-file=PATH]")
#: options of each scheme (anything else is an error)
OPTIONS = {"udp": {"send", "bind", "accept"}, "udp-listen": {"send", "bind", "accept"},
           "signalk": {"token", "token-file"}}
MAX_LINE = 1024  #: bytes without a line end after which the buffer is dropped
MAX_OUT = 65536  #: bytes queued for a slow TCP peer before old data is dropped
MAX_PEERS = 16
MAX_READ = 1 << 18  #: bytes one poll drains at most (256 KiB: ~8000 sentences; the rest next)


def _hostport(s: str, what: str) -> tuple[str, int]:
    if s.startswith("["):
        host, _, rest = s[1:].partition("]")
        port = rest[1:] if rest.startswith(":") else ""
    else:
        host, _, port = s.rpartition(":")
    try:
        p = int(port)
    except ValueError:
        raise ConfigError(f"{what}: port {port!r} is not a number; accepted: {SYNTAX}") from None
    if not 0 <= p <= 65535:
        raise ConfigError(f"{what}: port {p} out of 0..65535")
    return host, p


def parse_address(text: str) -> Address:
    """Parse an address (see the module docstring); :class:`ConfigError` says what is wrong."""
    if not isinstance(text, str) or "://" not in text:
        raise ConfigError(f"address {text!r}: expected SCHEME://..., accepted: {SYNTAX}")
    scheme = text.split("://", 1)[0].lower()
    if scheme not in SCHEMES:
        raise ConfigError(f"address {text!r}: unknown scheme {scheme!r}; accepted: {SYNTAX}")
    u = urlsplit(text)
    params = {k: v[-1] for k, v in parse_qs(u.query, keep_blank_values=True).items()}
    if scheme == "serial":
        path = u.netloc + u.path
        if not path:
            raise ConfigError(f"address {text!r}: no device; e.g. serial:///dev/ttyUSB0?baud=4800")
        baud = params.get("baud", "4800")
        if not baud.isdigit() or int(baud) not in (1200, 2400, 4800, 9600, 19200, 38400, 57600,
                                                   115200, 230400):
            raise ConfigError(f"address {text!r}: baud {baud!r}: accepted 1200..230400 "
                              "(4800 for NMEA 0183, 38400 for high speed)")
        return Address(scheme, "", 0, path, params)
    if u.path not in ("", "/"):
        raise ConfigError(f"address {text!r}: unexpected path {u.path!r}; accepted: {SYNTAX}")
    host, port = _hostport(u.netloc, f"address {text!r}")
    if scheme in ("udp", "tcp", "signalk") and (not host or port == 0):
        raise ConfigError(f"address {text!r}: {scheme} needs HOST:PORT with a port > 0")
    if scheme.endswith("listen") and not host:
        host = "127.0.0.1"
    unknown = set(params) - OPTIONS.get(scheme, set())
    if unknown:
        raise ConfigError(f"address {text!r}: unknown option(s) {', '.join(sorted(unknown))}")
    if scheme == "udp" and "send" in params:
        raise ConfigError(f"address {text!r}: ?send= is for udp-listen (udp:// sends to its "
                          "HOST:PORT)")
    acc = params.get("accept")
    if acc is not None and acc != "any":
        for item in acc.split(","):
            if ":" in item.strip("[]") or item.startswith("["):
                _hostport(item, f"address {text!r}: accept")
            elif not item:
                raise ConfigError(f"address {text!r}: accept= needs 'any' or HOST[:PORT],...")
    for item in (params.get("send") or "").split(",") if params.get("send") else ():
        _hostport(item, f"address {text!r}: send")
    return Address(scheme, host, port, "", params)


def _resolve(host: str, port: int, kind: int, what: str) -> tuple[int, Any]:
    try:
        info = socket.getaddrinfo(host, port, 0, kind)
    except (socket.gaierror, UnicodeError) as e:
        raise ConfigError(f"{what}: cannot resolve {host!r}: {e}") from None
    return info[0][0], info[0][4]


def route_source(fam: int, sa: Any, what: str) -> Any:
    """The socket address (port 0: any) of the interface the system routes ``sa`` through -
    what a UDP client binds, so that its port is not open on every interface (the wildcard
    address).  Connecting a datagram socket sends nothing; it only picks the route."""
    try:
        with socket.socket(fam, socket.SOCK_DGRAM) as probe:
            probe.connect(sa)
            local = probe.getsockname()
    except OSError as e:
        raise ConfigError(f"{what}: no route to the peer: {e.strerror} (give ?bind=HOST:PORT)") \
            from None
    return (local[0], 0) if fam == socket.AF_INET else (local[0], 0, 0, local[3])


class LineSplitter:
    """Bytes in, complete lines out; a line longer than :data:`MAX_LINE` is dropped whole
    (counted in ``dropped``), up to its line end."""

    def __init__(self) -> None:
        self.buf = b""
        self.dropped = 0
        self.skipping = False

    def feed(self, data: bytes, end_is_line: bool = False) -> list[bytes]:
        if self.skipping:
            i = data.find(b"\n")
            if i < 0:
                return []
            data, self.skipping = data[i + 1:], False
        lines = (self.buf + data).split(b"\n")
        self.buf = lines.pop()
        if end_is_line and self.buf:
            lines.append(self.buf)
            self.buf = b""
        if len(self.buf) > MAX_LINE:
            self.buf, self.skipping = b"", True
            self.dropped += 1
        out = []
        for ln in lines:
            if len(ln) > MAX_LINE:
                self.dropped += 1
            elif ln.strip():
                out.append(ln)
        return out


def _split_datagram(data: bytes) -> list[bytes]:
    return [ln for ln in data.split(b"\n") if ln.strip()]


class UdpTransport(Transport):
    """``udp://`` (client: sends to the address and accepts only what comes from it) or
    ``udp-listen://`` (server: accepts any sender unless ``?accept=`` restricts them; sends to
    the ``?send=`` destinations, or without them to the first peer heard, fixed from then on,
    so that another sender cannot divert the orders)."""

    def __init__(self, address: Address, clock: Clock = time.monotonic):
        super().__init__(address, clock)
        what = f"address {address.scheme}://{address.host}:{address.port}"
        fam, sa = _resolve(address.host, address.port, socket.SOCK_DGRAM, what)
        self.sock = socket.socket(fam, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.listen = address.scheme == "udp-listen"
        self.fixed: list[Any] = []  # where we send
        self.first_peer: Any = None  # udp-listen without ?send=: the peer we answer
        self._heard = False
        try:
            if self.listen:
                self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                self.sock.bind(sa)
            else:
                self.fixed.append(sa)
                bind = address.params.get("bind")
                self.sock.bind(_resolve(*_hostport(bind, what), socket.SOCK_DGRAM, what)[1]
                               if bind else route_source(fam, sa, what))
        except OSError as e:
            self.sock.close()
            raise ConfigError(f"{what}: cannot bind: {e.strerror}") from None
        for dest in (address.params.get("send") or "").split(","):
            if dest:
                self.fixed.append(_resolve(*_hostport(dest, what), socket.SOCK_DGRAM, what)[1])
        # who may send to us: None = anyone; else (ip, port or None) pairs
        acc = address.params.get("accept")
        self.accept: list[tuple[str, int | None]] | None
        if acc == "any" or (acc is None and self.listen):
            self.accept = None
        elif acc is None:
            self.accept = [(sa[0], sa[1])]
        else:
            self.accept = []
            for item in acc.split(","):
                if ":" in item.strip("[]") or item.startswith("["):
                    h, p = _hostport(item, what)
                else:
                    h, p = item, 0
                ip = _resolve(h, p, socket.SOCK_DGRAM, f"{what}: accept=")[1][0]
                self.accept.append((ip, p or None))
        self.link = (f"listening on udp-listen://{address.host}:{address.port}" if self.listen
                     else f"peer udp://{address.host}:{address.port}")

    @property
    def local_address(self) -> Any:
        return self.sock.getsockname()

    @property
    def peer_seen(self) -> bool:
        return self._heard

    def accepts(self, peer: Any) -> bool:
        """Whether a datagram from ``peer`` (a socket address) is taken."""
        if self.accept is None:
            return True
        return any(peer[0] == h and (p is None or peer[1] == p) for h, p in self.accept)

    def filenos(self) -> list[int]:
        return [self.sock.fileno()]

    def poll(self) -> list[bytes]:
        out: list[bytes] = []
        n = errors = 0
        while n < MAX_READ and errors < 100:
            try:
                data, peer = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # e.g. ICMP port unreachable reported on a later call
                self.stats["rx_errors"] += 1
                errors += 1
                continue
            n += len(data)
            self.stats["rx_bytes"] += len(data)
            if not self.accepts(peer):
                self.stats["refused"] += 1
                continue
            self._heard = True
            if self.listen and not self.fixed and self.first_peer is None:
                self.first_peer = peer
                self.link = (f"listening on udp-listen://{self.address.host}:"
                             f"{self.address.port}, answering {peer[0]}:{peer[1]}")
            out.extend(_split_datagram(data))
        return out

    def send(self, data: bytes) -> None:
        dests = self.fixed if self.fixed or self.first_peer is None else [self.first_peer]
        for dest in dests:
            try:
                self.sock.sendto(data, dest)
                self.stats["tx_bytes"] += len(data)
            except OSError:
                self.stats["tx_errors"] += 1

    def close(self) -> None:
        self.sock.close()


class _Stream:
    """One connected stream socket with a line splitter and a bounded output queue."""

    def __init__(self, sock: socket.socket, stats: dict):
        sock.setblocking(False)
        try:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        except OSError:
            pass
        self.sock, self.stats = sock, stats
        self.split = LineSplitter()
        self.out = b""
        self.alive = True

    def read(self) -> list[bytes]:
        """Drain the socket (up to :data:`MAX_READ` bytes)."""
        chunks = []
        n = 0
        while n < MAX_READ:
            try:
                data = self.sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self.alive = False
                break
            if not data:
                self.alive = False
                break
            n += len(data)
            chunks.append(data)
        if not chunks:
            return []
        self.stats["rx_bytes"] += n
        lines = self.split.feed(b"".join(chunks))
        self.stats["dropped"] += self.split.dropped
        self.split.dropped = 0
        return lines

    def write(self, data: bytes) -> None:
        self.out += data
        if len(self.out) > MAX_OUT:
            self.stats["dropped"] += 1
            self.out = self.out[-MAX_OUT:]
        try:
            n = self.sock.send(self.out)
            self.stats["tx_bytes"] += n
            self.out = self.out[n:]
        except (BlockingIOError, InterruptedError):
            pass
        except OSError:
            self.stats["tx_errors"] += 1
            self.alive = False

    def close(self) -> None:
        try:
            self.sock.close()
        except OSError:
            pass


def _reason(err: int | BaseException) -> str:
    """A lower-case reason ("connection refused") from an errno or an exception."""
    if isinstance(err, int):
        return os.strerror(err).lower()
    e = err
    while e.__context__ is not None and not getattr(e, "strerror", None):
        e = e.__context__
    text = getattr(e, "strerror", None) or str(e) or type(e).__name__
    return text.lower()


class TcpClient(Transport):
    """``tcp://HOST:PORT``: connects (and reconnects every ``retry_s``) without blocking."""

    def __init__(self, address: Address, retry_s: float = RETRY_S,
                 clock: Clock = time.monotonic, silence_s: float | None = None):
        super().__init__(address, clock)
        self.url = f"tcp://{address.host}:{address.port}"
        #: s (on ``clock``) without a byte from a connected peer after which the connection
        #: is dropped and reopened (None: never): a peer that hangs without closing
        self.silence_s = silence_s
        self._last_rx = 0.0
        self.stats["silent"] = 0
        self.what = f"address {self.url}"
        self.fam, self.sa = _resolve(address.host, address.port, socket.SOCK_STREAM, self.what)
        self.retry_s = retry_s
        self.stream: _Stream | None = None
        self._pending: socket.socket | None = None
        self._pending_t = 0.0
        self._next_try = -float("inf")
        self.link = f"connecting to {self.url}"
        self._try_connect()

    def _failed(self, now: float, reason: str) -> None:
        self._next_try = now + self.retry_s
        self.link = f"cannot connect to {self.url}: {reason} (retrying every {self.retry_s:g} s)"

    def _try_connect(self) -> None:
        now = self.clock()
        if self.stream is not None or (self._pending is None and now < self._next_try):
            return
        if self._pending is None:
            s = socket.socket(self.fam, socket.SOCK_STREAM)
            s.setblocking(False)
            err = s.connect_ex(self.sa)
            if err not in (0, errno.EINPROGRESS, errno.EWOULDBLOCK):
                s.close()
                self._failed(now, _reason(err))
                return
            self._pending, self._pending_t = s, now
        s = self._pending
        _, w, _ = select.select([], [s], [], 0)
        if w:
            err = s.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR)
            self._pending = None
            if err == 0:
                self.stream = _Stream(s, self.stats)
                self._last_rx = now
                self.stats["connects"] += 1
                self.link = f"connected to {self.url}"
            else:
                s.close()
                self._failed(now, _reason(err))
        elif now - self._pending_t > 5.0:
            s.close()
            self._pending = None
            self._failed(now, "no answer in 5 s")

    @property
    def connected(self) -> bool:
        return self.stream is not None

    def filenos(self) -> list[int]:
        return [self.stream.sock.fileno()] if self.stream else []

    def poll(self) -> list[bytes]:
        self._try_connect()
        if self.stream is None:
            return []
        n0 = self.stats["rx_bytes"]
        lines = self.stream.read()
        now = self.clock()
        if self.stats["rx_bytes"] != n0:
            self._last_rx = now
        why = None
        if not self.stream.alive:
            why = "lost"
        elif self.silence_s is not None and now - self._last_rx > self.silence_s:
            why = f"silent for {self.silence_s:g} s: dropped"
            self.stats["silent"] += 1
        if why is not None:
            self.stream.close()
            self.stream = None
            self._next_try = now + self.retry_s
            self.link = (f"connection to {self.url} {why} (reconnecting every "
                         f"{self.retry_s:g} s)")
        return lines

    def send(self, data: bytes) -> None:
        if self.stream is None:
            self.stats["tx_errors"] += 1
            return
        self.stream.write(data)

    def close(self) -> None:
        if self.stream:
            self.stream.close()
        if self._pending:
            self._pending.close()


class TcpServer(Transport):
    """``tcp-listen://HOST:PORT``: accepts clients; reads lines from all, sends to all."""

    def __init__(self, address: Address, clock: Clock = time.monotonic):
        super().__init__(address, clock)
        what = f"address tcp-listen://{address.host}:{address.port}"
        fam, sa = _resolve(address.host, address.port, socket.SOCK_STREAM, what)
        self.lsock = socket.socket(fam, socket.SOCK_STREAM)
        self.lsock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.lsock.bind(sa)
            self.lsock.listen(8)
        except OSError as e:
            self.lsock.close()
            raise ConfigError(f"{what}: cannot listen: {e.strerror}") from None
        self.lsock.setblocking(False)
        self.clients: list[_Stream] = []
        self._url = f"tcp-listen://{address.host}:{address.port}"
        self._set_link()

    def _set_link(self) -> None:
        self.link = f"listening on {self._url}, {len(self.clients)} client(s)"

    @property
    def local_address(self) -> Any:
        return self.lsock.getsockname()

    @property
    def connected(self) -> bool:
        return bool(self.clients)

    def filenos(self) -> list[int]:
        return [self.lsock.fileno()] + [c.sock.fileno() for c in self.clients]

    def poll(self) -> list[bytes]:
        for _ in range(MAX_PEERS):
            try:
                s, _ = self.lsock.accept()
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            if len(self.clients) >= MAX_PEERS:
                s.close()
                self.stats["refused"] += 1
                continue
            self.clients.append(_Stream(s, self.stats))
            self.stats["connects"] += 1
            self._set_link()
        lines: list[bytes] = []
        for c in self.clients:
            lines.extend(c.read())
        self._prune()
        return lines

    def _prune(self) -> None:
        dead = [c for c in self.clients if not c.alive]
        for c in dead:
            c.close()
            self.clients.remove(c)
        if dead:
            self._set_link()

    def send(self, data: bytes) -> None:
        for c in self.clients:
            c.write(data)
        self._prune()

    def close(self) -> None:
        for c in self.clients:
            c.close()
        self.lsock.close()


class SerialTransport(Transport):
    """``serial:///dev/ttyX?baud=4800`` through pyserial (8N1, non-blocking).

    A device that cannot be opened at the start is a configuration error; one that goes away
    later (a read or write error: unplugged, hung up) is closed and reopened every ``retry_s``
    (``stats["reopens"]`` counts the attempts), and nothing is waited on while it is away."""

    def __init__(self, address: Address, retry_s: float = RETRY_S,
                 clock: Clock = time.monotonic):
        super().__init__(address, clock)
        self.url = f"serial://{address.path}"
        self.retry_s = retry_s
        self.ser: Any = None
        self._next_try = -float("inf")
        self.split = LineSplitter()
        err = self._open()
        if err is not None:
            raise ConfigError(f"address {self.url}: cannot open: {err}")

    def _open(self) -> str | None:
        import serial  # pyserial

        try:
            self.ser = serial.Serial(self.address.path, int(self.address.params.get("baud", 4800)),
                                     timeout=0, write_timeout=0)
        except (serial.SerialException, OSError, ValueError) as e:
            self.ser = None
            return str(e)
        self.stats["connects"] += 1
        self.split = LineSplitter()
        self.link = f"connected to {self.url}"
        return None

    def _lost(self, e: BaseException) -> None:
        try:
            self.ser.close()
        except Exception:
            pass
        self.ser = None
        self._next_try = self.clock() + self.retry_s
        self.link = f"{self.url} lost: {_reason(e)} (reopening every {self.retry_s:g} s)"

    def _reopen(self) -> None:
        now = self.clock()
        if now < self._next_try:
            return
        self.stats["reopens"] += 1
        err = self._open()
        if err is not None:
            self._next_try = now + self.retry_s
            self.link = (f"cannot reopen {self.url}: {err} (retrying every "
                         f"{self.retry_s:g} s)")

    @property
    def connected(self) -> bool:
        return self.ser is not None

    def filenos(self) -> list[int]:
        if self.ser is None:
            return []
        try:
            return [self.ser.fileno()]
        except Exception:
            return []

    def poll(self) -> list[bytes]:
        if self.ser is None:
            self._reopen()
            if self.ser is None:
                return []
        try:
            data = self.ser.read(self.ser.in_waiting or 1)
        except Exception as e:
            self.stats["rx_errors"] += 1
            self._lost(e)
            return []
        self.stats["rx_bytes"] += len(data)
        lines = self.split.feed(data)
        self.stats["dropped"] += self.split.dropped
        self.split.dropped = 0
        return lines

    def send(self, data: bytes) -> None:
        if self.ser is None:
            self.stats["tx_errors"] += 1
            return
        try:
            self.ser.write(data)
            self.stats["tx_bytes"] += len(data)
        except Exception as e:
            self.stats["tx_errors"] += 1
            self._lost(e)

    def close(self) -> None:
        if self.ser is not None:
            self.ser.close()


def open_transport(address: str | Address, clock: Clock = time.monotonic,
                   gear: Transport | None = None, silence_s: float | None = None) -> Transport:
    """Open ``address`` (a string or :class:`Address`); its timers run on ``clock``.  For
    ``signalk://``, ``gear`` is where the sentences sent go (the steering gear's link).
    ``silence_s``: a ``tcp://`` peer silent this long is dropped and reconnected (the pilot
    gives its sensor timeout; None: never)."""
    a = parse_address(address) if isinstance(address, str) else address
    if a.scheme == "signalk":
        from .signalk import SignalKTransport

        if gear is None:
            raise ConfigError(f"address signalk://{a.host}:{a.port}: rudder orders need a "
                              "separate NMEA 0183 link to the steering gear (pilot --gear)")
        return SignalKTransport(a, gear=gear, clock=clock)
    if a.scheme in ("udp", "udp-listen"):
        return UdpTransport(a, clock=clock)
    if a.scheme == "tcp":
        return TcpClient(a, clock=clock, silence_s=silence_s)
    if a.scheme == "tcp-listen":
        return TcpServer(a, clock=clock)
    return SerialTransport(a, clock=clock)


def wait(transports: Sequence[Transport], timeout: float) -> bool:
    """Block until one of ``transports`` has data or ``timeout`` (s) passes; True if data."""
    fds = [fd for t in transports for fd in t.filenos()]
    timeout = max(0.0, timeout)
    if not fds:
        if timeout:
            time.sleep(timeout)
        return False
    try:
        r, _, _ = select.select(fds, [], [], timeout)
    except (OSError, ValueError, InterruptedError):
        return False
    return bool(r)
