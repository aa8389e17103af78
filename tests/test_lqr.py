"""Travel-time LQR (Lee eqs 14-19, 25-29): gains against independent Riccati solutions,
closed-loop stability, clear errors, integral action, the cost J and Delta T (eq 13)."""
import math

import control
import numpy as np
import pytest

from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.design.lqr import (
    design_model,
    lqr,
    lqr_for_ship,
    quadratic_cost,
    travel_time_increase,
    travel_time_lqr,
)
from coursekeeper.engine import Scenario, simulate
from coursekeeper.errors import ConfigError, DesignError
from coursekeeper.models import Env, get_ship, lee_state_space
from coursekeeper.units import DEG


def hamiltonian_are(A, B, Q, R):
    """Stabilising ARE solution from the stable invariant subspace of the Hamiltonian."""
    n = A.shape[0]
    Ri = np.linalg.inv(R)
    H = np.block([[A, -B @ Ri @ B.T], [-Q, -A.T]])
    w, V = np.linalg.eig(H)
    Vs = V[:, w.real < 0]
    assert Vs.shape[1] == n
    return np.real(Vs[n:] @ np.linalg.inv(Vs[:n]))


def kleinman(A, B, Q, R, K0, n_iter=60):
    """Newton-Kleinman iteration from a stabilising K0 (Lyapunov solves by Kronecker)."""
    n = A.shape[0]
    K = K0
    for _ in range(n_iter):
        Ac = A - B @ K
        M = np.kron(np.eye(n), Ac.T) + np.kron(Ac.T, np.eye(n))
        P = np.linalg.solve(M, -(Q + K.T @ R @ K).reshape(-1)).reshape(n, n)
        K = np.linalg.solve(R, B.T @ P)
    return K, P


def test_fuji_gain_against_hamiltonian_kleinman_and_python_control():
    A, B, C = lee_state_space(0.16, 10.0, 4.0, 6.0)
    d = travel_time_lqr(A, B, C, 4.0)
    Q, R = np.diag([1.0, 0, 0]), np.array([[4.0]])
    P_h = hamiltonian_are(A, B, Q, R)
    np.testing.assert_allclose(d.P, P_h, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(d.W, (np.linalg.inv(R) @ B.T @ P_h).ravel(), rtol=1e-8)
    # Kleinman from the stabilising gain (1, 2, 20) (checked stable below)
    K0 = np.array([[1.0, 2.0, 20.0]])
    assert np.all(np.linalg.eigvals(A - B @ K0).real < 0)
    K_k, P_k = kleinman(A, B, Q, R, K0)
    np.testing.assert_allclose(d.W, K_k.ravel(), rtol=1e-8)
    K_c, S_c, E_c = control.lqr(A, B, Q, R)
    np.testing.assert_allclose(d.W, np.ravel(K_c), rtol=1e-8)
    np.testing.assert_allclose(np.sort_complex(d.poles), np.sort_complex(E_c), rtol=1e-8)


def test_heading_gain_is_one_over_sqrt_rho():
    # A has a zero first column (psi is the integral of r): the (1,1) entry of the ARE gives
    # (B'P)_1^2 / rho = 1, so W_1 = 1/sqrt(rho) for every Nomoto ship and every rho.
    for rho in (0.5, 4.0, 30.0):
        d = lqr_for_ship(get_ship("fuji"), rho=rho)
        assert d.W[0] == pytest.approx(1.0 / math.sqrt(rho), rel=1e-9)
        for q in (1.0, 0.01):       # the same argument on mu/U: W_I = sqrt(q_int / rho)
            di = lqr_for_ship(get_ship("fuji"), rho=rho, integral=True, q_int=q)
            assert di.W_I == pytest.approx(math.sqrt(q / rho), rel=1e-9)


def test_integral_design_against_python_control():
    A, B, C = lee_state_space(0.16, 10.0, 4.0, 6.0)
    d = travel_time_lqr(A, B, C, 4.0, integral=True, q_int=1.0)      # eq 27 literally
    Aa = np.block([[A, np.zeros((3, 1))], [C, np.zeros((1, 1))]])
    Ba = np.vstack([B, [[0.0]]])
    K, S, E = control.lqr(Aa, Ba, np.diag([1.0, 0, 0, 1.0]), 4.0)
    np.testing.assert_allclose(d.gain, np.ravel(K), rtol=1e-8)
    assert np.all(d.poles.real < 0)
    d = travel_time_lqr(A, B, C, 4.0, integral=True)                    # default q_int
    K, S, E = control.lqr(Aa, Ba, np.diag([1.0, 0, 0, 0.01]), 4.0)
    np.testing.assert_allclose(d.gain, np.ravel(K), rtol=1e-8)


def test_integral_default_weight_survives_the_real_gear():
    # eq 27's unit weight on (mu/U)^2 is too stiff for FUJI's 2.5 deg/s gear; the default is not
    ship = get_ship("fuji")
    sc = Scenario(duration=300.0, dt=0.1, psi0=10 * DEG)
    res = simulate(ship, make_autopilot("lqr", ship, {"integral": True}), sc)
    assert abs(res["psi"][-1]) < 0.01 * DEG
    res = simulate(ship, make_autopilot("lqr", ship, {"integral": True, "q_int": 1.0}), sc)
    assert abs(res["psi"][-1]) > 1 * DEG


def test_closed_loop_stable_for_random_stable_and_unstable_ships():
    rng = np.random.default_rng(12)
    n_unstable = 0
    for _ in range(60):
        T1 = rng.uniform(2, 60) * rng.choice([-1.0, 1.0])      # T1 < 0: course-unstable
        T2 = rng.uniform(0.5, 10)
        T3 = rng.uniform(0.5, 15)
        K = np.sign(T1) * rng.uniform(0.02, 1.0)                # K/(T1 T2) > 0
        rho = 10 ** rng.uniform(-1, 2)
        A, B, C = lee_state_space(K, T1, T2, T3)
        n_unstable += np.any(np.linalg.eigvals(A).real > 1e-12)
        d = travel_time_lqr(A, B, C, rho)
        assert np.all(np.linalg.eigvals(A - B @ d.W[None, :]).real < 0)
        P_h = hamiltonian_are(A, B, np.diag([1.0, 0, 0]), np.array([[rho]]))
        np.testing.assert_allclose(d.P, P_h, rtol=1e-6, atol=1e-8 * np.abs(P_h).max())
    assert n_unstable > 10


def test_first_order_ship_gives_two_state_design():
    d = lqr_for_ship(get_ship("fuji1"))
    assert d.W.shape == (2,) and np.all(d.poles.real < 0)
    A, B, C = design_model(get_ship("fuji1"))
    assert A.shape == (2, 2)


@pytest.mark.parametrize("rho", [0.0, -1.0, float("nan"), float("inf"), "x"])
def test_invalid_rho_is_a_design_error(rho):
    A, B, C = lee_state_space(0.16, 10.0, 4.0, 6.0)
    with pytest.raises(DesignError, match="rho"):
        travel_time_lqr(A, B, C, rho)


def test_not_stabilisable_and_not_detectable():
    A = np.array([[0.0, 1.0], [0.0, 0.2]])       # unstable mode 0.2 ...
    B = np.array([[1.0], [0.0]])                  # ... the input cannot reach
    with pytest.raises(DesignError, match="not stabilisable"):
        lqr(A, B, np.eye(2), [[1.0]])
    A = np.diag([0.3, -1.0])
    with pytest.raises(DesignError, match="not detectable"):
        lqr(A, np.array([[1.0], [1.0]]), np.diag([0.0, 1.0]), [[1.0]])
    with pytest.raises(DesignError, match="positive semi-definite"):
        lqr(A, np.array([[1.0], [1.0]]), -np.eye(2), [[1.0]])


def test_ship_without_speed_loss_needs_rho():
    with pytest.raises(ConfigError, match="rho"):
        lqr_for_ship(get_ship("frigate"))
    d = lqr_for_ship(get_ship("frigate"), rho=4.0)   # linearised Norrbin: 2 states
    assert np.all(d.poles.real < 0)


def test_integral_action_removes_constant_disturbance_offset():
    ship = get_ship("fuji")
    dw = 1.0 * DEG
    sc = Scenario(duration=500.0, dt=0.1, env=Env(delta_w=dw))
    plain = simulate(ship, make_autopilot("lqr", ship, {}), sc)
    integ = simulate(ship, make_autopilot("lqr", ship, {"integral": True}), sc)
    # steady state of eq 16 with delta + delta_w: r = x3 = 0, delta = -delta_w = -W1 psi
    # and W1 = 1/sqrt(rho) = 0.5: the plain law holds psi = delta_w / 0.5 = 2 deg
    assert plain["psi"][-1] / DEG == pytest.approx(2.0, abs=1e-3)
    assert abs(integ["psi"][-1]) / DEG < 1e-3
    assert integ["delta"][-1] == pytest.approx(-dw, abs=1e-6)
    assert integ["ap.xi"][-1] != 0.0


def test_J_and_delta_T_against_definitions():
    t = np.linspace(0.0, 50.0, 501)
    th0, d0, k = 3 * DEG, 5 * DEG, 2.0
    theta, delta = np.full_like(t, th0), np.full_like(t, d0)
    # eq 13 exact: the ship sails 1/cos(theta) of the distance at (1 - k delta^2) of the speed
    exact = 50.0 * ((1 / math.cos(th0)) / (1 - k * d0 ** 2) - 1)
    assert travel_time_increase(t, theta, delta, k_sigma=k) == pytest.approx(exact, rel=1e-12)
    u = np.full_like(t, 7.0 * (1 - k * d0 ** 2))
    assert travel_time_increase(t, theta, u=u, U0=7.0) == pytest.approx(exact, rel=1e-12)
    small = 50.0 * (th0 ** 2 / 2 + k * d0 ** 2)
    assert travel_time_increase(t, theta, delta, k_sigma=k, exact=False) == pytest.approx(small)
    assert exact == pytest.approx(small, rel=0.03)     # small angles: eq 13 right-hand side
    # J (eq 14) with rho = 2 k_sigma is the small-angle Delta T (eqs 12-14)
    th = 0.1 * np.exp(-t / 10) * np.cos(t / 3)
    de = -0.05 * np.exp(-t / 7)
    J = quadratic_cost(t, th, de, 2 * k)
    assert J == pytest.approx(travel_time_increase(t, th, de, k_sigma=k, exact=False), rel=1e-12)
    # against the closed form for th = a e^{-t/tau}: 1/2 a^2 tau/2 (1 - e^{-2T/tau})
    th = 0.1 * np.exp(-t / 10)
    expected = 0.5 * 0.01 * 5.0 * (1 - math.exp(-10.0))
    assert quadratic_cost(t, th, 0 * t, 4.0) == pytest.approx(expected, rel=1e-3)


def test_simulated_lqr_cost_equals_riccati_prediction():
    from coursekeeper.steering import SteeringGear
    from coursekeeper.units import wrap_pi

    ship = get_ship("fuji")
    d = lqr_for_ship(ship)
    h = 0.02
    sc = Scenario(duration=150.0, dt=h, psi0=10 * DEG,
                  steering=SteeringGear(delta_max=89 * DEG, delta_rate_max=1e3, T_delta=h))
    res = simulate(ship, make_autopilot("lqr", ship, {"dt": h}), sc)
    J = quadratic_cost(res.t, wrap_pi(res["psi"]), res["delta"], 4.0)
    assert J == pytest.approx(d.cost([10 * DEG, 0, 0]), rel=2e-3)
