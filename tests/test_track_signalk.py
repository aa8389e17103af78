"""Track control on Signal K, without a server: ``pilot --connect signalk://... --route``'s Helm
fed the Signal K lines (coursekeeper.helm.signalk) that a server makes of a simulated ship's
NMEA 0183 sentences, in lockstep with a twin fed the sentences themselves.  The positions take
the NMEA fixes' road: the same source selection, monitor, commands and POSITION SENSOR FAIL."""
from __future__ import annotations

from pathlib import Path

import pytest

from coursekeeper.alerts import POSITION_FAIL
from coursekeeper.cli import build_parser
from coursekeeper.cli.pilot import _config, build_helm, track_spec
from coursekeeper.helm import nmea, signalk
from coursekeeper.helm.simship import SimConfig, SimShip
from coursekeeper.models import get_ship
from coursekeeper.units import DEG, wrap_pi
from test_signalk_data import delta, nmea_to_delta
from test_track_helm_plan import csv_route

RATE = 5.0
CUT = 80.0  # s: the first receiver's positions stop reaching the Signal K pilot


def to_delta(line: bytes) -> dict | None:
    """What signalk-server's NMEA 0183 input makes of a sentence: headings, rate, rudder and
    speed as in tests/test_signalk_data.py, and here the fixes and the motion over ground
    (the Signal K specification's paths; $source = provider id . talker)."""
    d = nmea_to_delta(line)
    s = nmea.parse(line)
    src = "sim." + s.talker
    if d is not None or not isinstance(s, (nmea.Position, nmea.GroundTrack)):
        return d
    ground = [("navigation.courseOverGroundTrue", s.cog), ("navigation.speedOverGround", s.sog)]
    if isinstance(s, nmea.GroundTrack):
        return delta(src, *ground)
    pos = ("navigation.position", {"latitude": s.lat_deg, "longitude": s.lon_deg})
    return delta(src, pos, *(ground if s.msg_id == "RMC" else []))


def pilot(route: Path, connect: str):
    args = build_parser().parse_args(
        ["pilot", "--connect", connect, "--rate", f"{RATE:g}", "--route", str(route),
         "--monitor-source", "none", "--heading-source", "HDT"])
    return build_helm("pid", "fuji", _config(args), None, track_spec(args))


@pytest.fixture(scope="module")
def twins(tmp_path_factory):
    route = csv_route(tmp_path_factory.mktemp("sk") / "Leg.csv", [(-100.0, 0.0), (5000.0, 0.0)])
    a = pilot(route, "udp://127.0.0.1:9")             # NMEA 0183
    b = pilot(route, "signalk://127.0.0.1:3000")      # the same data as Signal K lines
    assert b.cfg.signalk_input and not a.cfg.signalk_input
    sim = SimShip(get_ship("fuji"), SimConfig(psi0=0.0, gnss_rate=1.0, seed=3))
    reader = signalk.DeltaReader()
    rows = []
    for h in (a, b):
        h.command(0.0, "auto")
    for k in range(int(100 * RATE)):
        t = k / RATE
        sim.advance_to(t)
        for ln in sim.sentences():
            a.feed(ln, t)
            d = to_delta(ln)
            if d is None:
                continue
            if t >= CUT and d["updates"][0]["$source"] == "sim.GP":  # the receiver is cut
                continue
            for sl in reader.lines(d):
                assert b.feed(sl, t) == "ok", sl
        if k == 15:  # 3 s: the first fix is confirmed by the two after it (0, 1, 2 s)
            assert a.command(t, "track") == "ok" and b.command(t, "track") == "ok"
        out_a, out_b = a.tick(t), b.tick(t)
        for ln in out_a:
            sim.handle(ln)
        rows.append((t, a.tracking.cmd, b.tracking.cmd, a.modes.mode, b.modes.mode))
        del out_b
    return a, b, rows


def test_signal_k_positions_steer_the_route_as_nmea_fixes_do(twins):
    a, b, rows = twins
    sb = b.summary()["track"]
    # $source is the talker: the first heard is the selected source, the other the monitor
    assert sb["position_source"] == {"selected": "sim.GPGGA", "monitor": "sim.GNGGA"}
    assert sb["position_samples"]["ok"] > 60 and sb["position_samples"]["jump"] == 0
    on = [r for r in rows if 3.0 < r[0] < CUT]
    assert len(on) > 300 and all(ma == mb == "TRACK" for _, _, _, ma, mb in on)
    before = [(ca, cb) for _, ca, cb, _, _ in on]
    # the same fixes (degrees -> Signal K's radians -> degrees) and the same motion over
    # ground: the same commands, to rounding
    for ca, cb in before:
        assert cb.course == pytest.approx(ca.course, abs=1e-6)
        assert cb.xte_m == pytest.approx(ca.xte_m, abs=1e-4)
    assert sb["position_monitor_m"] is None or sb["position_monitor_m"] < 10.0


def test_a_signal_k_position_cut_is_a_position_sensor_failure(twins):
    a, b, rows = twins
    raised = [t for t, n, e in b.alarms.am.history if n == POSITION_FAIL and e == "raised"]
    # the last fix came at CUT - 1 s (1 Hz); the timeout is 3 s
    assert raised == [pytest.approx(CUT - 1.0 + 3.0, abs=1.0 / RATE + 1e-9)]
    assert b.modes.mode == "AUTO" and a.modes.mode == "TRACK"          # safe heading mode
    c_last = [cb.course for t, _, cb, _, _ in rows if t < raised[0] and cb][-1]
    assert abs(wrap_pi(b.modes.psi_set - c_last)) < 0.1 * DEG   # on the last commanded course


def test_a_signal_k_position_source_is_named_by_its_source():
    from coursekeeper.helm.settings import SourceSpec, parse_position_source
    assert parse_position_source("sim.GP") == SourceSpec("sim.GP", "GGA")
    assert parse_position_source("GPRMC") == SourceSpec("GP", "RMC")
