"""Speed scheduling: design models at speed, the frigate slowing from 12 to 6 m/s, and the
fixed-gain against the scheduled PID, LQR, observer LQR and LQG (docs/scheduling.md)."""
import math

import numpy as np
import pytest

from coursekeeper.autopilots.base import Measurement
from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.checks import check_autopilot, check_ship_model
from coursekeeper.design.lqr import design_model, travel_time_lqr
from coursekeeper.engine import Scenario, simulate, simulate_batch
from coursekeeper.errors import ConfigError
from coursekeeper.metrics import compute_metrics
from coursekeeper.models import BUILTIN, FRIGATE_TABLE, get_ship
from coursekeeper.ops import ARRAY
from coursekeeper.sensors import heading_sensor
from coursekeeper.units import DEG

frigate = BUILTIN["frigate"]
#: the LQR of the frigate tests: Lee's travel-time cost with integral action (eqs 25-29);
#: the frigate has no speed-loss data, so rho is given
LQR_OPTS = {"rho": 1.0, "integral": True}
STEP = Scenario(duration=400.0, course_changes=((0.0, 0.0), (10.0, 20 * DEG)))
#: the frigate's engine order is cut at t = 0: from 12 m/s it slows to 6 m/s with the surge
#: time constant T0 = 100 s (u = 6 + 6 exp(-t/100)); the 20 deg course change at 400 s is
#: made at ~6.1 m/s
SLOWING = Scenario(duration=800.0, u0=12.0, course_changes=((0.0, 0.0), (400.0, 20 * DEG)))


def overshoot(ship, ap, sc=STEP):
    return compute_metrics(simulate(ship, ap, sc))["overshoot_deg"]


def nomoto1_closed_loop(K, T, W, W_I):
    """Poles of ``T r' + r = K delta``, ``delta = -W (e, r) - W_I xi``, ``xi' = e``, built here
    by hand (independent of the package's design model)."""
    A = np.array([[0.0, 1.0, 0.0], [0.0, -1.0 / T, 0.0], [1.0, 0.0, 0.0]])
    B = np.array([0.0, K / T, 0.0])
    return np.linalg.eigvals(A - np.outer(B, [W[0], W[1], W_I]))


def damping(poles):
    """Damping ratio of the oscillatory pair (the least damped pole pair)."""
    p = poles[np.argmax(np.abs(poles.imag))]
    return -p.real / abs(p)


# ---- design models at speed ---------------------------------------------------------------

def test_nomoto_scaling_keeps_the_nondimensional_model():
    fuji = get_ship("fuji")
    K, T1, T2, T3 = fuji.nomoto2()
    L, U0 = fuji.L_m, fuji.U0
    for U in (0.5 * U0, 0.8 * U0, 1.1 * U0):
        s = fuji.at_speed(U)
        Ku, T1u, T2u, T3u = s.nomoto2()
        assert s.U0 == U and s.L_m == L
        assert Ku * L / U == pytest.approx(K * L / U0, rel=1e-12)       # K' = K L/U
        for a, b in ((T1u, T1), (T2u, T2), (T3u, T3)):
            assert a * U / L == pytest.approx(b * U0 / L, rel=1e-12)    # T' = T U/L
    lo, hi = fuji.speed_range()
    with pytest.raises(ConfigError, match="accepted"):
        fuji.at_speed(1.01 * hi)
    with pytest.raises(ConfigError, match="accepted"):
        fuji.at_speed(0.99 * lo)


def test_frigate_design_models_are_van_amerongens_table():
    ship = frigate(12.0)
    for U, K, T, n3 in FRIGATE_TABLE:
        s = ship.at_speed(U)
        assert (s.K, s.T, s.n3) == (K, T, n3)
    for U in (6.5, 7.25, 10.0, 11.9):   # between the data: np.interp, independently
        s = ship.at_speed(U)
        for col, v in zip((1, 2, 3), (s.K, s.T, s.n3)):
            assert v == pytest.approx(np.interp(U, FRIGATE_TABLE[:, 0], FRIGATE_TABLE[:, col]),
                                      rel=1e-12)
    assert ship.speed_range() == (5.0, 12.0)


def test_frigate_following_its_speed_slows_and_steers_as_the_table_says():
    slow = frigate(6.0, follow_speed=True)
    check_ship_model(slow)    # shapes, floats against arrays, determinism, rudder sign
    d = 10 * DEG
    sc = Scenario(duration=600.0, u0=12.0)
    res = simulate(slow, make_autopilot("none", slow, {"rudder": d}), sc)
    t = res.t
    # the surge equation T0 u' + u = U0 from u0 = 12: closed form
    np.testing.assert_allclose(res["u"], 6.0 + 6.0 * np.exp(-t / 100.0), rtol=1e-6)
    # at ~6 m/s the turn is the table's: n3 r^3 + r = K delta with K, n3 at 6 m/s
    _, K6, _, n36 = FRIGATE_TABLE[0]
    r_ss = min(z.real for z in np.roots([n36, 0.0, 1.0, -K6 * d]) if abs(z.imag) < 1e-12)
    assert res["r"][-1] == pytest.approx(r_ss, rel=2e-2)
    # the frigate of constant parameters (the default) keeps its 6 m/s dynamics throughout
    fixed = simulate(frigate(6.0), make_autopilot("none", slow, {"rudder": d}), sc)
    assert abs(fixed["r"][300] - res["r"][300]) > 0.05 * abs(fixed["r"][300])


# ---- the schedule --------------------------------------------------------------------------

def test_interpolated_lqr_gains_are_close_to_the_exact_redesign():
    ship = frigate(12.0)
    ap = make_autopilot("lqr", ship, dict(LQR_OPTS, schedule=True))
    sc = ap.schedule
    assert sc.knots[0] == 5.0 and sc.knots[-1] == 12.0 and {6.0, 9.0, 12.0} <= set(sc.knots)
    mids = 0.5 * (sc.knots[1:] + sc.knots[:-1])
    for U in mids:
        d = travel_time_lqr(*design_model(ship.at_speed(U)), 1.0, True)
        # measured: at most 0.69 % (at 5.25 m/s, where K changes fastest)
        np.testing.assert_allclose(sc.at("W", U), d.W, rtol=1e-2)
        assert sc.at("W_I", U) == pytest.approx(d.W_I, rel=1e-2)
        K, T = ship.at_speed(U).nomoto1()
        z_exact = damping(nomoto1_closed_loop(K, T, d.W, d.W_I))
        z_tab = damping(nomoto1_closed_loop(K, T, sc.at("W", U), sc.at("W_I", U)))
        assert z_tab == pytest.approx(z_exact, rel=2e-2)


def test_scheduled_pid_keeps_fossens_poles_at_every_speed_the_fixed_one_does_not():
    ship = frigate(12.0)
    fixed = make_autopilot("pid", ship)
    sched = make_autopilot("pid", ship, {"schedule": True})
    wn = 0.1   # Fossen's rule on the frigate: clip(4/T, 0.03, 0.1) at 12 and at 6 m/s
    for U in (6.0, 7.5, 9.0, 12.0):
        K, T = ship.at_speed(U).nomoto1()
        kp, kd = (sched.schedule.at(k, U) for k in ("Kp", "Kd"))
        poles = np.roots([T, 1 + K * kd, K * kp])     # T s^2 + (1 + K Kd) s + K Kp
        np.testing.assert_allclose(poles.real, [-wn, -wn], rtol=2e-2)
    K6, T6 = ship.at_speed(6.0).nomoto1()
    p_fixed = np.roots([T6, 1 + K6 * fixed.Kd, K6 * fixed.Kp])
    assert abs(p_fixed).min() < 0.7 * wn       # slow poles: the loop lost bandwidth (0.060)
    # the 20 deg course change: at 6 m/s the scheduled PID repeats its 12 m/s response
    m12 = compute_metrics(simulate(frigate(12.0), make_autopilot("pid", ship), STEP))
    m6s = compute_metrics(simulate(frigate(6.0), sched, STEP))
    m6f = compute_metrics(simulate(frigate(6.0), fixed, STEP))
    assert m6s["overshoot_deg"] == pytest.approx(m12["overshoot_deg"], abs=0.1)
    assert m6s["settling_s"] == pytest.approx(m12["settling_s"], rel=0.1)
    assert m6f["overshoot_deg"] > m12["overshoot_deg"] + 1.0      # measured 1.41 vs 0.0 deg
    assert m6f["settling_s"] > 2.0 * m12["settling_s"]             # measured 149 vs 62 s


def test_scheduled_lqr_keeps_damping_and_overshoot_from_12_to_6_m_s():
    ship = frigate(12.0)
    fixed = make_autopilot("lqr", ship, LQR_OPTS)
    sched = make_autopilot("lqr", ship, dict(LQR_OPTS, schedule=True))
    K12, T12 = ship.nomoto1()
    z_design = damping(nomoto1_closed_loop(K12, T12, fixed.W, fixed.W_I))
    K6, T6 = ship.at_speed(6.0).nomoto1()
    z_fixed = damping(nomoto1_closed_loop(K6, T6, fixed.W, fixed.W_I))
    z_sched = damping(nomoto1_closed_loop(K6, T6, sched.schedule.at("W", 6.0),
                                          sched.schedule.at("W_I", 6.0)))
    assert z_sched == pytest.approx(z_design, rel=0.10)       # 0.613 vs 0.629
    assert z_fixed < 0.7 * z_design                           # 0.311
    # the 20 deg course change at 12 m/s (design) and at 6 m/s
    o12 = overshoot(frigate(12.0), fixed)
    o6s = overshoot(frigate(6.0), sched)
    o6f = overshoot(frigate(6.0), fixed)
    assert abs(o6s - o12) < 1.0
    assert o6f > o12 + 3.0
    # and on the frigate slowing from 12 to 6 m/s (its K, T, n3 follow its speed)
    slow = frigate(6.0, follow_speed=True)
    res = simulate(slow, sched, SLOWING)
    assert res["u"][4000] == pytest.approx(6.0 + 6.0 * math.exp(-4.0), rel=1e-6)
    assert res["ap.scheduled"][4000] == pytest.approx(res["u"][4000], rel=0.02)
    o_slow_s = compute_metrics(res)["overshoot_deg"]
    o_slow_f = overshoot(slow, fixed, SLOWING)
    assert abs(o_slow_s - o12) < 1.0
    assert o_slow_f > o12 + 3.0


@pytest.mark.parametrize("name", ["lqg", "lqr-observer"])
def test_scheduled_estimating_laws_keep_their_overshoot(name):
    ship = frigate(12.0)
    sched = make_autopilot(name, ship, dict(LQR_OPTS, schedule=True))
    fixed = make_autopilot(name, ship, dict(LQR_OPTS, order=2) if name == "lqr-observer"
                           else LQR_OPTS)
    o12 = overshoot(frigate(12.0), fixed)
    assert abs(overshoot(frigate(12.0), sched) - o12) < 1.0
    slow = frigate(6.0, follow_speed=True)
    o_s = overshoot(slow, sched, SLOWING)
    o_f = overshoot(slow, fixed, SLOWING)
    assert abs(o_s - o12) < 1.0
    assert o_f > o12 + 3.0


@pytest.mark.parametrize("name", ["pid", "lqr", "lqr-observer", "lqg"])
def test_scheduled_batch_equals_single_runs_bit_for_bit(name):
    slow = frigate(6.0, follow_speed=True)
    ap = make_autopilot(name, frigate(12.0),
                        {"schedule": True} if name == "pid" else dict(LQR_OPTS, schedule=True))
    sc = Scenario(duration=60.0, u0=12.0, heading_sensor=heading_sensor(0.2),
                  course_changes=((0.0, 0.0), (5.0, 20 * DEG)))
    b = simulate_batch(slow, ap, sc, seeds=[3, 4])
    for i, seed in enumerate((3, 4)):
        one = simulate(slow, ap, sc, seed=seed)
        for k in ("delta_c", "ap.scheduled", "psi"):
            assert (b[k][i] == one[k]).all()


def test_a_speed_jump_moves_the_order_smoothly():
    ship = frigate(12.0)
    ap = make_autopilot("lqr", ship, dict(LQR_OPTS, schedule=True))
    e, r = 5 * DEG, 0.1 * DEG
    ap.reset(meas0=Measurement(e, r, 0.0, 12.0, [e, r]), psi_set0=0.0)
    orders = []
    for k in range(600):
        u = 12.0 if k < 300 else 6.0          # the log's speed jumps by 6 m/s
        orders.append(ap.step(k * ap.dt, Measurement(e, r, 0.0, u, [e, r]), 0.0))
    d = np.abs(np.diff(orders))
    sc = ap.schedule
    # at a steady speed only the integral moves the order: W_I e dt per sample
    integ = sc.at("W_I", 12.0) * e * ap.dt
    np.testing.assert_allclose(d[:299], integ, rtol=1e-9)
    # the naive switch: the 6 m/s gains applied at once on the same state
    xi = 300 * ap.dt * e
    jump = abs((sc.at("W", 6.0) - sc.at("W", 12.0)) @ [e, r]
               + (sc.at("W_I", 6.0) - sc.at("W_I", 12.0)) * xi)
    assert jump > 50 * integ
    integ6 = max(sc.at("W_I", 6.0), sc.at("W_I", 12.0)) * e * ap.dt
    assert d[299:].max() < integ6 + 0.02 * jump        # the change spread over the filter
    # the speed filter after 30 s at tau = 10 s
    assert ap.internal_values()[-1] == pytest.approx(6.0 + 6.0 * math.exp(-3.0), rel=1e-9)


def test_an_invalid_speed_holds_the_last_one():
    ap = make_autopilot("pid", frigate(12.0), {"schedule": True})
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, 9.0), psi_set0=0.0)
    for u in (math.nan, 0.0, -3.0, math.inf):
        ap.step(0.0, Measurement(0.0, 0.0, 0.0, u), 0.0)
        assert ap.schedule.U == 9.0
    ap.step(0.0, Measurement(0.0, 0.0, 0.0, 40.0), 0.0)      # clamped to the grid
    assert ap.schedule.U == pytest.approx(9.0 + ap.schedule.a * 3.0)
    ap.reset(ARRAY, 2, Measurement(np.zeros(2), np.zeros(2), np.zeros(2),
                                   np.array([7.0, math.nan])), 0.0)
    assert ap.schedule.U.tolist() == [7.0, 12.0]    # NaN: the design speed


def test_schedule_is_off_by_default_and_its_options_are_checked():
    ship = frigate(12.0)
    for name, o in (("pid", {}), ("lqr", LQR_OPTS), ("lqg", LQR_OPTS)):
        ap = make_autopilot(name, ship, o)
        assert ap.schedule is None and "scheduled" not in ap.internal_names
        assert "scheduled" in make_autopilot(name, ship, dict(o, schedule=True)).internal_names
    assert make_autopilot("pid", ship, {"schedule": "true"}).schedule is not None
    with pytest.raises(ConfigError, match="schedule = 'maybe'"):
        make_autopilot("pid", ship, {"schedule": "maybe"})
    with pytest.raises(ConfigError, match="schedule_tau needs schedule"):
        make_autopilot("lqr", ship, dict(LQR_OPTS, schedule_tau=5.0))
    with pytest.raises(ConfigError, match="schedule_tau"):
        make_autopilot("lqr", ship, dict(LQR_OPTS, schedule=True, schedule_tau=0.0))
    with pytest.raises(ConfigError, match="full-order observer"):
        make_autopilot("lqr-observer", ship, dict(LQR_OPTS, schedule=True, order=1))
    with pytest.raises(ConfigError, match="preset rate of turn"):
        make_autopilot("lqr", ship, dict(LQR_OPTS, schedule=True, r_max=0.01))
    with pytest.raises(ConfigError, match="preset rate of turn"):
        make_autopilot("pid", ship, {"schedule": True}, turn_rate=0.01)


def test_cli_simulate_takes_the_schedule_option(tmp_path, capsys):
    from coursekeeper.cli import main
    rc = main(["simulate", "--ship", "frigate", "--autopilot", "pid", "--option",
               "schedule=true", "--duration", "60", "--out", str(tmp_path / "run")])
    assert rc == 0
    header = (tmp_path / "run" / "trajectory.csv").read_text().splitlines()[1].split(",")
    assert header[-1] == "ap_scheduled_m_s"


@pytest.mark.parametrize("name,opts", [("pid", {}), ("lqr", {"rho": 1.0}),
                                       ("lqr-observer", {"rho": 1.0}),
                                       ("lqg", {"rho": 1.0, "integral": True}),
                                       ("lqg", {"rho": 1.0, "wave_filter": True})])
def test_scheduled_laws_pass_the_autopilot_checks(name, opts):
    ship = frigate(12.0)
    check_autopilot(make_autopilot(name, ship, dict(opts, schedule=True)), ship)
