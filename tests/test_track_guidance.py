"""Track guidance in ship time: LOS keeps its closed-form offset in a beam current while ILOS
and ALOS remove it, the Mariner's turns at its own radius stay within 0.1 L, the geometry of
the turns (tangent lengths, clothoid shift) against closed forms, waypoint switching on the
wheel-over line without skipping, and the approach check."""
import math
from pathlib import Path

import numpy as np
import pytest

from coursekeeper.engine import Scenario, simulate, simulate_batch
from coursekeeper.errors import ConfigError
from coursekeeper.models import get_ship
from coursekeeper.scenario import build
from coursekeeper.track.guidance import ApproachRefused, TrackGuidance, transition_path
from coursekeeper.track.metrics import track_metrics
from coursekeeper.track.route import Route
from coursekeeper.track.steer import TrackCourse
from coursekeeper.units import DEG, KNOT

ROOT = Path(__file__).resolve().parents[1]


def run_route(route, law="ilos", **kw):
    b = build(ship="mariner", route=route, guidance=law, **kw)
    simulate(b.ship, b.autopilot, b.scenario, seed=b.seed)
    return b, track_metrics(b.track)


@pytest.fixture(scope="module")
def beam_current():
    """A 2 km leg north with a 1 kn current towards the east (beam on), each law."""
    route = Route.from_ne("straight", [[0.0, 0.0], [2000.0, 0.0]])
    return {law: run_route(route, law, current=(KNOT, 90 * DEG)) for law in ("los", "ilos",
                                                                              "alos")}


def test_integral_and_adaptive_los_remove_the_current_offset(beam_current):
    steady = {law: m["xte_steady_m"] for law, (_, m) in beam_current.items()}
    assert steady["ilos"] <= 5.0 and steady["alos"] <= 5.0, steady
    assert steady["los"] > 3.0 * max(steady["ilos"], steady["alos"]), steady


def test_plain_los_offset_is_the_closed_form(beam_current):
    # in equilibrium the ground velocity has no cross-track part: U sin(atan(y/Delta)) = V_c,
    # so y = Delta V_c / sqrt(U^2 - V_c^2) (docs/track.md), to starboard (the current's side)
    b, m = beam_current["los"]
    U, Vc, D = b.ship.U0, KNOT, b.track.guidance.delta_la
    y = D * Vc / math.sqrt(U * U - Vc * Vc)
    assert m["xte_steady_m"] == pytest.approx(y, rel=0.08)
    h = b.track.history()
    assert np.all(h["xte"][h["north"] > 1000.0] > 0.0)
    # the crab: the ship heads into the current by asin(Vc/U) on the steady part of the leg
    # (past the last waypoint the order is the course made good: no longer the leg's law)
    on = (h["north"] > 1500.0) & (h["north"] < 2000.0)
    psi = np.mean(((h["psi"] + math.pi) % (2 * math.pi) - math.pi)[on])
    assert psi == pytest.approx(-math.asin(Vc / U), abs=0.6 * DEG)


def test_no_current_no_offset():
    b, m = run_route(Route.from_ne("straight", [[0.0, 0.0], [2000.0, 0.0]]), "los")
    # the helm's alarms: only the end-of-track warning, 60 s before the waypoint at U0
    assert m["xte_max_m"] < 1.0 and m["track_alarms"] == [[m["track_alarms"][0][0],
                                                           "END OF TRACK"]]
    assert m["track_alarms"][0][0] == pytest.approx(2000.0 / b.ship.U0 - 60.0, abs=1.0)


@pytest.fixture(scope="module")
def turns():
    """Three legs with a 60 deg turn to starboard and a 90 deg turn to port, at the radius of
    the Mariner's own preset rate of turn (no radius in the route)."""
    a, b = 60 * DEG, -30 * DEG
    p1 = np.array([2500.0, 0.0])
    p2 = p1 + 2500.0 * np.array([math.cos(a), math.sin(a)])
    p3 = p2 + 2500.0 * np.array([math.cos(b), math.sin(b)])
    return run_route(Route.from_ne("turns", [[0.0, 0.0], p1, p2, p3]))


def test_turns_at_the_ships_radius_overshoot_less_than_a_tenth_of_its_length(turns):
    b, m = turns
    L = b.ship.L_m
    assert len(m["turn_overshoot_m"]) == 2
    assert all(o <= 0.1 * L for o in m["turn_overshoot_m"]), m["turn_overshoot_m"]
    g = b.track.guidance
    assert [round(t.change / DEG) for t in g.turns if t is not None] == [60, 90]
    assert m["xte_steady_m"] < 2.0 and "CROSS TRACK" not in [n for _, n in m["track_alarms"]]


def test_waypoints_switch_on_the_wheel_over_line_one_at_a_time(turns):
    b, _ = turns
    g, src = b.track.guidance, b.track
    h = src.history()
    legs = h["leg"].astype(int)
    assert set(np.diff(legs)) <= {0, 1} and legs[-1] == 2          # never skips, never back
    wo = [t for t, e in src.events if e == "wheel_over"]
    assert len(wo) == 2 and [e for _, e in src.events].count("leg_change") == 2
    for t_w, turn in zip(wo, [t for t in g.turns if t is not None]):
        k = int(np.searchsorted(h["t"], t_w))
        p = np.array([h["north"][k], h["east"][k]])
        ahead = (p - turn.wop) @ np.array([math.cos(turn.chi_in), math.sin(turn.chi_in)])
        # on the line: at most one guidance step (u dt) past it, never before it
        assert 0.0 <= ahead <= h["u"][k] * src.dt + 1e-9
        assert h["in_turn"][k] == 1 and h["in_turn"][k - 1] == 0
        # the wheel-over point is where the ship's own advance puts it: before the arc
        assert turn.lead > 0.0 and turn.before == pytest.approx(turn.tangent + turn.lead)


@pytest.mark.parametrize("change_deg", [30.0, 60.0, 90.0, 120.0])
def test_turn_geometry_against_closed_forms(change_deg):
    R, ch = 800.0, change_deg * DEG
    path, T = transition_path(R, ch, 0.0)
    assert T == pytest.approx(R * math.tan(ch / 2), abs=1e-3)      # the plain arc
    Ls = 200.0
    path, T = transition_path(R, ch, Ls, ds=0.5)
    # the clothoid's end (Fresnel series) X = Ls (1 - th^2/10 + th^4/216), Y = Ls (th/3 -
    # th^3/42 + th^5/1320), th = Ls/(2R): the circle is shifted p = Y - R (1 - cos th) inside
    # and k = X - R sin th along (~Ls/2), and the tangent length is (R + p) tan(ch/2) + k
    th = Ls / (2 * R)
    X = Ls * (1 - th ** 2 / 10 + th ** 4 / 216)
    Y = Ls * (th / 3 - th ** 3 / 42 + th ** 5 / 1320)
    p, k = Y - R * (1 - math.cos(th)), X - R * math.sin(th)
    assert p == pytest.approx(Ls * Ls / (24 * R), rel=1e-2) and k == pytest.approx(Ls / 2,
                                                                                   rel=1e-3)
    assert T == pytest.approx((R + p) * math.tan(ch / 2) + k, abs=0.01)
    end = path[-1, :2]
    W = np.array([T, 0.0])
    d = end - W
    assert abs(math.cos(ch) * d[1] - math.sin(ch) * d[0]) < 1e-6   # ends on the out-leg
    assert path[-1, 2] == pytest.approx(ch) and path[-1, 3] == 0.0
    assert path[:, 3].max() == pytest.approx(1 / R)


def test_the_approach_check_refuses_with_a_reason():
    mariner = get_ship("mariner")
    route = Route.from_ne("r", [[0.0, 0.0], [3000.0, 0.0], [3000.0, 3000.0]], source="r.csv")
    g = TrackGuidance(route, mariner)
    with pytest.raises(ApproachRefused, match="starboard of the first leg"):
        g.start(0.0, 2.0 * g.delta_la, 0.0, 7.0)
    with pytest.raises(ApproachRefused, match="differs from the first leg's course"):
        g.start(0.0, 0.0, 90 * DEG, 7.0)
    with pytest.raises(ApproachRefused, match="past the wheel-over point"):
        g.start(2900.0, 0.0, 0.0, 7.0)
    g.start(100.0, -20.0, 5 * DEG, 7.0)
    c = g.step(0.0, 100.0, -20.0, 5 * DEG, 7.0, 0.1)
    # 20 m to port: xte < 0, and the order points to starboard of the track's course
    assert c.xte_m == pytest.approx(-20.0) and 0.0 < c.course < 10 * DEG
    assert c.leg == 0 and not c.in_turn and c.dist_to_wop_m == pytest.approx(
        3000.0 - g.turns[1].before - 100.0)
    assert c.dist_to_end_m == math.inf            # not on the last leg yet
    one = TrackGuidance(Route.from_ne("one", [[0.0, 0.0], [2000.0, 0.0]]), mariner)
    c = one.step(0.0, 100.0, 0.0, 0.0, 7.0, 0.1)
    assert c.dist_to_end_m == pytest.approx(1900.0) and c.dist_to_wop_m == math.inf
    c = one.step(0.1, 2000.5, 0.0, 0.0, 7.0, 0.1)
    assert c.finished and c.events == ("end_of_track",) and c.dist_to_end_m == 0.0


def test_the_course_source_runs_single_runs_only():
    b = build(ship="fuji", route=Route.from_ne("s", [[0.0, 0.0], [1000.0, 0.0]]),
              duration=20.0)
    with pytest.raises(ConfigError, match="one run at a time"):
        simulate_batch(b.ship, b.autopilot, b.scenario, seeds=[0, 1])
    assert isinstance(b.scenario.course_source, TrackCourse)
    assert b.scenario.describe()["course_source"] == "TrackCourse"
    assert Scenario().describe()["course_source"] is None


def test_the_integral_state_turns_with_the_current_along_the_leg():
    """examples/route.rtz (north, then 60 deg, then 330 deg) in 1 kn towards the east: the
    current along each leg is seen from the ship's progress over the ground, and at the end
    of a turn the integral state orders the crab of the new leg's cross current, which the
    old leg's cross-track estimate alone cannot know (the second turn, 90 deg to port: from
    0.5 V across to 0.87 V across)."""
    b = build(ship="mariner", route=str(ROOT / "examples" / "route.rtz"), guidance="ilos",
              current=(KNOT, 90 * DEG))
    g = b.track.guidance
    rows = []
    step = g.step

    def recording(t, *a):
        cmd = step(t, *a)
        rows.append((t, cmd.leg, cmd.in_turn, g.v_along, g._crab()))
        return cmd
    g.step = recording
    simulate(b.ship, b.autopilot, b.scenario, seed=b.seed)
    m = track_metrics(b.track)
    V = np.array([0.0, KNOT])                       # north, east (m/s)
    U = b.ship.U0

    def along(i):
        return float(V @ [math.cos(g.chi[i]), math.sin(g.chi[i])])

    def across(i):
        return float(V @ [-math.sin(g.chi[i]), math.cos(g.chi[i])])

    last = {i: [r for r in rows if r[1] == i and not r[2]][-1] for i in (0, 1)}
    assert last[0][3] == pytest.approx(along(0), abs=0.05)       # 0: a beam current
    assert last[1][3] == pytest.approx(along(1), rel=0.15)       # V cos 30 deg
    # at the end of the second turn, the crab of the third leg's cross current
    first3 = [r for r in rows if r[1] == 2 and not r[2]][0]
    assert first3[4] == pytest.approx(math.asin(across(2) / U), abs=0.5 * DEG)
    # the turn's overshoot: 15.9 m when only the old leg's cross estimate was carried
    assert m["turn_overshoot_m"][1] < 10.0 and m["turn_overshoot_m"][0] < 8.0


def _delayed_starts(t, cond, delay):
    """Times at which ``cond`` has held for ``delay`` seconds without a break (an independent
    reading of an alarm delay on the run's history)."""
    out, since = [], None
    for ti, c in zip(t, cond):
        since = (ti if since is None else since) if c else None
        if since is not None and ti - since >= delay - 1e-9 and (not out or out[-1][1] != since):
            out.append((ti, since))
    return [ti for ti, _ in out]


def test_a_simulated_run_raises_the_helms_alarms_after_their_delays():
    """A 5 m/s current across a 3 km leg with a 20 m limit: the run's track_alarms are the
    helm's (coursekeeper.track.alarms), with its 5 s cross-track and 10 s course-difference
    delays, read here from the run's own history."""
    b, m = run_route(Route.from_ne("leg", [[0.0, 0.0], [3000.0, 0.0]], xtd_m=20.0), "ilos",
                     current=(5.0, 90 * DEG))
    h = b.track.history()
    on = h["finished"] == 0
    t = h["t"][on]
    xte = _delayed_starts(t, np.abs(h["xte"][on]) > 20.0, 5.0)
    dc = np.abs((h["psi"] - h["track_course"] + math.pi) % (2 * math.pi) - math.pi)[on]
    course = _delayed_starts(t, dc > 30 * DEG, 10.0)
    got = {n: [ta for ta, name in m["track_alarms"] if name == n]
           for n in ("CROSS TRACK", "COURSE DIFFERENCE")}
    assert xte and course   # the crab asin(5/7.7) = 40 deg; the first swing beyond 20 m
    assert got["CROSS TRACK"][0] == pytest.approx(xte[0], abs=1e-9)
    assert got["COURSE DIFFERENCE"][0] == pytest.approx(course[0], abs=1e-9)
