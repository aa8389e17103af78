"""Fuzz: tens of thousands of random, truncated and corrupted lines into the pilot's input.

No crash, every line has exactly one outcome and every rejected one is counted by reason,
and steering goes on: a rudder order on every tick, the heading never lost.  The last test
sends the same kind of garbage to the pilot's real-time loop over loopback UDP.
"""
import io
import random
import socket

import pytest

from _lockstep import Lockstep
from coursekeeper.cli.pilot import build_helm
from coursekeeper.helm import nmea
from coursekeeper.helm.loop import HelmConfig
from coursekeeper.helm.realtime import LoopConfig, RealTimeLoop
from coursekeeper.helm.transports import LineSplitter, open_transport
from coursekeeper.units import DEG

VALID = [nmea.hdt(123.4 * DEG), nmea.hdg(100 * DEG, 3 * DEG), nmea.rot(0.2 * DEG),
         nmea.rsa(-2 * DEG), nmea.vhw(7.0, 1.0), nmea.htd(10 * DEG, "H", 11 * DEG),
         nmea.alr("001", True, False, "OFF HEADING"), nmea.frame("GPGSV,3,1,11,01,02,03,04"),
         nmea.frame("GPRMC,120000.00,A,5000.000,N,00100.000,E,12.5,090.0,131226,,,A"),
         nmea.htc(40 * DEG, "R", rudder_angle=3 * DEG, status="R")]  # a status, not a command
ALPHABET = b"$*,.-0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ\r\n\x00\xff \t"


def mutate(rng: random.Random) -> bytes:
    base = rng.choice(VALID)
    k = rng.randrange(9)
    if k == 0:  # random bytes
        return bytes(rng.randrange(256) for _ in range(rng.randrange(1, 120)))
    if k == 1:  # random characters of the NMEA alphabet
        return bytes(rng.choice(ALPHABET) for _ in range(rng.randrange(1, 100)))
    if k == 2:  # truncated
        return base[:rng.randrange(len(base))]
    if k == 3:  # one byte changed
        i = rng.randrange(len(base))
        return base[:i] + bytes([rng.randrange(256)]) + base[i + 1:]
    if k == 4:  # a field replaced, checksum recomputed: reaches the field decoders
        body = base.strip()[1:-3].decode("latin-1").split(",")
        i = rng.randrange(1, len(body)) if len(body) > 1 else 0
        body[i] = rng.choice(["", "nan", "inf", "-1e999", "x", "999999", "-0", ",,,", "A",
                              str(rng.uniform(-1e6, 1e6))])
        return nmea.frame(",".join(body).encode("latin-1", "replace").decode("ascii", "replace")
                          .replace("\ufffd", "?"))
    if k == 5:  # fields dropped or duplicated, checksum right
        body = base.strip()[1:-3].decode().split(",")
        body = body[:rng.randrange(1, len(body) + 1)] * rng.randrange(1, 3)
        return nmea.frame(",".join(body))
    if k == 6:  # overlong
        return base.strip() + b"0" * rng.randrange(100, 3000)
    if k == 7:  # two sentences glued
        return base.strip() + rng.choice(VALID).strip()
    return base[:-4] + b"%02X\r\n" % rng.randrange(256)  # checksum replaced


def garbage(rng: random.Random) -> bytes:
    """A mutated line that is not a well-formed heading or operator command: a different
    heading value or a command is not malformed input, the pilot rightly acts on it."""
    while True:
        line = mutate(rng)
        try:
            s = nmea.parse(line)
        except nmea.NMEAError:
            return line
        if not isinstance(s, (nmea.Heading, nmea.AlarmAck)) and not (
                isinstance(s, nmea.HeadingControl) and s.status == "C"):
            return line


def free_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def make_helm():
    return build_helm("pid", "fuji", HelmConfig(monitor_source=None))


def test_fuzz_helm_input_counts_every_rejection_and_keeps_steering():
    rng = random.Random(12345)
    helm = make_helm()
    outcomes = {}
    n_fuzz, ticks_with_order, ticks = 0, 0, 0
    first_order = None  # the tick of the first order (a first heading may need confirming)
    t = 0.0
    helm.command(0.0, "set 123.4")
    for k in range(3000):  # 300 s of a steady gyro at 10 Hz, 10 garbage lines per tick
        t = k * 0.1
        helm.feed(nmea.hdt((123.4 + 0.01 * (k % 3)) * DEG), t)
        helm.feed(nmea.rot(0.0), t)
        for _ in range(10):
            line = garbage(rng)
            r = helm.feed(line, t)
            outcomes[r] = outcomes.get(r, 0) + 1
            n_fuzz += 1
        out = helm.tick(t + 0.001)
        ticks += 1
        if any(s[3:6] == b"ROR" for s in out):
            ticks_with_order += 1
            first_order = k if first_order is None else first_order
    assert n_fuzz == 30000
    c = helm.counts
    assert c["rx"] == 30000 + 6000
    assert c["rx"] == c["accepted"] + c["ignored"] + sum(helm.rejected.values())
    for reason, n in helm.rejected.items():
        assert outcomes.get(reason, 0) == n  # what feed() said is what was counted
    assert helm.rejected["internal"] == 0  # every failure was a named NMEA rejection
    assert sum(helm.rejected.values()) > 15000
    assert first_order is not None and first_order <= 3  # steering started at once
    assert ticks_with_order == ticks - first_order  # and never stopped
    assert not helm.alarms.hs.failed and helm.mode_text == "AUTO"
    assert helm.modes.psi_set == pytest.approx(123.4 * DEG)  # garbage commands did not move it


def test_fuzz_parser_never_raises_anything_but_nmea_error():
    rng = random.Random(7)
    for _ in range(20000):
        line = mutate(rng)
        try:
            nmea.parse(line)
        except nmea.NMEAError as e:
            assert e.reason in nmea.REASONS


def test_fuzz_stream_splitter_random_chunks():
    rng = random.Random(3)
    data = b"".join(mutate(rng) + b"\r\n" for _ in range(5000))
    sp = LineSplitter()
    n = 0
    i = 0
    while i < len(data):
        j = i + rng.randrange(1, 300)
        for ln in sp.feed(data[i:j]):
            assert len(ln) <= 1024
            n += 1
        i = j
    assert n > 4000


def test_fuzz_into_the_running_pilot_loop_over_udp():
    """A test transport plays the ship (gyro at 10 Hz) and mixes 60 garbage lines into every
    datagram; the pilot's real-time loop, on a real loopback UDP transport, counts exactly the
    rejections the parser predicts.  Both run in lockstep on one fake clock (ship time), so
    the count does not depend on how busy the machine is."""
    rng = random.Random(99)
    pp, sp = free_port(), free_port()
    ship = open_transport(f"udp-listen://127.0.0.1:{sp}?send=127.0.0.1:{pp}")
    pilot = open_transport(f"udp://127.0.0.1:{sp}?bind=127.0.0.1:{pp}")
    ls = Lockstep(links=[(ship, pilot), (pilot, ship)])
    pilot.clock = ship.clock = ls.clock
    helm = make_helm()
    T = 36.0
    loop = RealTimeLoop(helm, pilot, LoopConfig(1.0, [(0.0, "set 45")], status_every=0),
                        out=io.StringIO(), clock=ls.clock, waiter=ls.wait)
    expected = {}
    n = {"garbage": 0, "valid": 0, "orders": 0}

    def play_ship():
        k = 0
        while ls.now < T - 1.0 and n["garbage"] < 19900:
            if ls.now < 0.1 * k:  # woken by an order: count it, send on time
                ls.wait([ship], 0.1 * k - ls.now)
                n["orders"] += sum(ln[3:6] == b"ROR" for ln in ship.poll())
                continue
            lines = [nmea.hdt((45 + 0.01 * (k % 3)) * DEG)]
            n["valid"] += 1
            for _ in range(60):
                g = garbage(rng).replace(b"\n", b" ")
                if not g.strip(b" \r\t\x00"):
                    continue
                try:
                    d = nmea.parse(g)
                    r = "accepted-or-ignored"
                    if (isinstance(d, nmea.RateOfTurn) and d.valid and abs(d.r) > 10 * DEG) \
                            or (isinstance(d, nmea.RudderAngle) and d.valid
                                and abs(d.delta) > 45 * DEG):
                        r = "implausible"
                except nmea.NMEAError as e:
                    r = "ignored" if e.reason == "unsupported" else e.reason
                expected[r] = expected.get(r, 0) + 1
                lines.append(g.rstrip(b"\r\n") + b"\r\n")
                n["garbage"] += 1
            ship.send(b"".join(lines))
            k += 1
        while ls.now < T:  # the pilot goes on without a gyro: count its orders to the end
            ls.wait([ship], T - ls.now)
            n["orders"] += sum(ln[3:6] == b"ROR" for ln in ship.poll())

    try:
        ls.run({"pilot": lambda: loop.run(T), "ship": play_ship})
    finally:
        ship.close(), pilot.close()
    s = helm.summary()
    assert n["garbage"] > 10000
    c = s["counts"]
    assert c["rx"] == n["valid"] + n["garbage"]  # nothing lost on loopback
    for reason in ("overlong", "framing", "checksum", "field", "implausible"):
        assert s["rejected"][reason] == expected.get(reason, 0), reason
    assert s["rejected"]["internal"] == 0
    # steering went on: engaged on the first heading, an order on every tick since, and the
    # gyro was never declared lost while it was sending
    t_engage = next(t for t, e in s["events"] if "-> AUTO" in e)
    assert t_engage <= 0.3 + 1e-9  # (a first heading may need two more to confirm it)
    assert c["orders"] >= c["ticks"] - round(t_engage * 10) - 2
    assert n["orders"] >= c["orders"] - 2
    assert c["ticks"] >= T * 10 - 2
    t_last = 0.1 * (n["valid"] - 1)  # the last heading sent
    assert [t for t, n_, e in s["alarm_history"] if n_ == "002" and e == "raised"] == [
        pytest.approx(t_last + 2.0, abs=0.11)]  # lost only when the gyro stopped: 2 s after
