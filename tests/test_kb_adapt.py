"""On-line identification of the knowledge base's model (Borkowski §2.4, issue 9 item 3): the
persistent-excitation check, recovery of a halved / doubled model on exciting data against an
independent batch least-squares fit, forgetting after a step change of the plant, the
rudder dither's budget, and the hybrid recovering a wrong model in closed loop."""
import numpy as np
import pytest

from coursekeeper.errors import ConfigError
from coursekeeper.kb.model import NorrbinYaw, PEIdentifier, RBFYaw, f_error, fit_rbf, rbf_features
from coursekeeper.units import DEG

H = 0.2
TRUE = NorrbinYaw(K=0.1, T=30.0, n1=1.0, n3=30000.0)


def _basis_model(true, fac=1.0):
    """``true`` projected on the identifier's basis, with f and b scaled by ``fac``."""
    m = RBFYaw.zeros(true.b)
    rr = np.linspace(-1 * DEG, 1 * DEG, 201)
    m.theta[:] = np.linalg.lstsq(rbf_features(rr, m.centres, m.sigma), true.f(rr), rcond=None)[0]
    m.theta *= fac
    m.b *= fac
    return m


def _log(plant_at, T, seed=0, steps=True, d0=0.0, lo=-20.0):
    """Euler plant under random rudder steps in [lo, 20] deg (or a constant rudder ``d0``),
    gear 2.5 deg/s."""
    rng = np.random.default_rng(seed)
    p0 = plant_at(0.0)
    r = p0.steady_rate(d0) if not steps else 0.0
    d = order = d0
    rs, ds = [], []
    for k in range(int(T / H)):
        if steps and k % 75 == 0:
            order = rng.uniform(lo, 20) * DEG
        d += H * np.clip(order - d, -2.5 * DEG, 2.5 * DEG)
        r += H * plant_at(k * H).rdot(r, d)
        rs.append(r)
        ds.append(d)
    return np.array(rs), np.array(ds)


def _identify(prior, rs, ds, **kw):
    idf = PEIdentifier(prior, H, **kw)
    for r, d in zip(rs, ds):
        idf.update(r, d)
    return idf


def test_pe_check_refuses_to_move_on_a_steady_turn():
    """A steady turn fixes f(r) + b delta = 0 only: b undetermined, the model stays put."""
    prior = _basis_model(TRUE, 0.5)
    rs, ds = _log(lambda t: TRUE, 600.0, steps=False, d0=10 * DEG)
    idf = _identify(prior, rs, ds)
    assert idf.n_windows > 250 and idf.n_updates == 0 and not idf.b_determined
    assert np.array_equal(idf.model.params(), prior.params())


def test_turns_to_one_side_do_not_determine_f_on_the_other():
    """Starboard rudder only: b and f for r > 0 are determined, f for r < 0 is not (the
    hybrid then does not rebuild its tables for both sides from it)."""
    rs, ds = _log(lambda t: TRUE, 1200.0, lo=2.0)
    assert rs.min() > -1e-6
    idf = _identify(_basis_model(TRUE, 0.5), rs, ds)
    assert idf.b_determined and idf.model.b == pytest.approx(TRUE.b, rel=0.05)
    assert idf.determines_f(np.array([0.2, 0.4]) * DEG, 0.1)
    assert not idf.determines_f(np.array([-0.2, 0.2]) * DEG, 0.1)


@pytest.mark.parametrize("fac", [0.5, 2.0])
def test_recovers_halved_and_doubled_model_on_exciting_data(fac):
    """Within 2 % (b) and 10 % (f on +-0.5 deg/s) of a batch least-squares fit of the same log."""
    rs, ds = _log(lambda t: TRUE, 1200.0)
    ref = fit_rbf(rs, ds, H)
    idf = _identify(_basis_model(TRUE, fac), rs, ds)
    assert idf.b_determined
    assert idf.model.b == pytest.approx(ref.b, rel=0.02)
    assert f_error(idf.model, ref, 0.5 * DEG) < 0.10
    assert f_error(_basis_model(TRUE, fac), ref, 0.5 * DEG) > 0.4     # it had far to go


def test_forgetting_follows_a_step_change_of_the_plant():
    """The rudder gain halves at 1200 s (a slower ship): with forgetting the estimate follows
    to within 10 % of a fit of the data after the change; without forgetting it lags."""
    after = NorrbinYaw(K=0.1 * 0.75, T=30.0 * 1.5, n1=1.0, n3=30000.0 * 1.5)
    plant_at = lambda t: TRUE if t < 1200.0 else after          # noqa: E731
    rs, ds = _log(plant_at, 2400.0)
    k = int(1200.0 / H)
    ref = fit_rbf(rs[k:], ds[k:], H)
    assert ref.b == pytest.approx(after.b, rel=0.05)
    prior = _basis_model(TRUE)
    follow = _identify(prior, rs, ds, forget=0.99)
    rigid = _identify(prior, rs, ds, forget=1.0)
    err = lambda m: abs(m.model.b / ref.b - 1)                  # noqa: E731
    assert err(follow) < 0.10 < err(rigid)


def _hybrid(ship, gear, prior, **opts):
    from coursekeeper.kb.factories import make_kb_hybrid
    from coursekeeper.kb.region import KnowledgeBase
    from coursekeeper.kb.tables import Grid, build_tables
    kb = KnowledgeBase.build(build_tables(prior, Grid(delta_max=gear.delta_max), gear))
    return make_kb_hybrid(ship, {"gear": gear, "kb": kb, "model": prior, **opts})


def test_dither_stays_within_its_budget_and_is_checked():
    """A +-0.5 deg random telegraph held 4 s, seeded, clipped to the rudder limit."""
    from coursekeeper.models import get_ship
    from coursekeeper.steering import SteeringGear
    ship = get_ship("frigate")
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    prior = _basis_model(TRUE)

    def seq(seed, order=0.0):
        ap = _coarse_hybrid(ship, gear, prior, identify=False, dither_deg=0.5, dither_seed=seed)
        ap.reset()
        return np.array([ap._dithered(0.2 * k, order) for k in range(2000)])

    a = seq(3)
    assert np.allclose(np.abs(a), 0.5 * DEG) and (a > 0).any() and (a < 0).any()
    flips = np.nonzero(np.diff(a))[0] + 1
    assert flips.size > 10 and np.allclose(0.2 * flips / 4.0, np.round(0.2 * flips / 4.0))
    assert np.array_equal(a, seq(3)) and not np.array_equal(a, seq(4))
    assert seq(3, order=35 * DEG).max() == pytest.approx(35 * DEG)
    with pytest.raises(ConfigError, match="dither_deg"):
        _coarse_hybrid(ship, gear, prior, dither_deg=10.0)


COARSE = dict(e_max=30 * DEG, r_max=1.0 * DEG)       # the old +-30 deg cube: fast to build


def _standin(K=0.08, T=25.0, n3=30000.0, U=7.7175):
    from coursekeeper.models.base import SteeringLimits
    from coursekeeper.models.norrbin import Norrbin
    return Norrbin("n", K=K, T=T, n1=1.0, n3=n3, L_m=160.93, U0=U,
                   steering=SteeringLimits(35 * DEG, 2.5 * DEG, 1.0))


def _wrong_standin(fac):
    """The stand-in, its gear, its trial fit and that fit with f and b scaled by ``fac``."""
    from coursekeeper.kb.trial import identified_model
    from coursekeeper.steering import SteeringGear
    ship = _standin()
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    trial = identified_model(ship, gear)
    bad = trial.copy()
    bad.theta *= fac
    bad.b *= fac
    return ship, gear, trial, bad


def _coarse_hybrid(ship, gear, prior, **opts):
    from coursekeeper.kb.factories import make_kb_hybrid
    from coursekeeper.kb.region import KnowledgeBase
    from coursekeeper.kb.tables import Grid, build_tables
    g = Grid(delta_max=gear.delta_max, **COARSE)
    return make_kb_hybrid(ship, {"gear": gear, "kb": KnowledgeBase.build(
        build_tables(prior, g, gear)), "model": prior, **opts})


def test_hybrid_recovers_a_halved_model_and_swaps_its_tables_bumplessly():
    """Closed loop, calm water, a 1-DOF ship, the full identifier (``id_model=full``: f and b
    free) and the default rebuild policy (``steady``): from a
    KB built on the halved trial fit, the identifier (on in every mode) is within 10 % of the
    trial fit after 90 deg and back; the new tables take over while the KB steers on a steady
    course, their order within one fine step (0.1 deg) of the order the old tables would have
    given in the same state, and the order held before within the steady band; the carried
    bias keeps the model's yaw acceleration (an identity checked on its own)."""
    from coursekeeper.engine import Scenario, simulate
    from coursekeeper.kb.autopilots import KB, STEADY_DORDER
    ship, gear, trial, bad = _wrong_standin(0.5)
    # 0.1 deg fine orders (the default is 0.01 deg): on this coarse grid the detector hands
    # over to FL on course once after the second change (1022-1032 s with 0.1 deg, 1046-1084 s
    # with 0.01 deg), and with 0.01 deg the third rebuild's swap (1048 s) falls in that FL
    # spell: no swap while the KB steers would be left to check
    ap = _coarse_hybrid(ship, gear, bad, fine_step=0.1 * DEG, id_model="full")
    assert ap.rebuild_at == "steady"
    sc = Scenario(duration=1600.0, dt=0.2, course_changes=((0.0, 90 * DEG), (800.0, 0.0)),
                  steering=gear)
    res = simulate(ship, ap, sc)
    assert ap.rebuilds >= 1 and len(ap.swaps) == ap.rebuilds
    assert ap.idf.model.b == pytest.approx(trial.b, rel=0.10)
    assert f_error(ap.idf.model, trial, 0.5 * DEG) < 0.10
    t, held, new, _no_carry, would, kb_steers = [sw for sw in ap.swaps if sw[5]][0]
    assert 800.0 < t < 1600.0 and t in ap.rebuild_t and kb_steers
    k = int(round(t / 0.2))
    assert abs(res["psi"][k]) < 0.5 * DEG and abs(res["r"][k]) < 0.05 * DEG   # on course
    assert abs(new - would) <= 0.1 * DEG + 1e-12
    assert abs(new - held) <= STEADY_DORDER
    # the carry-over identity, f_new + b_new (delta + d_new) = f_old + b_old (delta + d_old)
    o = ap.obs
    old_model, d_old, delta = o.model, o.d, ap._meas_delta
    acc = float(old_model.rdot(o.r, delta + d_old))
    ap._swap(t + 100.0, bad, ap.ctl.kb, 0.0)
    assert float(bad.rdot(o.r, delta + o.d)) == pytest.approx(acc, rel=1e-9, abs=1e-15)
    assert ap.mode == KB


def test_dither_does_not_random_walk_the_orders():
    """The KB decides on the rudder it ordered (the dither's share taken out): on course with a
    0.5 deg dither the rudder stays within 2 deg of its mean.  Deciding on the
    measured angle, as before, every decision "holds" the dithered rudder and the orders
    wander by the dither's sum (the defect that kept a halved-model KB off course)."""
    from coursekeeper.engine import Scenario, simulate
    from coursekeeper.kb.trial import identified_model
    from coursekeeper.steering import SteeringGear
    ship = _standin()
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    trial = identified_model(ship, gear)
    sc = Scenario(duration=1200.0, dt=0.2, course_changes=((0.0, 20 * DEG),), steering=gear)

    def spread(fixed, accel=True):
        ap = _coarse_hybrid(ship, gear, trial, identify=False, dither_deg=0.5, dither_seed=1,
                            accel=accel)
        if not fixed:
            ap._dither_share = lambda: None           # the dither's share not tracked
        res = simulate(ship, ap, sc)
        d = res["delta"][res.t > 600.0]
        return float(np.max(np.abs(d - d.mean())))

    # the default J (with the yaw acceleration of the held rudder) pulls the rudder toward the
    # one its model needs and does not random-walk either way; the change J without that term
    # only penalises the change, and there deciding on the measured angle wanders
    assert spread(True) < 2.0 * DEG and spread(False) < 2.0 * DEG
    good, old = spread(True, accel=False), spread(False, accel=False)
    assert good < 2.0 * DEG and old > 1.5 * good        # measured: 1.8 deg against 3.1 deg


def test_hybrid_follows_a_ship_that_slows_down():
    """The stand-in slows from 15 to 10 kn at 800 s (Froude scaling: b falls x0.44): the full
    identifier (``id_model=full``; the default time-scale one keeps the prior's steady-turn map,
    which Froude scaling changes) follows within 10 % of the slow ship's exact b = K/T and the
    tables are rebuilt
    after the change (the gains are measured by ``reproduce borkowski``)."""
    from coursekeeper.engine import Scenario, simulate
    from coursekeeper.kb.trial import identified_model
    from coursekeeper.reproduce.borkowski_adapt import ScheduledSwitch
    from coursekeeper.steering import SteeringGear
    fast = _standin()
    q = 10.0 / 15.0
    slow = _standin(K=0.08 * q, T=25.0 / q, n3=30000.0 / q ** 2, U=7.7175 * q)
    ship = ScheduledSwitch(fast, slow, 800.0)
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    m15 = identified_model(fast, gear)
    sc = Scenario(duration=2400.0, dt=0.2, steering=gear,
                  course_changes=((0.0, 90 * DEG), (800.0, 0.0), (1600.0, 90 * DEG)))
    ref = {"omega": 0.06, "zeta": 1.0, "r_max": 0.3 * DEG, "a_max": 0.05 * DEG}
    ap = _coarse_hybrid(ship, gear, m15, ref=ref, id_model="full")
    simulate(ship, ap, sc)
    assert ap.idf.model.b == pytest.approx(slow.K / slow.T, rel=0.10)
    assert m15.b == pytest.approx(fast.K / fast.T, rel=0.10)      # it had 56 % to go
    assert any(t > 800.0 for t in ap.rebuild_t)


def test_a_failed_background_build_keeps_the_old_tables():
    """A build that raises in the worker thread is recorded, and the old tables keep steering."""
    from concurrent.futures import Future

    from coursekeeper.kb.autopilots import REBUILD_LEAD_S, STEADY_PERIODS
    from coursekeeper.steering import SteeringGear
    ship = _standin()
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    prior = _basis_model(NorrbinYaw(K=0.08, T=25.0, n1=1.0, n3=30000.0))
    ap = _coarse_hybrid(ship, gear, prior)
    ap.reset()
    kb = ap.ctl.kb
    fut = Future()
    fut.set_exception(MemoryError("no room for the cube"))
    ap._pending, ap._steady = (fut, prior.copy(), 0.0, None), STEADY_PERIODS
    ap._steady_rebuild(REBUILD_LEAD_S)
    assert ap.ctl.kb is kb and ap.rebuilds == 0 and ap._pending is None
    assert ap.rebuild_errors == [f"{REBUILD_LEAD_S:.1f} s: MemoryError: no room for the cube"]


def test_low_pass_fit_recovers_the_low_frequency_gain_of_a_nomoto2_ship():
    """A linear Nomoto-2 ship with the Mariner's published fit (K 0.185 1/s, T1 118, T2 7.8,
    T3 18.5 s), simulated by scipy under short random rudder steps (corrections of 2-8 s):
    the 2 s window regression sees nearly the high-frequency gain K T3/(T1 T2) = 2.16 x the
    first-order K/T (T = T1 + T2 - T3); the state-variable-filter fit with 1/(1 + 40 s)^3 on
    every signal finds K/T (docs/borkowski.md §8, idea (a))."""
    from scipy.signal import TransferFunction, lsim

    from coursekeeper.reproduce.borkowski_adapt import svf_fit
    K, T1, T2, T3 = 0.185, 118.0, 7.8, 18.5
    b_lf, b_hf = K / (T1 + T2 - T3), K * T3 / (T1 * T2)
    assert b_hf / b_lf == pytest.approx(2.157, abs=0.001)
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 4000.0, H)
    order, k = np.zeros_like(t), 0
    while k < t.size:
        n = int(rng.uniform(2.0, 8.0) / H)
        order[k:k + n] = rng.uniform(-4.0, 4.0) * DEG
        k += n
    d = np.zeros_like(t)                    # the gear: 2.5 deg/s
    for i in range(1, t.size):
        d[i] = d[i - 1] + np.clip(order[i] - d[i - 1], -2.5 * DEG * H, 2.5 * DEG * H)
    _, r, _ = lsim(TransferFunction([K * T3, K], [T1 * T2, T1 + T2, 1.0]), d, t)
    assert np.abs(r).max() < 1 * DEG                       # inside the basis
    assert fit_rbf(r, d, H).b > 1.7 * b_lf
    assert svf_fit(r, d, H, RBFYaw.zeros(b_lf), 40.0, 3).b == pytest.approx(b_lf, rel=0.08)


def test_time_scale_identifier_is_the_least_squares_ratio_and_waits_for_its_data():
    """``ScaleIdentifier`` (id_model=scale): the model is c times the prior, c the forgotten
    least-squares ratio of the measured window slopes to the prior's prediction (computed
    here independently from the window regressors); from a halved prior of a 1-DOF ship, whose
    map is the prior's, c = 2 within 2 %.  On a steady turn (no information) and before
    ``n_min`` windows it does not move."""
    from coursekeeper.kb.model import ScaleIdentifier
    prior = _basis_model(TRUE, 0.5)
    rs, ds = _log(lambda t: TRUE, 1200.0)
    idf = ScaleIdentifier(prior, H, forget=1.0)
    for r, d in zip(rs, ds):
        idf.update(r, d)
    # 2 s windows sharing their end samples: the prior's mean r' (trapezoid) against the slope
    ends = np.arange(0, rs.size - 10, 10)
    x = np.array([np.trapezoid(prior.rdot(rs[k:k + 11], ds[k:k + 11]), dx=H) / 2.0
                  for k in ends])
    y = (rs[ends + 10] - rs[ends]) / 2.0
    assert idf.n_windows == y.size and idf.b_determined
    assert idf.c == pytest.approx(float(x @ y / (x @ x)), rel=1e-9)
    assert idf.c == pytest.approx(2.0, rel=0.02)
    assert np.allclose(idf.model.params(), idf.c * prior.params(), rtol=1e-12)
    early = ScaleIdentifier(prior, H)
    for r, d in zip(rs[:10 * 40], ds[:10 * 40]):           # 40 windows < n_min = 50
        early.update(r, d)
    assert early.n_updates == 0 and np.array_equal(early.model.params(), prior.params())
    rs, ds = _log(lambda t: TRUE, 600.0, steps=False, d0=10 * DEG)
    turn = ScaleIdentifier(prior, H)
    for r, d in zip(rs, ds):
        turn.update(r, d)
    assert turn.n_windows > 250 and turn.n_updates == 0 and not turn.b_determined


def test_hybrid_with_the_time_scale_identifier_recovers_a_doubled_model():
    """Closed loop on the 1-DOF stand-in, id_model=scale: from a KB on the doubled trial fit
    the tables are rebuilt on the trial fit's scale (within 2 %) after 90 deg and back."""
    from coursekeeper.engine import Scenario, simulate
    ship, gear, trial, bad = _wrong_standin(2.0)
    ap = _coarse_hybrid(ship, gear, bad, id_model="scale")
    sc = Scenario(duration=1600.0, dt=0.2, course_changes=((0.0, 90 * DEG), (800.0, 0.0)),
                  steering=gear)
    simulate(ship, ap, sc)
    assert ap.rebuilds >= 1
    assert ap.idf.model.b == pytest.approx(trial.b, rel=0.02)
    assert ap._kb_model.b == pytest.approx(trial.b, rel=0.02)      # the tables' model
    with pytest.raises(ConfigError, match="id_model"):
        _coarse_hybrid(ship, gear, bad, id_model="nomoto2")


def test_spiral_targets_of_a_model_agree_with_its_closed_form():
    """Target (b)'s measures on a Norrbin model, whose steady turn solves
    ``n3 r^3 + n1 r = K (delta + d0)`` in closed form (independent of the bisection and the
    root search): the neutral rudder is ``-d0`` and the steady rates are the cubic's roots."""
    from coursekeeper.reproduce.borkowski_adapt import (
        SPIRAL_DEG,
        model_spiral,
        neutral_rudder,
        spiral_error,
    )

    d0 = 0.8 * DEG
    m = NorrbinYaw(K=0.1, T=30.0, n1=1.0, n3=30000.0)

    class Biased(NorrbinYaw):
        def f(self, r):
            return super().f(r) + self.b * d0

    mb = Biased(K=0.1, T=30.0, n1=1.0, n3=30000.0)
    assert neutral_rudder(lambda d: 0.3 * (d - 0.01)) == pytest.approx(0.01, abs=1e-9)
    sp = model_spiral(mb)
    assert sp["neutral_deg"] == pytest.approx(-d0 / DEG, rel=1e-9)
    for d in SPIRAL_DEG:
        for sg in (1, -1):
            roots = np.roots([m.n3, 0.0, m.n1, -m.K * (sg * d * DEG + d0)])
            r = float(roots[np.argmin(np.abs(roots.imag))].real)
            assert sp["rate_deg_s"][f"{sg * d:g}"] == pytest.approx(r / DEG, rel=1e-4)
    assert spiral_error(sp, sp) == (0.0, 0.0)
    worse = {"rate_deg_s": {k: 1.1 * v for k, v in sp["rate_deg_s"].items()},
             "neutral_deg": sp["neutral_deg"] + 0.3}
    err, dn = spiral_error(worse, sp)
    assert err == pytest.approx(10.0, rel=1e-9) and dn == pytest.approx(0.3, rel=1e-9)
    slow = {"rate_deg_s": {k: 0.8 * v for k, v in sp["rate_deg_s"].items()},
            "neutral_deg": sp["neutral_deg"]}
    assert spiral_error(slow, sp)[0] == pytest.approx(20.0, rel=1e-9)  # too slow counts too


def test_time_scale_identifier_is_the_default_and_equals_its_batch_fit():
    """Issue 18: the default on-line identifier is the time-scale one (the full one stays
    selectable).  Its recursion is the batch least-squares scale of the same log in the same
    class (``fit_scale`` on the identifier's windows, with its forgetting: equal to 1e-9),
    and its interval is computed independently here: the no-intercept OLS standard error
    ``sqrt(sum e^2 / (n - 1) / sum x^2)`` times Student's t, and the widening
    ``sqrt((1 + a) / (1 - a))`` with ``a`` the residuals' lag-1 autocorrelation."""
    from scipy import stats

    from coursekeeper.kb.autopilots import HybridConfig
    from coursekeeper.kb.model import ScaleIdentifier, ar1_widening, fit_scale, window_row
    assert HybridConfig().id_model == "scale"
    ship, gear, trial, bad = _wrong_standin(2.0)
    for opts, kind in (({}, ScaleIdentifier), ({"id_model": "full"}, PEIdentifier)):
        ap = _coarse_hybrid(ship, gear, bad, **opts)
        ap.reset()
        assert type(ap.idf) is kind
    prior = _basis_model(TRUE, 0.5)
    rng = np.random.default_rng(4)
    rs, ds = _log(lambda t: TRUE, 1200.0)
    rs = rs + rng.normal(0.0, 0.002 * DEG, rs.size)          # rate-sensor noise
    for lam in (1.0, 0.995):
        idf = ScaleIdentifier(prior, H, forget=lam)
        for r, d in zip(rs, ds):
            idf.update(r, d)
        assert idf.c_ls == pytest.approx(fit_scale(rs, ds, H, prior, forget=lam), rel=1e-9)
    # the interval, forget = 1 (plain sums), against an independent computation
    idf = ScaleIdentifier(prior, H, forget=1.0)
    for r, d in zip(rs, ds):
        idf.update(r, d)
    rows = [window_row(rs[k:k + 11], ds[k:k + 11], H, prior.centres, prior.sigma)
            for k in range(0, rs.size - 10, 10)]
    x = np.array([xm @ prior.params() for xm, _ in rows])
    y = np.array([v for _, v in rows])
    c = float(x @ y / (x @ x))
    e = y - c * x
    a = float(e[1:] @ e[:-1] / (e @ e))
    se = np.sqrt(e @ e / (y.size - 1) / (x @ x))
    half = stats.t.ppf(0.975, y.size - 1) * se
    assert idf.c == pytest.approx(c, rel=1e-9) and idf.lag1() == pytest.approx(a, rel=1e-6)
    lo, hi = idf.interval(widen=False)
    assert (lo, hi) == pytest.approx((c - half, c + half), rel=1e-9)
    lo_w, hi_w = idf.interval()
    assert hi_w - c == pytest.approx(half * ar1_widening(a), rel=1e-6)
    assert ar1_widening(0.0) == 1.0 and ar1_widening(0.6) == pytest.approx(2.0)
    assert ar1_widening(-0.5) == 1.0 and ar1_widening(float("nan")) == 1.0
    assert lo < 2.0 < hi                                       # the true scale, 2 (prior halved)
    early = ScaleIdentifier(prior, H)          # 40 windows < n_min: the model has not moved,
    for r, d in zip(rs[:400], ds[:400]):       # and its interval is the model's (c = 1), not
        early.update(r, d)                     # the data's least-squares scale's
    lo, hi = early.interval()
    assert early.c == 1.0 and abs(early.c_ls - 1.0) > 0.5
    assert 0.5 * (lo + hi) == pytest.approx(1.0, rel=1e-12)


def test_what_a_log_shows_of_the_steady_turn_and_the_best_model_of_a_spiral():
    """Target (b)'s diagnostics on cases with known answers: ``coverage`` finds the
    quasi-steady stretches of a synthetic log (on course at -1 deg of rudder, one steady turn
    at 0.3 deg/s) and its rudder bands; ``shifted`` moves a model's neutral rudder exactly and
    its steady turns with it; ``best_in_class`` fitted to a Norrbin ship's own spiral holds it
    within 1 %."""
    from coursekeeper.reproduce.borkowski_adapt import (
        best_in_class,
        coverage,
        model_spiral,
        shifted,
        spiral,
        spiral_error,
    )

    class Log:
        def __init__(self, t, r, d):
            self.t, self._c = t, {"r": r, "delta": d}

        def __getitem__(self, k):
            return self._c[k]

    t = np.arange(0.0, 1000.0, H)
    d = np.where(t < 400.0, -1.0, np.where(t < 700.0, 10.0, 25.0)) * DEG
    r = np.where(t < 400.0, 0.0, np.where(t < 700.0, 0.3, 0.3 + 0.001 * (t - 700.0))) * DEG
    cov = coverage(Log(t, r, d), 900.0)
    assert cov["rudder_share"]["0-2"] == pytest.approx(0.4 / 0.9, abs=1e-3)
    assert cov["rudder_share"]["5-10"] == 0.0 and cov["rudder_share"]["10-20"] > 0.3
    assert cov["steady_rudder_on_course_deg"] == pytest.approx(-1.0)
    assert cov["steady_on_course"] > 0 and cov["steady_in_turns"] > 0
    assert np.allclose(cov["steady_turn_rates_deg_s"], 0.3)
    assert cov["r_max_deg_s"] == pytest.approx(0.5, abs=0.01)     # the ramp is not steady
    m = _basis_model(TRUE)
    sp = model_spiral(m)
    ms = model_spiral(shifted(m, -1.5))
    assert ms["neutral_deg"] == pytest.approx(-1.5, abs=1e-9)
    d0 = -1.5 - sp["neutral_deg"]
    assert ms["rate_deg_s"]["10"] == pytest.approx(m.steady_rate((10 - d0) * DEG) / DEG,
                                                   rel=1e-6)
    ship = _standin()
    err, neutral = spiral_error(model_spiral(best_in_class(ship, RBFYaw.zeros(1e-3))),
                                spiral(ship))
    assert err < 1.0 and abs(neutral) < 0.05


def test_a_swap_while_fl_steers_carries_the_bias_on_course():
    """Tables swapped while FL steers (the ship may be in a turn): the rudder bias is carried
    on course -- the new model with its bias holds course at the rudder the old one did -- not
    at the turning state, where a doubled model's carried bias came out at -11.5 deg on the
    Mariner (and the next alteration overshot 4.9 deg).  A model scaled in time keeps its
    neutral rudder, so its bias is kept exactly; while the KB steers the acceleration at the
    observer's state is kept (the bumpless identity of the steady swap)."""
    from coursekeeper.kb.autopilots import FL, KB
    ship, gear, trial, bad = _wrong_standin(2.0)
    ap = _coarse_hybrid(ship, gear, bad)
    ap.reset()
    o = ap.obs
    o.r, o.d, ap._meas_delta = 0.6 * DEG, -0.8 * DEG, 20 * DEG      # hard over in a turn
    held = lambda m, d: -float(m.f(0.0)) / m.b - d                   # noqa: E731
    ap.mode = FL
    before = held(o.model, o.d)
    ap._swap(0.0, trial, ap.ctl.kb, 0.0)
    assert o.d == pytest.approx(-0.8 * DEG, rel=1e-12)
    assert held(o.model, o.d) == pytest.approx(before, rel=1e-12)
    other = _basis_model(NorrbinYaw(K=0.08, T=25.0, n1=1.0, n3=20000.0))
    ap._swap(1.0, other, ap.ctl.kb, 0.0)
    assert held(other, o.d) == pytest.approx(before, rel=1e-9)
    ap.mode = KB
    acc = float(o.model.rdot(o.r, ap._meas_delta + o.d))
    ap._swap(2.0, bad, ap.ctl.kb, 0.0)
    assert float(bad.rdot(o.r, ap._meas_delta + o.d)) == pytest.approx(acc, rel=1e-9)
