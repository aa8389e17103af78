"""Functional observer (Lee eqs 20-24), full-order Luenberger, Kalman, and the eq 30 cost."""
import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import simpson, solve_ivp

from coursekeeper.autopilots.lqr import LQRFullState, LQRObserver
from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.design.kalman import kalman_continuous, kalman_discrete
from coursekeeper.design.lqr import design_model, quadratic_cost, travel_time_lqr
from coursekeeper.design.observers import (
    companion,
    functional_observer,
    inoue_coefficients,
    luenberger,
)
from coursekeeper.engine import Scenario, simulate, simulate_batch
from coursekeeper.errors import ConfigError, DesignError
from coursekeeper.models import get_ship, lee_state_space
from coursekeeper.steering import SteeringGear
from coursekeeper.units import DEG, wrap_pi

A, B, C = lee_state_space(0.16, 10.0, 4.0, 6.0)
D_FUJI = travel_time_lqr(A, B, C, 4.0)


def check_identities(o, A, B, C, W, poles):
    np.testing.assert_allclose(o.T @ A - o.D @ o.T, o.E @ C, atol=1e-9 * np.abs(o.T).max())
    np.testing.assert_allclose(o.F, o.T @ B, rtol=1e-12)
    np.testing.assert_allclose(o.P0 @ o.T + o.V @ C, np.atleast_2d(W), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(o.D)),
                               np.sort_complex(np.asarray(poles, complex)), atol=1e-8)


def test_fuji_observer_identities_and_companion_form():
    poles = [-0.9, -0.5]
    o = functional_observer(A, B, C, D_FUJI.W, poles)
    check_identities(o, A, B, C, D_FUJI.W, poles)
    # eq 22 for p = 2: D = [[0, -lambda2], [1, -lambda1]], s^2 + 1.4 s + 0.45
    np.testing.assert_allclose(o.D, [[0.0, -0.45], [1.0, -1.4]], atol=1e-14)
    np.testing.assert_allclose(o.E, [[1.0], [0.0]])


def test_companion_form_third_order():
    D, lam = companion([-1.0, -2.0, -3.0])     # (s+1)(s+2)(s+3) = s^3 + 6 s^2 + 11 s + 6
    np.testing.assert_allclose(lam, [6.0, 11.0, 6.0])
    np.testing.assert_allclose(D, [[0, 0, -6.0], [1, 0, -11.0], [0, 1, -6.0]])


def test_sylvester_route_equals_eqs_23_24():
    o = functional_observer(A, B, C, D_FUJI.W, [-0.9, -0.5])
    P0, V = inoue_coefficients(A, C, D_FUJI.W, o.lambdas)
    np.testing.assert_allclose(P0, o.P0, rtol=1e-8)
    np.testing.assert_allclose(V, o.V, rtol=1e-8)


def test_identities_for_random_ships_orders_and_poles():
    rng = np.random.default_rng(5)
    done = 0
    for _ in range(40):
        T1 = rng.uniform(3, 40) * rng.choice([-1.0, 1.0])
        A_, B_, C_ = lee_state_space(np.sign(T1) * rng.uniform(0.05, 0.5), T1,
                                     rng.uniform(1, 8), rng.uniform(1, 10))
        W = travel_time_lqr(A_, B_, C_, 10 ** rng.uniform(-0.5, 1.5)).W
        p = int(rng.integers(2, 4))              # order 2 (= n - 1) or 3 (= n)
        poles = -np.sort(rng.uniform(0.3, 2.0, p))
        if p == 3 and rng.random() < 0.5:
            poles = [-0.8 + 0.4j, -0.8 - 0.4j, -1.5]
        try:
            o = functional_observer(A_, B_, C_, W, poles)
        except DesignError as e:                 # only for poles close to eig(A)
            assert "ill-conditioned" in str(e) or "coincides" in str(e)
            continue
        check_identities(o, A_, B_, C_, W, poles)
        done += 1
    assert done > 30


def test_paper_poles_are_rejected_as_singular():
    with pytest.raises(DesignError, match=r"-0\.1 coincides with the eigenvalue -0\.1 of A"):
        functional_observer(A, B, C, D_FUJI.W, [-0.9, -0.1])
    with pytest.raises(DesignError, match="coincides"):
        functional_observer(A, B, C, D_FUJI.W, [-0.9, -0.1 + 1e-12])
    with pytest.raises(DesignError, match="ill-conditioned"):
        functional_observer(A, B, C, D_FUJI.W, [-0.9, -0.1 + 1e-7])
    functional_observer(A, B, C, D_FUJI.W, [-0.9, -0.1 + 1e-2])     # far enough: fine


@pytest.mark.parametrize("poles, msg", [([-0.5], "Inoue"), ([0.1, -0.5], "negative real"),
                                        ([-0.5 + 0.1j, -0.3], "conjugate"),
                                        ([-0.2, -0.3, -0.4, -0.5], "accepted 1..3"),
                                        ([-0.9, 0.0], "negative real")])
def test_impossible_observers_raise(poles, msg):
    with pytest.raises(DesignError, match=msg):
        functional_observer(A, B, C, D_FUJI.W, poles)


def test_first_order_observer_only_when_W_is_in_span_of_T_and_C():
    # FUJI's W: no first-order observer at any stable real pole (W not in span{T(d), C})
    for d in -np.linspace(0.3, 3.0, 10):
        with pytest.raises(DesignError, match="Inoue"):
            functional_observer(A, B, C, D_FUJI.W, [d])
    # a W built in that span has one, with the known P0 and V: T(d) = C (A - d I)^-1 solves
    # T A - d T = C for E = 1
    d = -0.7
    T = C @ np.linalg.inv(A - d * np.eye(3))
    W = 0.3 * T + 1.7 * C
    o = functional_observer(A, B, C, W, [d])
    np.testing.assert_allclose(o.T, T, rtol=1e-10)
    assert o.P0[0, 0] == pytest.approx(0.3) and o.V[0, 0] == pytest.approx(1.7)
    check_identities(o, A, B, C, W, [d])


def test_estimation_error_decays_at_the_chosen_poles_continuous():
    poles = [-0.9, -0.5]
    o = functional_observer(A, B, C, D_FUJI.W, poles)
    delta = lambda t: 0.1 * np.sin(0.3 * t) + 0.05 * np.cos(1.1 * t)   # any input

    def f(t, s):
        x, z = s[:3], s[3:]
        u = delta(t)
        return np.concatenate([A @ x + B[:, 0] * u,
                               o.D @ z + o.E[:, 0] * (C @ x)[0] + o.F[:, 0] * u])

    x0, z0 = np.array([0.2, 0.01, -0.003]), np.array([0.5, -1.0])
    ts = np.linspace(0, 30, 61)
    sol = solve_ivp(f, (0, 30), np.concatenate([x0, z0]), t_eval=ts, rtol=1e-11, atol=1e-13)
    e = sol.y[3:] - o.T @ sol.y[:3]
    e0 = z0 - o.T @ x0
    for k, t in enumerate(ts):
        np.testing.assert_allclose(e[:, k], sla.expm(o.D * t) @ e0, atol=1e-7)
    # the slowest mode: |e| ~ exp(-0.5 t) late on
    rate = np.log(np.linalg.norm(e[:, -1]) / np.linalg.norm(e[:, -21])) / (ts[-1] - ts[-21])
    assert rate == pytest.approx(-0.5, abs=0.01)
    # omega - W x = P0 e
    omega = o.P0 @ sol.y[3:] + o.V @ (C @ sol.y[:3])
    np.testing.assert_allclose(omega - D_FUJI.W @ sol.y[:3], o.P0 @ e, atol=1e-9)


def test_autopilot_estimation_error_decays_at_the_pole_in_the_engine():
    # FUJI reduced to first order: the design state (psi, r) is fully logged, order p = 1
    ship = get_ship("fuji1")
    pole = -0.4
    h = 0.01
    ap = make_autopilot("lqr-observer", ship, {"poles": [pole], "dt": h, "z0": "zero"})
    sc = Scenario(duration=30.0, dt=h, psi0=5 * DEG,
                  steering=SteeringGear(delta_max=89 * DEG, delta_rate_max=1e3, T_delta=h))
    res = simulate(ship, ap, sc)
    err = res["ap.omega"] - (ap.W[0] * wrap_pi(res["psi"]) + ap.W[1] * res["r"])
    t = res.t
    i1, i2 = np.searchsorted(t, 5.0), np.searchsorted(t, 25.0)
    rate = np.log(abs(err[i2]) / abs(err[i1])) / (t[i2] - t[i1])
    assert rate == pytest.approx(pole, rel=0.02)


def _cost_pair(ship, d, o, h, x0):
    gear = SteeringGear(delta_max=89 * DEG, delta_rate_max=1e3, T_delta=h)
    sc = Scenario(duration=150.0, dt=h, psi0=x0[0], steering=gear)
    J = []
    for ap in (LQRFullState(d, h, 89 * DEG),
               LQRObserver(d, o, h, 89 * DEG, z0="zero")):
        res = simulate(ship, ap, sc)
        J.append(quadratic_cost(res.t, wrap_pi(res["psi"]), res["delta"], d.rho))
    return J[1] - J[0]


def test_observer_cost_identity_eq30():
    ship = get_ship("fuji")
    d = travel_time_lqr(*design_model(ship), 4.0)
    o = functional_observer(d.A, d.B, d.C, d.W, [-0.9, -0.5])
    x0 = np.array([10 * DEG, 0.0, 0.0])
    e0 = -o.T @ x0                                  # z(0) = 0
    # Y by the integral definition of eq 30 (independent of solve_continuous_lyapunov)
    ts = np.linspace(0, 60, 6001)
    g = np.array([(o.P0 @ sla.expm(o.D * t) @ e0)[0] ** 2 for t in ts])
    dJ_int = 0.5 * d.rho * simpson(g, x=ts)
    predicted = o.cost_increase(e0, d.rho)
    assert predicted == pytest.approx(dJ_int, rel=1e-5)
    Y = o.cost_matrix(d.rho)
    np.testing.assert_allclose(o.D.T @ Y + Y @ o.D, -d.rho * o.P0.T @ o.P0, atol=1e-10)
    # simulated (linear plant, sampled loop): converges to the prediction as O(step)
    err2 = _cost_pair(ship, d, o, 0.02, x0) / predicted - 1
    err1 = _cost_pair(ship, d, o, 0.01, x0) / predicted - 1
    assert abs(err1) < 0.005
    assert 1.5 < err2 / err1 < 2.5


def test_full_order_luenberger_places_poles():
    poles = [-0.6, -0.7, -0.8]
    lo = luenberger(A, B, C, poles)
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(A - lo.L @ C).real), sorted(poles),
                               atol=1e-8)
    lo = luenberger(A, B, C, [-0.5, -0.5, -0.5])        # repeated: Ackermann
    np.testing.assert_allclose(np.poly(A - lo.L @ C), np.poly([-0.5] * 3), atol=1e-10)
    with pytest.raises(DesignError, match="3 poles"):
        luenberger(A, B, C, [-1.0])


def test_kalman_gain_solves_the_filter_riccati_equation():
    k = kalman_discrete(A, B, C, 0.1, 1 * DEG, 0.1 * DEG)
    Pp, Q, R = k.P, (k.Gamma * DEG) @ (k.Gamma * DEG).T, (0.1 * DEG) ** 2
    # prior covariance recursion at its fixed point
    S = C @ Pp @ C.T + R
    P_next = k.Phi @ (Pp - Pp @ C.T @ np.linalg.inv(S) @ C @ Pp) @ k.Phi.T + Q
    np.testing.assert_allclose(P_next, Pp, rtol=1e-6, atol=1e-14)
    assert np.all(np.abs(np.linalg.eigvals((np.eye(3) - k.L @ C) @ k.Phi)) < 1)
    L, P = kalman_continuous(A, B, C, [[1.0]], [[0.01]])
    assert np.all(np.linalg.eigvals(A - L @ C).real < 0)


@pytest.mark.parametrize("name, opts", [("lqr", {}), ("lqr", {"integral": True}),
                                        ("lqr-observer", {}), ("lqr-observer", {"order": 3}),
                                        ("lqr-observer", {"integral": True}),
                                        ("lqg", {}), ("lqg", {"integral": True})])
def test_autopilots_batch_equals_single_and_converge(name, opts):
    ship = get_ship("fuji")
    sc = Scenario(duration=150.0, dt=0.1, psi0=5 * DEG)
    single = simulate(ship, make_autopilot(name, ship, dict(opts)), sc, seed=2)
    batch = simulate_batch(ship, make_autopilot(name, ship, dict(opts)), sc, seeds=[1, 2])
    np.testing.assert_allclose(batch["psi"][1], single["psi"], rtol=0, atol=1e-12)
    assert abs(wrap_pi(single["psi"][-1])) < 0.05 * DEG


def test_factory_options_are_checked():
    ship = get_ship("fuji")
    with pytest.raises(ConfigError, match="does not take"):
        make_autopilot("lqr", ship, {"poles": [-1.0]})
    with pytest.raises(ConfigError, match="rho or trials"):
        make_autopilot("lqg", ship, {"rho": 4.0, "trials": "x.csv"})
    with pytest.raises(ConfigError, match="order = 2 but 3 poles"):
        make_autopilot("lqr-observer", ship, {"order": 2, "poles": [-1, -2, -3]})
    with pytest.raises(DesignError, match="coincides"):
        make_autopilot("lqr-observer", ship, {"poles": [-0.9, -0.1]})
    with pytest.raises(ConfigError, match="x3"):
        make_autopilot("lqr", get_ship("mariner"), {"rho": 4.0})


@pytest.mark.parametrize("name", ["lqr-observer", "lqg"])
def test_set_course_change_moves_the_estimate_with_the_error_state(name):
    # from steady on course, a 20 deg change at t = 50 s must give the same rudder as a run
    # that starts 20 deg off course (z0 'measured'): the estimate moves with the error state
    ship = get_ship("fuji")
    late = simulate(ship, make_autopilot(name, ship, {}),
                    Scenario(duration=150.0, course_changes=((0.0, 0.0), (50.0, 20 * DEG))))
    early = simulate(ship, make_autopilot(name, ship, {}),
                     Scenario(duration=100.0, course_changes=((0.0, 20 * DEG),)))
    k = np.searchsorted(late.t, 50.0 - 1e-9)
    np.testing.assert_allclose(late["delta_c"][k:], early["delta_c"], atol=1e-9)


def test_a_given_d_gives_the_same_observer_as_its_poles():
    """``D=`` (a matrix printed in a paper) instead of poles: the same design, with the
    characteristic coefficients of eig(D) (s^2 + 0.7 s + 0.12 for -0.3, -0.4)."""
    by_poles = functional_observer(A, B, C, D_FUJI.W, [-0.3, -0.4])
    by_d = functional_observer(A, B, C, D_FUJI.W, None, D=by_poles.D)
    assert np.allclose(by_d.lambdas, [0.7, 0.12]) and np.allclose(by_poles.lambdas, [0.7, 0.12])
    assert np.allclose(by_d.P0, by_poles.P0) and np.allclose(by_d.V, by_poles.V)
