"""Borkowski decision rule (§2.3) on hand-made cubes, FL adaptive law (§2.4): RBF convergence
under persistent excitation, projection of b-hat; switching counters; bumpless transfer;
the hybrid settling faster than FL on the standard 90-deg experiment; on it, no rudder chatter
and no standing offset (issue 9), the targets against the best FL, the old readings still
chattering when selected."""
import numpy as np
import pytest

from coursekeeper.errors import ConfigError
from coursekeeper.kb.controller import KBController
from coursekeeper.kb.fl import FLAdaptive, FLGains
from coursekeeper.kb.model import NorrbinYaw, rbf_features
from coursekeeper.kb.region import INF, KnowledgeBase
from coursekeeper.kb.switching import FL, KB, Switch
from coursekeeper.kb.tables import Grid, Tables
from coursekeeper.metrics import compute_metrics
from coursekeeper.reference import ReferenceModel3
from coursekeeper.units import DEG, wrap_pi

G = Grid(r_max=0.1 * DEG, dr=0.05 * DEG, e_max=2 * DEG, de=0.5 * DEG, delta_max=5 * DEG,
         ddelta=2.5 * DEG, m=(-1, 0, 1), r0=0.0, e0=0.0, delta0=0.0)


def hand_kb(values):
    """Tables: r unchanged, rudder goes to the order, heading moves by m_i nodes; cube by hand."""
    shp = (G.n_r, G.n_d, G.n_dec)
    R = np.broadcast_to(G.r_nodes()[:, None, None], shp).copy()
    D = np.broadcast_to(G.orders(G.d_nodes())[None], shp).copy()
    P = np.broadcast_to(np.asarray(G.m, float)[None, None, :] * G.de, shp).copy()
    tb = Tables(G, R, P, D, np.ones(shp, bool))
    reg = np.full(G.shape, INF, np.int32)
    for (j, k, l), v in values.items():
        reg[j, k, l] = v
    return KnowledgeBase(tb, reg)


def test_far_from_zero_tie_broken_by_kstar():
    # from (r=0, e=0, delta=0): decision i -> node (j=2, k=4+m_i, l=2+m_i)
    kb = hand_kb({(2, 3, 1): 3, (2, 4, 2): 2, (2, 5, 3): 2, (2, 6, 4): 1})
    d = KBController(kb, 2.5 * DEG).decide(0.0, 0.0, 0.0)
    assert list(d.K) == [3, 2, 2] and d.kmin == 2
    assert d.rule == "K*" and list(d.Kstar) == [0, 0, 1]
    assert d.i == 2 and d.order == pytest.approx(2.5 * DEG)


def test_unique_min_k_wins_over_j():
    kb = hand_kb({(2, 3, 1): 2, (2, 4, 2): 3, (2, 5, 3): 3})
    d = KBController(kb, 2.5 * DEG).decide(0.0, 0.0, 0.0)
    assert d.rule == "K" and d.i == 0


def test_near_zero_region_j_selects():
    # e = +0.5 deg: decisions lead to e' = 0, 0.5, 1.0 deg (k = 4, 5, 6)
    kb = hand_kb({(2, 4, 1): 0, (2, 5, 2): 0, (2, 6, 3): 1})
    ctl = KBController(kb, 2.5 * DEG, j_mode="lookahead", lam=0.1, tau=0.0)
    d = ctl.decide(0.0, 0.5 * DEG, 0.0)
    assert d.rule == "J" and d.kmin == 0 and d.i == 0       # back on course beats rudder cost
    # literal J of the paper: e'^2 + lam (r/rate_max)^2 delta'^2 -> same choice here
    d2 = KBController(kb, 2.5 * DEG, j_mode="literal").decide(0.0, 0.5 * DEG, 0.0)
    assert d2.i == 0
    # a large rudder weight with j_slack = 1 prefers no rudder even off course
    d3 = KBController(kb, 2.5 * DEG, lam=100.0, tau=0.0, j_slack=1).decide(0.0, 0.5 * DEG, 0.0)
    assert d3.i == 1


def test_off_grid_gives_no_decision_and_heading_wraps():
    kb = hand_kb({})
    d = KBController(kb, 2.5 * DEG).decide(0.0, 0.0, 0.0)
    assert d.i == -1 and d.rule == "none" and not np.isfinite(d.order)
    kb = hand_kb({(2, 4, 2): 0, (2, 3, 1): 1, (2, 5, 3): 1})
    # 360 deg off is on course
    assert KBController(kb, 2.5 * DEG).decide(0.0, 2 * np.pi, 0.0).kmin == 0
    with pytest.raises(ConfigError):
        KBController(kb, 2.5 * DEG, j_mode="bogus")


def _run_fl(law, model, psi_set_fn, t0, T, state, h=0.2):
    psi, r, d = state
    for k in range(int(round(t0 / h)), int(round((t0 + T) / h))):
        dc = law.command(psi, r, d, psi_set_fn(k * h))
        for _ in range(2):        # rudder servo 2.5 deg/s, then yaw (Euler at h/2)
            d += h / 2 * np.clip((dc - d) / 1.0, -2.5 * DEG, 2.5 * DEG)
            r += h / 2 * model.rdot(r, d)
            psi += h / 2 * r
    return psi, r, d


def test_rbf_approximator_converges_on_norrbin_nonlinearity():
    """Persistent excitation (set course switching +-20 deg every 200 s), gain known:
    f_hat(r) -> f(r) = -(n3 r^3 + n1 r)/T on the visited range, monotonically."""
    model = NorrbinYaw(K=0.05, T=20.0, n1=1.0, n3=15000.0)
    gains = FLGains(gamma=1e-3, gamma_b=0.0, b0=model.b)
    ref = ReferenceModel3(omega=0.05, zeta=1.0, r_max=0.5 * DEG, a_max=0.05 * DEG)
    law = FLAdaptive(35 * DEG, 0.2, gains, ref)
    rr = np.linspace(-0.4, 0.4, 9) * DEG
    scale = np.max(np.abs(model.f(rr)))
    def err():
        f_hat = rbf_features(rr, law.centres, law.sigma) @ law.theta
        return np.max(np.abs(f_hat - model.f(rr))) / scale
    assert err() == pytest.approx(1.0)
    square = lambda t: 20 * DEG if (t // 200) % 2 == 0 else -20 * DEG
    st = _run_fl(law, model, square, 0.0, 1000.0, (0.0, 0.0, 0.0))
    e1 = err()
    _run_fl(law, model, square, 1000.0, 3000.0, st)
    e2 = err()
    assert e2 < e1 < 0.8 and e2 < 0.3


def test_projection_keeps_gain_estimate_positive():
    gains = FLGains(gamma_b=1.0, b0=2e-4, b_min=1e-4)
    law = FLAdaptive(35 * DEG, 0.2, gains, None)
    seen = []
    # heading far to port, rudder to starboard: delta * s < 0 drives b down
    for _ in range(2000):
        law.command(-0.5, -0.01, 0.3, 0.0)
        seen.append(law.b_hat)
    assert min(seen) >= 1e-4 and law.b_hat == pytest.approx(1e-4)


def test_fl_reinit_is_bumpless():
    gains = FLGains(b0=0.002)
    law = FLAdaptive(35 * DEG, 0.2, gains, ReferenceModel3(0.06, 1.0, 0.5 * DEG, 0.5 * DEG))
    law.theta[:] = np.linspace(0.001, -0.001, gains.m)
    law.reinit(1.0, 0.3 * DEG, 7 * DEG)
    dc = law.command(1.0, 0.3 * DEG, 7 * DEG, 2.0, adapt=False)
    assert dc == pytest.approx(7 * DEG, abs=1e-9)


def test_switch_counters_paper_rule():
    sw = Switch(5, 5, k_close=1)
    assert sw.mode == FL
    # FL -> KB needs 5 consecutive periods whose KB decision lowers the index
    for k in (30, 29, 28, 27):
        assert sw.update(k, k - 1) == FL
    assert sw.update(26, 27) == FL          # decision would not reduce: counter reset
    for k in (25, 24, 23, 22):
        assert sw.update(k, k - 1) == FL
    assert sw.update(21, 20) == KB
    # KB -> FL after 5 periods without progress away from the zero region
    for _ in range(4):
        assert sw.update(10, 9) == KB
    assert sw.update(9, 8) == KB            # progress resets the counter
    for _ in range(4):
        assert sw.update(9, 8) == KB
    assert sw.update(9, 8) == FL
    # close to the zero region counts as fine; no decision hands over at once
    sw = Switch(5, 5, k_close=1, start=KB)
    for _ in range(20):
        assert sw.update(1, 0) == KB
    assert sw.update(3, int(INF)) == FL
    with pytest.raises(ConfigError):
        Switch(0, 5)


@pytest.fixture(scope="module")
def mariner():
    """The Mariner, the paper's gear, the trial-fitted prior, the default knowledge base and
    the previous default's (|e| <= 30 deg, |r| <= 1 deg/s), the 90/90 deg scenario."""
    from coursekeeper.kb.tables import build_tables
    from coursekeeper.kb.trial import identified_model
    from coursekeeper.models import get_ship
    from coursekeeper.reproduce.borkowski import _scenario
    from coursekeeper.steering import SteeringGear
    ship = get_ship("mariner")
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    prior = identified_model(ship, gear)
    kb = KnowledgeBase.build(build_tables(prior, Grid(), gear))
    kb30 = KnowledgeBase.build(build_tables(prior, Grid(e_max=30 * DEG, r_max=1.0 * DEG), gear))
    return ship, gear, prior, kb, kb30, _scenario(gear)


@pytest.fixture(scope="module")
def experiment(mariner):
    from coursekeeper.reproduce.borkowski import _compare, default_reference
    ship, gear, prior, kb, _, sc = mariner
    return _compare(ship, gear, kb, prior, {"ref": default_reference()}, {}, sc)


def test_hybrid_settles_faster_than_fl_on_the_standard_experiment(experiment):
    alts, summ, fl_res, hy_res, ap = experiment
    for a in alts:
        for band in ("1deg", "0.5deg"):
            fl, hy = a["settling_s"]["fl"][band], a["settling_s"]["hybrid"][band]
            assert np.isfinite(hy) and hy < fl
        # against the paper-like slow FL (omega_d = 0.06 rad/s): the KB steers the whole turn
        assert 10.0 <= a["improvement_pct"]["1deg"] <= 60.0
        assert a["overshoot_deg"]["hybrid"] < 1.0
    assert 0.9 < summ["hybrid"]["kb_share"] < 1.0


def test_switches_are_bumpless(experiment):
    _, _, _, hy_res, ap = experiment
    assert ap.switch_log
    g = ap.ctl.kb.grid
    for t, mode, _, after in ap.switch_log:
        k = int(round(t / 0.2))
        delta = hy_res["delta"][k]
        if mode == FL:       # FL starts from the measured rudder angle
            assert after == pytest.approx(delta, abs=1e-9)
        else:                # KB orders are at most one decision away from the rudder angle
            assert abs(after - delta) <= max(abs(m) for m in g.m) * g.step_dec + 1e-9


def test_factories_reject_unknown_options():
    from coursekeeper.autopilots.registry import make_autopilot
    from coursekeeper.models import get_ship
    ship = get_ship("mariner")
    for name in ("fl-adaptive", "kb", "kb-hybrid"):
        with pytest.raises(ConfigError):
            make_autopilot(name, ship, {"bogus": 1})
    ap = make_autopilot("fl-adaptive", ship, {"dt": 0.2})
    assert ap.vectorized is False and ap.name == "fl-adaptive"


def test_observer_keeps_the_kb_steady_under_heavy_sensor_noise(mariner):
    """0.5 deg gyro / 0.05 deg/s rate noise: raw look-ups put the state in the wrong region
    every period; through the observer the hybrid still settles in the 1 deg band first."""
    from coursekeeper.reproduce.borkowski import _compare, _scenario, default_reference
    from coursekeeper.sensors import Sensor
    ship, gear, prior, kb, _, _ = mariner
    sc = _scenario(gear, heading_sensor=Sensor(sigma=0.5 * DEG),
                   rate_sensor=Sensor(sigma=0.05 * DEG))
    alts, *_ = _compare(ship, gear, kb, prior, {"ref": default_reference()}, {}, sc)
    for a in alts:
        assert a["settling_s"]["hybrid"]["1deg"] < a["settling_s"]["fl"]["1deg"]


def _excite(model, idf, T=1500.0, h=0.2, seed=0):
    rng = np.random.default_rng(seed)
    r = d = 0.0
    order = 0.0
    for k in range(int(T / h)):
        if k % 75 == 0:
            order = rng.uniform(-20, 20) * DEG
        d += h * np.clip(order - d, -2.5 * DEG, 2.5 * DEG)
        r += h * model.rdot(r, d)
        idf.update(r, d)


def test_identifier_and_rebuild_under_excitation():
    """Window RLS learns a 1.5x stronger rudder from random-step data; the hybrid then rebuilds
    its tables and cube from the identified model (and only because it predicts better)."""
    from coursekeeper.kb.factories import make_kb_hybrid
    from coursekeeper.kb.model import WindowRLS
    from coursekeeper.kb.trial import ship_model
    from coursekeeper.models import get_ship
    from coursekeeper.steering import SteeringGear
    true = NorrbinYaw(K=0.05 * 1.5, T=20.0, n1=1.0, n3=15000.0 * 1.5)
    ship = get_ship("frigate")
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    prior = ship_model(ship, gear)               # any prior in the FL basis
    prior.theta[:] = 0.0
    prior.b = 0.5 * true.b
    idf = WindowRLS(prior, 0.2, p0=10.0)
    _excite(true, idf, T=3000.0)
    assert idf.model.b == pytest.approx(true.b, rel=0.05)
    grid = Grid(dr=0.05 * DEG, de=0.5 * DEG, e0=1.0 * DEG, r0=0.1 * DEG)
    ap = make_kb_hybrid(ship, {"gear": gear, "model": prior, "grid": grid, "ref": True})
    ap.reset()
    kb_before = ap.ctl.kb
    ap.idf = idf
    ap._maybe_rebuild(100.0)
    assert ap.rebuilds == 1 and ap.ctl.kb is not kb_before
    assert len(ap.rebuild_s) == 1       # its wall time is a figure of bench/kb.py, not a test
    assert ap.ctl.kb.tables.R.max() > kb_before.tables.R.max()   # stronger rudder, faster turns


def _run(mariner, who, ref=(0.06, 0.5), kb30=False, **opts):
    from coursekeeper.engine import simulate
    from coursekeeper.kb.autopilots import default_reference
    from coursekeeper.kb.factories import make_fl_adaptive, make_kb_hybrid
    ship, gear, prior, kb, kb_30, sc = mariner
    o = {"gear": gear, "ref": default_reference(r_max=ref[1] * DEG, omega=ref[0])}
    if who == "fl":
        return simulate(ship, make_fl_adaptive(ship, o), sc)
    return simulate(ship, make_kb_hybrid(ship, {**o, "kb": kb_30 if kb30 else kb,
                                                "model": prior, **opts}), sc)


def _figures(res):
    """Settling (1 deg band) per leg, overshoot, travel and reversals of the whole run, the
    on-course window 1200-1600 s (travel, direction changes > 0.5 deg counted here by hand),
    and the mean heading error of the last 200 s of each leg (deg)."""
    m = compute_metrics(res, 1.0 * DEG)
    d = res["delta"][res.t > 1200.0] / DEG
    piv, sgn, rev = d[0], 0, 0
    for x in d[1:]:          # an independent count: a turn-back by more than 0.5 deg
        if sgn == 0:
            if abs(x - piv) > 0.5:
                sgn, piv = (1 if x > piv else -1), x
        elif sgn * (x - piv) > 0:
            piv = x
        elif abs(x - piv) > 0.5:
            rev, sgn, piv = rev + 1, -sgn, x
    e = wrap_pi(res["psi"] - res["psi_set"]) / DEG
    off = [float(np.mean(e[(res.t > t1 - 200) & (res.t < t1 - 1e-9)])) for t1 in (800, 1600)]
    return {"settle": [lg["settling_s"] for lg in m["legs"]],
            "overshoot": max(lg["overshoot_deg"] for lg in m["legs"]),
            "travel": m["rudder_travel_deg"], "rev": m["rudder_reversals"],
            "on_travel": float(np.sum(np.abs(np.diff(d)))), "on_rev": rev, "offset": off}


def test_no_chatter_no_offset_and_the_targets_against_the_best_fl(mariner):
    """Issue 9's targets, against the FL at its best setting of the sweep (omega_d = 0.1 rad/s,
    r_max = 0.6 deg/s; overshoot under 1 deg), the hybrid with the same FL."""
    fl = _figures(_run(mariner, "fl", ref=(0.1, 0.6)))
    hy = _figures(_run(mariner, "hybrid", ref=(0.1, 0.6)))
    assert fl["overshoot"] <= 1.0
    for f, h in zip(fl["settle"], hy["settle"]):
        assert h <= 0.9 * f                               # >= 10 % faster to the 1 deg band
    assert hy["travel"] <= 2.0 * fl["travel"]
    assert hy["rev"] <= 3 * fl["rev"] + 10
    assert max(abs(x) for x in hy["offset"]) <= 0.1
    assert hy["on_rev"] == 0 and hy["on_travel"] < 10.0   # on course: no chatter
    assert hy["overshoot"] < 1.0


def test_integral_action_removes_the_standing_offset(mariner):
    """Without the rudder-bias estimate the KB holds course off by its model's neutral-rudder
    error; with it the offset is a fraction of that."""
    on = _figures(_run(mariner, "hybrid"))
    off = _figures(_run(mariner, "hybrid", integral=False))
    assert max(abs(x) for x in on["offset"]) <= 0.1
    assert abs(off["offset"][1]) > 0.05
    assert abs(on["offset"][1]) < 0.5 * abs(off["offset"][1])


@pytest.mark.parametrize("opts, kb30", [
    ({"j_mode": "lookahead", "orders": "relative", "integral": False}, True),   # previous default
    ({"j_mode": "literal", "kstar": "literal", "fl_progress": "measured", "orders": "relative",
      "integral": False}, False),                                               # paper-literal
])
def test_the_old_readings_still_chatter_on_course(mariner, opts, kb30):
    """Selected, the previous default and the paper-literal combination behave as before:
    the rudder cycles on course (issue 9 measured 133 reversals, 290 deg in 1200-1600 s)."""
    hy = _figures(_run(mariner, "hybrid", kb30=kb30, **opts))
    assert hy["on_rev"] >= 30 and hy["on_travel"] >= 100.0     # default: 0 and < 10 deg


def _on_course_rms(res, t0=300.0):
    q = res.t >= t0
    return float(np.sqrt(np.mean(res["delta"][q] ** 2))), float(np.sqrt(np.mean(res["r"][q] ** 2)))


def test_no_weave_on_course_under_gyro_noise(mariner):
    """The demo's case (90 deg at 10 s, gyro 0.5 deg, rate sensor 0.05 deg/s, seed 1): the
    change-weighted J without the acceleration of the held rudder makes the rudder the integral
    of e + tau r, undamped by the yaw rate, and the noise keeps the ship weaving on course
    (rudder +-5 deg); with it the hybrid settles before the FL and, on course, uses no more
    rudder than the FL does."""
    from coursekeeper.engine import Scenario, simulate
    from coursekeeper.kb.autopilots import default_reference
    from coursekeeper.kb.factories import make_fl_adaptive, make_kb_hybrid
    from coursekeeper.metrics import compute_metrics
    from coursekeeper.sensors import Sensor
    ship, gear, prior, kb, _, _ = mariner
    sc = Scenario(duration=800.0, dt=0.2, course_changes=((0.0, 0.0), (10.0, 90 * DEG)),
                  steering=gear,
                  heading_sensor=Sensor(sigma=0.5 * DEG), rate_sensor=Sensor(sigma=0.05 * DEG))
    ref = {"ref": default_reference()}
    fl = simulate(ship, make_fl_adaptive(ship, {"gear": gear, **ref}), sc, seed=1)
    runs = {acc: simulate(ship, make_kb_hybrid(ship, {"gear": gear, "kb": kb, "model": prior,
                                                      "accel": acc, **ref}), sc, seed=1)
            for acc in (True, False)}
    d_fl, r_fl = _on_course_rms(fl)
    d_hy, r_hy = _on_course_rms(runs[True])
    d_old, r_old = _on_course_rms(runs[False])
    assert compute_metrics(runs[True])["settling_s"] < compute_metrics(fl)["settling_s"]
    assert d_hy <= d_fl
    assert d_old > 1.5 * d_hy and r_old > 1.5 * r_hy       # the weave of the previous reading


def test_no_swing_on_course_after_the_alterations(experiment):
    """Calm water: after each alteration the rudder comes to rest (no reversal from 200 s after
    the change on), and the reversals of the whole run stay within 3 x the paper-like FL's + 10."""
    from coursekeeper.reproduce.borkowski import _on_course
    _, summ, _, hy_res, _ = experiment
    for t0 in (0.0, 800.0):
        assert _on_course(hy_res, (t0 + 200.0, t0 + 800.0))[1] == 0
    assert summ["hybrid"]["rudder_reversals"] <= 3 * summ["fl"]["rudder_reversals"] + 10
