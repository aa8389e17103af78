"""Benchmark the pilot's Signal K control port under a local denial of service: an
authenticated ``GET /state`` while 100 idle clients (connected, sending nothing) and 10 slow
ones (sending their request a byte every 100 ms) hold connections to it.

Run: ``python bench/skcontrol.py [--idle 100] [--slow 10] [--reads 30] [--cap 20]``

* **The port** (:class:`coursekeeper.helm.skcontrol.ControlServer`, aiohttp on an event loop
  with a head timeout, a connection limit that drops the oldest idle client, one request per
  connection): wall milliseconds of each read (connect, request, whole reply), median and
  largest of ``--reads``, and the server thread's share of CPU seconds.
* **Reference**: the same workload on the channel as it was before, the standard library's
  single-threaded ``http.server`` with a 2 s socket timeout, which serves one connection at a
  time: each idle client holds it for its timeout.  Its reads are given up after ``--cap``
  wall seconds (then reported as "> cap").

Latency is wall time by nature; both servers run in this process on loopback in the same run,
the machine's other load included.
"""
from __future__ import annotations

import argparse
import http.client
import http.server
import json
import socket
import statistics
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
from coursekeeper.cli.pilot import build_helm  # noqa: E402
from coursekeeper.helm import skcontrol  # noqa: E402
from coursekeeper.helm.loop import HelmConfig  # noqa: E402

TOKEN = "bench-token-0123456789abcdef"


class OldHandler(http.server.BaseHTTPRequestHandler):
    """The reference: the control channel's GET /state as it was on http.server."""

    timeout = 2.0
    state = b"{}"

    def log_message(self, format, *args):  # noqa: A002
        pass

    def do_GET(self):  # noqa: N802
        if self.headers.get("Authorization", "") != f"Bearer {TOKEN}":
            self.send_response(401)
            self.end_headers()
            return
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(self.state)))
        self.end_headers()
        self.wfile.write(self.state)


class Attack:
    """``idle`` connections that send nothing, ``slow`` ones trickling a request head; the
    dropped ones are opened again (as an attacker would), so the load lasts."""

    def __init__(self, port: int, idle: int, slow: int):
        self.port, self.stop = port, False
        self.idle = [self._open() for _ in range(idle)]
        self.slow = [self._open(b"GET /state HTTP/1.1\r\nX-Slow: ") for _ in range(slow)]
        self.th = threading.Thread(target=self._run, daemon=True)
        self.th.start()

    def _open(self, first: bytes = b"") -> socket.socket | None:
        try:
            s = socket.create_connection(("127.0.0.1", self.port), timeout=1.0)
            if first:
                s.sendall(first)
            return s
        except OSError:
            return None

    @staticmethod
    def _closed(s: socket.socket | None) -> bool:
        if s is None:
            return True
        try:
            s.setblocking(False)
            return s.recv(1) == b""
        except BlockingIOError:
            return False
        except OSError:
            return True
        finally:
            s.setblocking(True)

    def _run(self) -> None:
        while not self.stop:
            for i, s in enumerate(self.idle):
                if self._closed(s):
                    if s is not None:
                        s.close()
                    self.idle[i] = self._open()
            for i, s in enumerate(self.slow):
                try:
                    if s is None:
                        raise OSError
                    s.sendall(b"a")
                except OSError:
                    self.slow[i] = self._open(b"GET /state HTTP/1.1\r\nX-Slow: ")
            time.sleep(0.1)

    def close(self) -> None:
        self.stop = True
        self.th.join(2.0)
        for s in self.idle + self.slow:
            if s is not None:
                s.close()


def read(port: int, cap: float) -> float | None:
    """Wall seconds of one authenticated GET /state (None: no answer within ``cap``)."""
    t0 = time.perf_counter()
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=cap)
    try:
        c.request("GET", "/state", headers={"Authorization": f"Bearer {TOKEN}"})
        r = c.getresponse()
        body = r.read()
        if r.status != 200 or not body:
            return None
    except OSError:
        return None
    finally:
        c.close()
    return time.perf_counter() - t0


def measure(port: int, a: argparse.Namespace, reads: int) -> dict:
    att = Attack(port, a.idle, a.slow)
    try:
        time.sleep(0.5)  # the attack in place
        out = []
        for _ in range(reads):
            out.append(read(port, a.cap))
            time.sleep(0.2)  # the reads spread over several head timeouts
    finally:
        att.close()
    got = [x for x in out if x is not None]
    return {"reads": len(out), "answered": len(got),
            "median_ms": statistics.median(got) * 1e3 if got else None,
            "max_ms": max(got) * 1e3 if got else None}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--idle", type=int, default=100)
    ap.add_argument("--slow", type=int, default=10)
    ap.add_argument("--reads", type=int, default=30)
    ap.add_argument("--cap", type=float, default=20.0)
    a = ap.parse_args()
    helm = build_helm("pid", "fuji", HelmConfig())
    ctl = skcontrol.ControlServer(0, TOKEN)
    ctl.publish(helm)
    c0 = time.process_time()
    new = measure(ctl.port, a, a.reads)
    new["cpu_s"] = time.process_time() - c0
    new["counts"] = {k: v for k, v in ctl.counts.items() if v}
    ctl.close()
    OldHandler.state = json.dumps(skcontrol.status(helm)).encode()
    old_srv = http.server.HTTPServer(("127.0.0.1", 0), OldHandler)
    th = threading.Thread(target=old_srv.serve_forever, daemon=True)
    th.start()
    c0 = time.process_time()
    old = measure(old_srv.server_address[1], a, 3)
    old["cpu_s"] = time.process_time() - c0
    old_srv.shutdown()
    old_srv.server_close()

    def ms(x: float | None) -> str:
        return f"> {a.cap * 1e3:.0f}" if x is None else f"{x:.2f}"

    print(f"control port, {a.idle} idle + {a.slow} slow clients, authenticated GET /state:")
    print(f"  aiohttp (the pilot):  {new['answered']}/{new['reads']} answered, median "
          f"{ms(new['median_ms'])} ms, max {ms(new['max_ms'])} ms (process CPU "
          f"{new['cpu_s']:.2f} s, attackers included); "
          f"{new['counts']}")
    print(f"  http.server (before): {old['answered']}/{old['reads']} answered within "
          f"{a.cap:g} s, median {ms(old['median_ms'])} ms, max {ms(old['max_ms'])} ms")
    if new["max_ms"] is not None and new["answered"] == new["reads"]:
        print(f"  goal < 50 ms: {'met' if new['max_ms'] < 50 else 'NOT met'} "
              f"(largest {new['max_ms']:.2f} ms)")


if __name__ == "__main__":
    main()
