"""Pins of the adaptive autopilot's parts that mutation testing found unpinned
(docs/testing.md, "autopilots"): the identified model re-referred to a new speed, the
steady-course test of a change of law, the take-over, the shadow filter fed the applied order,
and what ``adaptation()`` reports.  Unit-level: each builds the autopilot and calls one part;
the options are given explicitly (the defaults of the rudder weights may change)."""
import math

import numpy as np
import pytest

from coursekeeper.autopilots.adaptive import ON_COURSE, ON_COURSE_RATE, SPEED_CI_REL, Adaptive
from coursekeeper.autopilots.base import Measurement
from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.models import get_ship
from coursekeeper.units import DEG, KNOT


def _adaptive(**opts):
    o = {"rho": 2.0, "rho_start": 1.5}
    o.update(opts)
    return make_autopilot("adaptive", get_ship("mariner"), o)


def _model_of(ap):
    """``(K, T, delta_0)`` of the discrete model ``r[k+1] = a r + b delta + c`` held in the
    scaled ``theta`` (module docstring: ``a = exp(-h/T)``, ``b = K (1 - a)``, ``delta_0 =
    -c/b``), computed from the definitions."""
    rs, ds, _ = ap.scale
    a, b, c = ap.theta[0], ap.theta[1] * rs / ds, ap.theta[2] * rs
    return b / (1 - a), -ap.h / math.log(a), -c / b


def test_the_model_re_referred_to_a_new_speed_is_nomotos_scaling_with_the_neutral_rudder():
    """K ~ U, T ~ 1/U, the neutral rudder kept, the covariance SPEED_CI_REL relative (1 sigma,
    sigma^2 P) on a's distance from 1, on b and on a neutral rudder of 3 deg; and the model must
    be determined again (no fresh update)."""
    ap = _adaptive()
    rs, ds, _ = ap.scale
    K, T, d0 = 0.02, 50.0, 2.0 * DEG
    a = math.exp(-ap.h / T)
    b = K * (1 - a)
    ap.theta = np.array([a, b * ds / rs, -b * d0 / rs])
    ap.K_hat, ap.T_hat = K, T
    ap.sigma2 = 4.0
    ap._fresh = 25
    U0 = ap.U_id
    ap._rescale_model(1.25 * U0)
    K1, T1, d1 = _model_of(ap)
    assert K1 == pytest.approx(1.25 * K, rel=1e-12) and T1 == pytest.approx(T / 1.25, rel=1e-12)
    assert d1 == pytest.approx(d0, rel=1e-12)
    assert (ap.K_hat, ap.T_hat, ap.U_id) == pytest.approx((1.25 * K, T / 1.25, 1.25 * U0))
    a1, b1 = ap.theta[0], ap.theta[1]
    sd = np.sqrt(np.diag(ap.sigma2 * ap.P))
    np.testing.assert_allclose(sd, SPEED_CI_REL * np.array([1 - a1, b1, b1 * 3 * DEG / ds]),
                               rtol=1e-12)
    assert ap._fresh == 0 and not ap.determined()


@pytest.mark.parametrize("err_deg,r_deg_s,ok", [
    (0.99, 0.0, True), (0.0, 0.049, True), (2.0, 0.0, False), (0.0, 0.1, False),
    (1.0, 0.0, False), (0.0, 0.05, False), (-0.99, -0.049, True)])
def test_a_steady_course_is_below_one_degree_and_0_05_deg_s(err_deg, r_deg_s, ok):
    """"On a steady course": heading error *and* rate of turn below ON_COURSE, ON_COURSE_RATE
    (strictly); the error is the heading minus the set course (a set course of 1 rad with the
    ship on it is on course)."""
    assert ON_COURSE == 1.0 * DEG and ON_COURSE_RATE == 0.05 * DEG
    psi_set = 1.0
    m = Measurement(psi_set + err_deg * DEG, r_deg_s * DEG, 0.0, 7.0)
    if err_deg == 1.0:   # exactly at the limit: the same float as ON_COURSE
        m = m._replace(psi=ON_COURSE)
        psi_set = 0.0
    if r_deg_s == 0.05:
        m = m._replace(r=ON_COURSE_RATE)
    assert Adaptive._on_course(m, psi_set) is ok


def test_the_shadow_filter_predicts_with_the_applied_order_within_the_gear_limit():
    ap = _adaptive()
    sh = ap._design(ap.K0, ap.T0, ap.U, 1.0)
    sh.reset()
    x0 = sh.x.copy()
    G = sh.kf.Gamma[:, 0]
    Adaptive._follow(sh, 0.10, 0.05)
    np.testing.assert_allclose(sh.x, x0 + G * 0.05, rtol=1e-12, atol=1e-15)
    x1 = sh.x.copy()
    Adaptive._follow(sh, 1.0, 0.05)                 # 1 rad ordered: the gear gives 35 deg
    np.testing.assert_allclose(sh.x, x1 + G * (sh.delta_max - 0.05), rtol=1e-12, atol=1e-15)


def test_take_over_hands_the_law_over_bumplessly_and_counts_the_design():
    ap = _adaptive()
    sh = ap._design(0.02, 50.0, 8.0, ap.rho)
    sh.reset()
    xi0 = sh.xi
    ap.shadow, ap.shadow_model = sh, (0.02, 50.0, 8.0)
    ap.designs = 2
    u = ap._take_over(500.0, 0.01, 0.03)
    assert u == 0.01                                # this tick: the old law's order
    assert sh.xi == pytest.approx(xi0 + (0.03 - 0.01) / sh.W_I, rel=1e-12)
    assert ap.law_ap is sh and ap.shadow is None
    assert (ap.K_design, ap.T_design, ap.U_design, ap.U_law) == (0.02, 50.0, 8.0, 8.0)
    assert ap.rho_law == 2.0 and ap.t_design == 500.0 and ap.designs == 3


def test_adaptation_reports_every_field_in_its_unit():
    ap = _adaptive()
    rs, ds, _ = ap.scale
    ap.updates, ap.designs, ap.rejected, ap.excited, ap.reschedules = 3, 2, 1, True, 5
    ap.K_hat, ap.T_hat = 0.0123, 45.6
    ap.ci = {"K_1_s": (0.01, 0.03), "T_s": (40.0, 60.0)}
    ap.K_design, ap.T_design = 0.02, 50.0
    ap.U_f, ap.U_id, ap.U_law, ap.U_design = 7.0, 7.2, 7.4, 7.6
    ap.theta = np.array([0.9, 0.5, -0.5 * 2.0 * DEG / ds])       # neutral rudder 2 deg
    assert ap.adaptation() == {
        "start": "L/U", "updates": 3, "designs": 2, "rejected": 1, "excited": True,
        "determined": False, "model": {"K_1_s": 0.0123, "T_s": 45.6},
        "ci95": {"K_1_s": [0.01, 0.03], "T_s": [40.0, 60.0]},
        "design": {"law": "lqg", "K_1_s": 0.02, "T_s": 50.0, "U_kn": pytest.approx(7.6 / KNOT),
                   "rho": 1.5},
        # a given rho is the designs' weight: nothing learnt from the speed log
        "speed_loss": {"rho": 2.0, "k_sigma": None, "from": "rho", "fit": None},
        "order": 1, "speed_kn": pytest.approx(7.0 / KNOT),
        "model_U_kn": pytest.approx(7.2 / KNOT), "schedule": True,
        "law_U_kn": pytest.approx(7.4 / KNOT), "reschedules": 5,
        "neutral_rudder_deg": pytest.approx(2.0, rel=1e-12)}
    from coursekeeper.autopilots.surge import SurgeSeen
    ap.surge = SurgeSeen(2.1, (1.6, 2.6), 120.0, 15.0 * KNOT, 30, True)
    assert ap.adaptation()["speed_loss"]["fit"] == {
        "k_sigma": 2.1, "ci95": [1.6, 2.6], "T0_s": 120.0, "u0_kn": pytest.approx(15.0),
        "blocks": 30, "determined": True}
    ap.surge = None
    assert ap.adaptation_text() == "ADAPT n 3 K 0.0123 T 45.6"
    from coursekeeper.autopilots.adaptive import MIN_UPDATES
    ap.updates = ap._fresh = MIN_UPDATES
    ap.ci = {"K_1_s": (0.012, 0.0126), "T_s": (45.0, 46.0)}
    assert ap.adaptation_text() == f"ADAPT n {MIN_UPDATES} K 0.0123 T 45.6 ok"
    assert ap.adaptation()["determined"] is True


def _ready(ap, K_rel=1.3):
    """``ap`` with a determined model 30 % off its design model, on course, its last design
    long ago: a redesign is due."""
    from coursekeeper.autopilots.adaptive import MIN_UPDATES
    ap.updates = ap._fresh = MIN_UPDATES
    ap.K_hat, ap.T_hat = ap.K_design * K_rel, ap.T_design
    ap.ci = {"K_1_s": (0.9 * ap.K_hat, 1.1 * ap.K_hat), "T_s": (0.9 * ap.T_hat, 1.1 * ap.T_hat)}
    m = Measurement(0.0, 0.0, 0.0, ap.U_id)
    ap.reset(meas0=m)
    return m


def test_a_redesign_waits_for_every_one_of_its_conditions():
    """A redesign starts only with no shadow law running, a determined model, redesign_min_s
    since the last design (inclusive) and a steady course."""
    ap = _adaptive(redesign_min_s=300.0)
    m = _ready(ap)
    ap._maybe_redesign(1000.0, m, 0.0)
    first = ap.shadow
    assert first is not None                                    # all conditions met
    ap._maybe_redesign(1001.0, m, 0.0)
    assert ap.shadow is first                                   # one at a time
    ap = _adaptive(redesign_min_s=300.0)
    m = _ready(ap)
    ap.ci = {"K_1_s": (0.1 * ap.K_hat, 1.9 * ap.K_hat), "T_s": ap.ci["T_s"]}
    ap._maybe_redesign(1000.0, m, 0.0)
    assert ap.shadow is None                                    # not determined
    ap = _adaptive(redesign_min_s=300.0)
    m = _ready(ap)
    ap.t_design = 800.0
    ap._maybe_redesign(1000.0, m, 0.0)
    assert ap.shadow is None                                    # 200 s since the last
    ap._maybe_redesign(1100.0, m, 0.0)
    assert ap.shadow is not None                                # exactly 300 s: due
    ap = _adaptive(redesign_min_s=300.0)
    m = _ready(ap)
    ap._maybe_redesign(1000.0, m._replace(psi=5 * DEG), 0.0)
    assert ap.shadow is None                                    # in a course change


def test_determined_at_exactly_ci_rel():
    """Half widths exactly ``ci_rel`` of the estimate (binary-exact numbers) count."""
    from coursekeeper.autopilots.adaptive import MIN_UPDATES
    ap = _adaptive(ci_rel=0.5)
    ap.updates = ap._fresh = MIN_UPDATES
    ap.K_hat, ap.T_hat = 0.25, 64.0
    ap.ci = {"K_1_s": (0.125, 0.375), "T_s": (32.0, 96.0)}
    assert ap.determined()


@pytest.mark.parametrize("K,T,due", [(0.625, 64.0, False), (0.5, 80.0, False),
                                     (0.6875, 64.0, True)])
def test_a_model_changed_by_exactly_redesign_rel_is_kept(K, T, due):
    """A redesign needs a change of K or T *beyond* redesign_rel (binary-exact numbers: 25 %
    exactly is kept, 37.5 % is not)."""
    ap = _adaptive(redesign_rel=0.25)
    m = _ready(ap)
    ap.K_design, ap.T_design = 0.5, 64.0
    ap.K_hat, ap.T_hat = K, T
    ap.ci = {"K_1_s": (0.9 * K, 1.1 * K), "T_s": (0.9 * T, 1.1 * T)}
    ap._maybe_redesign(1000.0, m, 0.0)
    assert (ap.shadow is not None) is due


def test_the_shadow_law_is_designed_on_the_identified_model_and_starts_on_the_set_course():
    """The shadow LQG: the travel-time design (rho) on the identified K, T at the model's
    speed; engaged on the set course at rest (its reference neither at the measured heading
    nor at the wave-disturbed rate), scalar; its model and start time kept for the take-over."""
    from coursekeeper.autopilots.adaptive import prior_ship
    from coursekeeper.design.lqr import design_model, travel_time_lqr
    from coursekeeper.ops import SCALAR
    ap = _adaptive()
    m = _ready(ap)
    ap.U_id = 1.1 * ap.U_design
    ap.K_hat = ap.K_hat * 1.1
    ap.T_hat = ap.T_hat / 1.1 * 1.3
    m = m._replace(psi=0.5 * DEG, r=0.02 * DEG)
    ap._maybe_redesign(1000.0, m, 0.0)
    sh = ap.shadow
    ref = travel_time_lqr(*design_model(prior_ship(ap.L, ap.U_id, ap.K_hat, ap.T_hat)), 2.0,
                          True)
    np.testing.assert_allclose(sh.W, ref.W, rtol=1e-9)
    assert sh.W_I == pytest.approx(ref.W_I, rel=1e-9)
    assert sh.ops is SCALAR and sh.psi_set == 0.0
    assert sh.ref.psi_d == 0.0 and sh.ref.r_d == 0.0
    assert ap.shadow_model == (ap.K_hat, ap.T_hat, ap.U_id) and ap.t_shadow == 1000.0
