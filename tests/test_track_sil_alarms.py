"""One track-alarm input for simulation and helm: the same route, current and seed through
``simulate`` (the engine with :class:`~coursekeeper.track.steer.TrackCourse`) and through
the software-in-the-loop helm (``sim-server``'s ship and ``pilot --route`` on loopback UDP in
lockstep, tests/_lockstep.py): the early course-change indications, the wheel-over alarms and
END OF TRACK come at the same ship times, to one period of the pilot (0.2 s)."""
from __future__ import annotations

from pathlib import Path

import pytest

from coursekeeper.engine import simulate
from coursekeeper.helm import alarms as al
from coursekeeper.scenario import build
from coursekeeper.track.metrics import track_metrics
from coursekeeper.units import DEG, KNOT
from test_track_helm_e2e import RATE, leg_points, raised, run, write_route

NAMES = {al.EARLY_COURSE_CHANGE: "EARLY COURSE CHANGE", al.WHEEL_OVER: "WHEEL OVER: CONFIRM",
         al.END_OF_TRACK: "END OF TRACK"}


@pytest.mark.slow
def test_simulate_and_the_sil_helm_raise_the_same_alarms_at_the_same_times(tmp_path: Path):
    # a route from the ship's start (0, 0) north, turns of 60 and 90 deg on 400 m radii, in a
    # 3 kn current along the first leg: the early indication and END OF TRACK at the speed
    # over ground (3 kn more than through the water)
    pts = leg_points((0.0, 0.0), [(2500.0, 0.0), (1600.0, 60.0), (1600.0, 150.0)])
    route = write_route(tmp_path / "sil.csv", pts, 400.0, 50.0)
    current = ["--current", "3,0"]
    helm = run(tmp_path, route, 700.0, current)
    h = helm["summary"]
    b = build(ship="fuji", autopilot="pid", route=str(route), current=(3 * KNOT, 0 * DEG),
              gnss_sigma=0.5, gnss_rate=1.0, seed=3, duration=700.0)
    simulate(b.ship, b.autopilot, b.scenario, seed=b.seed)
    m = track_metrics(b.track)
    period = 1.0 / RATE
    for number, name in NAMES.items():
        hs, ss = raised(h, number), [t for t, n in m["track_alarms"] if n == name]
        assert len(hs) == len(ss) == (1 if number == al.END_OF_TRACK else 2), (name, hs, ss)
        for th, ts in zip(hs, ss):
            assert abs(th - ts) <= period + 1e-6, (name, th, ts)
    # the indications at the speed over ground (9 + 3 kn here): 70 s before each line, and END
    # OF TRACK 60 s before the last waypoint (the simulated run's end-of-track event)
    early, wop = raised(h, al.EARLY_COURSE_CHANGE), raised(h, al.WHEEL_OVER)
    assert [w - e for e, w in zip(early, wop)] == [pytest.approx(70.0, abs=2 * period)] * 2
    t_end = next(t for t, e in b.track.events if e == "end_of_track")
    eot = [t for t, n in m["track_alarms"] if n == "END OF TRACK"][0]
    assert t_end - eot == pytest.approx(60.0, abs=1.0)
    # the position alarms ran on the simulated fixes (the first fix confirmed) and stayed quiet
    assert b.track.alarms.pos.ne is not None and b.track.alarms.pos.counts["ok"] > 600
    assert not any(n in ("POSITION SENSOR FAIL", "POSITION MONITOR")
                   for _, n in m["track_alarms"])
    assert raised(h, al.POSITION_FAIL) == raised(h, al.POSITION_MONITOR) == []


@pytest.mark.slow
def test_both_receivers_jumping_together_fail_and_stay_failed_at_the_helm(tmp_path: Path):
    """sim-server's two receivers both 1 km east from 60 s (they agree: no POSITION MONITOR):
    POSITION SENSOR FAIL after the timeout and safe heading mode, the jumped position not
    taken (before: taken 3 s later, with no alarm left) - until the operator, who
    acknowledges every alarm 10 s after it comes (tests/test_track_helm_e2e.py), accepts it."""
    pts = leg_points((0.0, 0.0), [(6000.0, 0.0)])
    route = write_route(tmp_path / "leg.csv", pts, 400.0, 50.0)
    r = run(tmp_path, route, 150.0, ["--fault", "gnss-bias:1000@60:200",
                                     "--fault", "gnss2-bias:1000@60:200"])
    s, helm = r["summary"], r["helm"]
    fail = raised(s, al.POSITION_FAIL)
    assert len(fail) == 1 and 60.0 < fail[0] <= 60.0 + 3.0 + 1.0 + 0.5
    assert raised(s, al.POSITION_MONITOR) == []
    t, modes = r["truth"][:, 0], r["modes"]
    held = [m for tt, m in zip(t, modes) if fail[0] + 0.5 < tt < fail[0] + 9.5]
    assert held and set(held) == {"AUTO"}                    # safe heading mode until the ack
    ev = [(tt, e) for tt, e in s["events"] if "position jump accepted" in e]
    assert len(ev) == 1 and ev[0][0] == pytest.approx(fail[0] + 10.0, abs=0.6)
    assert not helm.tracking.failed
    good = helm.tracking.alarms.pos.ne
    assert good is not None and good[1] > 900.0            # the new position, accepted
