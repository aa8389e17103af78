"""Pins of the knowledge-base autopilot's behaviour that mutation testing found unpinned by the
fast tests (docs/testing.md, the kb section).  Every expected value is derived by hand from the
rule the code documents (the paper's counters, a first-order filter, the Froude scaling), never
taken from a run of the code under test."""
import numpy as np
import pytest

from coursekeeper.autopilots.base import Measurement
from coursekeeper.kb.autopilots import SCHED_TAU, STEADY_PERIODS
from coursekeeper.kb.factories import make_kb_hybrid
from coursekeeper.reproduce.borkowski_adapt import standin
from coursekeeper.units import DEG

#: a small cube (|e| <= 30 deg, |r| <= 1 deg/s): 0.3 s to build
GRID = "e_max_deg=30,r_max_deg_s=1"


@pytest.fixture(scope="module")
def ship():
    return standin()


def _hybrid(ship, **opts):
    ap = make_kb_hybrid(ship, {"grid": GRID, "identify": False, **opts})
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, ship.U0))
    return ap


class _Feed:
    """Steps an autopilot in ship time, one KB period (10 steps of 0.2 s) at a time."""

    def __init__(self, ap):
        self.ap, self.t = ap, 0.0

    def periods(self, n, psi=0.0, r=0.0, u=None, psi_set=0.0):
        ap = self.ap
        for _ in range(n * ap.n_kb):
            ap.step(self.t, Measurement(psi, r, 0.0, u), psi_set)
            self.t += ap.dt


def test_the_speed_filter_starts_on_the_third_steady_period_and_is_first_order(ship):
    """``schedule``: on a steady course (the state in the zero region, the order still) the
    filtered speed is the measured one from the ``STEADY_PERIODS``-th period on (3), then a
    first-order filter with ``a = grid.dt / schedule_tau`` per KB period (2 s / 30 s):
    ``u_m = u1 + (u0 - u1) (1 - a)^m`` after a step of the measured speed from u0 to u1."""
    ap = _hybrid(ship, schedule=True, schedule_tol=0.5)     # tol 0.5: no rebuild here
    U = ship.U0
    f = _Feed(ap)
    assert STEADY_PERIODS == 3 and SCHED_TAU == 30.0
    f.periods(2, u=U)
    assert ap._u_on is None                                  # two steady periods: not yet
    f.periods(1, u=U)
    assert ap._u_on == U
    a = 2.0 / 30.0
    for m in range(1, 9):
        f.periods(1, u=0.9 * U)
        assert ap._u_on == pytest.approx(0.9 * U + 0.1 * U * (1 - a) ** m, rel=1e-12)
    assert ap.sched_log == [] and ap.rebuilds == 0            # 10 % is within tol 0.5
    u = ap._u_on
    f.periods(1, u=0.0)                                      # no speed measured: not taken
    assert ap._u_on == u
    f.periods(1, u=0.5)                                      # a slow ship's 0.5 m/s is
    assert ap._u_on == pytest.approx(u + a * (0.5 - u), rel=1e-12)


def test_a_turns_speed_loss_does_not_feed_the_filter_and_restarts_the_count(ship):
    """In a turn (40 deg off the set course, turning at 0.5 deg/s) at 0.8 U0 the filtered speed
    does not move and the steady count is 0; back on course the filter waits for three steady
    periods again; a measured speed of 0 (no log) is not taken either."""
    ap = _hybrid(ship, schedule=True, schedule_tol=0.5)
    U = ship.U0
    f = _Feed(ap)
    f.periods(3, u=U)
    assert ap._u_on == U
    f.periods(30, psi=40 * DEG, r=0.5 * DEG, u=0.8 * U)
    assert ap._u_on == U and ap._steady == 0 and ap.k_now > 0
    f.periods(1, u=0.8 * U)
    f.periods(1, u=0.8 * U)
    assert ap._u_on == U                              # on course, but only two periods yet
    for _ in range(5):
        f.periods(1, u=0.0)
    assert ap._u_on == U                              # no speed measured: nothing learnt
    f.periods(1, u=0.9 * U)
    assert ap._u_on == pytest.approx(U - 0.1 * U * 2.0 / 30.0, rel=1e-12)


def test_a_filter_time_constant_below_the_period_takes_the_speed_at_once(ship):
    """``schedule_tau`` below the KB period: the filter gain is clamped at 1 (the measured
    speed itself), not above (which would overshoot)."""
    ap = _hybrid(ship, schedule=True, schedule_tol=0.5, schedule_tau=0.5)
    U = ship.U0
    f = _Feed(ap)
    f.periods(3, u=U)
    f.periods(1, u=0.9 * U)
    assert ap._u_on == pytest.approx(0.9 * U, rel=1e-12)


def test_without_schedule_no_speed_is_filtered(ship):
    ap = _hybrid(ship)
    f = _Feed(ap)
    f.periods(6, u=0.9 * ship.U0)
    assert ap._u_on is None and ap.sched_log == []


def test_the_simple_switch_rule_is_kb_whenever_it_has_a_decision():
    """``rule="simple"`` (docs/borkowski.md §5): KB whenever the knowledge base has a finite
    decision, FL when it has none, at once and from either mode, with no counters."""
    from coursekeeper.kb.region import INF
    from coursekeeper.kb.switching import FL, KB, Switch
    sw = Switch(rule="simple")
    assert sw.mode == FL
    assert sw.update(7, 6) == KB                 # one period with a decision: KB at once
    assert sw.update(9, 9) == KB                 # no progress: the paper's rule would count
    assert sw.update(9, int(INF)) == FL          # no decision: FL at once
    assert sw.update(9, 9) == KB
    assert sw.n_switches == 3


def test_the_switch_counts_five_periods_from_each_hand_over():
    """The paper's counters (n_pr-LF = n_LF-pr = 5) start from zero at each hand-over: after
    FL -> KB, five periods without progress (the index not reduced, not close) hand back to FL;
    after KB -> FL, five periods whose KB decision would reduce the index hand over to KB.  A
    decision that only keeps the index (``kmin == k``) is no progress."""
    from coursekeeper.kb.switching import FL, KB, Switch
    sw = Switch()
    for k in range(30, 26, -1):
        assert sw.update(k, k - 1) == FL
    assert sw.update(26, 25) == KB and sw.n_switches == 1
    for _ in range(4):                          # 26 again and again: no progress, not close
        assert sw.update(26, 25) == KB
    assert sw.update(26, 25) == FL and sw.n_switches == 2
    for _ in range(4):
        assert sw.update(26, 25) == FL
    assert sw.update(26, 25) == KB
    sw = Switch()
    for _ in range(12):
        assert sw.update(8, 8) == FL            # a decision that keeps the index: no progress
    assert sw.n_switches == 0


def test_close_to_the_zero_region_is_index_one_by_default():
    """``k_close`` defaults to 1: a KB state stuck at index 1 is close (the KB keeps steering),
    one stuck at index 2 is not (FL after five periods)."""
    from coursekeeper.kb.switching import FL, KB, Switch
    sw = Switch(start=KB)
    for _ in range(12):
        assert sw.update(1, 1) == KB
    sw = Switch(start=KB)
    assert sw.update(2, 2) == KB                # the first index is progress (from INF)
    for _ in range(4):
        assert sw.update(2, 2) == KB
    assert sw.update(2, 2) == FL


@pytest.mark.parametrize("args, words", [((0, 5), "n_pr_lf=0"), ((5, 0), "n_lf_pr=0"),
                                         ((5, 5, -1), "k_close=-1"),
                                         ((5, 5, 1, "any"), "rule = 'any'"),
                                         ((5, 5, 1, "paper", "PR"), "start = 'PR'"),
                                         ((5, 5, 1, "paper", "FL", "now"), "fl_progress = 'now'")])
def test_the_switch_names_a_bad_setting(args, words):
    from coursekeeper.errors import ConfigError
    from coursekeeper.kb.switching import Switch
    with pytest.raises(ConfigError, match=words):
        Switch(*args)


def test_the_switchs_smallest_settings_are_accepted():
    from coursekeeper.kb.switching import FL, KB, Switch
    sw = Switch(1, 1, 0, fl_progress="measured")
    assert sw.update(3, 2) == KB                # one period of progress suffices
    assert sw.update(3, 2) == FL                # one without


def test_the_hybrid_comes_to_a_new_course_fl_first_then_the_kb(ship):
    """A 60 deg alteration of the stand-in under the hybrid (identification off; 0.9 s of
    ship simulation), the set course beyond the cube's +-30 deg.  The ship comes to the new
    course (0.5 deg band by 150 s: the reference turns at most 0.5 deg/s, 120 s for 60 deg;
    overshoot below 1 deg); FL steers while the heading error is off the cube, the KB from one
    hand-over on to the end, bumplessly (its first order at most one decision away from the
    rudder angle).  The KB decides at t = 0, 2, 4, ... s (``grid.dt``) and holds its order in
    between: while it steers, the order changes only at multiples of 2 s."""
    from coursekeeper.engine import Scenario, simulate
    ap = make_kb_hybrid(ship, {"grid": GRID, "identify": False})
    sc = Scenario(duration=260.0, dt=0.2, course_changes=((0.0, 0.0), (4.0, 60 * DEG)))
    res = simulate(ship, ap, sc)
    t, e = res.t, res["psi"] - 60 * DEG
    assert np.all(np.abs(e[t >= 150.0]) <= 0.5 * DEG)
    assert e.max() <= 1.0 * DEG
    mode = res["ap.mode_kb"]
    assert np.all(mode[t < 20.0] == 0.0) and np.all(mode[t > 150.0] == 1.0)
    assert [m for _, m, _, _ in ap.switch_log] == ["KB"]
    (t_kb, _, before, after), = ap.switch_log
    g = ap.ctl.kb.grid
    k = int(round(t_kb / 0.2))
    assert abs(after - res["delta"][k]) <= max(abs(m) for m in g.m) * g.step_dec + 1e-9
    assert before == res["delta_c"][k - 1] and after == res["delta_c"][k]
    # the FL adapts its estimates while it steers, and (adapt_fl_in_kb off) not while the KB does
    b_hat = res["ap.b_hat"]
    assert np.ptp(b_hat[(t > 4.0) & (t < t_kb)]) > 0
    assert np.ptp(b_hat[t > t_kb + 0.2]) == 0
    dc = res["delta_c"]
    i = np.nonzero(np.diff(dc))[0] + 1
    i = i[(mode[i] == 1.0) & (mode[i - 1] == 1.0)]
    assert i.size >= 5
    assert np.allclose(t[i] / 2.0, np.round(t[i] / 2.0), atol=1e-9)


def test_the_kb_looks_up_the_observers_state():
    """The KB is fed from the heading observer, not the raw gyro: one step after a 10 deg jump
    of the measured heading (from rest on course) the observer's heading has moved by
    ``l_psi`` = 0.3 of it, and the region index is that of the observer's state."""
    ship = standin()
    ap = _hybrid(ship)
    jump = 10 * DEG
    ap.step(0.0, Measurement(jump, 0.0, 0.0, ship.U0), 0.0)
    assert ap.obs.psi == pytest.approx(0.3 * jump, rel=1e-12)
    assert ap.k_now == ap.ctl.region_of(ap.obs.r, 0.3 * jump, 0.0)
    assert ap.k_now != ap.ctl.region_of(0.0, jump, 0.0)


def test_a_new_set_course_restarts_the_fl_at_the_ships_state(ship):
    """While FL steers, a new set course restarts the FL bumplessly at the ship's state: the
    first order after it is the measured rudder angle (5 deg), whatever the heading (3 deg)."""
    ap = _hybrid(ship)
    ap.step(0.0, Measurement(0.0, 0.0, 0.0, ship.U0), 0.0)
    assert ap.mode == "FL"
    out = ap.step(0.2, Measurement(3 * DEG, 0.1 * DEG, 5 * DEG, ship.U0), 10 * DEG)
    assert out == pytest.approx(5 * DEG, abs=1e-12)
    out = ap.step(0.4, Measurement(3 * DEG, 0.1 * DEG, 5 * DEG, ship.U0), 10 * DEG)
    assert out != pytest.approx(5 * DEG, abs=1e-6)     # then the FL steers to the new course


def test_fl_start_rebuilds_are_tried_at_the_first_kb_period_of_an_fl_phase_only(ship):
    """``rebuild_at="fl-start"``: a rebuild is tried only at the first KB period (every 2 s)
    after a set-course change while FL steers, not at the following ones nor before."""
    ap = make_kb_hybrid(ship, {"grid": GRID, "rebuild_at": "fl-start"})
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, ship.U0))
    tried: list[float] = []
    ap._maybe_rebuild = tried.append
    t, psi_set = 0.0, 0.0
    for k in range(40):                       # 8 s: KB periods at 0, 2, 4, 6 s
        if k == 2:
            psi_set = 50 * DEG                # at 0.4 s: FL steers (off the cube)
        ap.step(t, Measurement(0.0, 0.0, 0.0, ship.U0), psi_set)
        t = round(t + 0.2, 9)
    assert ap.mode == "FL" and tried == [2.0]


def test_the_observers_rudder_bias_is_learnt_near_course_only(ship):
    """The integral action's bias is learnt while the last Region index is at most
    ``INTEGRAL_K`` = 2 (near course), not at 3 (a turn, where the model's errors would wind it
    up): a rate innovation moves it at index 2 only."""
    from coursekeeper.kb.autopilots import INTEGRAL_K
    assert INTEGRAL_K == 2
    moved = {}
    for k in (2, 3):
        ap = _hybrid(ship)
        ap.k_now = k
        ap.step(0.0, Measurement(0.0, 0.1 * DEG, 0.0, ship.U0), 0.0)
        moved[k] = ap.obs.d != 0.0
    assert moved == {2: True, 3: False}


def test_without_the_observer_the_kb_looks_up_the_raw_measurements(ship):
    ap = _hybrid(ship, observer=False)
    assert ap.obs is None
    out = ap.step(0.0, Measurement(10 * DEG, 0.2 * DEG, 0.0, ship.U0), 0.0)
    assert np.isfinite(out) and ap.k_now == ap.ctl.region_of(0.2 * DEG, 10 * DEG, 0.0)


def test_the_dither_is_added_to_every_order(ship):
    """``dither_deg=0.5``: a random telegraph of +-0.5 deg is added to the FL's orders
    (the same measurements fed to a hybrid without dither give the orders without it), within
    the 35 deg rudder limit."""
    ap, plain = _hybrid(ship, dither_deg=0.5), _hybrid(ship)
    out, ref = [], []
    for k in range(100):
        m = Measurement(2 * DEG, 0.05 * DEG, 1 * DEG, ship.U0)
        out.append(ap.step(0.2 * k, m, 50 * DEG))
        ref.append(plain.step(0.2 * k, m, 50 * DEG))
    assert ap.mode == plain.mode == "FL"
    out, ref = np.array(out), np.array(ref)
    free = np.abs(ref) <= 34.5 * DEG
    diff = out - ref
    assert free.sum() >= 20 and np.allclose(np.abs(diff[free]), 0.5 * DEG, rtol=1e-9)
    assert np.all(np.abs(out) <= 35 * DEG + 1e-12) and np.any(out[~free] == 35 * DEG)


def test_the_identifier_is_fed_every_step_and_logged_every_kb_period(ship):
    """With ``identify`` (the time-scale identifier) every KB period appends one entry to
    ``id_history`` with the scale's 95 % interval widened and plain (the plain one inside);
    identities: those are the identifier's own, and it was fed the measured rate and rudder
    (a twin fed them directly holds the same data)."""
    ap = make_kb_hybrid(ship, {"grid": GRID})
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, ship.U0))
    idf = ap.idf
    twin = type(idf)(ap.prior, ap.dt, window_s=2.0, forget=ap.id_forget, pe_min=ap.id_pe_min)
    n = 40 * ap.n_kb
    w = 2 * np.pi / 60.0
    for k in range(n):
        t = 0.2 * k
        r, d = 0.2 * DEG * np.sin(w * t), 5 * DEG * np.sin(w * t + 1.0)
        ap.step(t, Measurement(0.2 * DEG / w * (1 - np.cos(w * t)), r, d, ship.U0), 0.0)
        twin.update(r, d, ship.U0)
    assert [h[0] for h in ap.id_history] == pytest.approx(np.arange(40) * 2.0)
    ci = ap.id_history[-1][-1]
    assert len(ci) == 5 and ci[0] <= ci[2] <= ci[3] <= ci[1]
    assert ci == (*idf.interval(), *idf.interval(widen=False), idf.lag1())
    assert len(idf._rows) >= 30
    assert len(twin._rows) == len(idf._rows)
    for (xa, ya), (xb, yb) in zip(twin._rows, idf._rows):
        assert np.array_equal(xa, xb) and np.array_equal(ya, yb)


def test_the_steady_policy_never_tries_an_immediate_rebuild(ship):
    """``rebuild_at="steady"`` (default) builds in the background at safe moments only: the
    immediate rebuild of the other policies is never tried, not even at an FL start."""
    ap = make_kb_hybrid(ship, {"grid": GRID})
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, ship.U0))
    tried: list[float] = []
    ap._maybe_rebuild = tried.append
    for k in range(40):
        ap.step(0.2 * k, Measurement(0.0, 0.0, 0.0, ship.U0), 50 * DEG if k >= 2 else 0.0)
    assert ap.mode == "FL" and tried == []


@pytest.mark.parametrize("opts, checked", [({}, True), ({"identify": False}, False),
                                           ({"identify": False, "schedule": True}, True),
                                           ({"rebuild_at": "fl"}, False)])
def test_the_background_rebuild_is_looked_at_every_kb_period_when_it_can_happen(ship, opts,
                                                                               checked):
    """The steady policy's background build (and the speed schedule, which goes through it) is
    looked at once per KB period (t = 0, 2, 4 s), before the decision, with the ship time;
    never without identification (or with another policy) and without the schedule."""
    ap = make_kb_hybrid(ship, {"grid": GRID, **opts})
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, ship.U0))
    seen: list[float] = []
    ap._steady_rebuild = seen.append
    for k in range(25):
        ap.step(0.2 * k, Measurement(0.0, 0.0, 0.0, ship.U0), 0.0)
    assert seen == (pytest.approx([0.0, 2.0, 4.0]) if checked else [])


def test_a_kb_to_fl_hand_over_restarts_the_fl_at_the_ships_state(ship):
    """The ``kb`` rule (KB whenever it has a decision): on course the KB steers; a heading 50
    deg off (beyond the cube: no decision) hands over to FL at the next KB period, bumplessly (the
    FL's first order is the measured rudder angle, 4 deg), and with ``rebuild_at="fl-start"`` a
    rebuild is tried at that period."""
    ap = make_kb_hybrid(ship, {"grid": GRID, "rule": "simple", "rebuild_at": "fl-start"})
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, ship.U0))
    tried: list[float] = []
    ap._maybe_rebuild = tried.append
    for k in range(10):
        ap.step(0.2 * k, Measurement(0.0, 0.0, 0.0, ship.U0), 0.0)
    assert ap.mode == "KB" and tried == []
    off = Measurement(50 * DEG, 0.2 * DEG, 4 * DEG, ship.U0)
    for k in range(10, 20):                 # the observer's heading follows in a few steps
        ap.step(0.2 * k, off, 0.0)
    assert ap.mode == "KB"                  # (decided at 2 s, on the observer's 15 deg)
    out = ap.step(4.0, off, 0.0)
    assert ap.mode == "FL" and out == pytest.approx(4 * DEG, abs=1e-12) and tried == [4.0]


@pytest.mark.parametrize("adapt", [False, True])
def test_the_fl_adapts_while_the_kb_steers_only_if_asked(ship, adapt):
    """``adapt_fl_in_kb``: the FL's estimates move while the KB steers (fed the measured
    heading, rate and rudder towards the set course), or stay put (default)."""
    ap = make_kb_hybrid(ship, {"grid": GRID, "rule": "simple", "identify": False,
                               "adapt_fl_in_kb": adapt})
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, ship.U0))
    b0, th0 = ap.law.b_hat, ap.law.theta.copy()
    for k in range(30):
        ap.step(0.2 * k, Measurement(5 * DEG, 0.1 * DEG, 2 * DEG, ship.U0), 0.0)
        assert ap.mode == "KB"
    moved = ap.law.b_hat != b0 or not np.array_equal(ap.law.theta, th0)
    assert moved == adapt


def test_the_full_identifier_logs_no_scale_interval(ship):
    """``id_model="full"`` (f and b free) has no time-scale interval: its history entries carry
    None there."""
    ap = make_kb_hybrid(ship, {"grid": GRID, "id_model": "full"})
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, ship.U0))
    _Feed(ap).periods(3, psi=1 * DEG, r=0.05 * DEG, u=ship.U0)
    assert len(ap.id_history) == 3 and all(h[-1] is None for h in ap.id_history)


def test_the_region_of_a_node_is_the_cubes_value_there_edges_included(ship):
    """``region_of`` at a grid node reads the cube at that node, the first and last nodes of
    every axis included (they are on the grid); half a step beyond an edge is off it (INF)."""
    from coursekeeper.kb.region import INF
    ctl = make_kb_hybrid(ship, {"grid": GRID, "identify": False}).ctl
    kb = ctl.kb
    g, cube = kb.grid, kb.region
    R, E, D = g.r_nodes(), g.e_nodes(), g.d_nodes()
    for j, k, l in [(0, 0, 0), (g.n_r - 1, g.n_e - 1, g.n_d - 1), (0, g.n_e // 2, g.n_d - 1),
                    (g.n_r // 2, 0, g.n_d // 2), (g.n_r // 2, g.n_e // 2, 0)]:
        assert ctl.region_of(R[j], E[k], D[l]) == cube[j, k, l]
    assert ctl.region_of(R[0] - 0.6 * g.dr, E[g.n_e // 2], D[0]) == INF
    assert ctl.region_of(R[-1] + 0.6 * g.dr, E[g.n_e // 2], D[0]) == INF
    assert ctl.region_of(R[0], E[g.n_e // 2], D[-1] + 0.6 * g.ddelta) == INF


def test_the_held_rudder_rate_is_the_bilinear_read_of_its_table(ship):
    """``R(r, delta; m = 0)`` between nodes is the bilinear interpolation of the table's four
    corner values (computed here by hand), in the first cells too, exact at the nodes; beyond
    the last node it is clamped to the edge (the edge value, not extrapolated)."""
    ctl = make_kb_hybrid(ship, {"grid": GRID, "identify": False}).ctl
    g, tb = ctl.kb.grid, ctl.kb.tables
    R0 = tb.R[:, :, list(g.m).index(0)]
    r_n, d_n = g.r_nodes(), g.d_nodes()

    def hand(j, l, wr, wd):
        a, b, c, e = R0[j, l], R0[j + 1, l], R0[j, l + 1], R0[j + 1, l + 1]
        return (1 - wr) * (1 - wd) * a + wr * (1 - wd) * b + (1 - wr) * wd * c + wr * wd * e

    for j, l in [(g.n_r // 3, g.n_d // 3), (0, 0)]:
        r, d = r_n[j] + 0.3 * g.dr, d_n[l] + 0.7 * g.ddelta
        got = ctl._held_rate(np.array([r, r_n[j]]), np.array([d, d_n[l]]))
        assert got[0] == pytest.approx(hand(j, l, 0.3, 0.7), rel=1e-9, abs=1e-15)
        assert got[1] == pytest.approx(R0[j, l], rel=1e-12)
    out = ctl._held_rate(np.array([r_n[-1] + 0.5 * g.dr, r_n[1]]),
                         np.array([d_n[1], d_n[-1] + 0.5 * g.ddelta]))
    assert out == pytest.approx([R0[-1, 1], R0[1, -1]], rel=1e-12)


def test_the_literal_j_is_the_papers_printed_cost():
    """``j_mode="literal"``: ``j_i = e'_i^2 + lam (r / rate_max)^2 delta'_i^2`` as printed
    (Borkowski eq 10), evaluated here by hand at three predicted states."""
    from coursekeeper.kb.controller import KBController
    ship = standin()
    kb = make_kb_hybrid(ship, {"grid": GRID, "identify": False}).ctl.kb
    ctl = KBController(kb, 2.5 * DEG, j_mode="literal", lam=0.5)
    X = np.array([[0.1 * DEG, 2 * DEG, 5 * DEG], [0.0, -1 * DEG, -10 * DEG],
                  [-0.2 * DEG, 0.5 * DEG, 20 * DEG]])
    r = 1.5 * DEG
    hand = X[:, 1] ** 2 + 0.5 * (1.5 / 2.5) ** 2 * X[:, 2] ** 2
    assert ctl._J(r, 0.0, X, None) == pytest.approx(hand, rel=1e-12)
