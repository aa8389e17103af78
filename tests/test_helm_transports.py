"""Transports on loopback and on a pseudo-terminal: who may send to the pilot, where its orders
go, and a serial device that goes away and comes back.  Timers run on a fake clock."""
from __future__ import annotations

import os
import socket
import time
from pathlib import Path

import pytest

from coursekeeper.errors import ConfigError
from coursekeeper.helm import nmea
from coursekeeper.helm.transports import Transport, open_transport, parse_address
from coursekeeper.units import DEG

HDT = nmea.hdt(30 * DEG)


def udp_socket() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(2.0)
    return s


def poll_until(tr: Transport, n: int, what: str = "lines") -> list[bytes]:
    """Poll until ``n`` lines came (loopback delivers at once; bounded wait)."""
    got: list[bytes] = []
    t_end = time.monotonic() + 5.0
    while len(got) < n and time.monotonic() < t_end:
        got += tr.poll()
        time.sleep(0.001)
    return got


def received(s: socket.socket) -> list[bytes]:
    s.setblocking(False)
    out = []
    while True:
        try:
            out.append(s.recv(65535))
        except BlockingIOError:
            return out


@pytest.fixture
def two_senders():
    a, b = udp_socket(), udp_socket()
    yield a, b
    a.close()
    b.close()


def test_udp_client_accepts_only_the_peer_it_connects_to(two_senders) -> None:
    peer, stranger = two_senders
    tr = open_transport(f"udp://127.0.0.1:{peer.getsockname()[1]}?bind=127.0.0.1:0")
    try:
        me = tr.local_address
        stranger.sendto(nmea.htc(200 * DEG, "R"), me)  # another machine tries to steer
        peer.sendto(HDT, me)
        got = poll_until(tr, 1)
        time.sleep(0.01)
        got += tr.poll()
        assert got == [HDT.rstrip(b"\n")]
        assert tr.stats["refused"] == 1
        tr.send(b"$AGROR,1.0,A,,,B*00\r\n")  # and the orders go to the peer only
        assert peer.recv(100).startswith(b"$AGROR")
        assert received(stranger) == []
    finally:
        tr.close()


def test_udp_client_opened_with_accept_any_takes_every_sender(two_senders) -> None:
    peer, stranger = two_senders
    tr = open_transport(f"udp://127.0.0.1:{peer.getsockname()[1]}?bind=127.0.0.1:0&accept=any")
    try:
        stranger.sendto(HDT, tr.local_address)
        peer.sendto(HDT, tr.local_address)
        assert len(poll_until(tr, 2)) == 2 and tr.stats["refused"] == 0
    finally:
        tr.close()


def test_udp_listen_answers_its_first_peer_only(two_senders) -> None:
    """Without ?send= the orders go to the first peer heard, fixed from then on: a second
    sender is heard (it is a listener) but cannot divert the orders."""
    first, other = two_senders
    tr = open_transport("udp-listen://127.0.0.1:0")
    try:
        me = tr.local_address
        tr.send(b"$AGHTD,nobody*00\r\n")  # nobody heard yet: sent nowhere
        first.sendto(HDT, me)
        assert len(poll_until(tr, 1)) == 1
        for _ in range(5):
            other.sendto(HDT, me)
        assert len(poll_until(tr, 5)) == 5
        for k in range(10):
            tr.send(b"$AGROR,%d.0,A,,,B*00\r\n" % k)
        assert len(received(first)) == 10
        assert received(other) == []
        assert tr.link.endswith(f"answering 127.0.0.1:{first.getsockname()[1]}")
    finally:
        tr.close()


def test_udp_listen_with_send_sends_there_and_accept_restricts_senders(two_senders) -> None:
    dest, other = two_senders
    dp = dest.getsockname()[1]
    tr = open_transport(f"udp-listen://127.0.0.1:0?send=127.0.0.1:{dp}&accept=127.0.0.1:{dp}")
    try:
        other.sendto(HDT, tr.local_address)
        dest.sendto(HDT, tr.local_address)
        assert len(poll_until(tr, 1)) == 1
        time.sleep(0.01)
        assert tr.poll() == [] and tr.stats["refused"] == 1
        tr.send(b"$AGROR,1.0,A,,,B*00\r\n")
        assert len(received(dest)) == 1 and received(other) == []
    finally:
        tr.close()


@pytest.mark.parametrize("text, msg", [
    ("udp://127.0.0.1:5?send=127.0.0.1:6", "?send= is for udp-listen"),
    ("udp://127.0.0.1:5?accept=", "accept= needs"),
    ("udp-listen://127.0.0.1:5?send=127.0.0.1:x", "not a number"),
    ("tcp://127.0.0.1:5?accept=any", "unknown option"),
])
def test_bad_udp_options_are_named(text: str, msg: str) -> None:
    with pytest.raises(ConfigError, match=msg.replace("?", r"\?")):
        parse_address(text)


def test_tcp_client_says_why_it_cannot_connect_and_retries_on_its_clock() -> None:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    now = [0.0]
    tr = open_transport(f"tcp://127.0.0.1:{port}", clock=lambda: now[0])
    try:
        for _ in range(3):
            tr.poll()
        assert tr.link == (f"cannot connect to tcp://127.0.0.1:{port}: connection refused "
                           "(retrying every 1 s)")
        srv = open_transport(f"tcp-listen://127.0.0.1:{port}")
        try:
            tr.poll()  # within the second: no new attempt yet
            assert not tr.connected
            now[0] = 1.0
            t_end = time.monotonic() + 5
            while not tr.connected and time.monotonic() < t_end:
                tr.poll(), srv.poll()
            assert tr.link == f"connected to tcp://127.0.0.1:{port}"
            srv.close()
            t_end = time.monotonic() + 5
            while tr.connected and time.monotonic() < t_end:
                tr.poll()
            assert "lost" in tr.link and "reconnecting every 1 s" in tr.link
        finally:
            srv.close()
    finally:
        tr.close()


# ---------------------------------------------------------------------- serial on a pty
class Pty:
    """A pseudo-terminal reached through a symlink, as a USB serial device by its udev name."""

    def __init__(self, link: Path):
        self.link = link
        self.master = self.slave = -1
        self.plug()

    def plug(self) -> None:
        self.master, self.slave = os.openpty()
        tmp = self.link.with_suffix(".new")
        os.symlink(os.ttyname(self.slave), tmp)
        os.replace(tmp, self.link)

    def unplug(self) -> None:
        os.close(self.master)
        os.close(self.slave)
        self.link.unlink()


def test_serial_device_that_goes_away_is_reopened_without_busy_looping(tmp_path: Path) -> None:
    pty = Pty(tmp_path / "ttyNMEA")
    now = [0.0]
    tr = open_transport(f"serial://{pty.link}?baud=4800", clock=lambda: now[0])
    try:
        os.write(pty.master, HDT)
        assert poll_until(tr, 1) == [HDT.rstrip(b"\n")]
        assert tr.link == f"connected to serial://{pty.link}"
        pty.unplug()  # the device goes away
        for _ in range(1000):  # a loop polling as fast as it can
            assert tr.poll() == []
        assert tr.stats["rx_errors"] == 1  # one error, then nothing is read while it is away
        assert tr.filenos() == []  # ... nor waited on: the loop sleeps to its next tick
        assert "lost" in tr.link and "reopening every 1 s" in tr.link
        now[0] = 1.0
        tr.poll()  # the path is gone: a failed attempt, the next one a second later
        assert tr.stats["reopens"] == 1 and "cannot reopen" in tr.link
        for _ in range(100):
            tr.poll()
        assert tr.stats["reopens"] == 1
        pty.plug()  # it comes back (a new pty at the same path)
        now[0] = 2.0
        tr.poll()
        assert tr.stats["reopens"] == 2 and tr.connected
        assert tr.link == f"connected to serial://{pty.link}"
        os.write(pty.master, HDT)
        assert poll_until(tr, 1) == [HDT.rstrip(b"\n")]
        tr.send(b"$AGROR,1.0,A,,,B*00\r\n")  # and orders reach the new device
        t_end = time.monotonic() + 2
        data = b""
        while b"\n" not in data and time.monotonic() < t_end:
            try:
                data += os.read(pty.master, 100)
            except BlockingIOError:
                time.sleep(0.001)
        assert data.startswith(b"$AGROR")
    finally:
        tr.close()
        pty.unplug()


def test_udp_client_binds_the_interface_that_routes_to_its_peer() -> None:
    """Not the wildcard address: for a loopback peer the loopback interface, so the port is
    not open on the ship's network; ``?bind=`` overrides it."""
    peer = udp_socket()
    port = peer.getsockname()[1]
    with open_transport(f"udp://127.0.0.1:{port}") as tr:
        assert tr.local_address[0] == "127.0.0.1" and tr.local_address[1] > 0
        tr.send(HDT)
        data, src = peer.recvfrom(4096)
        assert data.startswith(HDT) and src == tr.local_address
        peer.sendto(HDT, src)
        assert poll_until(tr, 1) == [HDT.rstrip(b"\n")]
    mine = udp_socket()
    free = mine.getsockname()
    mine.close()
    with open_transport(f"udp://127.0.0.1:{port}?bind=127.0.0.1:{free[1]}") as tr:
        assert tr.local_address == free
    if socket.has_ipv6:
        try:
            six = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
            six.bind(("::1", 0))
        except OSError:
            six = None
        if six is not None:
            with six, open_transport(f"udp://[::1]:{six.getsockname()[1]}") as tr:
                assert tr.local_address[0] == "::1"
    peer.close()


def test_a_silent_tcp_peer_is_dropped_and_reconnected_on_the_clock() -> None:
    """A peer that stops sending without closing (a hung server) holds the link "connected"
    for ever unless the client drops it: after ``silence_s`` without a byte it is closed and
    connected again ``retry_s`` later.  Data keep it open however long it lasts."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    srv.settimeout(5.0)
    now = [0.0]
    tr = open_transport(f"tcp://127.0.0.1:{srv.getsockname()[1]}", clock=lambda: now[0],
                        silence_s=2.0)
    peers = []
    try:
        c, _ = srv.accept()
        peers.append(c)
        t_end = time.monotonic() + 5.0
        while not tr.connected and time.monotonic() < t_end:
            tr.poll()
        assert tr.connected and tr.stats["connects"] == 1
        for _ in range(10):  # a line a second for 10 s: never dropped
            c.sendall(HDT)
            assert poll_until(tr, 1) == [HDT.rstrip(b"\n")]
            now[0] += 1.0
        assert tr.connected and tr.stats["silent"] == 0
        now[0] += 0.9  # the last line came 1 s ago: silent 1.9 s (< 2), still connected
        tr.poll()
        assert tr.connected
        now[0] += 0.2  # 2.1 s: dropped
        tr.poll()
        assert not tr.connected and tr.stats["silent"] == 1
        assert "silent for 2 s: dropped" in tr.link
        now[0] += 0.5  # before the retry: not yet
        tr.poll()
        assert not tr.connected and tr.stats["connects"] == 1
        now[0] += 0.6  # retry_s (1 s) after the drop: connected again
        t_end = time.monotonic() + 5.0
        while not tr.connected and time.monotonic() < t_end:
            tr.poll()
        c2, _ = srv.accept()
        peers.append(c2)
        assert tr.connected and tr.stats["connects"] == 2
        c2.sendall(HDT)
        assert poll_until(tr, 1) == [HDT.rstrip(b"\n")]
    finally:
        tr.close()
        for p in peers:
            p.close()
        srv.close()
