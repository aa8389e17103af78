"""A chart plotter's sharp switch at a waypoint (no arc) with ``pilot --track-source apb``:
the Mariner turns onto the new leg on its own radius (the track guidance's turn, its
wheel-over and rate of turn) instead of a step of the track course.  Software in the loop
(SimShip and the pilot's Helm on one ship-time axis), the plotter emulated from the ship's
true position with plain geometry: it switches on entering its arrival circle (OpenCPN's
arrival radius), or, late, at the waypoint's perpendicular; with ``route`` it also sends its
route (RTE and the waypoints' WPL), as plotters do when a route is activated."""
from __future__ import annotations

import math

import numpy as np
import pytest

from coursekeeper import alerts
from coursekeeper.cli import build_parser
from coursekeeper.cli.pilot import _config, build_helm, track_spec
from coursekeeper.helm import alarms as al
from coursekeeper.helm import nmea
from coursekeeper.helm.simship import START, SimConfig, SimShip
from coursekeeper.models import get_ship
from coursekeeper.track.geo import LocalFrame
from coursekeeper.units import DEG
from test_track_helm_apb import Plotter

RATE = 5.0
NM = 1852.0


def _dm(x: float, pos: str, neg: str, width: int) -> str:
    """Degrees and minutes of NMEA 0183 (ddmm.mmmm / dddmm.mmmm) and the hemisphere."""
    d = abs(x)
    deg = int(d)
    return f"{deg:0{width}d}{(d - deg) * 60.0:07.4f},{pos if x >= 0 else neg}"


def route_sentences(wps: np.ndarray) -> list[bytes]:
    """The plotter's route: RTE (complete, one sentence) and a WPL per waypoint, the
    positions through the sim-ship's own frame (its start)."""
    f = LocalFrame(*START)
    out = [nmea.frame("ECRTE,1,1,c,R1," + ",".join(f"WP{i + 1}" for i in range(len(wps))))]
    for i, (n, e) in enumerate(wps):
        lat, lon = f.to_geodetic(n, e)
        out.append(nmea.frame(f"ECWPL,{_dm(float(lat), 'N', 'S', 2)},"
                              f"{_dm(float(lon), 'E', 'W', 3)},WP{i + 1}"))
    return out


def run(change_deg: float, arrival: float, duration: float = 480.0,
        route: bool = False) -> dict:
    c = change_deg * DEG
    wps = np.array([[-100.0, 0.0], [1500.0, 0.0],
                    [1500.0 + 6000 * math.cos(c), 6000 * math.sin(c)]])
    args = build_parser().parse_args(["pilot", "--connect", "udp://127.0.0.1:9", "--rate",
                                      f"{RATE:g}", "--track-source", "apb"])
    helm = build_helm("pid", "mariner", _config(args), None, track_spec(args))
    sim = SimShip(get_ship("mariner"), SimConfig(psi0=0.0, dt=0.05, seed=2))
    plotter = Plotter(wps, arrival)
    rows = []
    helm.command(0.0, "auto")
    for k in range(int(duration * RATE)):
        t = k / RATE
        sim.advance_to(t)
        lines = sim.sentences()
        if k % int(RATE) == 0:
            lines += plotter.sentences(sim.north, sim.east)
            if route and k % int(10 * RATE) == 0:
                lines += route_sentences(wps)
        for ln in lines:
            helm.feed(ln, t)
        if k == int(3 * RATE):
            assert helm.command(t, "track") == "ok"
        if helm.tracking.alarms.wheel_over_pending and t > helm.alarms.am.alerts[
                al.WHEEL_OVER].t_raised + 5.0:
            helm.command(t, "confirm")
        for ln in helm.tick(t):
            sim.handle(ln)
        a, b = wps[1], wps[2]
        u = (b - a) / np.hypot(*(b - a))
        rows.append((t, plotter.leg, float((np.array([sim.north, sim.east]) - a)
                                           @ np.array([-u[1], u[0]])), sim.delta))
    h = np.array(rows)
    after = h[h[:, 1] == 1]
    reached = np.flatnonzero(after[:, 2] <= 0.0)   # the ship on (or past) the new leg
    return {"helm": helm, "after": after, "first": int(reached[0]) if len(reached) else None,
            "h": h}


def raised(helm, number: str) -> list[float]:
    return [t for t, n, e in helm.summary()["alarm_history"] if n == number and e == "raised"]


@pytest.mark.slow
@pytest.mark.parametrize("change, arrival_nm", [(60.0, 0.25), (90.0, 0.4)])
def test_a_plotters_switch_becomes_a_turn_within_half_a_ship_length(change, arrival_nm):
    r = run(change, arrival_nm * NM)
    L = get_ship("mariner").L_m
    after, k = r["after"], r["first"]
    assert k is not None
    overshoot = float(np.max(np.abs(after[k:, 2])))
    assert overshoot < 0.5 * L, overshoot       # before: 354-358 m (60), 977 m (90)
    # no swing: the turn at the rudder of the ship's turn.  The rudder may touch its limit
    # (35 deg) for a moment (gyro noise on a hard-over turn: seed 2 of today's noise streams
    # touches it once), never on both sides and never for long (before: +-35 deg for > 500 s)
    at_limit = np.abs(after[:, 3]) >= 35 * DEG - 1e-6
    assert at_limit.sum() / RATE <= 2.0, at_limit.sum() / RATE
    sides = set(np.sign(after[at_limit, 3]))
    assert len(sides) <= 1, sides
    assert r["helm"].tracking.source.late is False
    wo = [t for t, n, e in r["helm"].summary()["alarm_history"]
          if n == al.WHEEL_OVER and e == "raised"]
    assert len(wo) == 1   # the switch is still a wheel-over for the operator to confirm
    assert raised(r["helm"], alerts.LATE_SWITCH) == []   # in time: no warning


@pytest.mark.slow
@pytest.mark.parametrize("change", [60.0, 90.0])
def test_with_the_plotters_route_a_switch_at_the_waypoint_is_followed(change):
    """The plotter switches at the waypoint itself (no arrival circle), but it sent its route
    (RTE, WPL): the pilot knows the next leg, plans the turn on its own radius with its
    wheel-over point before the waypoint, and the Mariner stays within 0.5 L of the new leg
    (measured 6.5 m past it after 60 deg, 15.9 m after 90 deg; without the route 401 / 735
    m, bounded below by R (1 - cos) = 318 / 636 m)."""
    r = run(change, 0.0, 480.0 if change == 60.0 else 560.0, route=True)
    helm, after, k = r["helm"], r["after"], r["first"]
    src = helm.tracking.source
    assert k is not None and src.late is False
    assert float(np.max(np.abs(after[k:, 2]))) < 0.5 * get_ship("mariner").L_m
    assert raised(helm, alerts.LATE_SWITCH) == []
    # the wheel-over came from the planned turn, once, before the plotter's switch, and the
    # early indication at least 60 s (here 70 s at the speed over ground) before it
    wo, early = raised(helm, al.WHEEL_OVER), raised(helm, al.EARLY_COURSE_CHANGE)
    t_switch = float(after[0, 0])
    assert len(wo) == 1 and wo[0] < t_switch - 30.0
    assert len(early) == 1 and 60.0 <= wo[0] - early[0] <= 75.0


@pytest.mark.slow
def test_a_switch_too_late_for_the_turn_is_turned_without_a_swing_and_told():
    """The plotter switches at the waypoint itself: no turn fits any more, the pilot begins
    the turn on its own radius at once (the excursion is then the turn's own, at least
    R (1 - cos 60 deg) = 318 m for the Mariner's 636 m) and says so; the rudder is not swung
    from limit to limit (before: +-35 deg for over 500 s)."""
    r = run(60.0, 0.0, 600.0)
    after, helm = r["after"], r["helm"]
    assert helm.tracking.source.late is True
    assert any("late switch" in e for _, e in helm.summary()["events"])
    # the operator is warned at the switch, with the offset predicted from the planned turn
    # (its followed path's largest distance from the new leg): 401 m predicted, 401 m
    # measured; the warning ends once the ship is back on the plotter's leg
    t_switch = float(after[0, 0])
    assert raised(helm, alerts.LATE_SWITCH) == [pytest.approx(t_switch, abs=0.21)]
    hist = [e for t, n, e in helm.summary()["alarm_history"] if n == alerts.LATE_SWITCH]
    assert "cleared" in hist
    predicted = helm.tracking.alarms.late_predicted
    measured = float(np.max(np.abs(after[:, 2])))
    assert predicted >= 636.0 * (1 - math.cos(60 * DEG))     # the physical floor
    assert abs(predicted - measured) < 0.1 * measured, (predicted, measured)
    d = after[:, 3]
    at_limit = np.sum(np.abs(d) > 34 * DEG) / RATE
    assert at_limit <= 5.0, at_limit                        # measured 2.2 s
    big = np.sign(d[np.abs(d) > 20 * DEG])
    assert np.sum(np.diff(big) != 0) <= 1                   # in, then one check: no swing
    assert np.max(np.abs(after[:, 2])) < 450.0              # measured 401 m
    assert abs(after[-1, 2]) < 0.5 * get_ship("mariner").L_m   # back on the plotter's leg


def test_the_plotters_position_is_dead_reckoned_from_its_rmb():
    """Between the plotter's sentences (1 Hz) the ship's place on the plotter's leg moves on
    with the motion over ground: from the RMB's range and the cross-track error at its time,
    plus speed x elapsed along the course over ground."""
    from coursekeeper.helm.tracking import PlotterSource

    class Ground:
        def ground_value(self, t):
            return (5.0, 0.0)        # 5 m/s north

    src = PlotterSource(get_ship("mariner"))
    src.chi = 0.0                    # the leg north, its destination at the origin
    src.rmb = (1000.0, 0.0, 10.0)    # 1 km to go at t = 10 s
    p0 = src._where(10.0, 30.0, Ground())
    p1 = src._where(12.0, 30.0, Ground())
    assert p0 == pytest.approx([-math.sqrt(1000.0 ** 2 - 30.0 ** 2), 30.0])
    assert p1 - p0 == pytest.approx([10.0, 0.0])
