"""The adaptive autopilot (no design model): the on-line identification against known ships,
the excitation check, bumpless redesign, batch refusal, and software in the loop at the helm
(the Mariner in sea state 5 with a gusty 12 m/s wind against an LQG designed on its published
Nomoto fit, and against a wrong fixed design to show that the comparison discriminates)."""
import json
import math

import numpy as np
import pytest

from coursekeeper.autopilots.adaptive import AdaptiveConfig, prior_ship
from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.cli.common import to_json
from coursekeeper.cli.pilot import build_helm
from coursekeeper.engine import simulate, simulate_batch
from coursekeeper.errors import ConfigError
from coursekeeper.helm import nmea
from coursekeeper.helm.loop import HelmConfig
from coursekeeper.helm.simship import SimShip
from coursekeeper.models import get_ship
from coursekeeper.scenario import build
from coursekeeper.units import DEG, KNOT


def test_identifies_a_linear_nomoto1_ship_within_ten_percent():
    """On a ship that *is* Nomoto-1 (fuji1: K = 0.16 1/s, T = 8 s), course changes of +-20 deg
    every 300 s (1200 s, blocks of 0.5 s) excite enough for the RLS estimate to land within
    10 % of the truth, and the design follows it; the start (from L, U only) was 4x off in T."""
    ship = get_ship("fuji1")
    ap = make_autopilot("adaptive", ship, {"dt": 0.1, "id_dt": 0.5})
    assert ap.T_hat == pytest.approx(2.0 * ship.L_m / ship.U0)  # the start knows L, U only
    changes = tuple((t, (20 * DEG if i % 2 else -20 * DEG)) for i, t in
                    enumerate(range(0, 1200, 300)))
    b = build(ship="fuji1", autopilot="none", duration=1200.0, heading_sigma=0.05 * DEG,
              course_changes=changes)
    simulate(ship, ap, b.scenario, seed=1)
    a = ap.adaptation()
    assert a["updates"] > 50 and a["designs"] >= 1
    assert a["model"]["K_1_s"] == pytest.approx(ship.K, rel=0.10)
    assert a["model"]["T_s"] == pytest.approx(ship.T, rel=0.10)
    lo, hi = a["ci95"]["T_s"]
    assert lo < a["model"]["T_s"] < hi


def test_no_excitation_no_update():
    """Straight ahead in calm water: the fuji1 (symmetric, no disturbance) never varies and the
    model stays where it started (not one update).  The Mariner needs -1.1 deg of rudder to go
    straight: finding it excites a little at the start, then nothing moves for 800 s."""
    for name in ("fuji1", "mariner"):
        ship = get_ship(name)
        ap = make_autopilot("adaptive", ship, {"dt": 0.1})
        K0, T0 = ap.K_hat, ap.T_hat
        b = build(ship=name, autopilot="none", duration=1200.0)
        res = simulate(ship, ap, b.scenario, seed=0)
        late = res.t >= 400.0
        n = res["ap.updates"]
        assert n[late].min() == n[late].max()
        assert float(np.max(res["ap.excited"][late])) == 0.0
        assert np.ptp(res["ap.K_hat"][late]) == 0.0
        if name == "fuji1":
            assert ap.updates == 0 and ap.designs == 0
            assert (ap.K_hat, ap.T_hat) == (K0, T0)


def test_redesign_is_bumpless_and_batch_is_refused():
    """Every change of law keeps the order continuous (the largest order step at a take-over
    is no larger than the largest step of the run elsewhere), and a batch says why it cannot
    run."""
    ship = get_ship("mariner")
    ap = make_autopilot("adaptive", ship, {"dt": 0.1})
    b = build(ship="mariner", autopilot="none", duration=900.0, heading_sigma=0.05 * DEG,
              course_change=30 * DEG, course_change_at=10.0)
    res = simulate(ship, ap, b.scenario, seed=2)
    des = res["ap.designs"]
    k = np.flatnonzero(np.diff(des) > 0) + 1
    assert len(k) >= 1
    dc = np.abs(np.diff(res["delta_c"]))
    others = np.delete(dc, np.concatenate([k - 1, k]))
    assert dc[k - 1].max() <= others.max()
    with pytest.raises(ConfigError, match="does not run vectorised"):
        simulate_batch(ship, make_autopilot("adaptive", ship, {}), b.scenario, seeds=[0, 1])


def test_options_and_start():
    ship = get_ship("mariner")
    with pytest.raises(ConfigError, match="does not take option"):
        make_autopilot("adaptive", ship, {"gain": 1})
    with pytest.raises(ConfigError, match="start"):
        make_autopilot("adaptive", ship, {"start": "guess"})
    ap = make_autopilot("adaptive", ship, {"start": "model"})
    assert (ap.K_hat, ap.T_hat) == pytest.approx(ship.nomoto1())
    ap = make_autopilot("adaptive", ship, {"L_m": 100.0, "U_kn": 10.0})
    assert ap.K_hat == pytest.approx(4.0 * 10 * KNOT / 100.0)
    with pytest.raises(ConfigError, match="L_m"):
        build_helm("adaptive", None, HelmConfig(), {"L_m": 5000})
    for bad, msg in (({"schedule": "maybe"}, "schedule"), ({"identify": "never"}, "identify"),
                     ({"id_window_s": -1}, "id_window_s")):
        with pytest.raises(ConfigError, match=msg):
            make_autopilot("adaptive", ship, bad)
    assert make_autopilot("adaptive", ship, {"schedule": "false"}).schedule is False


def test_rho_of_a_start_model_with_a_speed_loss_is_lees():
    """From a model with a speed loss (a commission file) the LQG weighs the rudder with Lee's
    rho = 2 k_sigma, as the lqg designed on the same file, and does not learn it again;
    without one, or started from the particulars, the designs take 2 k_sigma of the prior
    k_sigma = 2 (rho = 4, Lee's FUJI) and learn it from the speed log (a cold start's start
    law at rho = 1: next test); a given rho or k_sigma wins."""
    from coursekeeper.models import Nomoto1, SpeedLoss, SteeringLimits

    def file_ship(K2):
        return Nomoto1("commissioned", 0.061, 32.0, 160.93, 15 * KNOT,
                       SteeringLimits(35 * DEG, 2.49 * DEG, 1.0),
                       speed_loss=SpeedLoss(112.0, 0.0, 0.0 if K2 is None else K2))

    ap = make_autopilot("adaptive", file_ship(2.04), {"start": "model"})
    assert ap.rho == pytest.approx(4.08)
    lqg = make_autopilot("lqg", file_ship(2.04), {"integral": True})
    assert ap.law_ap.W == pytest.approx(lqg.W)     # the same design as the file's lqg
    assert not ap.learn_k_sigma and ap.adaptation()["speed_loss"]["k_sigma"] == 2.04
    bare = make_autopilot("adaptive", file_ship(None), {"start": "model"})
    assert (bare.rho, bare.rho_law, bare.learn_k_sigma) == (4.0, 4.0, True)
    cold = make_autopilot("adaptive", file_ship(2.04), {})
    assert (cold.rho, cold.rho_law, cold.learn_k_sigma) == (4.0, 1.0, True)
    assert make_autopilot("adaptive", file_ship(None), {"k_sigma": 1.5}).rho == 3.0
    given = make_autopilot("adaptive", file_ship(None), {"rho": 2.5})
    assert (given.rho, given.learn_k_sigma, given.adaptation()["speed_loss"]["from"]) == \
        (2.5, False, "rho")
    assert make_autopilot("adaptive", file_ship(2.04), {"start": "model", "k_sigma": 1.0,
                                                        "learn_k_sigma": True}).rho == 2.0
    assert make_autopilot("adaptive", file_ship(2.04), {"start": "model"}).rho_law == \
        pytest.approx(4.08)    # from a model the start law is a design of the same weight
    fixed = make_autopilot("adaptive", file_ship(2.04), {"start": "model", "rho": 2.0})
    assert (fixed.rho, fixed.rho_law) == (2.0, 2.0)


def _lqr_gain(design, rho):
    """``[W, W_I]`` of the continuous LQR with the design's augmented ``Q`` and ``R = rho``,
    solved by scipy's Riccati solver (independently of coursekeeper's own)."""
    from scipy.linalg import solve_continuous_are
    A, B = np.asarray(design.A, float), np.asarray(design.B, float)
    n = A.shape[0]
    Aa = np.block([[A, np.zeros((n, 1))], [np.asarray(design.C, float).reshape(1, n), 0.0]])
    Ba = np.vstack([B.reshape(n, 1), [[0.0]]])
    P = solve_continuous_are(Aa, Ba, np.asarray(design.Q, float), [[rho]])
    return (Ba.T @ P / rho)[0]


def test_cold_start_law_at_rho_1_and_its_designs_at_the_given_rho():
    """A cold start with its defaults (Lee's rho = 2 k_sigma = 4 of the prior k_sigma = 2)
    steers with its start law at rho = 1 (RHO_START: the conservative guess K' = 4, T' = 2
    at rho = 4 corrects the first deviation too slowly) and designs every law on the
    identified model at rho = 4; a speed
    re-schedule of the start law keeps its weight.  The gains are checked against scipy's
    Riccati solution."""
    from coursekeeper.autopilots.base import Measurement
    ship = get_ship("mariner")
    ap = make_autopilot("adaptive", ship, {})
    assert ap.law_ap.design.rho == 1.0 and ap.adaptation()["design"]["rho"] == 1.0
    W = np.append(ap.law_ap.W, ap.law_ap.W_I)
    np.testing.assert_allclose(W, _lqr_gain(ap.law_ap.design, 1.0), rtol=1e-7)
    # a 12 % faster ship before any redesign: the start law re-solved, still at rho = 1
    m = Measurement(0.0, 0.0, 0.0, 1.12 * ship.U0)
    ap.reset(meas0=m)
    for k in range(600):
        ap.step(0.1 * k, m, 0.0)
    assert ap.reschedules >= 1 and ap.designs == 0
    assert ap.law_ap.design.rho == 1.0
    # an identified model 20 % off the start: the shadow law is designed at rho = 4 and takes
    # over at the end of its warm-up on a steady course
    ap.K_hat, ap.T_hat, ap.U_id = 1.2 * ap.K_design, ap.T_design, ap.U_design
    _determined_model(ap, 0.1, 0.1)
    ap._maybe_redesign(1000.0, m, 0.0)
    assert ap.shadow.design.rho == 4.0
    np.testing.assert_allclose(np.append(ap.shadow.W, ap.shadow.W_I),
                               _lqr_gain(ap.shadow.design, 4.0), rtol=1e-7)
    for k in range(int(ap.warmup_s / 0.1) + 2):
        ap.step(1000.0 + 0.1 * k, m, 0.0)
    assert ap.designs == 1 and ap.rho_law == 4.0
    assert ap.adaptation()["design"]["rho"] == 4.0
    with pytest.raises(ConfigError, match="rho_start"):
        make_autopilot("adaptive", ship, {"rho_start": 0.0})
    assert make_autopilot("adaptive", ship, {"rho_start": 2.0}).law_ap.design.rho == 2.0
    from coursekeeper.autopilots.options import check_options
    assert check_options("adaptive", {"rho_start": "2"}) == {"rho_start": 2.0}
    with pytest.raises(ConfigError, match="rho_start"):
        check_options("adaptive", {"rho_start": "fast"})
    for bad in ({"k_sigma": 0.0}, {"rho": -1.0}, {"k_sigma": math.inf}, {"rho": math.nan}):
        with pytest.raises(ConfigError, match=next(iter(bad))):
            make_autopilot("adaptive", ship, bad)
        with pytest.raises(ConfigError, match=next(iter(bad))):   # not only the option check
            AdaptiveConfig(**bad).check()
    assert check_options("adaptive", {"k_sigma": "3", "learn_k_sigma": "false"}) == \
        {"k_sigma": 3.0, "learn_k_sigma": False}
    with pytest.raises(ConfigError, match="learn_k_sigma"):
        check_options("adaptive", {"learn_k_sigma": "maybe"})


def _surge_log(k_sigma, amp_deg, T0=110.0, u0=15 * KNOT, h=8.0, until=300.0, fine=0.05,
               rounded=True):
    """Lee's surge model (eq 7) ``T0 u' + u = u0 (1 - k_sigma delta^2)`` integrated by scipy's
    ``solve_ivp`` (independently of the fit's discretisation) under a rudder swinging
    ``amp_deg`` with a 120 s period; the speed read at the ends of blocks of ``h`` s, rounded
    to the log's 0.01 kn (unless not ``rounded``); the block means of ``delta^2``.  Returns
    (u, q, h, delta(t))."""
    from scipy.integrate import solve_ivp

    def delta(t):
        return amp_deg * DEG * np.sin(2 * math.pi * t / 120.0)

    t_end = np.arange(0.0, until + 1e-9, h)
    sol = solve_ivp(lambda t, u: (u0 * (1 - k_sigma * delta(t) ** 2) - u) / T0,
                    (0.0, until), [u0], t_eval=t_end, rtol=1e-10, atol=1e-12, max_step=1.0)
    u = np.round(sol.y[0] / KNOT, 2) * KNOT if rounded else sol.y[0]
    per = int(round(h / fine))
    tf = (np.arange((len(t_end) - 1) * per) + 0.5) * (h / per)
    q = (delta(tf) ** 2).reshape(len(t_end) - 1, per).mean(axis=1)
    return u, q, h, delta


@pytest.mark.parametrize("k_sigma", [1.0, 2.04, 4.0])
def test_surge_fit_recovers_k_sigma_from_a_synthetic_surge_response(k_sigma):
    """Known k_sigma, T0, u0 (a speed log of 0.01 kn resolution, 300 s of a 20 deg swinging
    rudder, blocks of 8 s): the fit holds the truth within its 95 % interval and 5 %, and
    determines it; T0 and u0 within 5 % and 0.05 kn."""
    from coursekeeper.autopilots.adaptive import surge_fit
    u, q, h, _ = _surge_log(k_sigma, 20.0)
    f = surge_fit(u, q, h)
    assert f.determined and f.n == len(q)
    assert f.ci95[0] <= k_sigma <= f.ci95[1]
    assert f.k_sigma == pytest.approx(k_sigma, rel=0.05)
    assert f.T0 == pytest.approx(110.0, rel=0.05)
    assert f.u0 / KNOT == pytest.approx(15.0, abs=0.05)


def test_surge_fit_interval_is_widened_for_a_slowly_varying_surge_disturbance():
    """Lee's surge model (k_sigma = 2, T0 = 110 s, a 20 deg swinging rudder) driven also by a
    slowly varying surge force (an Ornstein-Uhlenbeck speed disturbance of 0.3 kn, time
    constant 40 s: wave drift, current), integrated on a 0.5 s grid, the log at 0.01 kn: the
    residuals of 8 s blocks are correlated, and over 200 seeds the 95 % interval widened for
    it holds the truth in at least 80 % of the fits (measured 86 %; taking the residuals as
    white, 52 %: still optimistic, the AR(1) correction from 37 residuals is not exact)."""
    from coursekeeper.autopilots.adaptive import surge_fit
    k, T0, u0, h, fine, tau, sd = 2.0, 110.0, 15 * KNOT, 8.0, 0.5, 40.0, 0.3 * KNOT
    t = np.arange(int(round(304.0 / fine))) * fine
    d2 = (20 * DEG * np.sin(2 * math.pi * t / 120.0)) ** 2
    q = d2.reshape(-1, int(round(h / fine))).mean(axis=1)
    ad, ea = math.exp(-fine / tau), math.exp(-fine / T0)
    hits = fits = 0
    for seed in range(200):
        w = np.random.default_rng(seed).normal(0.0, sd, t.size + 1)
        d, u, us = w[0], u0, [u0]
        for i in range(t.size):
            d = ad * d + math.sqrt(1 - ad * ad) * w[i + 1]
            u = ea * u + (1 - ea) * (u0 * (1 - k * d2[i]) + d)
            if (i + 1) % int(round(h / fine)) == 0:
                us.append(u)
        f = surge_fit(np.round(np.array(us) / KNOT, 2) * KNOT, q, h)
        if f is not None:
            fits += 1
            hits += f.ci95[0] <= k <= f.ci95[1]
    assert fits >= 190 and hits >= 0.8 * fits, (hits, fits)


def test_surge_fit_does_not_determine_what_the_log_cannot_show():
    """A course-keeping rudder (0.5 deg: a speed change of 0.001 kn, below the log's 0.01 kn),
    or 3 deg, even where the log happens to be exact, and a constant speed log determine
    nothing; a 5 deg
    rudder gives an interval that excludes 0 but is wider than half the value (not
    determined); a ship that gains speed with rudder (k_sigma = -1: no speed loss) is never
    determined however narrow its interval; too few blocks give no fit."""
    from coursekeeper.autopilots.surge import MIN_BLOCKS, surge_fit
    for amp in (0.5, 3.0):     # 3 deg: a mean speed loss of 0.04 kn, four steps of the log
        for rounded in (True, False):
            u, q, h, _ = _surge_log(2.0, amp, rounded=rounded)
            f = surge_fit(u, q, h)
            assert f is None or not f.determined, (amp, rounded, f)
    f = surge_fit(*_surge_log(2.0, 5.0)[:3])
    assert f.ci95[0] > 0 and f.ci95[1] - f.k_sigma > 0.5 * f.k_sigma and not f.determined
    f = surge_fit(*_surge_log(-1.0, 20.0)[:3])
    assert f.ci95[1] < 0 and f.ci95[1] - f.k_sigma < 0.5 * abs(f.k_sigma) and not f.determined
    u, q, h, _ = _surge_log(0.0, 20.0)
    f = surge_fit(u, q, h)
    assert f is None or not f.determined
    u, q, h, _ = _surge_log(2.0, 20.0, until=8.0 * (MIN_BLOCKS - 1))
    assert surge_fit(u, q, h) is None
    # a speed that runs away (1 % a block, rudder amidships: no surge lag, a > 1) or falls on
    # a straight line (a = 1: no approach speed) fits no surge model
    for growth in (1.01 ** np.arange(40), 1.0 - 0.001 * np.arange(40)):
        assert surge_fit(7.7 * growth, np.zeros(39), 8.0) is None


def _feed_manoeuvre(ap, k_sigma, amp_deg, t0=0.0, until=320.0, change=True):
    """The adaptive autopilot fed ``until`` s of the synthetic surge response's rudder (RSA)
    and speed (VHW) from ``t0`` (before it: a steady course, rudder amidships, the speed
    steady), heading and rate held; with ``change`` a set-course change at ``t0``."""
    from coursekeeper.autopilots.base import Measurement
    u, _, h, delta = _surge_log(k_sigma, amp_deg, h=ap.h, until=until + ap.h)
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, float(u[0])))
    for k in range(int(t0 / ap.dt)):
        ap.step(k * ap.dt, Measurement(0.0, 0.0, 0.0, float(u[0])), 0.0)
    for k in range(int(until / ap.dt)):
        t = k * ap.dt
        ub = float(np.interp(t, np.arange(len(u)) * ap.h, u))
        ap.step(t0 + t, Measurement(0.0, 0.0, float(delta(t)), ub),
                0.1 if change and t0 + t > 0 else 0.0)


def test_the_speed_log_sets_the_designs_weight_and_redesigns():
    """A cold start's manoeuvre with a 20 deg rudder on a ship of k_sigma = 3: when the
    manoeuvre's window (300 s) closes, the speed log has determined k_sigma (within 5 %) and
    the designs weigh the rudder with Lee's 2 k_sigma; after a first design, a determined
    weight more than redesign_rel from the law's starts a redesign at it even on an unchanged
    model.  A given rho learns nothing; a course-keeping rudder keeps the prior's rho = 4, and
    so does the swinging rudder on a steady course after the start's window (not a manoeuvre),
    unless ``identify = always``."""
    from coursekeeper.autopilots.base import Measurement
    ship = get_ship("mariner")
    ap = make_autopilot("adaptive", ship, {})
    _feed_manoeuvre(ap, 3.0, 20.0)
    sl = ap.adaptation()["speed_loss"]
    assert sl["fit"]["determined"] and sl["from"] == "speed log"
    assert ap.k_sigma == pytest.approx(3.0, rel=0.05) and ap.rho == 2 * ap.k_sigma
    lo, hi = sl["fit"]["ci95"]
    assert lo <= 3.0 <= hi
    ap.designs, ap.rho_law, ap.shadow = 1, 4.0, None
    ap.K_hat, ap.T_hat, ap.U_id = ap.K_design, ap.T_design, ap.U_design
    _determined_model(ap, 0.1, 0.1)
    m = Measurement(0.0, 0.0, 0.0, ap.U_design)
    ap._maybe_redesign(5000.0, m, 0.0)
    assert ap.shadow is not None and ap.shadow.design.rho == pytest.approx(ap.rho)
    ap.shadow, ap.rho_law = None, ap.rho * 1.05      # within redesign_rel: no redesign
    ap._maybe_redesign(5000.0, m, 0.0)
    assert ap.shadow is None
    given = make_autopilot("adaptive", ship, {"rho": 4.0})
    _feed_manoeuvre(given, 3.0, 20.0)
    assert given.surge is None and given.rho == 4.0
    calm = make_autopilot("adaptive", ship, {})
    _feed_manoeuvre(calm, 3.0, 0.5)
    assert calm.rho == 4.0 and calm.adaptation()["speed_loss"]["from"] == "k_sigma"
    # the same rudder and speed on a steady course after the start's window: not a
    # manoeuvre, not taken (the rudder there answers the sea, not the set course)
    late = make_autopilot("adaptive", ship, {})
    _feed_manoeuvre(late, 3.0, 20.0, t0=310.0, change=False)
    assert late.rho == 4.0 and not (late.surge and late.surge.determined)
    # a re-engagement starts a new manoeuvre's log (no speeds of the last engagement in it)
    again = make_autopilot("adaptive", ship, {})
    _feed_manoeuvre(again, 3.0, 20.0, until=150.0)
    assert again._surge_log
    again.reset(meas0=Measurement(0.0, 0.0, 0.0, 0.9 * ship.U0))
    assert again._surge_log == [] and again.surge is None
    # identify = always: every block is taken, the log fitted every id_window_s
    always = make_autopilot("adaptive", ship, {"identify": "always"})
    _feed_manoeuvre(always, 3.0, 20.0, change=False)
    assert always.surge.determined and always.rho == pytest.approx(6.0, rel=0.05)


def _determined_model(ap, K_half_rel, T_half_rel):
    """``ap`` with MIN_UPDATES fresh updates and 95 % half widths of these fractions."""
    from coursekeeper.autopilots.adaptive import MIN_UPDATES
    ap.updates = ap._fresh = MIN_UPDATES
    K, T = ap.K_hat, ap.T_hat
    ap.ci = {"K_1_s": (K * (1 - K_half_rel), K * (1 + K_half_rel)),
             "T_s": (T * (1 - T_half_rel), T * (1 + T_half_rel))}
    return ap


@pytest.mark.parametrize("k,t,ok", [(0.45, 0.45, True), (0.55, 0.3, False), (0.3, 0.55, False),
                                    (0.9, 0.3, False), (0.3, 0.9, False)])
def test_determined_means_both_half_widths_within_ci_rel(k, t, ok):
    """ci_rel 0.5: both 95 % half widths at most half the estimate (0.55 or 0.9 of it on
    either parameter is not determined: a rule half as strict would call it so)."""
    ap = make_autopilot("adaptive", get_ship("mariner"), {"ci_rel": 0.5})
    assert _determined_model(ap, k, t).determined() is ok


def test_fresh_updates_needed_after_a_speed_change():
    from coursekeeper.autopilots.adaptive import MIN_UPDATES
    ap = _determined_model(make_autopilot("adaptive", get_ship("mariner"), {}), 0.1, 0.1)
    assert ap.determined()
    ap._fresh = MIN_UPDATES - 1
    assert not ap.determined()


@pytest.mark.parametrize("K_rel,redesigns", [(1.0, False), (1.2, True)])
def test_redesign_compares_the_models_at_one_speed(K_rel, redesigns):
    """The identified model equals the design model re-referred to its speed by Nomoto's rule
    (``K ~ U``, ``T ~ 1/U``; 12 % faster): no redesign (a comparison at two speeds would see a
    12 % change, above redesign_rel 0.1).  20 % more K at that speed: a redesign starts."""
    from coursekeeper.autopilots.base import Measurement
    ap = make_autopilot("adaptive", get_ship("mariner"), {})
    f = 1.12
    ap.U_id = ap.U_design * f
    ap.K_hat, ap.T_hat = ap.K_design * f * K_rel, ap.T_design / f
    _determined_model(ap, 0.1, 0.1)
    m = Measurement(0.0, 0.0, 0.0, ap.U_id)
    ap.reset(meas0=m)
    ap._maybe_redesign(1000.0, m, 0.0)
    assert (ap.shadow is not None) is redesigns
    if redesigns:
        assert ap.shadow_model == (ap.K_hat, ap.T_hat, ap.U_id)


def test_speed_readings_that_are_not_a_speed_do_not_move_the_schedule():
    """NaN, 0 and negative speeds are held; an absurd one (a corrupt log, 200 m/s) is clamped
    to the start speed's range, so the law is never re-solved outside it."""
    from coursekeeper.autopilots.base import Measurement
    from coursekeeper.models.base import SPEED_RANGE_FRACTIONS

    ship = get_ship("mariner")
    ap = make_autopilot("adaptive", ship, {"dt": 0.1})
    m = Measurement(0.0, 0.0, 0.0, ship.U0, None)
    ap.reset(meas0=m)
    for k, u in enumerate([float("nan"), 0.0, -3.0] * 100):
        ap.step(0.1 * k, m._replace(u=u), 0.0)
    assert ap.U_f == ship.U0 and ap.reschedules == 0
    for k in range(3000):
        ap.step(30.0 + 0.1 * k, m._replace(u=200.0), 0.0)
    hi = SPEED_RANGE_FRACTIONS[1] * ship.U0
    assert ap.reschedules >= 1 and ap.U_law <= hi * (1 + 1e-12) and ap.U_f <= hi


#: the SIL sea: sea state 5 (Hs 3.25 m) and a 12 m/s wind (Beaufort 6, gusts of 10 %), both from
#: 090 deg, i.e. 60 deg on the starboard bow after the change to 030.  The first-order wave yaw
#: is in the gyro and rate readings only (docs/seaway.md); the gusts' yaw moment moves the
#: ship's true heading, which the test judges
SEA = dict(sea_state=5, wave_dir=90 * DEG, wind=(12.0, 90 * DEG))


def _sil(autopilot, ship_model, opts, until, rate_hz=5.0, seed=3, events=(), sea=SEA,
         ship="mariner"):
    """SimShip (``ship``, default the Mariner, in ``sea``) and the pilot's Helm on one ship-time
    axis at ``rate_hz``; a 30 deg course change at 10 s; ``events``: ``(t, action)`` pairs,
    ``action(sim, helm, t)`` at ship time ``t``.  Returns (t, true heading deg unwrapped,
    helm, sim)."""
    b = build(ship=ship, autopilot="none", duration=until, seed=seed,
              heading_sigma=0.05 * DEG, **sea)
    sim = SimShip.from_scenario(b.ship, b.scenario, seed=seed)
    helm = build_helm(autopilot, ship_model, HelmConfig(rate_hz=rate_hz), opts)
    helm.command(0.0, "auto")
    h = 1.0 / rate_hz
    todo = sorted(events, key=lambda e: e[0])
    ts, psi, dc, resched = [], [], [], []
    for k in range(int(round(until / h))):
        t = k * h
        while todo and todo[0][0] <= t:
            todo.pop(0)[1](sim, helm, t)
        sim.advance_to(t)
        for ln in sim.sentences():
            helm.feed(ln, t + 0.001)
        if k == int(round(10.0 / h)):
            helm.command(t, "set 30")
        for s in helm.tick(t + 0.002):
            if isinstance(nmea.parse(s), nmea.RudderOrder):
                sim.handle(s)
        ts.append(t)
        psi.append(sim.psi)   # the plant's heading: the truth, without the sensors' wave yaw
        dc.append(sim.delta_c)
        resched.append(getattr(helm.ap, "reschedules", 0))
    sim.orders, sim.reschedules = np.array(dc), np.array(resched)   # for the tests
    return np.array(ts), np.unwrap(np.array(psi)) / DEG, helm, sim


def _rms(t, psi, t0, t1, psi_set=30.0):
    """True heading RMS about the set course over ``t0 <= t < t1`` (deg)."""
    k = (t >= t0) & (t < t1)
    return math.sqrt(float(np.mean((psi[k] - psi_set) ** 2)))


def _mariner_file(path, K_factor=1.0):
    """A ship file of the Mariner's published Nomoto-2 fit, its K times ``K_factor``."""
    K, T1, T2, T3 = get_ship("mariner").nomoto2()
    path.write_text(f'name = "mariner-fit-{K_factor:g}"\nmodel = "nomoto2"\nL_m = 160.93\n'
                    f'U_kn = 15.0\nK_1_s = {K * K_factor!r}\nT1_s = {T1!r}\nT2_s = {T2!r}\n'
                    f'T3_s = {T3!r}\n')
    return str(path)


#: the window of the course-keeping comparison (s of ship time), after the change has settled
KEEP = (400.0, 1000.0)


@pytest.fixture(scope="module")
def lqg_published(tmp_path_factory):
    """The reference: an LQG designed on the Mariner's published Nomoto-2 fit (K, T1, T2, T3 =
    0.185 1/s, 118, 7.8, 18.5 s; integral action) at the weight the cold start designs at by
    default, Lee's rho = 2 k_sigma of the prior k_sigma (K_SIGMA_PRIOR = 2: rho = 4; the weight
    is the ship's, Lee eq 14, so pilot and reference are judged at the same one), the same
    course change in the same sea, 1000 ship seconds.  Also the same LQG designed on twice the
    published K (half the gains, a wrong model), which must be measurably worse, or the 20 %
    test would say nothing."""
    assert get_ship("mariner").nomoto2() == (0.185, 118.0, 7.8, 18.5)
    d = tmp_path_factory.mktemp("fit")
    from coursekeeper.autopilots.adaptive import K_SIGMA_PRIOR
    opts = {"rho": 2.0 * K_SIGMA_PRIOR, "integral": True}
    t, psi, helm, _ = _sil("lqg", _mariner_file(d / "fit.toml"), opts, KEEP[1])
    assert json.loads(to_json(helm.summary()))["adaptation"] is None
    tw, psiw, _, _ = _sil("lqg", _mariner_file(d / "wrong.toml", 2.0), opts, KEEP[1])
    rms, rms_wrong = _rms(t, psi, *KEEP), _rms(tw, psiw, *KEEP)
    assert rms > 1.5 * 0.05   # the sea moves the ship: above the gyro noise (0.05 deg)
    assert rms_wrong > 1.3 * rms, (rms_wrong, rms)
    print(f"LQG on the published fit: RMS {rms:.4f} deg; on 2 K: {rms_wrong:.4f} deg")
    return t, psi


@pytest.fixture(scope="module")
def lqg_published_rho_1(tmp_path_factory):
    """The same LQG on the published fit at rho = 1: the reference of a pilot given rho = 1."""
    path = _mariner_file(tmp_path_factory.mktemp("fit1") / "fit.toml")
    t, psi, _, _ = _sil("lqg", path, {"rho": 1.0, "integral": True}, KEEP[1])
    return t, psi


def test_sil_mariner_cold_start_course_change_and_seaway(lqg_published):
    """The pilot is told only L = 160.93 m and U = 15 kn (not the ship): from a cold start it
    steers the Mariner 30 deg (overshoot <= 2 deg), identifies it, redesigns, and keeps course
    in :data:`SEA` with a true heading RMS within 20 % of the LQG on the published fit at its
    default weight (rho = 4; against the LQG at rho = 1, which holds this gusty sea better, it
    was 1.35 / 1.08 / 1.14 / 1.46x on seeds 1-4: docs/helm.md).  1000 ship seconds at 5 Hz; RMS
    over 400-1000 s."""
    until = KEEP[1]
    t, psi, helm, _ = _sil("adaptive", None, {"L_m": 160.93, "U_kn": 15.0}, until)
    assert helm.ap.K_hat != pytest.approx(prior_ship(160.93, 15 * KNOT).K)  # it moved
    overshoot = psi[t > 10].max() - 30.0
    assert overshoot <= 2.0
    rms, rms_lqg = _rms(t, psi, *KEEP), _rms(*lqg_published, *KEEP)
    assert rms <= 1.2 * rms_lqg, (rms, rms_lqg)
    # what the pilot shows: the status line and the JSON summary's key "adaptation"
    a = json.loads(to_json(helm.summary()))["adaptation"]
    assert a["updates"] == helm.ap.updates > 0 and a["designs"] >= 1
    lo, hi = a["ci95"]["K_1_s"]
    assert lo < a["model"]["K_1_s"] < hi
    assert f"ADAPT n {a['updates']}" in helm.status_line(until)
    print(f"overshoot {overshoot:.3f} deg, RMS {rms:.4f} vs LQG {rms_lqg:.4f} deg, "
          f"{a['updates']} updates, {a['designs']} designs, K {a['model']['K_1_s']:.4f} 1/s, "
          f"T {a['model']['T_s']:.1f} s")


def test_sil_after_commissioning(lqg_published_rho_1, tmp_path):
    """``commission`` on the Mariner (10/10 zig-zag, 2 reversals, in lockstep over loopback UDP:
    tests/test_commission.py), then the adaptive autopilot started from the ship file it wrote:
    the 30 deg change overshoots <= 2 deg and the true heading RMS over 400-1000 s in
    :data:`SEA` is within 20 % of the LQG on the published fit.  1000 ship seconds at 5 Hz.
    At rho = 1, against the LQG at rho = 1: at the file's own Lee weight (2 k_sigma = 4.9
    here) or at 4 the from-file law settles this gusty sea's 30 deg change slowly (1.4 deg RMS
    over 300-400 s) and misses the rho = 4 LQG's RMS by 1.45x / 1.41x (docs/helm.md: a row
    where Lee's weight loses); this test judges the start from a file given the weight."""
    from test_commission import commission

    c = commission(tmp_path, "mariner", ["--L-m", "160.93", "--reversals", "2"])
    assert c["code"] == 0
    assert c["res"]["speed_loss"]["written"]   # the file has one: the reference's rho is given
    t, psi, helm, _ = _sil("adaptive", c["res"]["ship_file"], {"rho": 1.0}, 1000.0)
    a = helm.summary()["adaptation"]
    assert a["start"] == "model commissioned" and a["updates"] > 0
    overshoot = psi[t > 10].max() - 30.0
    assert overshoot <= 2.0
    rms, rms_lqg = _rms(t, psi, *KEEP), _rms(*lqg_published_rho_1, *KEEP)
    assert rms <= 1.2 * rms_lqg, (rms, rms_lqg)
    print(f"commissioned K {c['res']['model']['K_1_s']:.4f} 1/s; overshoot {overshoot:.3f} deg, "
          f"RMS {rms:.4f} vs LQG {rms_lqg:.4f} deg, {a['updates']} updates, "
          f"{a['designs']} designs, K {a['model']['K_1_s']:.4f} 1/s, T {a['model']['T_s']:.1f} s")


def _slowing(opts):
    """The Mariner (calm water, gyro noise) from a cold start: 30 deg at 10 s; at 300 s its
    engine is set to 10 kn (the surge equation slows it: 10.0 kn at 900 s); at 900 s the set
    course goes back to 0.  1200 ship seconds at 5 Hz.  Returns (t, psi, helm, sim, the
    adaptation at 300 s and at 900 s)."""
    snap = {}

    def slow(sim, helm, t):
        sim.ship.U0 = 10 * KNOT       # the propeller set for 10 kn
        snap["before"] = helm.ap.adaptation()

    def back(sim, helm, t):
        helm.command(t, "set 0")
        snap["mid"] = helm.ap.adaptation()

    t, psi, helm, sim = _sil("adaptive", None, dict({"L_m": 160.93, "U_kn": 15.0}, **opts),
                             1200.0, events=((300.0, slow), (900.0, back)), sea={})
    return t, psi, helm, sim, snap


def test_slowing_from_15_to_10_kn_is_followed_and_re_identified():
    """A speed change in mid-run.  The adaptive autopilot follows the measured speed (its own
    design model scaled by Nomoto's K ~ U, T ~ 1/U, bumplessly), re-refers its identified
    model to the new speed and determines it again in the next course change; the model it
    finds then holds, inside its 95 % intervals, the changed ship's effective Nomoto-1 values
    found independently by output-error fits (fit_nomoto) of open-loop 5/5 and 10/10
    zig-zags of the Mariner at 10 kn; the later course change overshoots <= 2 deg.  The same
    fits at 15 kn confirm the scaling the schedule relies on (K within 5 %, T within 8 %).
    (A change the schedule cannot predict, and the redesign it needs: the next test.)"""
    from coursekeeper.identification import fit_nomoto, log_from_result
    from coursekeeper.maneuvers import zigzag
    from coursekeeper.models.mariner import Mariner

    # the identifier given the excitation of one course change by a law at rho = 1 (stated:
    # at the default's rho = 4 the gentler law's change at 900 s did not determine the model
    # by 1200 s, docs/helm.md; the weight is the ship's, the identifier's accuracy is tested)
    t, psi, helm, sim, snap = _slowing({"rho": 1.0})
    a = helm.ap.adaptation()
    assert sim.u / KNOT == pytest.approx(10.0, abs=0.1)
    assert a["reschedules"] >= 5 and a["law_U_kn"] == pytest.approx(10.0, rel=0.05)
    assert a["model_U_kn"] == pytest.approx(10.0, rel=0.05)
    assert a["updates"] > snap["mid"]["updates"] and a["determined"]   # re-identified
    # bumpless: no order step at a re-schedule beyond the largest step elsewhere
    k = np.flatnonzero(np.diff(sim.reschedules) > 0) + 1
    step = np.abs(np.diff(sim.orders))
    assert len(k) >= 5 and step[k - 1].max() <= np.delete(step, k - 1).max()
    assert -psi[t > 900.0].min() <= 2.0           # overshoot of the change back to 0
    fits = {}
    for U in (15, 10):
        for amp in (5, 10):
            # 1 s samples and one pass: the same K, T to 0.2 % as 0.1 s and three passes
            zz = zigzag(Mariner(U0=U * KNOT), amp * DEG, dt=1.0)
            f = fit_nomoto(log_from_result(zz.result, "true"), order=1, passes=1)
            fits[U, amp] = dict(zip(f.names, f.theta))
    for amp in (5, 10):
        K10, T10, K15, T15 = (fits[u, amp][n] for u in (10, 15) for n in ("K", "T"))
        assert K10 / K15 == pytest.approx(10 / 15, rel=0.05)
        assert T10 / T15 == pytest.approx(15 / 10, rel=0.08)   # measured 1.42, 1.46
        (klo, khi), (tlo, thi) = a["ci95"]["K_1_s"], a["ci95"]["T_s"]
        assert klo <= K10 <= khi and tlo <= T10 <= thi, (amp, K10, T10, a["ci95"])
    print(f"at 10 kn: K {a['model']['K_1_s']:.4f} {a['ci95']['K_1_s']} 1/s, T "
          f"{a['model']['T_s']:.1f} {a['ci95']['T_s']} s; zig-zag fits 5/5 K "
          f"{fits[10, 5]['K']:.4f} T {fits[10, 5]['T']:.1f}, 10/10 K {fits[10, 10]['K']:.4f} "
          f"T {fits[10, 10]['T']:.1f}; {a['reschedules']} reschedules, {a['designs']} designs")


def test_a_loading_change_in_mid_run_is_identified_and_redesigned_for():
    """A change the speed schedule cannot predict: at 600 s the ``fuji1`` (Nomoto 1, K = 0.16
    1/s, T = 8 s, at constant speed) is loaded, K to 0.7 and T to 1.5 times (0.112 1/s, 12 s).
    With its default settings but rho = 1 (blocks of 1 s here: a fast ship) the adaptive
    autopilot, which had found K and T within 2 % before, re-identifies the loaded ship within
    10 % by 1300 s (the forgetting still holds some of the light ship: its intervals, which
    assume a constant ship, are too narrow to hold the truth), redesigns on it (the design
    moves by more than the 10 % threshold toward it), and the course change after the
    redesign overshoots <= 2 deg.
    Set courses 30 deg at 10 s, 0 at 300 s, 30 at 700 s, 0 at 1000 s; SIL at 5 Hz."""
    ship = get_ship("fuji1")
    assert (ship.K, ship.T) == (0.16, 8.0)
    snap = {}

    def load(sim, helm, t):
        sim.ship.K, sim.ship.T = 0.7 * sim.ship.K, 1.5 * sim.ship.T
        snap["before"] = helm.ap.adaptation()

    def set_course(deg):
        return lambda sim, helm, t: helm.command(t, f"set {deg}")

    events = ((300.0, set_course(0)), (600.0, load), (700.0, set_course(30)),
              (1000.0, set_course(0)))
    # rho = 1 stated: the identifier's accuracy given the excitation of a rho = 1 law (at the
    # default's rho = 4 the gentler course changes gave T = 8.79 s before loading, 10 % off;
    # docs/helm.md has the default's numbers)
    t, psi, helm, sim = _sil("adaptive", None, {"L_m": ship.L_m, "U_kn": 15.0, "id_dt": 1.0,
                                                "rho": 1.0},
                             1300.0, events=events, sea={}, ship="fuji1")
    b, a = snap["before"], helm.ap.adaptation()
    assert b["model"]["K_1_s"] == pytest.approx(0.16, rel=0.02)
    assert b["model"]["T_s"] == pytest.approx(8.0, rel=0.02)
    assert a["model"]["K_1_s"] == pytest.approx(0.112, rel=0.10)
    assert a["model"]["T_s"] == pytest.approx(12.0, rel=0.10)
    assert a["designs"] > b["designs"] and a["reschedules"] == 0
    assert a["design"]["K_1_s"] < 0.9 * b["design"]["K_1_s"]
    assert a["design"]["T_s"] > 1.1 * b["design"]["T_s"]
    assert -psi[t > 1000.0].min() <= 2.0
    print(f"before loading K {b['model']['K_1_s']:.4f} T {b['model']['T_s']:.2f}; after K "
          f"{a['model']['K_1_s']:.4f} {a['ci95']['K_1_s']} T {a['model']['T_s']:.2f} "
          f"{a['ci95']['T_s']}; design K {a['design']['K_1_s']:.4f} T {a['design']['T_s']:.2f}"
          f"; {a['designs']} designs; overshoot {-psi[t > 1000.0].min():.4f} deg")


def test_the_law_reference_starts_at_rest_on_a_wave_disturbed_rate():
    """Engaging at a measured rate of 0.07 deg/s (wave yaw in sea state 4 on the Mariner): from
    a model (a commissioned file) the law's turn reference starts at rest on the measured
    heading; the cold start keeps the measured rate (docs/helm.md: why)."""
    from coursekeeper.autopilots.base import Measurement
    m0 = Measurement(0.3, 0.07 * DEG, 0.0, 7.7)
    for opts, r_d in (({"start": "model"}, 0.0), ({}, 0.07 * DEG),
                      ({"engage_at_rest": "true"}, 0.0)):
        ap = make_autopilot("adaptive", get_ship("mariner"), opts)
        ap.reset(meas0=m0, psi_set0=0.3)
        ref = ap.law_ap.ref
        assert ref.r_d == pytest.approx(r_d, abs=1e-15) and ref.psi_d == pytest.approx(0.3)
