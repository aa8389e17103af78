"""``pilot --track-source apb``: the pilot follows a chart plotter's APB/XTE/RMB, in software in
the loop (SimShip and the pilot's Helm on one ship-time axis, no sockets), with a plotter
emulated here from the ship's true position: independent plain geometry."""
from __future__ import annotations

import math

import numpy as np
import pytest

from coursekeeper.cli import build_parser
from coursekeeper.cli.pilot import _config, build_helm, track_spec
from coursekeeper.helm import alarms as al
from coursekeeper.helm import nmea
from coursekeeper.helm.simship import SimConfig, SimShip
from coursekeeper.models import get_ship
from coursekeeper.models.base import Env
from coursekeeper.units import DEG, KNOT

RATE = 5.0
WPS = np.array([[-100.0, 0.0], [1600.0, 0.0], [1600.0 + 1500 * math.cos(40 * DEG),
                                               1500 * math.sin(40 * DEG)]])


class Plotter:
    """A chart plotter on a route: the active leg, its cross-track error (+ starboard), the
    bearings, the destination's range; the next leg once the perpendicular at the destination
    is passed (what most plotters do), or once inside ``arrival`` metres of it (an arrival
    circle, as OpenCPN's)."""

    def __init__(self, wps: np.ndarray, arrival: float = 0.0):
        self.wps, self.leg, self.arrival = wps, 0, arrival

    def sentences(self, n: float, e: float) -> list[bytes]:
        a, b = self.wps[self.leg], self.wps[self.leg + 1]
        d = b - a
        u = d / np.hypot(*d)
        p = np.array([n, e])
        if self.leg + 2 < len(self.wps) and ((p - a) @ u > np.hypot(*d)
                                             or np.hypot(*(b - p)) < self.arrival):
            self.leg += 1
            return self.sentences(n, e)
        xte = float((p - a) @ np.array([-u[1], u[0]]))
        chi = math.atan2(d[1], d[0])
        to = b - p
        brg, rng = math.atan2(to[1], to[0]), float(np.hypot(*to))
        dest = f"WP{self.leg + 2}"
        rmb = nmea.frame(f"ECRMB,A,{abs(xte) / 1852:.4f},{'L' if xte > 0 else 'R'},WP"
                         f"{self.leg + 1},{dest},5000.000,N,00100.000,W,{rng / 1852:.3f},"
                         f"{math.degrees(brg) % 360:.1f},15.0,V,A")
        return [nmea.apb(xte, chi, dest, brg, brg), nmea.xte(xte, "EC"), rmb]


def run(duration: float, current_kn: float = 1.0, cut: float | None = None,
        extra: list[str] = ()):
    args = build_parser().parse_args(["pilot", "--connect", "udp://127.0.0.1:9", "--rate",
                                      f"{RATE:g}", "--track-source", "apb", *extra])
    helm = build_helm("pid", "fuji", _config(args), None, track_spec(args))
    vc = current_kn * KNOT
    sim = SimShip(get_ship("fuji"), SimConfig(psi0=0.0, dt=0.05, env=Env(cx=0.0, cy=vc), seed=2))
    plotter = Plotter(WPS)
    log, replies = [], []
    helm.command(0.0, "auto")
    for k in range(int(duration * RATE)):
        t = k / RATE
        sim.advance_to(t)
        lines = sim.sentences()
        if k % int(RATE) == 0 and (cut is None or t < cut):
            lines += plotter.sentences(sim.north, sim.east)
        for ln in lines:
            helm.feed(ln, t)
        if abs(t - 2.0) < 1e-9:
            replies.append(helm.command(t, "track"))
        if helm.tracking.alarms.wheel_over_pending and t > helm.alarms.am.alerts[
                al.WHEEL_OVER].t_raised + 5.0:
            replies.append(helm.command(t, "confirm"))
        for ln in helm.tick(t):
            sim.handle(ln)
        a, b = plotter.wps[plotter.leg], plotter.wps[plotter.leg + 1]
        u = (b - a) / np.hypot(*(b - a))
        xte = (np.array([sim.north, sim.east]) - a) @ np.array([-u[1], u[0]])
        log.append((t, plotter.leg, xte, sim.psi, helm.modes.mode))
    return helm, log, replies


@pytest.fixture(scope="module")
def followed():
    return run(520.0, cut=480.0)


def test_follows_the_plotters_legs_in_a_current(followed):
    helm, log, replies = followed
    assert replies[0] == "ok" and helm.summary()["track"]["engagements"] == 1
    leg0 = [abs(x) for t, leg, x, psi, m in log if leg == 0 and m == "TRACK"]
    leg1 = [abs(x) for t, leg, x, psi, m in log if leg == 1 and m == "TRACK"]
    assert max(leg0) < 50.0 and max(leg1[len(leg1) // 2:]) < 50.0
    # ILOS on the plotter's XTE takes the current's offset out: over the last 60 s of leg 0
    # the error is under half of plain LOS's steady offset Delta tan(crab) (16.7 m here:
    # Delta = 2 L = 250 m, crab = asin(Vc / U) for 1 kn across at 15 kn), and shrinking
    t_switch = next(t for t, leg, *_ in log if leg == 1)
    tail = [abs(x) for t, leg, x, psi, m in log if t_switch - 60 <= t < t_switch]
    U, vc = get_ship("fuji").U0, 1.0 * KNOT
    los_offset = 250.0 * math.tan(math.asin(vc / U))
    assert max(tail) < 0.5 * los_offset and tail[-1] < tail[0], (max(tail), los_offset)


def test_the_plotters_waypoint_switch_is_a_wheel_over_to_confirm(followed):
    helm, log, replies = followed
    s = helm.summary()
    t_switch = next(t for t, leg, *_ in log if leg == 1)
    wo = [t for t, n, e in s["alarm_history"] if n == al.WHEEL_OVER and e == "raised"]
    assert wo == [pytest.approx(t_switch, abs=1.01)]
    assert "ok" in replies[1:] and s["track"]["leg"] == 1
    # confirmed after 5 s: no back-up alarm (until the plotter's data are cut at 480 s)
    assert not [a for a in s["alarm_history"] if a[1] == al.BACKUP and a[0] < 480.0]


def test_plotter_data_lost_goes_to_safe_heading_with_an_alarm(followed):
    helm, log, replies = followed
    s = helm.summary()
    fail = [t for t, n, e in s["alarm_history"] if n == al.POSITION_FAIL and e == "raised"]
    last_data = max(t for t in np.arange(0, 480.0, 1.0))
    assert len(fail) == 1 and 5.0 < fail[0] - last_data <= 5.0 + 1.0 / RATE + 1e-9
    modes = {m for t, leg, x, psi, m in log if t > fail[0]}
    assert modes == {"AUTO"}
    hold = s["psi_set_deg"] * DEG
    late = [abs((psi - hold + math.pi) % (2 * math.pi) - math.pi) for t, _, _, psi, m in log
            if t > fail[0] + 20]
    assert max(late) < 1.0 * DEG
    assert any("NO TRACK DATA" in str(a) for a in s["alarms"])


def test_engage_refused_far_from_the_track_and_pending_without_data():
    args = build_parser().parse_args(["pilot", "--connect", "udp://127.0.0.1:9", "--rate",
                                      "5", "--track-source", "apb"])
    h = build_helm("pid", "fuji", _config(args), None, track_spec(args))
    sim = SimShip(get_ship("fuji"), SimConfig(psi0=0.0))
    for k in range(20):
        t = k / 5
        for ln in sim.sentences():
            h.feed(ln, t)
        h.tick(t)
    assert h.command(4.0, "track").startswith("pending: track control refused: no valid APB")
    far = nmea.apb(900.0, 0.0, "WP2", 0.0, 0.0)  # 900 m to starboard of the plotter's leg
    h.feed(far, 4.1)
    r = h.command(4.2, "track")
    assert r.startswith("refused:") and "900 m starboard" in r and h.modes.mode == "STANDBY"
    assert h.operator.track_pending is None  # refused for good, not retried


def test_fuzzed_position_and_track_sentences_never_stop_track_control(monkeypatch):
    """10 000 mutated GGA/RMC/VTG/APB/XTE/RMB/HTD lines (tests/test_helm_fuzz.py's
    mutations) into a pilot in TRACK mode on a plotter's good APB: every line ends in one
    count, nothing raises, an order goes out on every tick."""
    import random

    import test_helm_fuzz as fz

    good = [nmea.gga(50.0, -1.0, 100.0), nmea.rmc(50.0, -1.0, 7.7, 0.0, 100.0),
            nmea.vtg(7.7, 0.0), nmea.apb(12.0, 0.0, "WP2", 0.1, 0.1), nmea.xte(-40.0),
            nmea.frame("ECRMB,A,0.000,L,001,002,3609.727,N,00522.316,W,0.821,291.359,0.2,V"),
            nmea.gga(89.9, 10.0, 101.0), nmea.htd(1.0, "T", 1.0, off_track_limit_m=100.0,
                                                  track=1.0, off_track=False)]
    rng = random.Random(7)
    args = build_parser().parse_args(["pilot", "--connect", "udp://127.0.0.1:9", "--rate",
                                      "5", "--track-source", "apb"])
    helm = build_helm("pid", "fuji", _config(args), None, track_spec(args))
    sim = SimShip(get_ship("fuji"), SimConfig(psi0=0.0))
    helm.command(0.0, "auto")
    with_order = []
    monkeypatch.setattr(fz, "VALID", good)  # the fuzz test's mutations of these lines
    for k in range(1000):
        t = k / 5
        sim.advance_to(t)
        for ln in sim.sentences():
            helm.feed(ln, t)
        helm.feed(nmea.apb(3.0, 0.0, "WP2", 0.0, 0.0), t)
        if k == 5:
            assert helm.command(t, "track") == "ok" and helm.modes.mode == "TRACK"
        for _ in range(10):
            helm.feed(fz.mutate(rng), t)
        out = helm.tick(t)
        with_order.append(any(s[3:6] == b"ROR" for s in out))
        for s in out:
            sim.handle(s)
    c = helm.counts
    assert c["rx"] == c["accepted"] + c["ignored"] + sum(helm.rejected.values())
    assert helm.rejected["internal"] == 0 and helm.rejected["field"] > 500
    first = with_order.index(True)  # the first heading is confirmed by three samples
    assert first <= 3 and all(with_order[first:])
    assert helm.modes.mode == "TRACK"  # the good plotter data kept it in track control
