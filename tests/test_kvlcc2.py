"""KVLCC2 by the MMG standard method (Yasukawa & Yoshimura 2015): checked against shipmmg, an
independent implementation of the same paper, and against physics.

shipmmg (``shipmmg.mmg_3dof``) differs from the paper in two terms (docs/ships.md, "KVLCC2"):
it uses the earlier wake form ``w_P = w_P0 exp(-4 beta_P^2)`` instead of eq 16, and it takes
``U`` and ``beta`` from ``v - x_G r`` while integrating the midship sway ``v_m``.  With our
model set to shipmmg's wake (``wake="exp4"``) and ``x_G = 0`` (where both readings of ``U``
coincide) the two implementations must agree to rounding; the paper's own terms are checked
separately below.
"""
import math
from dataclasses import replace

import numpy as np
import pytest
from shipmmg.mmg_3dof import (
    Mmg3DofBasicParams,
    Mmg3DofManeuveringParams,
    get_sub_values_from_simulation_result,
    simulate_mmg_3dof,
)

from coursekeeper.autopilots.base import OpenLoop
from coursekeeper.engine import Scenario, simulate
from coursekeeper.models import get_ship
from coursekeeper.models.base import CALM, Env
from coursekeeper.models.mmg import KVLCC2_COEF, KVLCC2_L7, KVLCC2_SCALE, MMG3, with_config
from coursekeeper.ops import ARRAY, SCALAR
from coursekeeper.units import DEG

RHO = 1025.0
X_P_SHIPMMG = -0.650  # shipmmg's documented KVLCC2 x'_P (used with its exp4 wake)


def shipmmg_params(p, c, x_P):
    """shipmmg's parameter objects for our particulars ``p`` and coefficients ``c``."""
    q = 0.5 * RHO * p.L ** 2 * p.d
    m = RHO * p.nabla
    basic = Mmg3DofBasicParams(
        L_pp=p.L, B=p.B, d=p.d, x_G=p.x_G, D_p=p.D_P, m=m, I_zG=m * (0.25 * p.L) ** 2,
        A_R=p.A_R, η=p.D_P / p.H_R, m_x=c["m_x"] * q, m_y=c["m_y"] * q,
        J_z=c["J_z"] * q * p.L ** 2, f_α=c["f_alpha"], ϵ=c["epsilon"], t_R=c["t_R"],
        x_R=c["x_R"] * p.L, a_H=c["a_H"], x_H=c["x_H"] * p.L, γ_R_minus=c["gamma_R_minus"],
        γ_R_plus=c["gamma_R_plus"], l_R=c["l_R"], κ=c["kappa"], t_P=c["t_P"], w_P0=c["w_P0"],
        x_P=x_P)
    man = Mmg3DofManeuveringParams(**{k: c[k] for k in ("k_0", "k_1", "k_2")},
                                   R_0_dash=c["R_0"],
                                   **{f"{k}_dash": c[k] for k in c if k[0] in "XYN"})
    return basic, man


@pytest.fixture(scope="module")
def twin():
    """Our model set up as shipmmg's (exp4 wake, its x'_P, x_G = 0) and shipmmg's parameters."""
    p = replace(KVLCC2_L7, x_G=0.0)
    c = dict(KVLCC2_COEF, x_P=X_P_SHIPMMG)
    ours = with_config(get_ship("kvlcc2-model"), particulars=p, coef=c, wake="exp4")
    return ours, shipmmg_params(p, c, X_P_SHIPMMG)


def test_forces_equal_shipmmg_at_random_states(twin):
    """Hull, propeller and rudder forces at 200 random states against shipmmg's force helper.

    shipmmg's helper ``get_sub_values_from_simulation_result`` writes ``Y_R = -(1 - t_R) F_N
    cos delta``, a slip (its equations of motion and the paper, eq 13, have ``1 + a_H``): our
    ``Y_R`` is checked against the paper's factor on shipmmg's ``F_N``, and the slip is pinned
    so that a fixed shipmmg shows up here."""
    ours, (basic, man) = twin
    rng = np.random.default_rng(7)
    n = 200
    U0, n_P = ours.U0, ours.n_prop
    u = U0 * rng.uniform(0.4, 1.1, n)
    v = U0 * rng.uniform(-0.3, 0.3, n)
    r = U0 / ours.L_m * rng.uniform(-0.8, 0.8, n)
    d = rng.uniform(-35, 35, n) * DEG
    ref = get_sub_values_from_simulation_result(u, v, r, d, np.full(n, n_P), basic, man, RHO,
                                                return_all_vals=True)
    X_H, X_R, X_P, Y_H, Y_R, N_H, N_R = (np.asarray(a) for a in ref[:7])
    F_N = np.asarray(ref[-1])
    c = KVLCC2_COEF
    assert np.allclose(Y_R, -(1 - c["t_R"]) * F_N * np.cos(d), rtol=1e-15, atol=0)
    hull = ours.hull(u, v, r, ARRAY)
    prop = ours.propeller_rudder(u, v, r, d, ARRAY)
    for name, a, b in (("X_H", hull[0], X_H), ("Y_H", hull[1], Y_H), ("N_H", hull[2], N_H),
                       ("X_P", prop[0], X_P), ("X_R", prop[1], X_R),
                       ("Y_R", prop[2], -(1 + c["a_H"]) * F_N * np.cos(d)), ("N_R", prop[3], N_R)):
        scale = np.max(np.abs(b))
        assert scale > 0, name
        assert np.max(np.abs(a - b)) <= 1e-12 * scale, name


@pytest.mark.parametrize("rudder_deg", [35.0, -20.0])
def test_trajectory_equals_shipmmg(twin, rudder_deg):
    """A step of rudder held from t = 0 (no gear): shipmmg's solve_ivp (RK45, tight
    tolerances) against our rhs by RK4 at 0.02 s: the same trajectory to 1e-6 of the scales."""
    ours, (basic, man) = twin
    T = 60.0
    t = np.linspace(0.0, T, 601)
    d = rudder_deg * DEG
    sol = simulate_mmg_3dof(basic, man, t, np.full(t.size, d), np.full(t.size, ours.n_prop),
                            u0=ours.U0, rtol=1e-11, atol=1e-12)
    ref = sol.sol(T)
    x = ours.coast(d, T, h=0.02)
    L, U = ours.L_m, ours.U0
    for i, scale in ((0, U), (1, U), (2, U / L), (3, L), (4, L), (5, 1.0)):
        assert abs(x[i] - ref[i]) <= 1e-6 * scale, ours.state_names[i]
    assert abs(ref[5]) > 1.0  # it turned more than 57 deg: a real manoeuvre was compared


def test_wake_is_eq16_of_the_paper():
    ship = get_ship("kvlcc2")
    c = KVLCC2_COEF
    for bp in (-0.3, -0.05, 0.0, 0.02, 0.4):
        C2 = c["C_2_plus"] if bp > 0 else c["C_2_minus"]
        lit = (1 - c["w_P0"]) * (1 + (1 - math.exp(-c["C_1"] * abs(bp))) * (C2 - 1))
        assert ship.wake(bp, SCALAR) == pytest.approx(lit, rel=1e-15)
    assert ship.wake(0.0, SCALAR) == pytest.approx(1 - c["w_P0"], rel=1e-15)
    # the wake fraction falls (1 - w_P grows) with |beta_P|, more for beta_P > 0
    assert ship.wake(0.2, SCALAR) > ship.wake(-0.2, SCALAR) > ship.wake(0.0, SCALAR)


def test_equilibrium_revs_hold_the_speed():
    for name in ("kvlcc2", "kvlcc2-model"):
        ship = get_ship(name)
        xd = ship.rhs(ship.initial_state(), 0.0, CALM, SCALAR)
        assert abs(xd[0]) < 1e-12 * ship.U0 and xd[1] == 0.0 and xd[2] == 0.0
        end = ship.coast(0.0, 300.0)
        assert end[0] == pytest.approx(ship.U0, rel=1e-9)
    full, model = get_ship("kvlcc2"), get_ship("kvlcc2-model")
    # Froude similarity: n ~ 1/sqrt(lambda) (the coefficients are the same)
    assert full.n_prop * math.sqrt(KVLCC2_SCALE) == pytest.approx(model.n_prop, rel=1e-12)
    assert full.L_m == pytest.approx(320.0) and model.L_m == 7.0


def test_full_and_model_scale_are_froude_similar():
    """Same non-dimensional turning circle at both scales (gear Froude-scaled): the model
    scale of the paper and the default full scale are one ship."""
    full, model = get_ship("kvlcc2"), get_ship("kvlcc2-model")
    lam = math.sqrt(KVLCC2_SCALE)
    sc = lambda s, T: Scenario(duration=T, dt=0.1 * (1 if s is full else 1 / lam))
    a = simulate(full, OpenLoop.constant(35 * DEG, dt=0.1), sc(full, 600.0))
    b = simulate(model, OpenLoop.constant(35 * DEG, dt=0.1 / lam), sc(model, 600.0 / lam))
    assert np.allclose(a["x"] / full.L_m, b["x"] / model.L_m, atol=1e-9)
    assert np.allclose(a["y"] / full.L_m, b["y"] / model.L_m, atol=1e-9)
    assert np.allclose(a["psi"], b["psi"], atol=1e-11)


def test_positive_rudder_turns_to_starboard_and_slows():
    ship = get_ship("kvlcc2")
    res = simulate(ship, OpenLoop.constant(35 * DEG, dt=0.1), Scenario(duration=600.0))
    assert res["r"][-1] > 0 and res["y"][-1] > 0
    assert 0.3 < res["u"][-1] / ship.U0 < 0.8  # a full-form tanker loses much speed in a turn


def test_float_array_agreement_and_environment():
    ship = get_ship("kvlcc2")
    rng = np.random.default_rng(3)
    X = [ship.U0 * rng.uniform(0.5, 1.0, 5), rng.normal(0, 0.5, 5), rng.normal(0, 0.005, 5),
         rng.normal(0, 100, 5), rng.normal(0, 100, 5), rng.normal(0, 1, 5)]
    d = rng.normal(0, 0.3, 5)
    env = Env(0.01, 0.3, -0.2, 1e5, -2e5, 3e7)
    arr = ship.rhs(X, d, env, ARRAY)
    for i in range(5):
        one = ship.rhs([float(c[i]) for c in X], float(d[i]), env, SCALAR)
        assert np.allclose([a[i] for a in arr], one, rtol=1e-13, atol=0)
    x = [ship.U0, 0.1, 0.002, 0.0, 0.0, 0.3]
    # delta_w adds to the rudder; forces add to the hydrodynamics with the mass matrix
    assert ship.rhs(x, 0.1, Env(0.05), SCALAR) == pytest.approx(
        ship.rhs(x, 0.15, CALM, SCALAR), rel=1e-14)
    calm = ship.rhs(x, 0.0, CALM, SCALAR)
    pushed = ship.rhs(x, 0.0, Env(X_w=1e6), SCALAR)
    assert pushed[0] - calm[0] == pytest.approx(1e6 / ship._mx, rel=1e-9)


def test_nomoto_design_model_is_the_linearisation():
    ship = get_ship("kvlcc2")
    K, T1, T2, T3 = ship.nomoto2()
    # a near-neutral full-form tanker: the rate gain K/T1 is what is well defined
    assert K / T1 > 0 and abs(T1) > 10 * abs(T2)
    # the linear model's rate after 60 s of 1 deg rudder is the nonlinear model's within 10 %:
    # not closer, because eq 16 has |beta_P| (a kink at beta_P = 0), so the wake and the rudder
    # inflow change at first order in |v|, |r| and the response is homogeneous, not linear
    r_nl = ship.coast(1 * DEG, 60.0, h=0.1)[ship.i_r]
    from coursekeeper.models import Nomoto2
    lin = Nomoto2("lin", K=K, T1=T1, T2=T2, T3=T3, L_m=ship.L_m, U0=ship.U0,
                  steering=ship.steering)
    r_lin = lin.coast(1 * DEG, 60.0, h=0.1)[lin.i_r]
    assert r_lin == pytest.approx(r_nl, rel=0.1)
    assert abs(r_lin - r_nl) > 0.02 * r_nl  # the kink is there (a mutant without it fails)
    assert isinstance(ship, MMG3)


def test_equations_of_motion_are_eq4_with_the_centre_of_gravity():
    """Our accelerations against the paper's eq 4 written as the linear system
    M [u', v', r'] = F and solved by numpy, x_G = 11.2 m (the shipmmg check runs at x_G = 0)."""
    ship = get_ship("kvlcc2")
    p, c = ship.p, ship.c
    m, L = RHO * p.nabla, p.L
    q = 0.5 * RHO * L * L * p.d
    mx, my, Jz, IzG, xG = c["m_x"] * q, c["m_y"] * q, c["J_z"] * q * L * L, \
        m * (0.25 * L) ** 2, p.x_G
    assert xG == pytest.approx(0.25 * KVLCC2_SCALE)
    M = np.array([[m + mx, 0, 0], [0, m + my, xG * m], [0, xG * m, IzG + xG * xG * m + Jz]])
    rng = np.random.default_rng(11)
    for _ in range(20):
        u = ship.U0 * rng.uniform(0.5, 1.0)
        v, r = ship.U0 * rng.uniform(-0.2, 0.2), ship.U0 / L * rng.uniform(-0.6, 0.6)
        d = rng.uniform(-0.5, 0.5)
        X_H, Y_H, N_H = ship.hull(u, v, r, SCALAR)
        X_P, X_R, Y_R, N_R = ship.propeller_rudder(u, v, r, d, SCALAR)
        F = np.array([X_H + X_P + X_R + (m + my) * v * r + xG * m * r * r,
                      Y_H + Y_R - (m + mx) * u * r, N_H + N_R - xG * m * u * r])
        want = np.linalg.solve(M, F)
        got = ship.rhs([u, v, r, 0.0, 0.0, 0.3], d, CALM, SCALAR)[:3]
        assert np.allclose(got, want, rtol=1e-10, atol=0)


def test_ops_exp_and_atan2_give_the_same_bits_on_floats_and_arrays():
    """The float path uses numpy's exp and arctan2 (the C library's round some arguments
    differently), so that a batch member equals its single run bit for bit."""
    rng = np.random.default_rng(5)
    x, y = rng.normal(0, 3, 4000), rng.normal(0, 3, 4000)
    assert [SCALAR.exp(float(a)) for a in x] == ARRAY.exp(x).tolist()
    assert [SCALAR.atan2(float(a), float(b)) for a, b in zip(y, x)] == ARRAY.atan2(y, x).tolist()
