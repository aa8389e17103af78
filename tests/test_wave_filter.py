"""Kalman wave filter (LQG on ship + wave model) and course changes at a preset rate of turn."""
import math

import numpy as np
import pytest

from coursekeeper.autopilots.lqr import LQGWaveFilter
from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.autopilots.turning import RateTurn, TurnShaped, turn_rate_of
from coursekeeper.design.kalman import posterior_covariance, van_loan
from coursekeeper.engine import Scenario, simulate, simulate_batch
from coursekeeper.environment.seaway import Seaway
from coursekeeper.environment.waves import WaveField
from coursekeeper.environment.wind import Wind
from coursekeeper.metrics import compute_metrics
from coursekeeper.models import get_ship
from coursekeeper.ops import ARRAY
from coursekeeper.rng import stream
from coursekeeper.sensors import Sensor
from coursekeeper.units import DEG, KNOT


def _wave_opts(sw):
    f = sw.wave_filter
    return {"wave_filter": True, "wave_omega": f.w0, "wave_lambda": f.lam,
            "wave_sigma_deg": math.sqrt(f.variance) / DEG}


def test_kalman_error_covariance_matches_riccati():
    """Simulate the filter's own discrete model (process and gyro noise as designed): the
    sample covariance of the prior and posterior estimation errors is the Riccati P."""
    ship = get_ship("fuji")
    ap = make_autopilot("lqg", ship, {"wave_filter": True, "wave_omega": 0.8,
                                      "wave_lambda": 0.15, "wave_sigma_deg": 0.3})
    assert isinstance(ap, LQGWaveFilter)
    kf = ap.kf
    Aa, Ba, Ga, Ca = ap.model
    Phi, Qd = van_loan(Aa, Ga, ap.Qc, ap.dt)
    assert np.allclose(Phi, kf.Phi)
    w, V = np.linalg.eigh(Qd)
    Sq = V * np.sqrt(np.clip(w, 0, None))
    n, runs, steps, burn = Phi.shape[0], 400, 2500, 500
    g = stream(11, "riccati-test")
    x = np.zeros((n, runs))
    xh = np.zeros((n, runs))
    Lg = kf.L[:, 0]
    sv = math.sqrt(ap.Rd[0, 0])
    S_prior = np.zeros((n, n))
    S_post = np.zeros((n, n))
    for k in range(steps):
        y = Ca @ x + sv * g.standard_normal(runs)
        e_prior = x - xh
        xp = xh + np.outer(Lg, y - Ca @ xh)
        e_post = x - xp
        if k >= burn:
            S_prior += e_prior @ e_prior.T
            S_post += e_post @ e_post.T
        x = Phi @ x + Sq @ g.standard_normal((n, runs))
        xh = Phi @ xp
    m = runs * (steps - burn)
    S_prior, S_post = S_prior / m, S_post / m
    P, Pp = kf.P, posterior_covariance(kf, ap.Rd)
    d = np.sqrt(np.diag(P))
    # every variance within 5 %, every correlation within 0.03
    assert np.allclose(np.diag(S_prior), np.diag(P), rtol=0.05)
    assert np.allclose(np.diag(S_post), np.diag(Pp), rtol=0.05)
    assert np.allclose(S_prior / np.outer(d, d), P / np.outer(d, d), atol=0.03)


def _sea(ship, ss, seed_wind=20):
    return Seaway(ship, WaveField.from_sea_state(ss, dir_from=45 * DEG),
                  Wind(seed_wind * KNOT, 60 * DEG))


def wave_filter_comparison(duration=600.0, seeds=(1, 2, 3)):
    """Mean heading RMS and rudder travel of PID, LQG with integral action and the wave-filter
    LQG in sea state 5 (bench/full_cases.py runs it at full size)."""
    ship = get_ship("fuji")
    sw = _sea(ship, 5)
    sc = Scenario(duration=duration, dt=0.1, disturbance=sw,
                  heading_sensor=Sensor(sigma=0.05 * DEG))
    out = {}
    for label, name, opts in (("pid", "pid", {}), ("lqg", "lqg", {"integral": True}),
                              ("wf", "lqg", _wave_opts(sw))):
        ap = make_autopilot(name, ship, dict(opts))
        m = simulate_batch(ship, ap, sc, seeds=list(seeds), metrics_only=True)
        out[label] = {k: float(np.mean(m[k])) for k in ("heading_rms_deg", "rudder_travel_deg")}
    return out


@pytest.mark.slow
def test_wave_filter_cuts_rudder_activity_at_comparable_heading_error():
    # 600 s (was 900 s): the same ratios to 1 %: heading 0.89, travel 0.21 x LQG, 0.098 x PID
    out = wave_filter_comparison(600.0, (1, 2, 3))
    wf, lqg, pid = out["wf"], out["lqg"], out["pid"]
    assert wf["heading_rms_deg"] < 1.5 * min(lqg["heading_rms_deg"], pid["heading_rms_deg"]), out
    assert wf["rudder_travel_deg"] < 0.3 * lqg["rudder_travel_deg"], out
    assert wf["rudder_travel_deg"] < 0.1 * pid["rudder_travel_deg"], out


def test_wave_filter_estimates_the_wave_yaw():
    ship = get_ship("fuji")
    sw = _sea(ship, 6)
    ap = make_autopilot("lqg", ship, _wave_opts(sw))
    res = simulate(ship, ap, Scenario(duration=600.0, dt=0.1, disturbance=sw), seed=4)
    from coursekeeper.units import wrap_pi
    psi_w = wrap_pi(res["psi_m"] - res["psi"])[1000:]
    est = res["ap.psi_w_hat"][1000:]
    # the one-step prediction of the wave yaw explains most of its variance
    assert np.var(psi_w - np.roll(est, 1)) < 0.3 * np.var(psi_w)


def test_rate_turn_reference_holds_rate_and_does_not_overshoot():
    ref = RateTurn(0.5 * DEG, 0.05 * DEG)
    ref.reset(0.0)
    psi, r = [], []
    for _ in range(3000):
        p, rd, _ = ref.step(60 * DEG, 0.1)
        psi.append(p)
        r.append(rd)
    psi, r = np.array(psi), np.array(r)
    assert np.max(np.abs(r)) <= 0.5 * DEG + 1e-12
    assert np.max(psi) <= 60 * DEG + 1e-9 and psi[-1] == pytest.approx(60 * DEG, abs=1e-12)
    # ~ 110 s at the preset rate
    assert np.count_nonzero(np.abs(r - 0.5 * DEG) < 1e-12) * 0.1 > 100
    # arrays over runs give the same numbers
    refb = RateTurn(0.5 * DEG, 0.05 * DEG)
    refb.reset(np.zeros(3), ops=ARRAY)
    for _ in range(3000):
        pb, _, _ = refb.step(np.array([60 * DEG, -30 * DEG, 60 * DEG]), 0.1)
    assert pb[0] == psi[-1] and pb[1] == pytest.approx(-30 * DEG)


def test_turn_radius_is_rate():
    assert turn_rate_of(turn_radius=1000.0, U0=7.5) == pytest.approx(0.0075)
    assert turn_rate_of(turn_rate=0.01) == 0.01


@pytest.mark.parametrize("name,opts", [("pid", {}), ("lqr", {}), ("lqr-observer", {}),
                                       ("lqg", {}), ("lqg", {"wave_filter": True}),
                                       ("state-feedback", {})])
def test_course_change_at_preset_rate(name, opts):
    ship = get_ship("fuji")
    r_set = 0.5 * DEG
    ap = make_autopilot(name, ship, dict(opts), turn_rate=r_set)
    res = simulate(ship, ap, Scenario(duration=400.0, dt=0.1,
                                      course_changes=((0.0, 0.0), (10.0, 60 * DEG))))
    psi, r = res["psi"], res["r"]
    hold = (psi > 15 * DEG) & (psi < 45 * DEG)
    # set-point shaping only (no feed-forward), or a filter that takes the turn's start
    # for a bias, hold the rate less tightly
    tol = 0.08 if name == "state-feedback" or opts else 0.03
    assert np.max(np.abs(r[hold] - r_set)) < tol * r_set
    m = compute_metrics(res)
    assert m["overshoot_deg"] < 0.5
    assert m["settling_s"] < 200.0
    if name == "state-feedback":
        assert isinstance(ap, TurnShaped)


def test_course_change_at_preset_rate_batch_equals_single():
    ship = get_ship("fuji")
    ap = make_autopilot("lqg", ship, {}, turn_rate=0.5 * DEG)
    sc = Scenario(duration=120.0, dt=0.1, course_changes=((0.0, 0.0), (10.0, 30 * DEG)),
                  heading_sensor=Sensor(sigma=0.1 * DEG))
    a = simulate(ship, ap, sc, seed=3)
    b = simulate_batch(ship, ap, sc, seeds=[2, 3])
    # the LQG's matrix products go through BLAS, whose rounding depends on the batch width:
    # equal to rounding (bit-for-bit for the scalar-arithmetic laws, e.g. lqr and pid)
    assert np.allclose(b["psi"][1], a["psi"], rtol=0, atol=1e-12)
    assert np.allclose(b["delta"][1], a["delta"], rtol=0, atol=1e-12)
    assert not np.allclose(b["psi"][0], a["psi"], rtol=0, atol=1e-6)


def test_course_change_on_a_preset_turning_radius():
    """``--turn-radius R``: the track in the steady part of the turn has radius R."""
    ship = get_ship("fuji")
    R = 1000.0
    ap = make_autopilot("lqg", ship, {}, turn_rate=turn_rate_of(turn_radius=R, U0=ship.U0))
    res = simulate(ship, ap, Scenario(duration=400.0, dt=0.1,
                                      course_changes=((0.0, 0.0), (10.0, 90 * DEG))))
    hold = (res["psi"] > 25 * DEG) & (res["psi"] < 65 * DEG)
    radius = res["u"][hold] / res["r"][hold]
    assert np.allclose(radius, R, rtol=0.03)
    assert compute_metrics(res)["overshoot_deg"] < 0.5
