"""Ship models and the engine against analytic solutions and independent computations."""
import math

import control
import numpy as np
import pytest

from coursekeeper.autopilots import PID, OpenLoop, StateFeedback
from coursekeeper.engine import Scenario, simulate, simulate_batch
from coursekeeper.models import Env, Nomoto1, SpeedLoss, SteeringLimits, catalogue, get_ship
from coursekeeper.sensors import Sensor, heading_sensor, rate_sensor
from coursekeeper.steering import SteeringGear
from coursekeeper.units import DEG, KNOT


def _open_loop(ship, delta, duration, dt=0.1, **kw):
    """Constant rudder from t = 0 with the rudder already there (no gear transient)."""
    sc = Scenario(duration=duration, dt=dt, delta0=delta, **kw)
    return simulate(ship, OpenLoop.constant(delta, dt=dt), sc)


def test_nomoto1_step_matches_analytic():
    ship = get_ship("fuji1")
    d = 5 * DEG
    res = _open_loop(ship, d, 60.0)
    r_exact = ship.K * d * (1 - np.exp(-res.t / ship.T))
    psi_exact = ship.K * d * (res.t - ship.T * (1 - np.exp(-res.t / ship.T)))
    np.testing.assert_allclose(res["r"], r_exact, atol=1e-10)
    np.testing.assert_allclose(res["psi"], psi_exact, atol=1e-9)


def test_nomoto2_matches_python_control_step():
    ship = get_ship("fuji")
    d = 3 * DEG
    res = _open_loop(ship, d, 120.0)
    K, T1, T2, T3 = ship.nomoto2()
    G = control.tf([K * T3, K], [T1 * T2, T1 + T2, 1.0])
    t, y = control.step_response(G * d, T=res.t)
    np.testing.assert_allclose(res["r"], y, atol=1e-7 * abs(K * d) + 1e-12)


@pytest.mark.parametrize("name", ["fuji", "fuji1", "frigate"])
def test_steady_turn_rate_is_K_delta_for_linear_behaviour(name):
    ship = get_ship(name)
    d = 1 * DEG  # small rudder: Norrbin's cubic term negligible
    K = ship.nomoto1()[0]
    res = _open_loop(ship, d, 400.0)
    assert res["r"][-1] == pytest.approx(K * d, rel=2e-3 if name == "frigate" else 1e-6)
    assert ship.steady_turn_rate(d) == pytest.approx(res["r"][-1], rel=1e-3)


def test_straight_run_kinematics_and_speed():
    ship = get_ship("fuji")
    res = _open_loop(ship, 0.0, 100.0, psi0=30 * DEG)
    np.testing.assert_allclose(res["x"][-1], ship.U0 * 100 * math.cos(30 * DEG), rtol=1e-12)
    np.testing.assert_allclose(res["y"][-1], ship.U0 * 100 * math.sin(30 * DEG), rtol=1e-12)
    np.testing.assert_allclose(res["u"], ship.U0, rtol=1e-14)


def test_speed_loss_in_steady_turn_is_lee_eq8():
    ship = get_ship("fuji")  # K2 = k_sigma = 2.0 1/rad^2, K1 = 0
    d = 10 * DEG
    res = _open_loop(ship, d, 1500.0, dt=0.2)
    assert res["u"][-1] == pytest.approx(ship.U0 * (1 - 2.0 * d * d), rel=1e-6)


def test_turning_circle_radius_from_kinematics():
    """Constant r and u: the track is a circle of radius u/r."""
    ship = get_ship("fuji1")
    d = 10 * DEG
    res = _open_loop(ship, d, 2500.0, dt=0.2)
    i = res.t > 1800  # steady
    r, u = res["r"][i][-1], res["u"][i][-1]
    x, y = res["x"][i], res["y"][i]
    cx, cy = 0.5 * (x.max() + x.min()), 0.5 * (y.max() + y.min())
    R = np.hypot(x - cx, y - cy)
    assert np.ptp(R) / R.mean() < 2e-3
    assert R.mean() == pytest.approx(u / r, rel=2e-3)


def test_current_drifts_the_track():
    ship = get_ship("fuji")
    c = 1.0 * KNOT
    res = _open_loop(ship, 0.0, 100.0, env=Env(0.0, 0.0, c))
    assert res["y"][-1] == pytest.approx(c * 100.0, rel=1e-12)


def test_equivalent_rudder_disturbance_acts_like_rudder():
    ship = get_ship("fuji1")
    a = _open_loop(ship, 0.0, 50.0, env=Env(2 * DEG))
    b = _open_loop(ship, 2 * DEG, 50.0)
    np.testing.assert_allclose(a["psi"], b["psi"], atol=1e-12)


def test_steering_gear_limits():
    ship = get_ship("fuji")
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    sc = Scenario(duration=60.0, dt=0.05, delta0=35 * DEG, steering=gear)
    res = simulate(ship, OpenLoop.constant(-60 * DEG, dt=0.05), sc)
    rate = np.diff(res["delta"]) / np.diff(res.t)
    assert rate.min() >= -2.5 * DEG * (1 + 1e-9)
    assert res["delta"].min() >= -35 * DEG - 1e-9
    # 35 -> -30 deg at 2.5 deg/s takes 26 s (SOLAS asks <= 28 s); the exponential tail adds
    # ~1 T_delta
    t30 = res.t[np.argmax(res["delta"] <= -30 * DEG)]
    assert 26.0 <= t30 <= 26.0 + 1.1


def test_dead_band_holds_small_orders():
    gear = SteeringGear(35 * DEG, 5 * DEG, 1.0, dead_band=0.5 * DEG)
    from coursekeeper.ops import SCALAR
    assert gear.rate(0.4 * DEG, 0.0, SCALAR) == 0.0
    assert gear.rate(1.5 * DEG, 0.0, SCALAR) == pytest.approx(1.0 * DEG)


def test_sensor_noise_statistics_bias_quantisation():
    ship = get_ship("fuji")
    sc = Scenario(duration=2000.0, dt=0.1, heading_sensor=heading_sensor(0.5, bias_deg=0.2),
                  rate_sensor=rate_sensor(0.05, quantum_deg_s=0.01))
    res = simulate(ship, OpenLoop.constant(0.0), sc, seed=3)
    err = (res["psi_m"] - res["psi"] + math.pi) % (2 * math.pi) - math.pi
    assert err.mean() == pytest.approx(0.2 * DEG, abs=0.02 * DEG)
    assert err.std() == pytest.approx(0.5 * DEG, rel=0.03)
    q = res["r_m"] / (0.01 * DEG)
    np.testing.assert_allclose(q, np.round(q), atol=1e-9)
    assert res["r_m"].std() == pytest.approx(0.05 * DEG, rel=0.05)


def test_sensor_period_holds_samples():
    ship = get_ship("fuji")
    sc = Scenario(duration=10.0, dt=0.1, heading_sensor=Sensor(sigma=1 * DEG, period=1.0))
    res = simulate(ship, OpenLoop.constant(0.0), sc, seed=1)
    steps = np.flatnonzero(np.diff(res["psi_m"]) != 0)
    assert len(steps) == 10 and np.all(np.diff(steps) == 10)  # new sample each 1 s, held


def test_same_seed_same_numbers_other_seed_other_numbers():
    ship = get_ship("fuji")
    sc = Scenario(duration=100.0, heading_sensor=heading_sensor(0.5), rate_sensor=rate_sensor(0.05),
                  course_changes=((0.0, 10 * DEG),))
    ap = StateFeedback([0.5, 0.586, 12.35])
    a, b = simulate(ship, ap, sc, seed=7), simulate(ship, ap, sc, seed=7)
    c = simulate(ship, ap, sc, seed=8)
    np.testing.assert_array_equal(a["delta"], b["delta"])
    assert not np.array_equal(a["delta"], c["delta"])


def _registry(name, **opts):
    from coursekeeper.autopilots.registry import make_autopilot
    return lambda s: make_autopilot(name, s, dict(opts))


@pytest.mark.parametrize("ap_factory", [lambda s: StateFeedback([0.5, 0.586, 12.35]),
                                        lambda s: PID.for_ship(s), _registry("lqr-observer"),
                                        _registry("lqg"), _registry("lqg", integral=True)])
def test_batch_equals_single_runs_bit_for_bit(ap_factory):
    ship = get_ship("fuji")
    sc = Scenario(duration=120.0, heading_sensor=heading_sensor(0.5), rate_sensor=rate_sensor(0.05),
                  course_changes=((0.0, 0.0), (5.0, 25 * DEG)))
    seeds = [3, 11, 12, 40]
    b = simulate_batch(ship, ap_factory(ship), sc, seeds=seeds)
    assert b["psi"].shape == (4, len(b.t))
    for i, s in enumerate(seeds):
        r = simulate(ship, ap_factory(ship), sc, seed=s)
        for k in r.signals:
            np.testing.assert_array_equal(b[k][i], r[k], err_msg=k)


def test_batch_parameter_variation_equals_single_ships():
    """Ship parameters given as arrays over runs: each run is the ship with its parameter."""
    Ks = np.array([0.1, 0.16, 0.25])
    st = SteeringLimits(35 * DEG, 2.5 * DEG, 1.0)
    make = lambda K: Nomoto1("v", K, 8.0, 125.0, 7.7, st, SpeedLoss(100.0, 0.0, 2.0))
    sc = Scenario(duration=100.0, course_changes=((0.0, 20 * DEG),))
    b = simulate_batch(make(Ks), StateFeedback([0.5, 0.6]), sc, seeds=[0, 0, 0])
    for i, K in enumerate(Ks):
        r = simulate(make(float(K)), StateFeedback([0.5, 0.6]), sc)
        np.testing.assert_allclose(b["psi"][i], r["psi"], rtol=0, atol=1e-14)


def test_autopilot_sample_period_is_zero_order_hold():
    ship = get_ship("fuji")
    sc = Scenario(duration=20.0, dt=0.1, course_changes=((0.0, 10 * DEG),))
    res = simulate(ship, StateFeedback([0.5, 0.586, 12.35], dt=1.0), sc)
    changes = np.flatnonzero(np.diff(res["delta_c"]) != 0) + 1
    assert np.all(res.t[changes] % 1.0 < 1e-9) and len(changes) > 5


def test_bad_periods_are_rejected():
    from coursekeeper.errors import ConfigError
    ship = get_ship("fuji")
    with pytest.raises(ConfigError, match="whole multiple"):
        simulate(ship, StateFeedback([0.5, 0.586, 12.35], dt=0.25), Scenario(duration=10, dt=0.1))


def test_catalogue_contract():
    cat = catalogue()
    names = {c["name"] for c in cat}
    assert {"fuji", "frigate", "mariner"} <= names
    for c in cat:
        for k in ("name", "model", "L_m", "U_m_s", "delta_max_deg", "delta_rate_max_deg_s",
                  "source"):
            assert k in c, (c["name"], k)
        assert c["source"]


def test_log_states_gives_the_full_state_consistent_with_the_model():
    """x3 of Lee's realisation, logged, satisfies r' = a22 r + x3 + b2 delta (eq 16)."""
    ship = get_ship("fuji")
    res = simulate(ship, StateFeedback([0.5, 0.586, 12.35]),
                   Scenario(duration=60.0, dt=0.01, course_changes=((0.0, 10 * DEG),),
                            log_states=True))
    x3, r, d, t = res["state.x3"], res["r"], res["delta"], res.t
    A, B, _ = ship.state_space()
    rdot = np.gradient(r, t)
    pred = A[1, 1] * r + x3 + B[1, 0] * d
    np.testing.assert_allclose(rdot[5:-5], pred[5:-5], atol=2e-4 * np.max(np.abs(rdot)))
    np.testing.assert_allclose(res["state.c"] ** 2 + res["state.s"] ** 2, 1.0, atol=1e-12)


class _WaveYaw:
    """A test disturbance: a sinusoidal first-order wave yaw and a constant equivalent rudder."""

    def reset(self, seeds, dt, n_steps):
        self.seeds = seeds

    def env(self, k, t):
        return Env(delta_w=1 * DEG, psi_w=2 * DEG * math.sin(0.6 * t),
                   r_w=1.2 * DEG * math.cos(0.6 * t))


def test_time_varying_disturbance_reaches_model_and_sensors_only_as_documented():
    ship = get_ship("fuji1")
    sc = Scenario(duration=50.0, dt=0.1, disturbance=_WaveYaw())
    res = simulate(ship, OpenLoop.constant(0.0), sc)
    ref = _open_loop(ship, 0.0, 50.0, env=Env(delta_w=1 * DEG))
    np.testing.assert_allclose(res["psi"], ref["psi"], atol=1e-14)  # the LF model sees delta_w only
    wave = 2 * DEG * np.sin(0.6 * res.t)
    err = (res["psi_m"] - res["psi"] - wave + math.pi) % (2 * math.pi) - math.pi
    np.testing.assert_allclose(err, 0.0, atol=1e-12)  # the gyro sees LF + WF
    np.testing.assert_allclose(res["r_m"] - res["r"], 1.2 * DEG * np.cos(0.6 * res.t), atol=1e-12)
