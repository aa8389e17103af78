"""The knowledge base's trial builders (coursekeeper.kb.trial) pinned: the random-step trial
is the seeded program its docstring states (rebuilt here from numpy's generator), same seed
same log, and the models built from it keep the options they are given; the 1-DOF model is
the least-squares projection of the exact f on the basis."""
import numpy as np
import pytest

from coursekeeper.kb.model import fit_rbf, rbf_features, yaw_model_of
from coursekeeper.kb.trial import identified_model, ship_model, trial_log
from coursekeeper.models import get_ship
from coursekeeper.steering import SteeringGear
from coursekeeper.units import DEG

MARINER = get_ship("mariner")
GEAR = SteeringGear.of(MARINER)


def _program(seed, duration, amp, hold):
    """The step times and orders, drawn as the docstring says (independently of the code)."""
    g = np.random.default_rng(seed)
    times, orders, t = [], [], 0.0
    while t < duration:
        times.append(t)
        orders.append(g.uniform(-amp, amp))
        t += g.uniform(hold[0], hold[1])
    return np.array(times), np.array(orders)


@pytest.mark.parametrize("seed, amp, hold", [(0, 35 * DEG, (10.0, 60.0)),
                                             (7, 20 * DEG, (5.0, 15.0))])
def test_trial_log_is_the_seeded_random_step_program(seed, amp, hold):
    duration, h = 400.0, 0.5
    kw = {} if seed == 0 else {"amp": amp, "hold": hold}
    res = trial_log(MARINER, GEAR, duration=duration, h=h, seed=seed, **kw)
    times, orders = _program(seed, duration, amp, hold)
    assert res.t[0] == 0.0 and res.t[-1] == pytest.approx(duration)
    assert np.allclose(np.diff(res.t), h)
    # the order at each sample is the last step's (zero-order hold of the open-loop program)
    k = np.searchsorted(times, res.t + 1e-9, side="right") - 1
    assert np.array_equal(res["delta_c"], orders[k])
    assert len(times) > 3 and np.abs(orders).max() <= amp
    assert res.meta["seed"] == seed


def test_same_seed_same_log_another_seed_another():
    a = trial_log(MARINER, GEAR, duration=300.0, seed=3)
    b = trial_log(MARINER, GEAR, duration=300.0, seed=3)
    c = trial_log(MARINER, GEAR, duration=300.0, seed=4)
    for s in ("psi", "r", "delta", "delta_c", "u", "x", "y"):
        assert np.array_equal(a[s], b[s]), s
    assert not np.array_equal(a["delta_c"], c["delta_c"])
    assert np.array_equal(a.t, np.arange(1501) * 0.2)      # default step 0.2 s


def test_trial_log_steers_with_the_given_gear():
    slow = SteeringGear(delta_max=10 * DEG, delta_rate_max=1.0 * DEG)
    res = trial_log(MARINER, slow, duration=200.0, seed=1)
    assert np.abs(res["delta"]).max() <= 10 * DEG + 1e-12
    assert np.abs(np.diff(res["delta"])).max() <= 1.0 * DEG * 0.2 + 1e-12


def test_identified_model_is_the_fit_of_that_trial():
    m = identified_model(MARINER, GEAR, r_span=0.8 * DEG, m=7, seed=2, duration=600.0)
    log = trial_log(MARINER, GEAR, duration=600.0, seed=2)
    ref = fit_rbf(log["r"], log["delta"], 0.2, r_span=0.8 * DEG, m=7)
    assert np.array_equal(m.theta, ref.theta) and m.b == ref.b
    assert m.centres[-1] == pytest.approx(0.8 * DEG) and len(m.theta) == 7
    # the Mariner's rudder turns it to port for positive delta: b > 0 in r' = f(r) + b delta
    assert m.b > 0
    # defaults: a 1200 s trial with seed 0, 11 centres on +-1 deg/s
    d = identified_model(MARINER, GEAR)
    log0 = trial_log(MARINER, GEAR, duration=1200.0, seed=0)
    assert np.array_equal(d.theta, fit_rbf(log0["r"], log0["delta"], 0.2).theta)


def test_ship_model_projects_the_exact_f_or_identifies_a_3dof_ship():
    ship = get_ship("frigate")
    mdl, exact = ship_model(ship, SteeringGear.of(ship), r_span=0.9 * DEG, m=9), \
        yaw_model_of(ship)
    assert mdl.b == exact.b and len(mdl.theta) == 9
    assert mdl.centres[-1] == pytest.approx(0.9 * DEG)
    # least squares on 201 rates over the span: the residual is orthogonal to the basis
    rr = np.linspace(-0.9 * DEG, 0.9 * DEG, 201)
    X = rbf_features(rr, mdl.centres, mdl.sigma)
    res = X @ mdl.theta - exact.f(rr)
    assert np.abs(X.T @ res).max() < 1e-9 * np.abs(X.T @ exact.f(rr)).max()
    # a 3-DOF ship: the trial fit with the same options and seed
    m3 = ship_model(MARINER, GEAR, r_span=0.9 * DEG, m=9, seed=5)
    ref = identified_model(MARINER, GEAR, r_span=0.9 * DEG, m=9, seed=5)
    assert np.array_equal(m3.theta, ref.theta) and m3.b == ref.b
    assert not np.array_equal(ship_model(MARINER, GEAR, r_span=0.9 * DEG, m=9).theta,
                              m3.theta)


def test_the_factories_take_the_prior_from_the_trial_in_the_fls_basis():
    """Without a ``model`` the KB's prior is the trial fit of the ship with the option ``seed``
    (default 0), on the FL's basis (its ``m`` centres); ``kb`` steers by the simple rule
    without identification, ``kb-hybrid`` by the paper's with it."""
    from coursekeeper.kb.factories import make_kb, make_kb_hybrid

    kb = make_kb_hybrid(get_ship("frigate"), {}).kb0     # one knowledge base, reused below
    hy = make_kb_hybrid(MARINER, {"kb": kb})
    ref = identified_model(MARINER, GEAR, r_span=hy.law.g.r_span, m=hy.law.g.m, seed=0)
    assert np.array_equal(hy.prior.theta, ref.theta) and hy.prior.b == ref.b
    assert hy.switch.rule == "paper" and hy.identify and hy.kb0 is kb
    k = make_kb(MARINER, {"kb": kb, "seed": 3, "fl": {"m": 7}})
    ref3 = identified_model(MARINER, GEAR, r_span=k.law.g.r_span, m=7, seed=3)
    assert len(k.prior.theta) == 7 and np.array_equal(k.prior.theta, ref3.theta)
    assert k.switch.rule == "simple" and not k.identify
