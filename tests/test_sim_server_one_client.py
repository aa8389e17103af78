"""The one-client rule of a udp sim-server (issue 22): a second client's datagrams are not
obeyed, it is told so in an NMEA TXT sentence, and the server says so on stderr."""
from __future__ import annotations

import socket
import time

from coursekeeper.cli.sim_server import one_client
from coursekeeper.helm.nmea import checksum
from coursekeeper.helm.transports import open_transport, parse_address


def _poll_until(tr, n, timeout=2.0):
    out, t0 = [], time.monotonic()
    while len(out) < n and time.monotonic() - t0 < timeout:
        out += tr.poll()
        time.sleep(0.01)
    return out


def test_second_udp_client_is_refused_and_told(capsys) -> None:
    tr = open_transport(parse_address("udp-listen://127.0.0.1:0"))
    one_client(tr)
    port = tr.local_address[1]
    a, b = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
    try:
        a.sendto(b"$APROR,5.0,,A,,*00\r\n", ("127.0.0.1", port))
        assert _poll_until(tr, 1) == [b"$APROR,5.0,,A,,*00\r"]
        b.sendto(b"$APROR,-30.0,,A,,*00\r\n", ("127.0.0.1", port))
        b.sendto(b"$APROR,-31.0,,A,,*00\r\n", ("127.0.0.1", port))
        assert _poll_until(tr, 1, timeout=0.3) == []        # never obeyed
        b.settimeout(2.0)
        line = b.recv(200).decode()
        body = line[1:line.index("*")]
        assert body.startswith("SMTXT,01,01,01,SIM-SERVER BUSY: IT SERVES ONE CLIENT")
        assert line[line.index("*") + 1:].strip() == checksum(body)
        b.settimeout(0.2)
        try:                                          # told once, not for every datagram
            b.recv(200)
            raise AssertionError("told twice within TELL_EVERY_S")
        except TimeoutError:
            pass
        assert tr.stats["refused"] == 2
        err = capsys.readouterr().err
        assert err.count("refused a second client") == 1
        a.sendto(b"$APROR,6.0,,A,,*00\r\n", ("127.0.0.1", port))   # the first is still served
        assert _poll_until(tr, 1) == [b"$APROR,6.0,,A,,*00\r"]
    finally:
        a.close()
        b.close()
        tr.close()
