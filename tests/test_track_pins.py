"""Behaviour of the track guidance and alarms that each had no test (issue 21): the ILOS gain
against the closed-form critically damped loop, the along-current filter's time constant, the
sign of the along current in the turned ALOS estimate, the alarms' clearing margins, the
once-per-wheel-over early indication, the order after the last waypoint, the turn-model
cache keyed on every parameter, and turns within 0.1 L at large radii."""
from __future__ import annotations

import math

import numpy as np
import pytest

from coursekeeper.engine import simulate
from coursekeeper.helm import alarms as al
from coursekeeper.models import Norrbin, get_ship
from coursekeeper.scenario import build
from coursekeeper.track import guidance as G
from coursekeeper.track.alarms import TrackAlarms, TrackAlarmSettings
from coursekeeper.track.guidance import TrackCommand, TrackGuidance, steady_radius
from coursekeeper.track.metrics import track_metrics
from coursekeeper.track.route import Route
from coursekeeper.units import DEG, KNOT

MARINER = get_ship("mariner")


def _leg(length=20000.0):
    return Route.from_ne("leg", [[0.0, 0.0], [length, 0.0]])


def _kinematic(g, y0, T, dt=0.05, U=None, v_along=0.0):
    """The guidance on a point ship that heads the order at once at U, from y0 m to
    starboard of a northbound leg; optionally a current ``v_along`` along the leg."""
    U = g.U if U is None else U
    n, e = 0.0, y0
    out = []
    psi = 0.0
    g.start(n, e, psi, U)
    for k in range(int(T / dt)):
        c = g.step(k * dt, n, e, psi, U, dt)
        psi = c.course
        n += dt * (U * math.cos(psi) + v_along)
        e += dt * U * math.sin(psi)
        out.append((k * dt, e, c))
    return out


def test_ilos_default_gain_is_the_critically_damped_loop():
    """kappa = U/(4 zeta^2), zeta = 1: y'' + (U/D) y' + (U kappa/D^2) y = 0 has the double
    root -U/(2D); from y0 with y'(0) = -U y0/D the error is y0 (1 - tau/2) e^(-tau/2),
    tau = U t / D (with kappa = U/2 it would be the underdamped zeta = 0.71 loop)."""
    g = TrackGuidance(_leg(), MARINER, "ilos")
    D, U = g.delta_la, g.U
    assert g.kappa == pytest.approx(U / 4.0)
    y0 = 2.0                        # small against D: the linear loop
    for t, y, _ in _kinematic(g, y0, 12 * D / U)[::20]:
        tau = U * t / D
        closed = y0 * (1.0 - tau / 2.0) * math.exp(-tau / 2.0)
        assert y == pytest.approx(closed, abs=0.01 * y0), (t, y, closed)


def test_the_along_current_estimate_is_a_60_s_first_order_filter():
    g = TrackGuidance(_leg(), MARINER, "ilos")
    V = 0.8
    hist = _kinematic(g, 0.0, 130.0, dt=0.1, v_along=V)
    assert G.ALONG_TAU == 60.0
    # after 60 s: 1 - e^-1 of the step (the first step has no previous position)
    assert g.v_along == pytest.approx(V * (1 - math.exp(-(130.0 - 0.1) / 60.0)), rel=0.01)
    g2 = TrackGuidance(_leg(), MARINER, "ilos")
    hist = _kinematic(g2, 0.0, 60.1, dt=0.1, v_along=V)
    assert g2.v_along == pytest.approx(V * (1 - math.exp(-1.0)), rel=0.01)
    del hist


@pytest.mark.parametrize("law", ["ilos", "alos"])
def test_the_along_current_turned_across_the_path_has_the_crab_physics_asks(law):
    """A current V along the old leg, none across: after a 90 deg turn to starboard it
    flows from starboard to port across the new path (it pushes the ship to port), so the
    ship must head to starboard of the path by asin(V/U): the order is chi + asin(V/U),
    i.e. a negative crab estimate (ALOS beta = -asin(V/U), ILOS kappa y_int/D = -tan)."""
    g = TrackGuidance(_leg(), MARINER, law)
    U, V = 7.0, 1.0
    g.start(0.0, 0.0, 0.0, U)
    g.v_along = V
    yi, beta = g.turned(math.pi / 2, U)
    crab = math.asin(V / U)
    if law == "alos":
        assert beta == pytest.approx(-crab, abs=1e-12)
    else:
        assert g.kappa * yi / g.delta_la == pytest.approx(-math.tan(crab), abs=1e-12)
    # and to port (-90 deg) the other way
    yi, beta = g.turned(-math.pi / 2, U)
    assert (beta if law == "alos" else g.kappa * yi / g.delta_la) > 0


def _cmd(leg=0, t_wop=math.inf, finished=False, course=0.0):
    return TrackCommand(course, 0.0, 0.0, leg, course, t_wop * 5.0, t_wop, False, finished, ())


def _alarms(**kw):
    am = al.AlertManager(al.AlarmSettings())
    return TrackAlarms(TrackAlarmSettings(**kw), am, [None, None, None]), am


def test_course_difference_clears_only_2_deg_inside_its_limit():
    ta, am = _alarms(course_diff_limit=30 * DEG, course_diff_delay=10.0)
    t = 0.0
    for psi_deg, until, active in ((35.0, 20.0, True), (28.5, 30.0, True), (27.9, 31.0, False)):
        while t < until:
            ta.update(t, _cmd(), psi_deg * DEG, 5.0)
            t = round(t + 0.5, 6)
        assert ta.course_active is active, psi_deg


def test_low_speed_clears_only_half_a_knot_above_its_limit():
    ta, am = _alarms(min_speed=3 * KNOT, low_speed_delay=10.0)
    t = 0.0
    for kn, until, active in ((2.0, 20.0, True), (3.4, 30.0, True), (3.6, 31.0, False)):
        while t < until:
            ta.update(t, _cmd(), 0.0, kn * KNOT)
            t = round(t + 0.5, 6)
        assert ta.low_speed is active, kn


def test_the_early_indication_comes_once_per_wheel_over():
    """The time to the wheel-over line jitters about the warning time (a noisy position or
    speed): the indication is raised once for the leg, not again when it clears and the time
    comes under the limit a second time; the next leg's wheel-over has its own."""
    ta, am = _alarms(early_warning_s=70.0)
    t = 0.0
    for k in range(40):
        ta.update(t, _cmd(leg=0, t_wop=69.0 if k % 2 else 71.0), 0.0, 5.0)
        am.update(t)
        if k == 20:   # the indication cleared by hand (as at a wheel-over) in between
            am.set(t, al.EARLY_COURSE_CHANGE, False)
        t += 0.5
    for _ in range(4):
        ta.update(t, _cmd(leg=1, t_wop=65.0), 0.0, 5.0)
        am.update(t)
        t += 0.5
    r = [x for x, n, e in am.history if n == al.EARLY_COURSE_CHANGE and e == "raised"]
    assert r == [0.5, 20.0]


def test_after_the_last_waypoint_the_order_is_the_last_legs_course_made_good():
    """Past the last waypoint the ship is not steered back to the extended line: the order is
    the last leg's course less the crab angle of its integral state, frozen."""
    for law in ("los", "ilos", "alos"):
        g = TrackGuidance(Route.from_ne("l", [[0.0, 0.0], [500.0, 0.0]]), MARINER, law)
        g.start(0.0, 0.0, 0.0, 7.0)
        if law == "ilos":
            g.y_int = 20.0
        if law == "alos":
            g.beta_hat = 0.05
        crab = {"los": 0.0, "ilos": math.atan(g.kappa * 20.0 / g.delta_la), "alos": 0.05}[law]
        want = (-crab) % (2 * math.pi)
        for k, (n, e) in enumerate(((501.0, 0.0), (600.0, 30.0), (700.0, -80.0))):
            c = g.step(k, n, e, 0.0, 7.0, 1.0)
            assert c.finished
            assert c.course == pytest.approx(want, abs=1e-12), (law, n, e)


def test_the_turn_cache_is_keyed_on_every_parameter():
    """Two Norrbin ships that differ only in n3: each its own steady radius, the same as with
    an empty cache (the issue: 343.8 m for both, the second's is 495.2 m)."""
    base = dict(K=0.1, T=20.0, n1=1.0, L_m=160.93, U0=7.7, steering=MARINER.steering)
    a, b = Norrbin("n", n3=0.0, **base), Norrbin("n", n3=3000.0, **base)
    ra, rb = steady_radius(a, 20 * DEG), steady_radius(b, 20 * DEG)
    G._LEAD_CACHE.clear()
    assert steady_radius(b, 20 * DEG) == rb and rb > 1.3 * ra
    G._LEAD_CACHE.clear()
    assert steady_radius(a, 20 * DEG) == ra
    # the steady Norrbin turn: n3 r^3 + n1 r = K delta at the steady speed (its own model)
    assert ra != rb


@pytest.mark.slow
@pytest.mark.parametrize("ship, radius, change", [
    ("mariner", 1000.0, 90), ("mariner", 1500.0, 90), ("frigate", 500.0, 120)])
def test_turns_at_large_radii_within_a_tenth_of_the_ship_length(ship, radius, change):
    """The issue's cases (before: 7.5, 16.0, 27.8 m on the Mariner at 636 / 1000 / 1500 m,
    36 m for the frigate's 120 deg at 500 m): the transition curves are capped so that the
    followed path's arc lies at most 0.03 L inside the planned one."""
    L = 3000.0 + 3 * radius
    c = math.radians(change)
    route = Route.from_ne("t", [[0.0, 0.0], [L, 0.0], [L + L * math.cos(c), L * math.sin(c)]],
                          radius_m=radius)
    b = build(ship=ship, route=route, guidance="ilos")
    simulate(b.ship, b.autopilot, b.scenario, seed=b.seed)
    m = track_metrics(b.track)
    tt = b.track.guidance.turns[1]
    assert tt.transition ** 2 / (24 * radius) <= 0.03 * b.ship.L_m + 1e-9
    assert len(m["turn_overshoot_m"]) == 1
    assert m["turn_overshoot_m"][0] <= 0.1 * b.ship.L_m, m["turn_overshoot_m"]
    assert np.isfinite(m["xte_max_m"])
