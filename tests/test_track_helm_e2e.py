"""Track control end to end over loopback UDP, judged in ship time on one lockstep fake clock
(tests/_lockstep.py): the simulated ship as ``sim-server`` builds it (FUJI, a current, two GNSS
receivers), the pilot as ``pilot --route`` builds it, and an operator who confirms
wheel-overs (or, once, does not).

Run A: a three-leg route (60 and 90 deg turns) in a 1 kn current across the first leg: the
ship stays within the legs' cross-track limit; the early course-change indication comes at
least 60 s before each wheel-over line; a wheel-over left unconfirmed raises the back-up
alarm after 30 s; the end-of-track warning comes; the second receiver biased by 60 m raises
the position monitor; the first receiver cut raises the position-sensor failure and the pilot
keeps the present course in safe heading mode.  Run B: a current too strong to hold the
track raises the cross-track, course-difference and low-speed alarms, once each.
"""
from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from _lockstep import route_csv, udp_pair
from coursekeeper.cli import build_parser
from coursekeeper.cli.pilot import (
    _config,
    _meta,
    build_helm,
    config_from_meta,
    schedule,
    track_spec,
)
from coursekeeper.cli.sim_server import build_ship
from coursekeeper.helm import alarms as al
from coursekeeper.helm import nmea
from coursekeeper.helm.realtime import LoopConfig, RealTimeLoop
from coursekeeper.helm.record import Recorder, load, replay
from coursekeeper.helm.simship import ServeConfig, serve
from coursekeeper.units import DEG, KNOT

RATE = 5.0  # Hz, sensors and pilot
XTD = 50.0  # m, the cross-track limit of every leg of route A


def write_route(path: Path, ne: list[tuple[float, float]], radius: float, xtd: float) -> Path:
    """A CSV route about the sim's start (the same frame conversion as the pilot's)."""
    return route_csv(path, ne, radius, xtd)


def leg_points(start: tuple[float, float], legs: list[tuple[float, float]]) -> list:
    pts = [start]
    for length, chi in legs:
        n, e = pts[-1]
        pts.append((n + length * math.cos(chi * DEG), e + length * math.sin(chi * DEG)))
    return pts


def run(tmp: Path, route: Path, duration: float, sim_flags: list[str],
        pilot_flags: list[str] = (), confirm_after: dict[int, float] | None = None) -> dict:
    """The ship and the pilot (``auto`` at 0, ``track`` at 2 s) in lockstep for ``duration``;
    the operator confirms the k-th wheel-over ``confirm_after[k]`` s after it is raised."""
    ship_tr, pilot_tr, ls = udp_pair()
    p = build_parser()
    sargs = p.parse_args(["sim-server", "--ship", "fuji", "--listen", "udp://127.0.0.1:1",
                          "--rate", f"{RATE:g}", "--seed", "3", *sim_flags])
    _, sim = build_ship(sargs)
    pargs = p.parse_args(["pilot", "--connect", "udp://127.0.0.1:9", "--rate", f"{RATE:g}",
                          "--status-every", "0", "--route", str(route),
                          "--at", "2:track", *pilot_flags])
    pargs.autopilot, pargs.ship_model = "pid", "fuji"
    helm = build_helm("pid", "fuji", _config(pargs), None, track_spec(pargs))
    rec = Recorder(str(tmp / "track.jsonl"), _meta(pargs, _config(pargs)))
    loop = RealTimeLoop(helm, pilot_tr, LoopConfig(1.0, schedule(pargs), status_every=0),
                        rec, out=io.StringIO(), clock=ls.clock, waiter=ls.wait)

    def command(t: float, text: str) -> str:
        rec.cmd(t, text)  # the operator's commands are in the record, as local control's
        return helm.command(t, text)
    truth: list[tuple[float, float, float, float, str]] = []  # t, north, east, psi, mode

    def ship() -> Any:
        return serve(sim, ship_tr, ServeConfig(RATE, 1.0, duration), clock=ls.clock,
                     waiter=ls.wait)

    def operator() -> None:
        """Watches the pilot's alarms (as a person on the bridge) and logs the true state:
        acknowledges every alarm 10 s after it is raised (but the wheel-over, which it
        confirms as told, and the back-up alarm, which goes by itself)."""
        seen: list[float] = []
        while ls.now < duration:
            ls.wait([], 0.5)
            t = ls.now
            truth.append((t, sim.north, sim.east, sim.psi, helm.modes.mode))
            for n, a in list(helm.alarms.am.alerts.items()):
                if n not in (al.WHEEL_OVER, al.BACKUP) and not a.acknowledged \
                        and t >= a.t_raised + 10.0:
                    command(t, f"ack {n}")
            a = helm.alarms.am.alerts.get(al.WHEEL_OVER)
            if a is not None and a.active and (not seen or seen[-1] != a.t_raised):
                seen.append(a.t_raised)
            if seen and helm.tracking.alarms.wheel_over_pending:
                k = len(seen) - 1
                wait = (confirm_after or {}).get(k, 5.0)
                if t >= seen[-1] + wait:
                    assert command(t, "confirm") == "ok"

    try:
        ls.run({"ship": ship, "pilot": lambda: loop.run(duration), "operator": operator})
    finally:
        ship_tr.close()
        pilot_tr.close()
        rec.close()
    return {"helm": helm, "record": tmp / "track.jsonl", "summary": helm.summary(),
            "truth": np.array([r[:4] for r in truth]), "modes": [r[4] for r in truth],
            "route": route}


def raised(summary: dict, number: str) -> list[float]:
    return [t for t, n, e in summary["alarm_history"] if n == number and e == "raised"]


def true_xte(route_ne: np.ndarray, n: float, e: float) -> float:
    """Distance (m) from the true position to the nearest leg of the route (independent of
    the guidance: plain point-to-segment geometry)."""
    best = math.inf
    for a, b in zip(route_ne, route_ne[1:]):
        d = b - a
        s = np.clip(((n - a[0]) * d[0] + (e - a[1]) * d[1]) / (d @ d), 0.0, 1.0)
        best = min(best, math.hypot(n - a[0] - s * d[0], e - a[1] - s * d[1]))
    return best


def on_straights(route_ne: np.ndarray, radius: float, margin: float, n: float,
                 e: float) -> bool:
    """Away from the turns: farther than the arc's tangent length ``R tan(change / 2)`` and
    ``margin`` from every inner waypoint (there the track is the arc, not the legs)."""
    for a, w, b in zip(route_ne, route_ne[1:], route_ne[2:]):
        c1, c2 = math.atan2(*(w - a)[::-1]), math.atan2(*(b - w)[::-1])
        change = abs((c2 - c1 + math.pi) % (2 * math.pi) - math.pi)
        if math.hypot(n - w[0], e - w[1]) < radius * math.tan(change / 2) + margin:
            return False
    return True


CUT_T = 600.0  # the first receiver is cut here (after the end of track)
BIAS = (330.0, 40.0)  # the second receiver biased by 60 m east from 330 s for 40 s


@pytest.fixture(scope="module")
def route_a(tmp_path_factory: Any) -> dict:
    tmp = tmp_path_factory.mktemp("track_e2e")
    pts = leg_points((-100.0, 0.0), [(1700.0, 0.0), (1300.0, 60.0), (1300.0, 150.0)])
    route = write_route(tmp / "three_legs.csv", pts, 400.0, XTD)
    r = run(tmp, route, CUT_T + 40.0,
            ["--current", "1,90", "--fault", f"gnss2-bias:60@{BIAS[0]:g}:{BIAS[1]:g}",
             "--fault", f"gnss-cut@{CUT_T:g}:60"],
            confirm_after={0: 5.0, 1: 35.0})
    r["pts"] = np.array(pts)
    return r


def test_route_followed_within_the_cross_track_limit(route_a: dict) -> None:
    s, tr = route_a["summary"], route_a["truth"]
    trk = s["track"]
    assert trk["engagements"] == 1 and trk["finished"]
    tracking = [i for i, m in enumerate(route_a["modes"]) if m == "TRACK"]
    assert tracking and tr[tracking[0], 0] < 5.0  # engaged at once (the first fix came)
    t_end = next(t for t, e in s["events"] if "end of track" in e)
    pts = route_a["pts"]
    straight = [true_xte(pts, n, e) for t, n, e, psi in tr[tracking]
                if t < t_end and on_straights(pts, 400.0, 2 * 125.0, n, e)]
    assert len(straight) > 0.3 * len([i for i in tracking if tr[i, 0] < t_end])
    # on the straights: the true position against the route's geometry; in the turns: the
    # guidance's own cross-track error against its planned arcs
    assert max(straight) < XTD, max(straight)
    assert trk["xte_max_m"] < XTD
    route_a["measured"] = {"xte_max_straights_m": max(straight), "xte_max_m": trk["xte_max_m"]}
    # the whole route was sailed: the ship passed near the last waypoint
    d_end = min(math.hypot(n - route_a["pts"][-1][0], e - route_a["pts"][-1][1])
                for t, n, e, psi in tr)
    assert d_end < XTD
    for n in (al.CROSS_TRACK, al.COURSE_DIFFERENCE, al.LOW_SPEED, al.HEADING_FAIL):
        assert raised(s, n) == [], n


def test_indications_wheel_over_confirmation_and_backup(route_a: dict) -> None:
    s = route_a["summary"]
    early, wop = raised(s, al.EARLY_COURSE_CHANGE), raised(s, al.WHEEL_OVER)
    assert len(early) == 2 and len(wop) == 2
    for e, w in zip(early, wop):
        assert w - e >= 60.0, (e, w)  # at least 1 min before the wheel-over line
    # the first wheel-over confirmed after 5 s: no back-up; the second left 35 s: back-up at 30
    assert raised(s, al.BACKUP) == [pytest.approx(wop[1] + 30.0, abs=0.3)]
    acks = [t for t, n, e in s["alarm_history"] if n == al.WHEEL_OVER and e == "acknowledged"]
    assert acks == [pytest.approx(wop[0] + 5.0, abs=0.6), pytest.approx(wop[1] + 35.0, abs=0.6)]
    assert len(raised(s, al.END_OF_TRACK)) == 1


def test_position_monitor_and_position_failure_to_safe_heading(route_a: dict) -> None:
    s, tr, modes = route_a["summary"], route_a["truth"], route_a["modes"]
    mon = raised(s, al.POSITION_MONITOR)
    assert len(mon) == 1 and BIAS[0] + 10.0 - 1e-6 <= mon[0] <= BIAS[0] + 12.0  # its delay
    fail = raised(s, al.POSITION_FAIL)
    assert len(fail) == 1 and 0 < fail[0] - CUT_T <= 3.0 + 1.0 + 0.5  # last fix + timeout
    i = next(k for k, t in enumerate(tr[:, 0]) if t > fail[0] + 0.5)
    assert modes[i - 2] == "TRACK" or tr[i - 2, 0] < fail[0]
    assert set(modes[i:]) == {"AUTO"}  # safe heading mode: course keeping, not standby
    psi_hold = s["psi_set_deg"] * DEG
    later = tr[tr[:, 0] > fail[0] + 20.0]
    err = [abs((psi - psi_hold + math.pi) % (2 * math.pi) - math.pi) for psi in later[:, 3]]
    assert max(err) < 1.0 * DEG  # the present course kept
    assert any("safe heading mode" in e[1] for e in s["events"])


def test_the_track_record_replays_exactly(route_a: dict) -> None:
    """The record (with the route's path and the track settings in its header) replayed
    into a fresh pilot gives the same rudder orders: track control is a pure function of the
    events, like heading control."""
    meta, events = load(route_a["record"])
    assert meta["track"]["route"] == str(route_a["route"])
    helm = build_helm(meta["autopilot"], meta["ship_model"], config_from_meta(meta),
                      meta["autopilot_options"], meta["track"])
    res = replay(events, helm)
    assert res["orders"] == res["recorded_orders"] > 3000 and res["mismatches"] == 0
    # what the pilot sent in TRACK: HTD with steer mode T, the leg's limit, the track, and
    # XTE within the limit
    sent = [nmea.parse(ln) for e in events if e["k"] == "tx"
            for ln in e["s"].encode("latin-1").splitlines(keepends=True)
            if ln[3:6] in (b"HTD", b"XTE")]
    htd = [s for s in sent if s.msg_id == "HTD" and s.steer_mode == "T"]
    xte = [s.xte_m for s in sent if s.msg_id == "XTE"]
    assert len(htd) > 400 and len(xte) == len(htd)
    assert all(abs(s.off_track_limit_m - XTD) < 1.0 for s in htd)  # 0.027 NM on the wire
    assert {s.off_track_status for s in htd} == {"A"} and all(s.track is not None for s in htd)
    assert max(abs(x) for x in xte) < XTD
    assert helm.summary()["track"]["alarms_raised"] == route_a["summary"]["track"][
        "alarms_raised"]


def test_operator_commands_in_track_mode(route_a: dict) -> None:
    helm = route_a["helm"]
    assert helm.command(1e4, "next").startswith("refused: the waypoints cannot change")
    assert helm.command(1e4, "confirm") == "refused: no wheel-over to confirm"
    assert helm.command(1e4, "heading") == "refused: not in track control"


def test_a_current_too_strong_to_hold_the_track(tmp_path: Path) -> None:
    """5 m/s (9.7 kn) from the west across a northbound leg, for FUJI at 15 kn: the crab
    angle it needs (40 deg) is beyond the course-difference limit, the cross-track error
    builds up beyond the limit before the integral action takes it back, and the speed over
    ground falls under a preset 12 kn."""
    pts = leg_points((-100.0, 0.0), [(4000.0, 0.0)])
    route = write_route(tmp_path / "one_leg.csv", pts, 400.0, XTD)
    r = run(tmp_path, route, 200.0, ["--current", f"{5.0 / KNOT:.4f},100"],
            ["--min-speed", "12"])
    s = r["summary"]
    for n in (al.CROSS_TRACK, al.COURSE_DIFFERENCE, al.LOW_SPEED):
        assert len(raised(s, n)) == 1, (n, s["alarm_history"])
    assert s["track"]["xte_max_m"] > XTD
