"""Tests that pin what mutation testing of ``coursekeeper.autopilots`` found unpinned
(docs/testing.md, "autopilots"): the registry's defaults and options, the turn shaping of
laws without a feed-forward, the wave filter's gain on its bias, the PID, LQR and observer
laws' details.  Each checks a documented rule, an identity or a hand-derived value; all are
unit-level (no long simulation)."""
import numpy as np
import pytest

from coursekeeper.autopilots.base import Autopilot, Measurement, OpenLoop
from coursekeeper.autopilots.lqr import LQRFullState, _bool
from coursekeeper.autopilots.pid import PID, PIDConfig, fossen_gains
from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.autopilots.turning import RateTurn, TurnShaped
from coursekeeper.design.lqr import design_model, travel_time_lqr
from coursekeeper.errors import ConfigError
from coursekeeper.models import get_ship
from coursekeeper.ops import ARRAY
from coursekeeper.reference import ReferenceModel3
from coursekeeper.units import DEG

# ---- registry: state feedback ------------------------------------------------------------

def test_state_feedback_defaults_to_lees_fuji_gains_and_takes_dt():
    """DESCRIPTIONS: "default: FUJI W = 0.5, 0.586, 12.35" (Lee's gains) on a Nomoto-2 ship;
    ``dt`` is the option's; a ship of another model needs W, and the error names the ship."""
    ap = make_autopilot("state-feedback", get_ship("fuji"), {"dt": 0.25})
    assert ap.W == [0.5, 0.586, 12.35]
    assert ap.dt == 0.25
    assert make_autopilot("state-feedback", get_ship("fuji")).dt == 0.1
    with pytest.raises(ConfigError, match="state-feedback on ship 'fuji1' .* needs gains W"):
        make_autopilot("state-feedback", get_ship("fuji1"))
    with pytest.raises(ConfigError, match="autopilot 'state-feedback' does not take option"):
        make_autopilot("state-feedback", get_ship("fuji"), {"W": [1.0, 2.0], "wn": 1.0})


# ---- turn shaping (laws without a turn feed-forward) -----------------------------------------

class _Named(Autopilot):
    """A law with internal names but no units."""
    internal_names = ("a",)

    def step(self, t, meas, psi_set):
        return 0.0


def test_turn_shaped_law_keeps_the_inner_laws_identity_and_adds_the_reference():
    ship = get_ship("fuji")
    ap = make_autopilot("state-feedback", ship, {}, turn_rate=0.5 * DEG)
    assert isinstance(ap, TurnShaped)
    assert (ap.name, ap.vectorized, ap.needs_true_state) == ("state-feedback", True, True)
    assert ap.internal_names == ("e", "psi_d", "r_d")
    assert ap.internal_units == ("rad", "rad", "rad/s")
    ts = TurnShaped(_Named(), RateTurn(0.5 * DEG, 0.05 * DEG))
    assert ts.internal_units == ("-", "rad", "rad/s")       # no units given: "-" each
    assert ts.vectorized is True and ts.needs_true_state is False

    class Ref:
        pass
    assert repr(TurnShaped(_Named(), Ref())).endswith("ref=Ref)")


def test_turn_shaped_reset_starts_the_reference_on_the_ship_and_the_inner_law_on_it():
    ts = TurnShaped(OpenLoop.step_at(5.0, 0.1), RateTurn(0.5 * DEG, 0.05 * DEG))
    ts.reset()
    assert ts.ref.psi_d == 0.0 and ts.ref.r_d == 0.0
    ts.reset(psi_set0=0.2)
    assert ts.ref.psi_d == 0.2 and ts.ref.r_d == 0.0 and ts.ref.a_d == 0.0
    ts.reset(meas0=Measurement(0.3, 0.2 * DEG, 0.0, 7.0), psi_set0=0.0)
    assert ts.ref.psi_d == 0.3 and ts.ref.r_d == pytest.approx(0.2 * DEG)
    # the inner law is a time table: it sees the time (0 before 5 s, 0.1 from 5 s)
    assert ts.step(1.0, Measurement(0.3, 0.0, 0.0, 7.0), 0.3) == 0.0
    assert ts.step(6.0, Measurement(0.3, 0.0, 0.0, 7.0), 0.3) == 0.1
    # a batch: the reference over runs, the inner law told the batch
    ts.reset(ARRAY, 3, None, 0.1)
    assert ts.ops is ARRAY and ts.n_runs == 3 and ts.inner.n_runs == 3 and ts.inner.ops is ARRAY
    assert np.shape(ts.ref.psi_d) == (3,) and np.all(ts.ref.psi_d == 0.1)
    psi_d, r_d, _ = ts.ref.step(np.full(3, 0.5), 0.1)
    assert np.shape(psi_d) == (3,) and np.all(r_d > 0)


def test_turn_shaped_inner_law_steers_to_the_references_heading():
    """The inner law is given the reference's psi_d, not the set course: on a set course 60
    deg away the state feedback's error is the ship's heading minus psi_d."""
    ship = get_ship("fuji")
    ap = make_autopilot("state-feedback", ship, {}, turn_rate=0.5 * DEG)
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, 7.0, [0.0, 0.0, 0.0, 0.0]))
    m = Measurement(0.0, 0.0, 0.0, 7.0, [0.0, 0.0, 0.0, 0.0])
    for k in range(20):
        ap.step(0.1 * k, m, 60 * DEG)
    assert 0 < ap.ref.psi_d < 1 * DEG
    assert ap.inner.e == pytest.approx(-ap.ref.psi_d)


# ---- LQG with the wave filter, speed-scheduled ---------------------------------------------------

def test_scheduled_wave_filter_lqg_acts_on_the_bias_not_on_the_wave_states():
    """``delta_c = -W X_hat_LF - b_hat``: the gain on the filter state is W, then 0 on the two
    wave states and 1 on the bias, at every speed of the schedule."""
    ship = get_ship("fuji")
    ap = make_autopilot("lqg", ship, {"wave_filter": True, "schedule": True})
    sc = ap.schedule
    for U in (sc.lo, ship.U0, sc.hi):
        Wx, W = sc.at("Wx", U), sc.at("W", U)
        n = len(W)
        np.testing.assert_allclose(Wx[:n], W, rtol=1e-12)
        assert list(Wx[n:]) == [0.0, 0.0, 1.0]


def test_turn_shaped_inner_law_is_reset_on_the_measurement_and_the_references_heading():
    """The adaptive law is turn-shaped (no feed-forward): it is engaged on the first
    measurement (its speed) with the reference's heading as its set course."""
    ship = get_ship("mariner")
    ap = make_autopilot("adaptive", ship, {"rho": 1.0, "rho_start": 1.0}, turn_rate=0.3 * DEG)
    assert isinstance(ap, TurnShaped)
    ap.reset(meas0=Measurement(0.4, 0.0, 0.0, 0.9 * ship.U0), psi_set0=0.1)
    assert ap.inner.U_f == 0.9 * ship.U0
    assert ap.inner._psi_set_last == ap.ref.psi_d == 0.4


# ---- PID ----------------------------------------------------------------------------------------



def _m(psi, r=0.0, u=7.0):
    return Measurement(psi, r, 0.0, u)


def test_pid_law_by_hand_wrapped_error_rate_damping_integral_and_saturation():
    """``delta = -(Kp e + Kd r + Ki z)``, ``e = ssa(psi - psi_set)``, saturated at delta_max;
    z integrates e dt (conditional integration: not while saturated with the error pushing
    further out)."""
    pid = PID(PIDConfig(Kp=2.0, Kd=30.0, Ki=0.05, delta_max=20 * DEG, dt=0.2))
    pid.reset()
    assert pid.psi_d == 0.0 and pid.r_d == 0.0                   # set course 0 by default
    u = pid.step(0.0, _m(2 * np.pi - 0.01, 1e-3), 0.0)          # e = -0.01 across north
    assert u == pytest.approx(-(2.0 * -0.01 + 30.0 * 1e-3))
    assert pid.z == pytest.approx(0.2 * -0.01) and pid.e == pytest.approx(-0.01)
    u = pid.step(0.2, _m(0.02, 0.0), 0.0)
    assert u == pytest.approx(-(2.0 * 0.02 + 0.05 * 0.2 * -0.01))
    assert pid.z == pytest.approx(0.2 * (0.02 - 0.01))
    # saturated: 1 rad of error asks -2 rad; the order is -20 deg and z does not move
    z0 = pid.z
    assert pid.step(0.4, _m(1.0), 0.0) == pytest.approx(-20 * DEG)
    assert pid.z == z0
    # saturated by a large rate: with the error of the order's sign, integrating it pulls the
    # order back (u = ... - Ki z): it integrates; with the other sign it would push further
    pid.reset()
    assert pid.step(0.0, _m(0.001, -1.0), 0.0) == pytest.approx(20 * DEG)
    assert pid.z == pytest.approx(0.2 * 0.001)                  # u > 0, e > 0: integrates
    pid.reset()
    assert pid.step(0.0, _m(-0.001, -1.0), 0.0) == pytest.approx(20 * DEG)
    assert pid.z == 0.0                                          # u > 0, e < 0: stops
    pid.reset()                                  # just beyond the limit: u = 0.5 rad, e > 0
    assert pid.step(0.0, _m(0.001, -0.5 / 30.0 + 0.002 / 30.0), 0.0) == pytest.approx(20 * DEG)
    assert pid.z == pytest.approx(0.2 * 0.001)
    assert pid.internal_values() == (pid.e, pid.z, pid.psi_d, pid.r_d)
    assert pid.internal_names == ("e", "integral", "psi_d", "r_d")
    assert pid.internal_units == ("rad", "rad s", "rad", "rad/s")


def test_pid_batch_integrates_as_its_single_runs():
    """The array path of the conditional integration equals the scalar one, run by run."""
    from coursekeeper.ops import SCALAR
    cfg = PIDConfig(Kp=2.0, Kd=30.0, Ki=0.05, delta_max=20 * DEG, dt=0.2)
    psis = np.array([-0.001, 0.001, 0.02, 1.0, -1.0, 0.001])
    rs = np.array([-1.0, -1.0, 0.0, 0.0, 0.01, -0.5 / 30.0 + 0.002 / 30.0])
    b = PID(cfg)
    b.reset(ARRAY, len(psis))
    ub = [b.step(0.2 * k, Measurement(psis, rs, 0.0, 7.0), 0.0) for k in range(3)]
    for i in range(len(psis)):
        s = PID(cfg)
        s.reset(SCALAR)
        us = [s.step(0.2 * k, _m(psis[i], rs[i]), 0.0) for k in range(3)]
        assert [u[i] for u in ub] == pytest.approx(us, rel=1e-15, abs=0)
        assert b.z[i] == pytest.approx(s.z, rel=1e-15, abs=0)


def test_pid_without_integral_gain_does_not_integrate():
    pid = PID(PIDConfig(Kp=1.0, Kd=0.0, Ki=0.0))
    pid.reset()
    pid.step(0.0, _m(0.1), 0.0)
    assert pid.z == 0.0


def test_pid_feed_forward_is_nomotos_rudder_for_the_references_turn():
    """With a reference: ``delta_ff = (T a_d + r_d)/K``; on the reference's own heading and rate
    (zero error) the order is the feed-forward alone."""
    K, T = 0.2, 10.0
    ref = ReferenceModel3(omega=0.1, zeta=1.0, r_max=1 * DEG, a_max=0.02 * DEG)
    twin = ReferenceModel3(omega=0.1, zeta=1.0, r_max=1 * DEG, a_max=0.02 * DEG)
    pid = PID(PIDConfig(Kp=2.0, Kd=30.0, Ki=0.0, K=K, T=T, ref=ref, delta_max=80 * DEG))
    pid.reset(meas0=_m(0.0))
    twin.reset(0.0, 0.0, 0.0)
    psi, r = 0.0, 0.0
    for k in range(30):
        u = pid.step(0.1 * k, _m(psi, r), 30 * DEG)
        psi_d, r_d, a_d = twin.step(30 * DEG, 0.1)
        e = psi - psi_d
        assert u == pytest.approx((T * a_d + r_d) / K - (2.0 * e + 30.0 * (r - r_d)),
                                  rel=1e-12, abs=1e-15)
        assert (pid.psi_d, pid.r_d) == (psi_d, r_d)
        psi, r = psi_d, r_d                                       # the ship on the reference
    assert r_d > 0


def test_pid_reset_starts_the_reference_and_the_rate_filter_on_the_measurement():
    ref = ReferenceModel3(omega=0.1, zeta=1.0, r_max=1 * DEG, a_max=0.1 * DEG)
    pid = PID(PIDConfig(Kp=1.0, Kd=10.0, K=0.05, T=40.0, ref=ref, Tf=2.0))
    pid.reset(meas0=_m(0.3, 0.002), psi_set0=0.1)
    assert (ref.psi_d, ref.r_d, ref.a_d) == (0.3, 0.002, 0.0)
    assert pid.psi_d == 0.1 and pid.r_d == 0.0 and pid.r_f == 0.002
    assert pid.z == 0.0 and pid.e == 0.0
    pid.reset(psi_set0=0.2)
    assert (ref.psi_d, ref.r_d) == (0.2, 0.0) and pid.r_f == 0.0
    pid.reset(ARRAY, 3, _m(0.3, 0.002))
    assert ref.ops is ARRAY                                       # the reference over runs
    assert np.shape(pid.r_f) == (3,) and np.all(pid.r_f == 0.002)
    assert np.shape(pid.z) == (3,) and np.all(pid.z == 0)
    rates = np.array([0.001, 0.002, 0.003])
    pid.reset(ARRAY, 3, Measurement(np.zeros(3), rates, 0.0, 7.0))
    np.testing.assert_array_equal(pid.r_f, rates)                 # one rate per run


@pytest.mark.parametrize("cfg,words", [
    (dict(Kp=-1.0, Kd=1.0), "gains Kp=-1.0, Kd=1.0, Ki=0.0: must be >= 0"),
    (dict(Kp=1.0, Kd=-1.0), "must be >= 0"), (dict(Kp=1.0, Kd=1.0, Ki=-0.1), "must be >= 0"),
    (dict(Kp=1.0, Kd=1.0, Tf=-1.0), "Tf = -1.0: must be >= 0 s"),
    (dict(Kp=1.0, Kd=1.0, ref=ReferenceModel3()),
     "^PID with a reference model needs the Nomoto K, T for feed-forward$"),
    (dict(Kp=1.0, Kd=1.0, ref=ReferenceModel3(), K=0.05), "needs the Nomoto K, T"),
    (dict(Kp=1.0, Kd=1.0, ref=ReferenceModel3(), T=40.0), "needs the Nomoto K, T")])
def test_pid_config_errors_name_the_value_and_range(cfg, words):
    with pytest.raises(ConfigError, match=words.replace("(", r"\(")):
        PID(PIDConfig(**cfg))
    cfg = PIDConfig(Kp=0.0, Kd=0.0, Ki=0.0, Tf=0.0)               # zero is accepted
    assert PID(cfg).config is cfg


def test_pid_kalman_refusals():
    from coursekeeper.design.kalman import kalman_discrete
    from coursekeeper.design.lqr import design_model
    ship = get_ship("fuji1")
    kf = kalman_discrete(*design_model(ship), 0.1, 1 * DEG, 0.1 * DEG)
    PID(PIDConfig(1.0, 1.0, kalman=kf))
    with pytest.raises(ConfigError, match=r"^PID: give the Kalman estimator or the rate "
                       r"filter Tf, not both$"):
        PID(PIDConfig(1.0, 1.0, Tf=1.0, kalman=kf))
    with pytest.raises(ConfigError, match=r"period 0.1 s is not the PID's 0.2 s"):
        PID(PIDConfig(1.0, 1.0, dt=0.2, kalman=kf))
    with pytest.raises(ConfigError, match=r"^PID: the Kalman estimator and the speed schedule "
                       r"do not go together \(the filter is designed at one speed\)$"):
        PID(PIDConfig(1.0, 1.0, kalman=kf, schedule=object()))


def test_fossen_gains_by_hand():
    """Kp = T wn^2/K, Kd = (2 zeta wn T - 1)/K, Ki = wn Kp/10; default wn = clip(4/|T|, 0.03,
    0.1) raised to 1/(2 zeta T) if Kd would be negative."""
    K, T = 0.05, 40.0
    Kp, Kd, Ki, wn = fossen_gains(K, T, 0.06, 0.8)
    assert (Kp, Kd, Ki, wn) == pytest.approx((T * 0.06**2 / K, (2 * 0.8 * 0.06 * T - 1) / K,
                                              0.06 * T * 0.06**2 / K / 10, 0.06))
    assert fossen_gains(K, 400.0)[3] == pytest.approx(0.03)       # 4/400 = 0.01, clipped up
    assert fossen_gains(K, 20.0)[3] == pytest.approx(0.1)         # 4/20 = 0.2, clipped down
    assert fossen_gains(K, 80.0)[3] == pytest.approx(0.05)        # 4/80 inside the clip
    # T = 4 s: wn 0.1, 2 zeta wn T = 0.8 < 1 would make Kd < 0: wn = 1/(2 zeta T) = 0.125
    assert fossen_gains(K, 4.0)[3] == pytest.approx(0.125)
    assert fossen_gains(K, 4.0, zeta=2.0)[3] == pytest.approx(0.1)  # 1/16 < 0.1: kept
    assert fossen_gains(K, 4.0)[1] == pytest.approx(0.0, abs=1e-12)
    assert fossen_gains(K, 0.5)[3] == pytest.approx(1.0)         # a fast ship, T below 1 s
    # a small Kp (a large K) is still the pole placement
    Kp, Kd, _, _ = fossen_gains(1.0, 10.0, 0.1)
    assert (Kp, Kd) == pytest.approx((0.1, 1.0))
    # the gains are never negative (PID refuses them): a negative K (the rudder's sign
    # reversed) at the raised wn (Kd exactly 0) takes the gains by |K|
    Kp, Kd, Ki, wn = fossen_gains(-0.05, 4.0)
    assert Kp > 0 and Kd > 0 and Ki > 0
    for bad in (dict(wn=0.0), dict(wn=-1.0), dict(wn=0.1, zeta=0.0)):
        with pytest.raises(ConfigError, match="must be > 0"):
            fossen_gains(K, T, **bad)


def test_fossen_gains_of_a_course_unstable_model_place_the_poles_of_its_loop():
    """T < 0 (course-unstable): the gains of the mirrored loop ``|K|/(s (|T| s + 1))`` by
    Fossen's rule with the sign of the damping term turned, ``Kp = |T| wn^2/|K|``,
    ``Kd = (2 zeta wn |T| + 1)/|K|``, ``Ki = wn Kp/10``: values by hand."""
    K, T, wn, zeta = 0.05, -30.0, 0.08, 0.8
    Kp, Kd, Ki, _ = fossen_gains(K, T, wn, zeta)
    assert Kp == pytest.approx(30.0 * wn * wn / 0.05)
    assert Kd == pytest.approx((2 * zeta * wn * 30.0 + 1) / 0.05)
    assert Ki == pytest.approx(wn * Kp / 10)


# ---- the LQR family ------------------------------------------------------------------------------



def _fuji1_design(integral=True, rho=4.0):
    return travel_time_lqr(*design_model(get_ship("fuji1")), rho, integral)


def test_lqr_integral_is_clamped_so_that_its_order_stays_within_the_rudder_limit():
    """``xi`` integrates e dt, clamped to ``delta_max/|W_I|``: the law is ``-W X - W_I xi``;
    floats and arrays alike."""
    d = _fuji1_design()
    ap = LQRFullState(d, dt=0.5, delta_max=10 * DEG, x_index=())
    ap.reset()
    e = 0.2
    u = ap.step(0.0, _m(e, 0.01), 0.0)
    assert u == pytest.approx(-(d.W[0] * e + d.W[1] * 0.01))   # xi was 0
    assert ap.xi == pytest.approx(0.5 * e)
    u = ap.step(0.5, _m(e, 0.01), 0.0)
    assert u == pytest.approx(-(d.W[0] * e + d.W[1] * 0.01) - d.W_I * 0.5 * e)
    lim = 10 * DEG / abs(d.W_I)
    for k in range(int(4 * lim / (0.5 * e)) + 2):
        ap.step(0.5 * k, _m(e), 0.0)
    assert ap.xi == pytest.approx(lim, rel=1e-12)
    for k in range(int(4 * lim / (0.5 * e)) + 2):
        ap.step(0.5 * k, _m(-e), 0.0)
    assert ap.xi == pytest.approx(-lim, rel=1e-12)
    ap.reset(ARRAY, 2)
    for k in range(int(4 * lim / (0.5 * e)) + 2):
        ap.step(0.5 * k, Measurement(np.array([e, -e]), np.zeros(2), 0.0, 7.0), 0.0)
    np.testing.assert_allclose(ap.xi, [lim, -lim], rtol=1e-12)
    assert ap.internal_values() == (ap.e, ap.xi)


def test_lqr_steady_turn_feed_forward_and_reference_defaults():
    """set_turn_rate: the steady turn of the design model at rate r needs the rudder r/K (a
    Nomoto-1 ship: g_r = 1/K) and, for the Nomoto-2 realisation, x3 at its steady value; the
    reference's omega is 0.7 of the slowest closed-loop pole, clipped to 0.02..0.1 rad/s; the
    acceleration feed-forward is T/K when K, T are given, else none."""
    ship = get_ship("fuji1")
    K, T = ship.nomoto1()
    d = _fuji1_design(False)
    ap = LQRFullState(d, x_index=()).set_turn_rate(0.5 * DEG)
    assert ap.g_r == pytest.approx(1 / K, rel=1e-9) and ap.g_a == 0.0
    slow = np.min(np.abs(np.real(d.poles)))
    assert ap.ref.omega == pytest.approx(min(0.1, max(0.02, 0.7 * slow)))
    assert ap.ref.r_max == ap.r_max == 0.5 * DEG
    assert ap.ref.a_max == pytest.approx(0.5 * DEG * ap.ref.omega)
    ap = LQRFullState(d, x_index=()).set_turn_rate(0.5 * DEG, 0.05, K, T)
    assert ap.ref.omega == 0.05 and ap.g_a == pytest.approx(T / K)
    # the clip: a quick ship's loop (poles beyond 1/7 rad/s) and a sluggish one's
    from coursekeeper.models import Nomoto1, SteeringLimits
    quick = Nomoto1("quick", K=1.0, T=2.0, L_m=20.0, U0=8.0, steering=SteeringLimits(0.6, 0.2))
    dq = travel_time_lqr(*design_model(quick), 0.01, False)
    assert np.min(np.abs(np.real(dq.poles))) > 0.1 / 0.7
    assert LQRFullState(dq, x_index=()).set_turn_rate(1 * DEG).ref.omega == 0.1
    slug = Nomoto1("slug", K=0.005, T=300.0, L_m=300.0, U0=5.0,
                   steering=SteeringLimits(0.6, 0.02))
    ds = travel_time_lqr(*design_model(slug), 100.0, False)
    assert np.min(np.abs(np.real(ds.poles))) < 0.02 / 0.7
    assert LQRFullState(ds, x_index=()).set_turn_rate(1 * DEG).ref.omega == 0.02
    for bad in (0.0, -1.0):
        with pytest.raises(ConfigError, match="r_max = .*: must be > 0 rad/s"):
            LQRFullState(d, x_index=()).set_turn_rate(bad)
    # Nomoto 2 (FUJI): on the steady turn A X + B delta = 0 with psi free
    fuji = get_ship("fuji")
    d2 = travel_time_lqr(*design_model(fuji), 4.0)
    ap2 = LQRFullState(d2).set_turn_rate(0.5 * DEG)
    X = np.concatenate([[0.0, 1.0], ap2.g_x])
    np.testing.assert_allclose((d2.A @ X + d2.B[:, 0] * ap2.g_r)[1:], 0.0, atol=1e-12)
    assert ap2.g_r == pytest.approx(1 / fuji.nomoto1()[0], rel=1e-6)


def test_lqr_in_a_turn_acts_on_the_error_about_the_reference():
    """``delta_c = delta_ff - W (X - X_d)``, ``X_d = (0, r_d)``, ``delta_ff = g_r r_d``."""
    d = _fuji1_design(False)
    ap = LQRFullState(d, x_index=()).set_turn_rate(0.5 * DEG, 0.05)
    twin = ReferenceModel3(omega=0.05, zeta=1.0, r_max=0.5 * DEG, a_max=0.5 * DEG * 0.05)
    ap.reset(meas0=_m(0.0))
    twin.reset(0.0, 0.0, 0.0)
    for k in range(20):
        u = ap.step(0.1 * k, _m(0.01, 0.001), 30 * DEG)
        psi_d, r_d, a_d = twin.step(30 * DEG, 0.1)
        assert u == pytest.approx(ap.g_r * r_d - (d.W[0] * (0.01 - psi_d)
                                                   + d.W[1] * (0.001 - r_d)), rel=1e-12)
    assert r_d > 0


def test_option_bool_words():
    for v in (True, "true", "Yes", "1"):
        assert _bool("integral", v) is True
    for v in (False, "false", "NO", "0"):
        assert _bool("integral", v) is False
    with pytest.raises(ConfigError, match="option integral = 'maybe': must be true or false"):
        _bool("integral", "maybe")
    with pytest.raises(ConfigError, match="must be true or false"):
        _bool("integral", 1)


def test_lqr_family_option_refusals():
    ship = get_ship("fuji")
    for name in ("lqr", "lqg"):
        with pytest.raises(ConfigError, match=f"^autopilot '{name}': schedule = true does not "
                           "take a preset rate of turn"):
            make_autopilot(name, ship, {"schedule": True, "r_max": 0.01})
    with pytest.raises(ConfigError, match="give r_max .* not both"):
        make_autopilot("lqr", ship, {"r_max": 0.01}, turn_rate=0.01)
    with pytest.raises(ConfigError, match="ref_omega needs r_max"):
        make_autopilot("lqg", ship, {"ref_omega": 0.05})
    with pytest.raises(ConfigError, match="lqr-observer order = 4: accepted 1..3"):
        make_autopilot("lqr-observer", ship, {"order": 4})
    with pytest.raises(ConfigError, match="lqr-observer order = 0: accepted 1..3"):
        make_autopilot("lqr-observer", ship, {"order": 0})
    with pytest.raises(ConfigError, match="lqg option wave_omega needs wave_filter = true"):
        make_autopilot("lqg", ship, {"wave_omega": 0.8})
    for k in ("wave_omega", "wave_lambda", "wave_sigma_deg"):
        with pytest.raises(ConfigError, match=f"{k} = .*must be > 0"):
            make_autopilot("lqg", ship, {"wave_filter": True, k: 0.0})
    with pytest.raises(ConfigError, match="autopilot 'lqg' does not take option"):
        make_autopilot("lqg", ship, {"wave_filter": True, "poles": [-1.0]})
    with pytest.raises(ConfigError, match="autopilot 'lqg' does not take option"):
        make_autopilot("lqg", ship, {"poles": [-1.0]})


def test_lqr_factory_options_reach_the_design():
    """dt, rho, integral, q_int, sigmas and the wave model reach what they set."""
    ship = get_ship("fuji")
    ap = make_autopilot("lqr", ship, {"dt": 0.2, "rho": 2.0, "integral": "yes", "q_int": 0.04})
    ref = travel_time_lqr(*design_model(ship), 2.0, True, 0.04)
    assert ap.dt == 0.2 and ap.W_I == pytest.approx(ref.W_I)
    np.testing.assert_allclose(ap.W, ref.W, rtol=1e-12)
    assert ap.x_index == (ship.state_names.index("x3"),)
    g = make_autopilot("lqg", ship, {"sigma_w_deg": 2.0, "sigma_psi_deg": 0.3})
    assert (g.sigma_w, g.sigma_psi) == pytest.approx((2.0 * DEG, 0.3 * DEG))
    assert make_autopilot("lqg", ship, {}).sigma_w == pytest.approx(1.0 * DEG)
    w = make_autopilot("lqg", ship, {"wave_filter": True, "wave_omega": 0.6, "wave_lambda": 0.2,
                                     "wave_sigma_deg": 0.5, "sigma_b_deg": 0.02})
    # K_w of a shaping filter with variance sigma^2: sigma sqrt(4 lam w0)
    assert (w.w0, w.lam) == (0.6, 0.2)
    assert w.K_w == pytest.approx(0.5 * DEG * np.sqrt(4 * 0.2 * 0.6))
    assert w.Qc[2, 2] == pytest.approx((0.02 * DEG) ** 2)
    assert w.Qc[0, 0] == pytest.approx((0.1 * DEG) ** 2 * 0.1)     # sigma_w 0.1 deg default
    o = make_autopilot("lqr-observer", ship, {"order": 3})
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(o.D).real), [-0.7, -0.5, -0.3])
    o = make_autopilot("lqr-observer", ship, {})
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(o.D).real), [-0.5, -0.3])
    assert o.z0 == "measured"


# ---- open loop, registry ----------------------------------------------------------------------

def test_step_at_is_zero_until_t0_then_the_order():
    ap = OpenLoop.step_at(5.0, 0.1, dt=0.2)
    ap.reset()
    assert ap.dt == 0.2 and ap.times == [0.0, 5.0]
    assert [ap.step(t, _m(0.0), 0.0) for t in (0.0, 4.9, 5.0, 9.0)] == [0.0, 0.0, 0.1, 0.1]
    at0 = OpenLoop.step_at(0.0, 0.1, dt=0.2)
    assert at0.dt == 0.2 and at0.times == [0.0]
    at0.reset()
    assert at0.step(0.0, _m(0.0), 0.0) == 0.1
    half = OpenLoop.step_at(0.5, 0.1)                              # a step within the first second
    assert half.dt == 0.1 and half.times == [0.0, 0.5]


def test_every_registered_autopilot_is_available():
    from coursekeeper.autopilots.registry import AUTOPILOTS, available
    assert available() == list(AUTOPILOTS)


def test_pid_scheduled_logs_its_speed_and_the_turn_mode_replaces_the_reference():
    from coursekeeper.autopilots.turning import turn_mode
    ship = get_ship("fuji1")
    pid = PID.for_ship(ship, schedule=True, ref=False)
    pid.reset()                                                    # no measurement: U0
    assert pid.internal_values()[-1] == pytest.approx(ship.U0)
    assert pid.internal_names == ("e", "integral", "psi_d", "r_d", "scheduled")
    assert pid.internal_units == ("rad", "rad s", "rad", "rad/s", "m/s")
    pid.reset(meas0=_m(0.0, 0.0, 0.8 * ship.U0))
    assert pid.internal_values()[-1] == pytest.approx(0.8 * ship.U0)
    pid.step(0.0, _m(0.0, 0.0, 0.7 * ship.U0), 0.0)             # the filter follows the log
    a = pid.schedule.a
    assert pid.internal_values()[-1] == pytest.approx(0.8 * ship.U0 - a * 0.1 * ship.U0)
    assert PID.internal_names == ("e", "integral", "psi_d", "r_d")   # the class keeps its own
    tm = turn_mode(ship, 0.5 * DEG)
    pid = PID.for_ship(ship, turn=tm)
    assert pid.ref is tm.ref and (pid.K, pid.T) == (tm.K, tm.T)


# ---- state feedback, the scheduled observer ---------------------------------------------------

def test_state_feedback_on_unmeasured_states_without_the_true_state_says_why():
    from coursekeeper.autopilots.statefeedback import StateFeedback
    ap = StateFeedback([0.5, 0.586, 12.35])
    ap.reset()
    with pytest.raises(ConfigError, match=r"^state feedback on unmeasured states needs the "
                       r"simulator's true state \(use an observer-based autopilot on a real "
                       r"ship\)$"):
        ap.step(0.0, _m(0.1), 0.0)
    ap.reset(ARRAY, 3)
    assert ap.ops is ARRAY and ap.n_runs == 3 and np.shape(ap.internal_values()[0]) == (3,)


def test_scheduled_observer_tabulates_its_own_matrices_at_each_speed():
    """A scheduled lqr-observer (full order) tabulates ``Phi, gE, gF, P0`` with the gains; at
    the design speed (interpolated between the grid's knots) the tables are the fixed
    full-order observer's."""
    ship = get_ship("fuji")
    sch = make_autopilot("lqr-observer", ship, {"schedule": True})
    fix = make_autopilot("lqr-observer", ship, {"order": 3})
    sc = sch.schedule
    assert {"W", "W_I", "Phi", "gE", "gF", "P0"} <= set(sc.tables)
    for k in ("Phi", "gE", "gF", "P0"):
        np.testing.assert_allclose(sc.at(k, ship.U0), getattr(fix, k), rtol=2e-3, atol=1e-5)
    assert set(fix.gain_tables(fix.design)) == {"W", "W_I", "Phi", "gE", "gF", "P0"}
    # the functional observer (order 2, no poles kept): the gains only
    assert set(make_autopilot("lqr-observer", ship, {}).gain_tables(fix.design)) == {"W", "W_I"}


def test_scheduled_lqg_and_lqr_follow_the_speed_with_their_filters_tables():
    ship = get_ship("fuji")
    sch = make_autopilot("lqg", ship, {"schedule": True})
    fix = make_autopilot("lqg", ship, {})
    sc = sch.schedule
    assert {"W", "W_I", "L", "Phi_k", "Gam", "Wx"} <= set(sc.tables)
    for k, mine in (("L", fix.L), ("Phi_k", fix.Phi_k), ("Gam", fix.Gam), ("Wx", fix.Wx)):
        np.testing.assert_allclose(sc.at(k, ship.U0), mine, rtol=2e-3, atol=1e-5)
    lqr = make_autopilot("lqr", ship, {"schedule": True})
    lqr.reset(meas0=Measurement(0.0, 0.0, 0.0, ship.U0, [0.0] * 4))
    lqr.step(0.0, Measurement(0.0, 0.0, 0.0, 0.7 * ship.U0, [0.0] * 4), 0.0)
    assert lqr.internal_values()[-1] < ship.U0                      # the speed it follows


def test_full_state_lqr_keeps_its_turn_mode_and_only_its_extra_states():
    ship = get_ship("fuji")
    ap = make_autopilot("lqr", ship, {}, turn_rate=0.5 * DEG)
    assert isinstance(ap.ref, RateTurn) and ap.ref.r_max == 0.5 * DEG
    d = travel_time_lqr(*design_model(ship), 4.0)
    assert LQRFullState(d, x_index=(2, 5)).x_index == (2,)         # one extra state: x3


def test_lqr_turn_on_nomoto2_feeds_forward_the_steady_turn_and_the_acceleration():
    """``delta_c = g_r r_d + (T/K) a_d - W (X - X_d)``, ``X_d = (0, r_d, g_x r_d)`` (the steady
    turn's x3), the reference Fossen's 3rd-order model with zeta = 1 at r_max (by hand)."""
    ship = get_ship("fuji")
    d = travel_time_lqr(*design_model(ship), 4.0)
    K, T = 0.16, 10.0
    ap = LQRFullState(d).set_turn_rate(0.4 * DEG, 0.05, K, T)
    assert ap.g_a == pytest.approx(T / K)
    twin = ReferenceModel3(omega=0.05, zeta=1.0, r_max=0.4 * DEG, a_max=0.4 * DEG * 0.05)
    st = [0.0, 0.0, 0.0, 0.0]
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, 7.0, st))
    twin.reset(0.0, 0.0, 0.0)
    x3 = 1e-4
    for k in range(400):
        u = ap.step(0.1 * k, Measurement(0.0, 0.0, 0.0, 7.0, [0.0, 0.0, x3, 0.0]), 30 * DEG)
        psi_d, r_d, a_d = twin.step(30 * DEG, 0.1)
        X_d = np.array([0.0, r_d, ap.g_x[0] * r_d])
        X = np.array([0.0 - psi_d, 0.0, x3])
        assert u == pytest.approx(ap.g_r * r_d + T / K * a_d - d.W @ (X - X_d), rel=1e-9,
                                  abs=1e-12)
    assert r_d > 0.3 * DEG and a_d != 0.0                          # turning, accelerating
    ap2 = LQRFullState(d).set_turn_rate(0.4 * DEG, 0.05, K, None)
    assert ap2.g_a == 0.0                                           # K alone: no acceleration
