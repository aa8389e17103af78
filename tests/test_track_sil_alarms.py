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
