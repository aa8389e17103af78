"""Pins of constants that deliberate mutations changed without any test failing: the PID's
integral gain and the reference's preset rate of turn (Fossen's rules), the knowledge-base
switching counters (Borkowski §2.4, n_pr-LF = n_LF-pr = 5), the zig-zag switch angle of the
speed-loss trials (Lee eq 9).  Each is checked against an independent computation or by the
behaviour it causes."""
import math

import numpy as np
import pytest

from coursekeeper.autopilots.base import Measurement, ZigZagPilot
from coursekeeper.autopilots.pid import PID
from coursekeeper.engine import Scenario, simulate
from coursekeeper.kb.factories import make_kb_hybrid
from coursekeeper.kb.region import INF
from coursekeeper.kb.switching import FL, KB, Switch
from coursekeeper.models import Env, Nomoto1, SteeringLimits, get_ship
from coursekeeper.ops import ARRAY
from coursekeeper.trials import simulate_trials
from coursekeeper.units import DEG, KNOT, wrap_2pi


def test_pid_integral_state_balances_a_constant_disturbance_by_fossens_ki():
    """Fossen's rule Ki = wn Kp / 10: in the steady state under an equivalent-rudder
    disturbance delta_w the heading error is 0 and the integral term alone holds the rudder at
    -delta_w, so the integral state is delta_w / Ki."""
    ship = get_ship("fuji1")
    K, T = ship.nomoto1()
    wn = min(0.1, max(0.03, 4.0 / T, 1.0 / (2.0 * T)))          # the documented default
    Ki = wn * (T * wn * wn / K) / 10.0
    ap = PID.for_ship(ship, ref=False)
    dw = 2.0 * DEG
    res = simulate(ship, ap, Scenario(duration=1500.0, dt=0.1, env=Env(delta_w=dw)))
    assert abs(res["psi"][-1]) < 1e-4 * DEG                     # integral action: no offset
    assert res["delta"][-1] == pytest.approx(-dw, rel=1e-4)
    assert res["ap.integral"][-1] == pytest.approx(dw / Ki, rel=1e-3)


def test_pid_reference_turns_at_70_percent_of_the_steady_turn_rate():
    """A slow-turning ship (steady rate below 1/0.7 deg/s at full rudder): the reference model's
    preset rate is 0.7 K delta_max, and a large course change is made at that rate."""
    ship = Nomoto1("slow", K=0.02, T=20.0, L_m=100.0, U0=12 * KNOT,
                   steering=SteeringLimits(35 * DEG, 5 * DEG, 1.0))
    r_ss = 0.02 * 35 * DEG                       # linear model: r = K delta, 0.7 deg/s
    ap = PID.for_ship(ship)
    assert ap.ref.r_max == pytest.approx(0.7 * r_ss, rel=1e-3)
    res = simulate(ship, ap, Scenario(duration=400.0, dt=0.1,
                                      course_changes=((0.0, 0.0), (1.0, 90 * DEG))))
    r_d = res["ap.r_d"]
    assert np.max(r_d) == pytest.approx(0.7 * r_ss, rel=1e-6)
    assert np.mean(np.abs(r_d - 0.7 * r_ss) < 1e-6 * r_ss) > 0.3    # held through the turn


def _kb_hold(sw, k, kmin, n):
    return [sw.update(k, kmin) for _ in range(n)]


@pytest.mark.parametrize("make", [lambda: Switch(start=KB),
                                  lambda: _hybrid_switch(start=KB)])
def test_kb_hands_over_to_fl_after_exactly_five_periods_without_progress(make):
    sw = make()
    assert _kb_hold(sw, 7, 5, 1) == [KB]          # a first period that lowers the index
    modes = _kb_hold(sw, 7, 5, 5)      # then not reduced, not close, a finite decision
    assert modes == [KB, KB, KB, KB, FL]


@pytest.mark.parametrize("make", [lambda: Switch(start=FL),
                                  lambda: _hybrid_switch(start=FL)])
def test_fl_hands_back_to_kb_after_exactly_five_periods_of_predicted_progress(make):
    sw = make()
    modes = _kb_hold(sw, 6, 4, 5)      # the KB's best decision would lower the index
    assert modes == [FL, FL, FL, FL, KB]
    assert _kb_hold(sw, 6, INF, 1) == [FL]      # no decision: back at once


def _hybrid_switch(start):
    """The switch of a ``kb-hybrid`` built by its factory with no switch options."""
    from test_kb_controller_fl import hand_kb

    ap = make_kb_hybrid(get_ship("fuji1"), {"kb": hand_kb({}), "dt": 0.2})
    sw = ap.switch
    sw.start = start
    sw.reset()
    return sw


def test_trial_zigzag_reverses_when_the_heading_change_reaches_the_rudder_angle():
    """Lee's a/a Z-manoeuvres: the rudder reverses at the first sample where the heading
    change reaches +a, then at the first where it reaches -a."""
    _, zz = simulate_trials(get_ship("fuji"), spiral_deg=(), zigzag_deg=(10, 20), duration=300.0,
                            dt=0.5)
    for i, a in enumerate((10 * DEG, 20 * DEG)):
        e = zz["psi"][i] - zz["psi"][i][0]
        d = zz["ap.sign"][i]
        sw = np.flatnonzero(np.diff(np.sign(d)) != 0) + 1
        assert len(sw) >= 3
        first = int(np.argmax(e >= a))
        assert sw[0] == first             # the sample where the heading change reaches +a
        assert sw[1] == first + int(np.argmax(e[first:] <= -a))


def test_zigzag_program_does_not_reverse_falsely_past_180_deg():
    """A ship that cannot check its yaw swings past 180 deg after the first reversal: the
    heading deviation is +200 deg, not -160 deg, so the rudder stays to port."""
    for n_runs in (None, 2):
        ap = ZigZagPilot(20 * DEG, 20 * DEG, first=1, dt=1.0)
        ops = ARRAY if n_runs else None
        def one(v, n=n_runs):
            return np.full(n, v) if n else v
        kw = {"ops": ops} if ops else {}
        ap.reset(n_runs=n_runs, meas0=Measurement(one(0.0), 0.0, 0.0, 5.0), **kw)
        signs = []
        for k, deg in enumerate(range(0, 361, 5)):    # a full swing to starboard
            psi = one(wrap_2pi(deg * DEG))
            signs.append(np.asarray(ap.step(float(k), Measurement(psi, 0.0, 0.0, 5.0), 0.0)))
        signs = np.array(signs) / (20 * DEG)
        assert np.all(signs[:4] == 1.0) and np.all(signs[4:] == -1.0)   # reversed at 20 deg only
        assert float(np.ravel(ap.e)[0]) == pytest.approx(2 * math.pi)
