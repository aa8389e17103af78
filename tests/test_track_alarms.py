"""The track alarms and indications (MSC.74(69) Annex 2, 5.3) as a state machine in ship time."""
from __future__ import annotations

import math

import pytest

from coursekeeper.helm import alarms as al
from coursekeeper.track.alarms import TrackAlarms, TrackAlarmSettings
from coursekeeper.track.guidance import TrackCommand
from coursekeeper.units import DEG, KNOT


def cmd(xte=0.0, leg=0, course=0.0, t_wop=math.inf, events=(), finished=False):
    return TrackCommand(course, 0.0, xte, leg, course, t_wop * 5.0, t_wop, False, finished,
                        tuple(events))


def make(**kw):
    am = al.AlertManager(al.AlarmSettings())
    return TrackAlarms(TrackAlarmSettings(**kw), am, [None, 20.0]), am


def run(ta, am, t0, t1, f, dt=0.1):
    """Step from t0 to t1 with ``f(t) -> (cmd, psi, speed)``; alarm history as (t, number)."""
    t = t0
    while t < t1 - 1e-9:
        ta.update(t, *f(t))
        am.update(t)
        t = round(t + dt, 9)
    return t


def raised(am, number):
    return [t for t, n, e in am.history if n == number and e == "raised"]


def test_cross_track_alarm_after_its_delay_on_the_legs_own_limit():
    ta, am = make(xte_delay=5.0)
    run(ta, am, 0, 30, lambda t: (cmd(xte=40.0 if t >= 10 else 0.0), 0.0, 5.0))
    assert raised(am, al.CROSS_TRACK) == []  # leg 0: the preset 0.1 NM
    run(ta, am, 30, 60, lambda t: (cmd(xte=-25.0 if t >= 40 else 0.0, leg=1), 0.0, 5.0))
    assert raised(am, al.CROSS_TRACK) == [pytest.approx(45.0)]  # leg 1: its own 20 m, 5 s
    run(ta, am, 60, 70, lambda t: (cmd(xte=-19.0, leg=1), 0.0, 5.0))  # within, not 90 %
    assert ta.xte_active
    run(ta, am, 70, 80, lambda t: (cmd(xte=-17.0, leg=1), 0.0, 5.0))
    assert not ta.xte_active and len(raised(am, al.CROSS_TRACK)) == 1


def test_course_difference_and_low_speed():
    ta, am = make()
    run(ta, am, 0, 40, lambda t: (cmd(course=10 * DEG), (10 + (35 if t >= 5 else 0)) * DEG,
                                  5.0 if t < 20 else 2.5 * KNOT))
    assert raised(am, al.COURSE_DIFFERENCE) == [pytest.approx(15.0)]
    assert raised(am, al.LOW_SPEED) == [pytest.approx(30.0)]
    # across north: 355 against 005 is 10 deg, no alarm
    ta, am = make()
    run(ta, am, 0, 40, lambda t: (cmd(course=5 * DEG), 355 * DEG, 5.0))
    assert raised(am, al.COURSE_DIFFERENCE) == []


def test_early_course_change_wheel_over_confirmation_and_backup():
    """The indication >= 60 s before the wheel-over line, once; the wheel-over alarm waits
    for a confirmation; 30 s unconfirmed raise the back-up navigator alarm."""
    ta, am = make(early_warning_s=70.0)
    wop = 200.0  # the ship reaches the wheel-over line at t = 200 s

    def f(t):
        ev = ("wheel_over",) if abs(t - wop) < 0.05 else ()
        leg = 0 if t < wop else 1
        return cmd(leg=leg, t_wop=(wop - t) if t < wop else 500.0 - t, events=ev), 0.0, 5.0

    run(ta, am, 0, wop + 0.05, f)
    early = raised(am, al.EARLY_COURSE_CHANGE)
    assert early == [pytest.approx(130.0)] and wop - early[0] >= 60.0
    assert raised(am, al.WHEEL_OVER) == [pytest.approx(wop)]
    assert al.EARLY_COURSE_CHANGE not in am.alerts  # an indication: gone at the line
    run(ta, am, wop + 0.05, wop + 29.0, f)
    assert al.BACKUP not in am.alerts
    run(ta, am, wop + 29.0, wop + 31.0, f)
    assert raised(am, al.BACKUP) == [pytest.approx(wop + 30.0)]
    assert am.alerts[al.BACKUP].text == "BACKUP: 015"
    assert ta.confirm(wop + 31.0) and not ta.confirm(wop + 31.5)
    am.update(wop + 31.0)
    assert al.WHEEL_OVER not in am.alerts and al.BACKUP not in am.alerts
    # confirmed in time: no back-up alarm
    ta, am = make()
    run(ta, am, 0, wop + 10, f)
    assert ta.confirm(wop + 10)
    run(ta, am, wop + 10, wop + 60, f)
    assert raised(am, al.BACKUP) == [] and al.WHEEL_OVER not in am.alerts


def test_end_of_track_warning():
    ta, am = make(end_warning_s=60.0)
    for t in range(0, 100):
        ta.update(float(t), cmd(finished=t >= 95), 0.0, 5.0, time_to_end_s=95.0 - t)
    assert raised(am, al.END_OF_TRACK) == [pytest.approx(35.0)]
    ta.stop(100.0)
    assert not am.alerts[al.END_OF_TRACK].active


def test_end_of_track_is_latched_against_a_jittering_time_to_the_end():
    """Near the warning time a noisy position moves the time to the end back and forth across
    it: END OF TRACK is raised once and stays until track control ends, then can come again."""
    ta, am = make(end_warning_s=60.0)
    for k in range(0, 200):
        t = 0.1 * k
        jitter = 0.5 if k % 2 else -0.5           # +-0.5 s about the warning time
        ta.update(t, cmd(), 0.0, 5.0, time_to_end_s=60.0 + jitter + max(0.0, 10.0 - t))
        am.update(t)
    # first below the warning time at k = 96 (9.6 s: 60 - 0.5 + 0.4), above it every other step
    assert raised(am, al.END_OF_TRACK) == [pytest.approx(9.6)]
    assert am.alerts[al.END_OF_TRACK].active
    ta.stop(20.0)
    assert not am.alerts[al.END_OF_TRACK].active and not ta.end_active
    ta.update(21.0, cmd(), 0.0, 5.0, time_to_end_s=30.0)
    assert raised(am, al.END_OF_TRACK) == [pytest.approx(9.6), 21.0]


def test_position_failure_jump_and_monitor():
    ta, am = make(position_timeout=3.0, monitor_limit_m=30.0, monitor_delay=10.0)
    speed = 5.0
    fails = []
    for k in range(0, 120):  # 1 Hz fixes, the ship going north at 5 m/s
        t = float(k)
        ne = (speed * t, 0.0)
        p = None if 20 <= t < 30 else (ne, t)  # the receiver silent for 10 s
        if t == 50:
            p = ((ne[0] + 500.0, 0.0), t)  # one wild fix: dropped
        m = (ne[0], 0.0 + (40.0 if t >= 70 else 0.0))  # the monitor 40 m off from 70 s
        fails.append(ta.positions(t + 0.05, p, (m, t)))
        am.update(t)
    assert raised(am, al.POSITION_FAIL) == [pytest.approx(22.05)]  # last good fix at 19 s
    assert fails.index(True) == 22 and fails[31] and not fails[32]  # fixes 30, 31, 32 end it
    assert ta.pos.counts["jump"] == 1 and not fails[50]
    assert raised(am, al.POSITION_MONITOR) == [pytest.approx(80.05)]
    assert ta.monitor.diff == pytest.approx(40.0)


def test_settings_checked():
    with pytest.raises(Exception, match="early_warning_s"):
        TrackAlarmSettings(early_warning_s=30.0)
    with pytest.raises(Exception, match="course_diff_limit"):
        TrackAlarmSettings(course_diff_limit=1 * DEG)


def _jump_run(ta, am, jump_at=50.0, back_at=None, ground=True, t_end=200.0):
    """1 Hz fixes of a ship going north at 5 m/s; from ``jump_at`` BOTH receivers 1 km east
    (until ``back_at``); the motion over ground known (as RMC/VTG give it) or not."""
    fails = []
    for k in range(int(t_end)):
        t = float(k)
        ne = (5.0 * t, 0.0)
        jumped = t >= jump_at and (back_at is None or t < back_at)
        fix = (ne[0], ne[1] + (1000.0 if jumped else 0.0))
        fails.append(ta.positions(t + 0.05, (fix, t), (fix, t),
                                  ground=(5.0, 0.0) if ground else None))
        am.update(t + 0.05)
    return fails


def test_a_jump_of_both_receivers_fails_and_is_not_taken_until_confirmed():
    """Both receivers 1 km off together: they agree (no POSITION MONITOR), the fixes are
    implausible against the dead-reckoned track: POSITION SENSOR FAIL after the timeout, and
    the jumped position is not taken while it stays off the dead-reckoned track (150 s)."""
    ta, am = make(position_timeout=3.0)
    fails = _jump_run(ta, am)
    assert raised(am, al.POSITION_FAIL) == [pytest.approx(52.05)]   # last good fix at 49 s
    assert all(fails[52:]) and not any(fails[:52])
    assert ta.pos.ne == (245.0, 0.0) and ta.pos.cause == "jump"     # the last good fix kept
    assert raised(am, al.POSITION_MONITOR) == []
    assert ta.pos.counts["jump"] == 150
    # the operator accepts the new position (acknowledging 017): the jumped fixes are good
    assert ta.pos.relock(200.0)
    assert not ta.positions(200.05, ((1000.0, 1000.0), 200.0), (None, None), ground=(5.0, 0.0))
    assert ta.pos.ne == (1000.0, 1000.0)


def test_fixes_back_on_the_dead_reckoned_track_end_the_failure():
    ta, am = make(position_timeout=3.0)
    fails = _jump_run(ta, am, back_at=80.0, t_end=100.0)
    assert fails[79] and fails[81] and not fails[82]      # fixes 80, 81, 82 agree again
    assert ta.pos.ne == (5.0 * 99, 0.0)
    assert not ta.pos.relock(100.0)                       # nothing to accept


def test_without_the_motion_over_ground_a_jump_is_taken_only_once_plausible_at_30_kn():
    """Without speed and course over ground the ship may be anywhere within 30 kn of the
    last good fix: the 1 km jump (955 m from where it was 50 s before... ) becomes plausible
    once 50 m + 15.43 m/s x elapsed reaches it."""
    ta, am = make(position_timeout=3.0)
    fails = _jump_run(ta, am, ground=False)
    k = fails.index(False, 53)
    t_ok = 49.0 + (math.hypot(1000.0, 5.0 * (k - 49)) - 50.0) / (30 * KNOT)
    assert k - 3 < t_ok <= k  # the first plausible fix, then two more to agree


def test_the_first_fix_is_a_candidate_until_two_more_agree():
    ta, am = make()
    ta.positions(0.05, ((5000.0, 0.0), 0.0), (None, None))        # one wild first fix
    for k in range(1, 5):
        ta.positions(k + 0.05, ((5.0 * k, 0.0), float(k)), (None, None))
        if k < 3:
            assert ta.pos.ne is None
    assert ta.pos.ne == (20.0, 0.0) and ta.pos.counts["unconfirmed"] == 1


def test_recovery_needs_fixes_that_agree_with_each_other_too():
    """After an outage, fixes each within the dead-reckoning tolerance of the expected
    position but 90 m apart from one another (more than 50 m + 30 kn x 1 s) do not end the
    failure; three that agree do."""
    ta, am = make(position_timeout=3.0)
    fails = []
    for k in range(60):
        t = float(k)
        ne = (5.0 * t, 0.0)
        if 10 <= t < 20:
            fix = None                                         # the receiver silent
        elif 20 <= t < 40:
            fix = ((ne[0], 45.0 if k % 2 else -45.0), t)      # scattered about the track
        else:
            fix = (ne, t)
        fails.append(ta.positions(t + 0.05, fix, (None, None), ground=(5.0, 0.0)))
    assert fails[13] and all(fails[13:41])
    assert not fails[42]                                       # fixes 40, 41, 42 agree
