"""Alarm logic on hand-made time series (pure, no clock)."""
import pytest

from coursekeeper.errors import ConfigError
from coursekeeper.helm import alarms as al
from coursekeeper.units import DEG


def series(t0, t1, dt=0.1):
    n = int(round((t1 - t0) / dt))
    return [t0 + i * dt for i in range(n)]


@pytest.mark.parametrize("lim", [4.9, 31.0])
def test_off_heading_limit_accepted_5_to_30_deg(lim):
    with pytest.raises(ConfigError):
        al.AlarmSettings(off_heading_limit=lim * DEG)


def test_off_heading_raised_after_delay_and_cleared():
    s = al.AlarmSettings(off_heading_limit=10 * DEG, off_heading_delay=20.0)
    oh = al.OffHeading(s)
    # 12 deg off from t = 5 s: raised at 25 s, not before
    raised = None
    for t in series(0, 40):
        e = 12 * DEG if t >= 5 - 1e-9 else 0.0
        if oh.update(t, e) and raised is None:
            raised = t
    assert raised == pytest.approx(25.0, abs=0.11)
    assert oh.update(40.0, 2 * DEG) is False


def test_off_heading_short_excursion_does_not_alarm():
    oh = al.OffHeading(al.AlarmSettings(off_heading_delay=20.0))
    for t in series(0, 60):
        e = 15 * DEG if (int(t) % 30) < 19 else 0.0  # 19 s out, 11 s in, repeated
        assert not oh.update(t, e)


def test_off_heading_suppressed_during_commanded_turn_then_armed():
    oh = al.OffHeading(al.AlarmSettings(off_heading_delay=5.0))
    oh.commanded_turn(0.0, 90 * DEG)
    # heading error decays from 90 deg at 1 deg/s: 80 s with |e| > 10 deg, no alarm
    for t in series(0, 85):
        assert not oh.update(t, max(90 - t, 5) * DEG)
    assert not oh.turning
    # after the turn the alarm is armed again
    hits = [oh.update(t, 20 * DEG) for t in series(100, 110)]
    assert any(hits)


def test_commanded_turn_that_never_completes_still_alarms():
    oh = al.OffHeading(al.AlarmSettings(off_heading_delay=5.0), min_turn_rate=1 * DEG)
    oh.commanded_turn(0.0, 30 * DEG)  # suppression ends at 30 + 60 s
    hits = [t for t in series(0, 120) if oh.update(t, 30 * DEG)]
    assert hits and 94.9 < hits[0] < 96


def feed(hs, samples, r=None):
    out = []
    for t, psi in samples:
        k = hs.sample(t, psi, r)
        out.append((t, k, hs.update(t)))
    return out


def test_heading_timeout_failure_and_recovery():
    hs = al.HeadingSensor(al.AlarmSettings(heading_timeout=2.0, recover_samples=3))
    feed(hs, [(t, 10 * DEG) for t in series(0, 5)])
    assert not hs.failed
    # feed cut from 5 s to 10 s
    assert not hs.update(6.9)
    assert hs.update(7.05) and hs.cause == "timeout"
    res = feed(hs, [(t, 12 * DEG) for t in series(10, 11)])
    assert [f for _, _, f in res][:3] == [True, True, False]  # third good sample recovers
    assert hs.heading() == pytest.approx(12 * DEG)


def test_invalid_data_failure_cause():
    hs = al.HeadingSensor(al.AlarmSettings(heading_timeout=1.0))
    feed(hs, [(t, 10 * DEG) for t in series(0, 1)])
    res = feed(hs, [(t, None) for t in series(1, 3)])
    assert res[-1][2] and hs.cause == "invalid"
    assert hs.counts["invalid"] == 20
    assert hs.heading() == pytest.approx(10 * DEG)  # last good kept


def test_frozen_heading_detected_with_rate_sensor():
    s = al.AlarmSettings(frozen_time=5.0, frozen_angle=2 * DEG)
    hs = al.HeadingSensor(s)
    # ship turning at 1 deg/s, gyro output stuck at 20 deg from t = 2 s
    for t in series(0, 10):
        psi = (t if t < 2 else 2.0) * 10 * DEG / 10 + 18 * DEG
        hs.sample(t, psi, r=1 * DEG)
        hs.update(t)
    assert hs.failed and hs.cause == "frozen"


def test_constant_heading_with_no_turn_is_not_frozen():
    hs = al.HeadingSensor(al.AlarmSettings(frozen_time=5.0))
    feed(hs, [(t, 20 * DEG) for t in series(0, 60)], r=0.0)
    assert not hs.failed


def test_single_spike_rejected_persistent_jump_fails_until_relock():
    hs = al.HeadingSensor(al.AlarmSettings(recover_samples=3))
    feed(hs, [(t, 50 * DEG) for t in series(0, 2)])
    assert hs.sample(2.0, 90 * DEG) == "jump"  # a spike
    assert hs.sample(2.1, 50.1 * DEG) == "ok" and not hs.update(2.1)
    res = feed(hs, [(t, 70 * DEG) for t in series(3, 5)])
    assert hs.failed and hs.cause == "jump"
    assert res[2][2] and not res[1][2]  # failed on the third jump in a row
    assert hs.heading() == pytest.approx(50.1 * DEG)
    assert hs.relock(5.0) and not hs.failed and hs.heading() == pytest.approx(70 * DEG)


def test_jump_latch_cleared_by_return_to_old_track():
    hs = al.HeadingSensor(al.AlarmSettings())
    feed(hs, [(t, 50 * DEG) for t in series(0, 1)])
    feed(hs, [(t, 80 * DEG) for t in series(1, 2)])
    assert hs.failed
    feed(hs, [(2.0, 50.5 * DEG)])
    assert not hs.failed


def test_fast_but_plausible_turn_is_not_a_jump():
    hs = al.HeadingSensor(al.AlarmSettings(max_yaw_rate=10 * DEG))
    res = feed(hs, [(t, (5 * t % 360) * DEG) for t in series(0, 20)])  # 5 deg/s
    assert all(k == "ok" for _, k, _ in res)


def test_heading_monitor_difference_delay_and_lost_source():
    m = al.HeadingMonitor(al.AlarmSettings(monitor_limit=5 * DEG, monitor_delay=5.0))
    for t in series(0, 10):
        assert not m.update(t, 10 * DEG, t, 13 * DEG, t)
    hits = [t for t in series(10, 20) if m.update(t, 10 * DEG, t, 17 * DEG, t)]
    assert hits[0] == pytest.approx(15.0, abs=0.11)
    assert not m.update(20.0, 359 * DEG, 20.0, 1 * DEG, 20.0)  # wraps: 2 deg apart
    assert m.update(30.0, 10 * DEG, 30.0, 10 * DEG, 20.0) and m.lost


def test_alert_manager_ack_escalation_after_30s():
    am = al.AlertManager(al.AlarmSettings(escalation_time=30.0))
    am.set(0.0, al.OFF_HEADING, True)
    assert am.changes() == [(al.OFF_HEADING, True, False, "OFF HEADING")]
    for t in series(0, 29.9):
        am.update(t)
    assert al.BACKUP not in am.alerts
    am.update(30.0)
    assert am.alerts[al.BACKUP].active
    ch = dict((n, (a, k)) for n, a, k, _ in am.changes())
    assert ch[al.BACKUP] == (True, False)
    am.ack(31.0, al.OFF_HEADING)
    assert al.BACKUP not in am.alerts
    am.set(40.0, al.OFF_HEADING, False)
    assert am.alerts == {}
    events = [e for _, n, e in am.history if n == al.OFF_HEADING]
    assert events == ["raised", "escalated", "acknowledged", "cleared"]


def test_rectified_alarm_stays_until_acknowledged_and_acked_alarm_does_not_escalate():
    am = al.AlertManager(al.AlarmSettings())
    am.set(0.0, al.HEADING_FAIL, True)
    am.ack(1.0)
    am.update(100.0)
    assert al.BACKUP not in am.alerts
    am.set(0.0, al.HEADING_MONITOR, True)
    am.set(5.0, al.HEADING_MONITOR, False)
    assert al.HEADING_MONITOR in am.alerts and not am.alerts[al.HEADING_MONITOR].active
    am.ack(6.0, al.HEADING_MONITOR)
    assert al.HEADING_MONITOR not in am.alerts


def test_no_heading_at_all_is_a_failure_after_the_timeout():
    hs = al.HeadingSensor(al.AlarmSettings(heading_timeout=2.0))
    assert not hs.update(0.0) and not hs.update(2.0)
    assert hs.update(2.1) and hs.cause == "timeout"
    feed(hs, [(t, 5 * DEG) for t in series(3, 3.3)])
    assert not hs.failed


def test_rudder_follow_flags_a_stuck_rudder_not_a_moving_one():
    rf = al.RudderFollow()
    # a gear moving at 2.5 deg/s towards a 30 deg order is fine the whole way
    assert not any(rf.update(t, 30 * DEG, min(30.0, 2.5 * t) * DEG) for t in series(0, 15))
    rf = al.RudderFollow()
    hits = [t for t in series(0, 10) if rf.update(t, 10 * DEG, 2 * DEG)]  # stuck at 2 deg
    assert hits and 2.7 <= hits[0] <= 3.1
    assert not rf.update(10.0, 3 * DEG, 2 * DEG)  # order within tolerance again


def test_rudder_follow_starts_its_window_again_at_an_order_step():
    """A zig-zag reversal (+10 -> -10 deg) with a gear at 2.5 deg/s is no alarm: the rudder's
    standstill at +10 before the step says nothing about following the new order.  A rudder
    stuck after the step is flagged one window after the step; an order that drifts away in
    small steps from a stuck rudder is still flagged (no reset by small changes)."""
    rf = al.RudderFollow()
    t_step = 10.0

    def rudder(t):  # at +10 deg until the step, then towards -10 at the gear's 2.5 deg/s
        return 10.0 if t < t_step else max(-10.0, 10.0 - 2.5 * (t - t_step))

    hits = [t for t in series(0, 20) if rf.update(t, (10.0 if t < t_step else -10.0) * DEG,
                                                   rudder(t) * DEG)]
    assert hits == []
    rf = al.RudderFollow()
    hits = [t for t in series(0, 20) if rf.update(t, (10.0 if t < t_step else -10.0) * DEG,
                                                   10.0 * DEG)]  # stuck at +10 deg
    assert hits and t_step + 2.7 <= hits[0] <= t_step + 3.1
    rf = al.RudderFollow()
    hits = [t for t in series(0, 20) if rf.update(t, 0.5 * t * DEG, 0.0)]  # 0.05 deg a tick
    assert hits and hits[0] <= 9.1  # beyond the 3 deg tolerance at 6 s, flagged a window on
