"""Benchmark `helm`: heading sentence received -> rudder order sent, and loop jitter at 20 Hz.

Run: ``python bench/helm.py [--seconds 15]``.  A feeder in this process plays the gyro: it
sends ``HDT + ROT + RSA`` in one UDP datagram every 50 ms (monotonic schedule) to

* the **pilot** (``coursekeeper pilot`` in its own process, 20 Hz, heading-synchronised), and
* a **plain reference**: a minimal ``select / recvfrom / sendto`` echo loop in its own process
  that answers every datagram with a fixed ROR at once,

and times, for each heading it sends, the ROR that comes back (round trip on loopback).  The
pilot's own figures come from its JSON summary: latency from reading the heading off the
socket to the ROR handed to the socket (p50/p99), and the jitter of its tick spacing around
50 ms, once heading-synchronised and once on the clock alone (``--sync clock``).
Goals (issue 6): p99 <= 2 ms, jitter <= 5 ms.
"""
from __future__ import annotations

import argparse
import json
import select
import socket
import subprocess
import sys
import time

from coursekeeper.helm import nmea
from coursekeeper.units import DEG

RATE = 20.0
WARMUP = 1.3  # s of feeding before the round trips count (the pilot keeps its own after 3 s)


def echo_server(port: int, seconds: float) -> None:
    """The plain reference: answer every datagram with a ROR, nothing else."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    reply = nmea.ror(1.0 * DEG)
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        r, _, _ = select.select([s], [], [], 0.1)
        if r:
            _, peer = s.recvfrom(65535)
            s.sendto(reply, peer)


def sleep_loop(seconds: float) -> list:
    """The plain jitter reference: ``time.sleep`` to a 20 Hz monotonic schedule, nothing else;
    returns |spacing - period| (s)."""
    period = 1.0 / RATE
    t0 = time.monotonic()
    last, out = None, []
    for k in range(1, int(seconds * RATE) + 1):
        due = t0 + k * period
        time.sleep(max(0.0, due - time.monotonic()))
        now = time.monotonic()
        if last is not None:
            out.append(abs(now - last - period))
        last = now
    return out


def helm_cpu(n: int = 5000):
    """The pilot's own work per tick without sockets or clock: feed HDT+ROT+RSA, tick."""
    from coursekeeper.cli.pilot import build_helm
    from coursekeeper.helm.loop import HelmConfig

    helm = build_helm("pid", "fuji", HelmConfig(rate_hz=RATE, monitor_source=None))
    helm.command(0.0, "set 45")
    lines = [nmea.hdt(45.01 * DEG), nmea.rot(0.001), nmea.rsa(0.0)]
    dts = []
    for k in range(n):
        t = k / RATE
        w0 = time.perf_counter()
        for ln in lines:
            helm.feed(ln, t)
        b"".join(helm.tick(t + 1e-4))
        dts.append(time.perf_counter() - w0)
    return dts[n // 10:]


def free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def pct(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, int(q / 100 * len(v)))] if v else float("nan")


def feed(sock, dest, seconds: float):
    """Send a heading every 1/RATE s; return the round-trip times (s) of the RORs."""
    period = 1.0 / RATE
    t0 = time.monotonic() + 0.2
    rtts, sent_at = [], None
    warm = t0 + WARMUP
    send_late = []  # how late the feeder itself sent (its own jitter, s)
    k = 0
    while True:
        due = t0 + k * period
        if due - t0 > seconds + WARMUP:
            break
        while True:  # wait for the due time, collecting replies meanwhile
            now = time.monotonic()
            if now >= due:
                break
            r, _, _ = select.select([sock], [], [], max(0.0, min(due - now - 0.0005, 0.01)))
            if r:
                data = sock.recv(65535)
                t_rx = time.monotonic()
                if sent_at is not None and b"ROR" in data:
                    if sent_at >= warm:
                        rtts.append(t_rx - sent_at)
                    sent_at = None  # one reply per heading
        psi = (45.0 + 0.01 * (k % 7)) * DEG
        sock.sendto(nmea.hdt(psi) + nmea.rot(0.001) + nmea.rsa(0.0), dest)
        sent_at = time.monotonic()
        if sent_at >= warm:
            send_late.append(sent_at - due)
        k += 1
    return rtts, k, send_late


def run_pilot(seconds: float, sync: str, priority: str = "normal"):
    fport, pport = free_port(), free_port()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", fport))
    p = subprocess.Popen([sys.executable, "-m", "coursekeeper", "pilot", "--connect",
                          f"udp://127.0.0.1:{fport}?bind=127.0.0.1:{pport}", "--rate", str(RATE),
                          "--set", "45", "--duration", str(seconds + 4.5), "--sync", sync,
                          "--monitor-source", "none", "--status-every", "0", "--json",
                          "--stats-after", "3.0", "--priority", priority],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        time.sleep(1.5)  # imports, bind
        rtts, n, late = feed(sock, ("127.0.0.1", pport), seconds)
        out, err = p.communicate(timeout=seconds + 30)
    finally:
        if p.poll() is None:
            p.kill()
        p.wait()
        sock.close()
    return rtts, n, json.loads(out)["loop"], late


def run_echo(seconds: float, priority: str = "normal"):
    fport, eport = free_port(), free_port()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", fport))
    p = subprocess.Popen([sys.executable, __file__, "--echo", str(eport), "--seconds",
                          str(seconds + 3.0), "--priority", priority])
    try:
        time.sleep(1.0)
        rtts, n, _ = feed(sock, ("127.0.0.1", eport), seconds)
    finally:
        p.kill()
        p.wait()
        sock.close()
    return rtts, n


def ms(x):
    return f"{x * 1e3:6.3f}"


def report(n_s, priority):
    from coursekeeper.helm.realtime import set_priority

    got = set_priority(priority)  # the feeder too
    e_rtt, e_n = run_echo(n_s, priority)
    p_rtt, p_n, loop, late = run_pilot(n_s, "heading", priority)
    _, _, loop_clock, _ = run_pilot(min(n_s, 10.0), "clock", priority)
    ref_jit = sleep_loop(min(n_s, 10.0))
    cpu = helm_cpu()
    print(f"helm: {RATE:g} Hz, {n_s:g} s per run, loopback UDP, pilot = pid on fuji, "
          f"all processes at {got}; load average {open('/proc/loadavg').read().split()[0]}")
    print("  round trip heading -> ROR seen by the feeder (ms)        p50     p99     max")
    print(f"    plain echo loop ({len(e_rtt)}/{e_n} answered)            {ms(pct(e_rtt, 50))} "
          f"{ms(pct(e_rtt, 99))} {ms(max(e_rtt))}")
    print(f"    pilot           ({len(p_rtt)}/{p_n} answered)            {ms(pct(p_rtt, 50))} "
          f"{ms(pct(p_rtt, 99))} {ms(max(p_rtt))}")
    print(f"    pilot minus echo (processing)                          "
          f"{ms(pct(p_rtt, 50) - pct(e_rtt, 50))} {ms(pct(p_rtt, 99) - pct(e_rtt, 99))}")
    print(f"  pilot, heading read -> ROR sent (its own clock):  p50 {loop['latency_p50_ms']:.3f}"
          f" ms, p99 {loop['latency_p99_ms']:.3f} ms  (goal p99 <= 2 ms)")
    print(f"  pilot CPU per tick, in process without sockets (feed 3 sentences + tick): p50 "
          f"{pct(cpu, 50) * 1e6:.0f} us, p99 {pct(cpu, 99) * 1e6:.0f} us")
    st = loop["stage_p99_ms"]
    print("  pilot stage p99 (ms): " + ", ".join(f"{k} {v:.3f}" for k, v in st.items()))
    print(f"  the feeder's own lateness (its jitter, what a synchronised loop inherits): p50 "
          f"{pct(late, 50) * 1e3:.3f}, p99 {pct(late, 99) * 1e3:.3f}, max {max(late) * 1e3:.3f} ms")
    print(f"  plain sleep loop at 20 Hz (jitter reference)           : p50 "
          f"{pct(ref_jit, 50) * 1e3:.3f}, p99 {pct(ref_jit, 99) * 1e3:.3f}, max "
          f"{max(ref_jit) * 1e3:.3f} ms")
    for name, lp in (("heading-synchronised", loop), ("clock only", loop_clock)):
        print(f"  loop jitter |spacing - 50 ms|, {name:<20}: p50 {lp['jitter_p50_ms']:.3f}, "
              f"p99 {lp['jitter_p99_ms']:.3f}, max {lp['jitter_max_ms']:.3f} ms "
              f"(goal <= 5 ms); overruns {lp['overruns']}, late ticks {lp['late_ticks']}")
        if lp["outliers"]:
            print("    outliers (t ship s, what, ms): " + ", ".join(
                f"({t:.2f} {w[:-3]} {v:.1f})" for t, w, v in lp["outliers"][:8]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=15.0)
    ap.add_argument("--priority", choices=("normal", "high", "realtime", "both"), default="both",
                    help="scheduling of all processes (both: normal, then realtime)")
    ap.add_argument("--echo", type=int, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.echo:
        from coursekeeper.helm.realtime import set_priority
        set_priority(a.priority)
        echo_server(a.echo, a.seconds)
        return
    for prio in (("normal", "realtime") if a.priority == "both" else (a.priority,)):
        report(a.seconds, prio)


if __name__ == "__main__":
    main()
