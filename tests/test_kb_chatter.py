"""Course keeping without rudder chatter (issue 9, items 1-2): the change-weighted J and the
fine orders on hand-made tables (closed-form minimiser), the readings selectable, and on the
Mariner's 90/90 deg experiment: no chatter and no standing offset with the defaults, the
targets against the best FL, the old readings still chattering."""
import numpy as np
import pytest

from coursekeeper.errors import ConfigError
from coursekeeper.kb.controller import J_MODES, ORDERS, KBController
from coursekeeper.kb.region import INF, KnowledgeBase
from coursekeeper.kb.tables import Grid, Tables
from coursekeeper.metrics import compute_metrics
from coursekeeper.units import DEG, wrap_pi

G = Grid(r_max=0.1 * DEG, dr=0.05 * DEG, e_max=2 * DEG, de=0.5 * DEG, delta_max=5 * DEG,
         ddelta=2.5 * DEG, m=(-1, 0, 1), r0=0.0, e0=0.0, delta0=0.0)


def linear_kb():
    """Tables linear in the order: r unchanged, rudder goes to the order, heading moves by
    m_i nodes; Region 0 around (r = 0, e = 0, any rudder)."""
    shp = (G.n_r, G.n_d, G.n_dec)
    R = np.broadcast_to(G.r_nodes()[:, None, None], shp).copy()
    D = np.broadcast_to(G.orders(G.d_nodes())[None], shp).copy()
    P = np.broadcast_to(np.asarray(G.m, float)[None, None, :] * G.de, shp).copy()
    reg = np.full(G.shape, INF, np.int32)
    reg[2, 2:7, :] = 0
    return KnowledgeBase(Tables(G, R, P, D, np.ones(shp, bool)), reg)


def test_fine_orders_minimise_the_change_weighted_j():
    """J(mu) = ((e + mu de)/e0)^2 + lam (mu ddelta / delta0)^2 has its minimum at
    mu* = -(e de / e0^2) / (de^2 / e0^2 + lam (ddelta/delta0)^2); the fine order is the grid
    point nearest to it, where the 2.5 deg decisions of eq (3) can only hold (dead band)."""
    kb, lam, e = linear_kb(), 1.0, 0.25 * DEG
    ctl = KBController(kb, 2.5 * DEG, lam=lam, tau=0.0, fine_step=0.1 * DEG)
    e0, d0 = max(G.e0, G.de), max(G.delta0, G.ddelta)
    mu = -(e * G.de / e0 ** 2) / (G.de ** 2 / e0 ** 2 + lam * (G.ddelta / d0) ** 2)
    expect = round(mu * G.ddelta / (0.1 * DEG)) * 0.1 * DEG
    d = ctl.decide(0.0, e, 0.0)
    assert d.rule == "J" and d.order == pytest.approx(expect, abs=1e-12)
    assert abs(d.order) < G.ddelta and d.order != 0.0
    rel = KBController(kb, 2.5 * DEG, lam=lam, tau=0.0, orders="relative").decide(0.0, e, 0.0)
    assert rel.order == 0.0


def test_change_weighted_j_holds_the_rudder_the_ship_needs():
    """On course with 2.5 deg of rudder (as if the ship needed it), lambda on the change holds
    it; lambda on the rudder itself pulls it toward zero."""
    kb = linear_kb()
    hold = KBController(kb, 2.5 * DEG, tau=0.0).decide(0.0, 0.0, 2.5 * DEG)
    assert hold.order == pytest.approx(2.5 * DEG, abs=1e-12)
    pull = KBController(kb, 2.5 * DEG, j_mode="lookahead", tau=0.0).decide(0.0, 0.0, 2.5 * DEG)
    assert pull.order < 2.5 * DEG - 0.05 * DEG
    # the J vector of eq (10) is the stated formula on the table predictions
    ctl = KBController(kb, 2.5 * DEG, lam=3.0, tau=20.0, orders="relative")
    d = ctl.decide(0.02 * DEG, 0.3 * DEG, 2.5 * DEG)
    X = kb.tables.predict(np.array([0.02 * DEG]), np.array([2.5 * DEG]))[0]
    e1 = 0.3 * DEG + X[:, 1]
    J = ((e1 + 20.0 * X[:, 0]) / 0.5 / DEG) ** 2 + 3.0 * ((X[:, 2] - 2.5 * DEG) / 2.5 / DEG) ** 2
    np.testing.assert_allclose(d.J, J, rtol=1e-9)


def test_every_reading_is_selectable_and_bad_ones_are_refused():
    kb = linear_kb()
    for j in J_MODES:
        for o in ORDERS:
            d = KBController(kb, 2.5 * DEG, j_mode=j, orders=o).decide(0.0, 0.25 * DEG, 0.0)
            assert d.rule == "J" and abs(d.order) <= G.ddelta
    for bad in ({"orders": "absolute"}, {"fine_step": 0.0}, {"fine_step": 10 * DEG},
                {"j_mode": "bogus"}):
        with pytest.raises(ConfigError):
            KBController(kb, 2.5 * DEG, **bad)


# ---- the Mariner's 90/90 deg experiment ----------------------------------------------------
@pytest.fixture(scope="module")
def mariner():
    from coursekeeper.kb.autopilots import identified_model
    from coursekeeper.kb.tables import build_tables
    from coursekeeper.models import get_ship
    from coursekeeper.reproduce.borkowski import _scenario
    from coursekeeper.steering import SteeringGear
    ship = get_ship("mariner")
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    prior = identified_model(ship, gear)
    kb = KnowledgeBase.build(build_tables(prior, Grid(), gear))
    kb30 = KnowledgeBase.build(build_tables(prior, Grid(e_max=30 * DEG, r_max=1.0 * DEG), gear))
    return ship, gear, prior, kb, kb30, _scenario(gear)


def _run(mariner, who, ref=(0.06, 0.5), kb30=False, **opts):
    from coursekeeper.engine import simulate
    from coursekeeper.kb.autopilots import default_reference, make_fl_adaptive, make_kb_hybrid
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
