"""Mariner class 3-DOF model: agreement with published data and physics checks.

References (also in docs/mariner.md):
* Fossen (2011), Handbook of Marine Craft Hydrodynamics and Motion Control, Table 7.2: Nomoto
  fit of the Mariner (Chislett & Strøm-Tejsen 1965) K' = 3.86, T1' = 5.66, T2' = 0.38,
  T3' = 0.89 -> K = 0.185 1/s, T1 = 118 s, T2 = 7.8 s, T3 = 18.5 s.
* Borkowski specification §5 (prototype on the MSS Mariner): steady turn rates 0.42, 0.51,
  0.59, 0.62 deg/s at 5, 10, 20, 35 deg rudder.
"""
import math

import numpy as np
import pytest

from coursekeeper.autopilots.base import OpenLoop
from coursekeeper.engine import Scenario, simulate, simulate_batch
from coursekeeper.models import get_ship
from coursekeeper.models.base import CALM, Env, SteeringLimits
from coursekeeper.models.mariner import Mariner
from coursekeeper.ops import ARRAY, SCALAR
from coursekeeper.units import DEG


@pytest.fixture(scope="module")
def ship():
    return get_ship("mariner")


def linear_nomoto(ship):
    """K, T1, T2, T3 of r/delta from a finite-difference linearisation of the sway-yaw rhs."""
    x0 = ship.initial_state()

    def f(x, d):
        return np.array(ship.rhs(list(x), d, CALM, SCALAR))

    eps = 1e-6
    A = np.zeros((2, 2))
    for j, i in enumerate((1, 2)):  # v, r
        xp, xm = list(x0), list(x0)
        xp[i] += eps
        xm[i] -= eps
        A[:, j] = (f(xp, 0.0) - f(xm, 0.0))[1:3] / (2 * eps)
    b = (f(x0, eps) - f(x0, -eps))[1:3] / (2 * eps)
    (a11, a12), (a21, a22) = A
    # r/d = (b2 s + a21 b1 - a11 b2) / (s^2 - tr(A) s + det(A))
    det = np.linalg.det(A)
    K = (a21 * b[0] - a11 * b[1]) / det
    T3 = b[1] / (a21 * b[0] - a11 * b[1])
    T1, T2 = sorted(-1.0 / np.linalg.eigvals(A).real, reverse=True)
    return K, T1, T2, T3


def test_linearisation_matches_published_nomoto_fit(ship):
    K, T1, T2, T3 = linear_nomoto(ship)
    Kp, T1p, T2p, T3p = ship.nomoto2()
    assert (Kp, T1p, T2p, T3p) == (0.185, 118.0, 7.8, 18.5)
    assert K == pytest.approx(Kp, rel=0.01)
    assert T1 == pytest.approx(T1p, rel=0.01)
    assert T2 == pytest.approx(T2p, rel=0.02)
    assert T3 == pytest.approx(T3p, rel=0.01)


@pytest.mark.parametrize("rudder_deg, r_deg_s", [(5, 0.42), (10, 0.51), (20, 0.59), (35, 0.62)])
def test_steady_turn_rates_of_prototype(ship, rudder_deg, r_deg_s):
    res = simulate(ship, OpenLoop.constant(rudder_deg * DEG, dt=0.2),
                   Scenario(duration=1500.0, dt=0.2))
    r = res["r"]
    assert r[-1] / DEG == pytest.approx(r_deg_s, rel=0.10)
    assert abs(r[-1] - r[-250]) < 1e-3 * abs(r[-1])  # steady over the last 50 s


def test_positive_rudder_turns_to_starboard(ship):
    res = simulate(ship, OpenLoop.constant(20 * DEG, dt=0.2), Scenario(duration=300.0, dt=0.2))
    assert res["r"][-1] > 0 and res["psi"][-1] > 0 and res["y"][-1] > 0
    # speed loss in the turn
    assert res["u"][-1] < ship.U0


def test_built_in_steering_limits_and_docstring(ship):
    st = ship.steering
    assert (st.delta_max / DEG, st.delta_rate_max / DEG, st.T_delta) == pytest.approx((35, 2.5, 1))
    assert "40 deg" in Mariner.__doc__ and "5 deg/s" in Mariner.__doc__
    assert ship.state_names[ship.i_u] == "u" and ship.state_names[ship.i_psi] == "psi"


def test_rhs_same_on_floats_and_arrays(ship):
    rng = np.random.default_rng(1)
    X = [ship.U0 + rng.normal(0, 0.3, 5), rng.normal(0, 0.3, 5), rng.normal(0, 0.005, 5),
         rng.normal(0, 100, 5), rng.normal(0, 100, 5), rng.normal(0, 1, 5)]
    d = rng.normal(0, 0.3, 5)
    env = Env(0.01, 0.3, -0.2)
    arr = ship.rhs(X, d, env, ARRAY)
    for i in range(5):
        one = ship.rhs([float(c[i]) for c in X], float(d[i]), env, SCALAR)
        assert np.allclose([a[i] for a in arr], one, rtol=1e-13, atol=0)


def test_batch_equals_single_runs(ship):
    delta0 = np.array([-0.1, 0.0, 0.2])
    sc = Scenario(duration=200.0, dt=0.2, delta0=delta0)
    ap = OpenLoop.step_at(20.0, 15 * DEG, dt=0.2)
    batch = simulate_batch(ship, ap, sc, seeds=range(3))
    for i, d0 in enumerate(delta0):
        one = simulate(ship, ap, Scenario(duration=200.0, dt=0.2, delta0=float(d0)), seed=i)
        for k in ("psi", "r", "u", "x", "y", "delta"):
            assert np.allclose(batch.run(i)[k], one[k], rtol=1e-11, atol=1e-12), k


@pytest.mark.parametrize("name", ["mariner", "kvlcc2", "container", "esso-osaka"])
def test_current_drifts_the_track_and_leaves_the_hydrodynamics(name):
    """Hydrodynamics on relative velocity: a uniform current only adds c t to the track (the
    Mariner, and the benchmark ships of docs/ships.md)."""
    ship = get_ship(name)
    ap = OpenLoop.constant(20 * DEG, dt=0.2)
    calm = simulate(ship, ap, Scenario(duration=300.0, dt=0.2))
    cx, cy = 0.5, -0.8
    cur = simulate(ship, ap, Scenario(duration=300.0, dt=0.2, env=Env(0.0, cx, cy)))
    assert np.allclose(cur["psi"], calm["psi"], atol=1e-12)
    assert np.allclose(cur["x"], calm["x"] + cx * calm.t, atol=1e-8)
    assert np.allclose(cur["y"], calm["y"] + cy * calm.t, atol=1e-8)


def test_equivalent_rudder_disturbance_adds_to_the_rudder(ship):
    x = [ship.U0, 0.1, 0.002, 0.0, 0.0, 0.3]
    a = ship.rhs(x, 0.1, Env(0.05), SCALAR)
    b = ship.rhs(x, 0.15, CALM, SCALAR)
    assert a == pytest.approx(b, rel=1e-14)


def test_tanker_builtin_is_course_unstable():
    t = get_ship("tanker")
    K, T1, T2, T3 = t.nomoto2()
    assert (K, T1, T2, T3) == (-0.019, -124.1, 16.4, 46.0)
    A, B, _ = t.state_space()
    assert max(np.linalg.eigvals(A[1:, 1:]).real) > 0  # an unstable yaw mode
    assert K / (T1 * T2) > 0 and math.isclose(t.L_m, 350.0)


def test_simulated_steady_turn_is_the_algebraic_equilibrium(ship):
    """X' = Y' = N' = 0 solved for (u, v, r) at 20 deg rudder (scipy, no time integration)
    equals the end of a long simulated turn; the MSS gear (40 deg, 5 deg/s) changes only the
    transient."""
    from scipy.optimize import fsolve

    d = -20 * DEG  # published sign
    L = ship.L_m

    def eqs(z):
        u, v, r = z
        U = math.hypot(u, v)
        return ship.forces((u - ship.U0) / U, v / U, r * L / U, d)

    u, v, r = fsolve(eqs, [ship.U0 * 0.9, -0.3, 0.01], xtol=1e-13)
    for gear in (ship, Mariner(steering=SteeringLimits(40 * DEG, 5 * DEG, 1.0))):
        res = simulate(gear, OpenLoop.constant(20 * DEG, dt=0.2), Scenario(duration=2000.0, dt=0.2))
        assert res["r"][-1] == pytest.approx(r, rel=1e-4)
        assert res["u"][-1] == pytest.approx(math.hypot(u, v), rel=1e-5)
