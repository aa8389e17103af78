"""Pins of coursekeeper.track that `make mutate` found unpinned (docs/testing.md lists the
survivors shown equivalent instead).

The operator's relock of a jumped position (PositionSensor.relock) takes the latest fix only
while fixes still come, by the same rule as the failure itself (a fix exactly
``position_timeout`` old still counts), only after a *jump* failure, and takes that fix as it
is; the track alarms' events carry the tick's time when a warning is raised and when track
control ends."""
from __future__ import annotations

import math

import pytest

from coursekeeper import alerts as al
from coursekeeper.errors import ConfigError
from coursekeeper.track.alarms import PositionSensor, TrackAlarms, TrackAlarmSettings
from coursekeeper.track.guidance import TrackCommand
from coursekeeper.units import DEG, KNOT

S = TrackAlarmSettings()          # position_timeout 3 s, recover_fixes 3


def _locked() -> PositionSensor:
    """A sensor locked on (0, 0) by the fixes of 0, 1 and 2 s; the motion over ground unknown."""
    ps = PositionSensor(S)
    for k in range(S.recover_fixes):
        ps.sample(float(k), (0.0, 0.0))
    assert ps.ne == (0.0, 0.0) and ps.t_good == 2.0
    return ps


def _jumped(t_last: float = 10.0) -> PositionSensor:
    """Every fix from 3 s to ``t_last`` 5.8 km off (beyond 50 m + 30 kn x 8 s): a jump failure."""
    ps = _locked()
    k = 3.0
    while k <= t_last:
        assert ps.sample(k, (5000.0, 3000.0)) == "jump"
        ps.update(k)
        k += 1.0
    assert ps.failed and ps.cause == "jump"
    return ps


def test_relock_takes_the_latest_fix_as_it_is():
    ps = _jumped()
    assert ps.relock(10.5)
    assert ps.ne == (5000.0, 3000.0) and ps.t_good == 10.0 and not ps.failed
    assert ps.sample(11.0, (5001.0, 3000.0)) == "ok"       # the new position is the good one


def test_relock_needs_fixes_that_still_come_by_the_failures_own_rule():
    """The latest fix at 10 s: at 13 s it is exactly ``position_timeout`` old, which is not a
    failure (update: older *than* the timeout), so the relock takes it; at 13.5 s it is stale
    and the relock refuses, the failure and the last good position stay."""
    edge = _jumped()
    assert not _locked().update(2.0 + S.position_timeout)     # the same boundary
    assert edge.relock(10.0 + S.position_timeout)
    stale = _jumped()
    assert not stale.relock(10.0 + S.position_timeout + 0.5)
    assert stale.failed and stale.ne == (0.0, 0.0)


def test_relock_is_refused_after_a_timeout_failure_even_with_a_fresh_fix():
    """A receiver silent past the timeout fails with cause ``timeout``; its next fix, plausible,
    starts the recovery; accepting "the present fixes" is for jumps only."""
    ps = _locked()
    for k in range(3, 7):
        assert ps.sample(float(k), None) == "invalid"
        ps.update(float(k))
    assert ps.failed and ps.cause == "timeout"
    assert ps.sample(7.0, (10.0, 0.0)) == "ok" and ps.failed  # one good fix of three
    assert not ps.relock(7.0)
    assert ps.failed and ps.ne == (0.0, 0.0)


def _events(am: al.AlertManager, number: str) -> list[tuple[float, str]]:
    return [(t, e) for t, n, e in am.history if n == number]


def test_the_late_switch_warning_and_its_clearing_carry_the_ticks_time():
    am = al.AlertManager()
    ta = TrackAlarms(S, am)
    ta.late_switch(12.5, 80.0)
    ta.late_switch(20.0, None)
    assert _events(am, al.LATE_SWITCH) == [(12.5, "raised"), (20.0, "cleared")]
    assert [t for t, _ in ta.raised] == [12.5]


def test_stopping_track_control_clears_its_alarms_at_the_stop():
    am = al.AlertManager()
    ta = TrackAlarms(S, am)
    far = TrackCommand(0.0, 0.0, 2 * S.xte_limit_m, 0, 0.0, 1e4, 1e3, False, False, ())
    t = 0.0
    while t <= S.xte_delay + 1.0:
        ta.update(t, far, 0.0, 5.0)
        t += 1.0
    assert _events(am, al.CROSS_TRACK) == [(S.xte_delay, "raised")]
    ta.stop(40.0)
    assert _events(am, al.CROSS_TRACK)[-1] == (40.0, "cleared")
    assert not am.alerts[al.CROSS_TRACK].active                 # kept until acknowledged


def test_a_fix_exactly_at_the_plausible_distance_is_plausible():
    """'Further than max_speed x dt + jump_margin_m is implausible' (TrackAlarmSettings): a fix
    exactly that far (60 m after 1 s at 10 m/s with a 50 m margin) is taken, a centimetre
    more is a jump."""
    s = TrackAlarmSettings(max_speed=10.0, jump_margin_m=50.0)
    for d, kind in ((60.0, "ok"), (60.01, "jump")):
        ps = PositionSensor(s)
        for k in range(s.recover_fixes):
            ps.sample(float(k), (0.0, 0.0))
        assert ps.sample(float(s.recover_fixes), (0.0, d)) == kind


def test_a_fast_receiver_gets_no_more_than_its_own_interval_of_motion():
    """At 10 Hz the tolerance is 50 m + 10 m/s x 0.1 s = 51 m: a fix 60 m off after 0.1 s is a
    jump (no second of motion is granted to a fix that comes sooner)."""
    s = TrackAlarmSettings(max_speed=10.0, jump_margin_m=50.0)
    for d, kind in ((51.0 - 0.01, "ok"), (60.0, "jump")):
        ps = PositionSensor(s)
        for k in range(s.recover_fixes):
            ps.sample(0.1 * k, (0.0, 0.0))
        assert ps.sample(0.1 * s.recover_fixes, (0.0, d)) == kind


def test_an_invalid_fix_restarts_the_count_of_fixes_that_end_a_failure():
    """After a timeout failure, ``recover_fixes`` (3) consecutive good fixes end it; a fix the
    receiver marks invalid in between starts the count again."""
    ps = _locked()
    for k in range(3, 7):
        ps.sample(float(k), None)
        ps.update(float(k))
    assert ps.failed
    fixes = [(7.0, (1.0, 0.0)), (8.0, (2.0, 0.0)), (9.0, None), (10.0, (3.0, 0.0)),
             (11.0, (4.0, 0.0))]
    for t, ne in fixes:
        ps.sample(t, ne)
        assert ps.failed, t                    # two good fixes since the invalid one
    ps.sample(12.0, (5.0, 0.0))
    assert not ps.failed and ps.ne == (5.0, 0.0)


# ---------------------------------------------------------------- TrackAlarms.update
def _cmd(xte: float = 0.0, leg: int = 0, course: float = 0.0, dist_wop: float = math.inf,
         t_wop: float = math.inf, events: tuple[str, ...] = (), dist_end: float = math.inf
         ) -> TrackCommand:
    return TrackCommand(course, 0.0, xte, leg, course, dist_wop, t_wop, False, False, events,
                        dist_end)


def _alarms(leg_limits: tuple[float | None, ...] = ()) -> tuple[TrackAlarms, al.AlertManager]:
    am = al.AlertManager()
    return TrackAlarms(S, am, leg_limits), am


def _hold(ta: TrackAlarms, t0: float, t1: float, cmd: TrackCommand | None, psi: float | None,
          speed: float | None) -> None:
    t = t0
    while t <= t1 + 1e-9:
        ta.update(t, cmd, psi, speed)
        t += 1.0


def _active(am: al.AlertManager, number: str) -> bool:
    a = am.alerts.get(number)
    return a is not None and a.active


def test_the_course_difference_is_heading_minus_track_course():
    """On a leg of course 90 deg, heading 90 deg is no difference; 90 + 35 deg is (30 deg
    limit) after its delay."""
    ta, am = _alarms()
    east = 90 * DEG
    _hold(ta, 0.0, 3 * S.course_diff_delay, _cmd(course=east), east, 5.0)
    assert not _active(am, al.COURSE_DIFFERENCE)
    _hold(ta, 100.0, 100.0 + S.course_diff_delay, _cmd(course=east), east + 35 * DEG, 5.0)
    assert _events(am, al.COURSE_DIFFERENCE) == [(100.0 + S.course_diff_delay, "raised")]


@pytest.mark.parametrize("what", ["xte", "course", "speed"])
def test_each_limit_itself_is_inside_and_each_clearing_threshold_clears(what):
    """'Beyond the limit' raises: a value exactly at the limit does not; the alarm clears at
    its threshold itself (90 % of the cross-track limit, the course limit less 2 deg, the
    speed limit plus 0.5 kn)."""
    ta, am = _alarms((20.0,))
    lim_c, v_min = S.course_diff_limit, S.min_speed
    at, beyond, clear, number = {
        "xte": ((_cmd(xte=20.0), 0.0, 5.0), (_cmd(xte=25.0), 0.0, 5.0),
                (_cmd(xte=0.9 * 20.0), 0.0, 5.0), al.CROSS_TRACK),
        "course": ((_cmd(), lim_c, 5.0), (_cmd(), lim_c + DEG, 5.0),
                   (_cmd(), lim_c - 2 * DEG, 5.0), al.COURSE_DIFFERENCE),
        "speed": ((_cmd(), 0.0, v_min), (_cmd(), 0.0, v_min - 0.1), (_cmd(), 0.0,
                  v_min + 0.5 * KNOT), al.LOW_SPEED)}[what]
    _hold(ta, 0.0, 30.0, *at)
    assert not _active(am, number)
    _hold(ta, 31.0, 61.0, *beyond)
    assert _active(am, number)
    _hold(ta, 62.0, 62.0, *clear)
    assert not _active(am, number)


@pytest.mark.parametrize("dist, early", [(600.0, True), (800.0, False)])
def test_the_early_indication_comes_at_the_time_to_wheel_over_at_the_speed_over_ground(
        dist, early):
    """At 10 m/s over ground the wheel-over line 600 m ahead is 60 s away (<= 70 s: the
    indication), 800 m is 80 s, whatever time the guidance computed through the water."""
    ta, am = _alarms()
    ta.update(1.0, _cmd(dist_wop=dist, t_wop=1e4), 0.0, 10.0)
    assert _active(am, al.EARLY_COURSE_CHANGE) is early


@pytest.mark.parametrize("dist, near", [(25.0, True), (50.0, False)])
def test_a_ship_nearly_stopped_is_timed_at_the_0_1_m_s_floor_only_below_it(dist, near):
    """At 0.5 m/s (above the 0.1 m/s floor) 25 m is 50 s: the early indication and END OF
    TRACK (60 s) come; 50 m is 100 s: neither."""
    ta, am = _alarms()
    ta.update(1.0, _cmd(dist_wop=dist, t_wop=math.inf, dist_end=dist), 0.0, 0.5)
    assert _active(am, al.EARLY_COURSE_CHANGE) is near
    assert _active(am, al.END_OF_TRACK) is near


def test_without_a_speed_the_guidance_times_stand_and_the_end_is_timed_at_the_floor():
    """No speed: the indication comes at the guidance's own time to the wheel-over; the time
    to the end is the distance at 0.1 m/s (10 m: 100 s, beyond the 60 s warning)."""
    ta, am = _alarms()
    ta.update(1.0, _cmd(dist_wop=1e4, t_wop=30.0, dist_end=10.0), 0.0, None)
    assert _active(am, al.EARLY_COURSE_CHANGE) and not _active(am, al.END_OF_TRACK)
    ta.update(2.0, _cmd(dist_wop=1e4, t_wop=30.0, dist_end=5.0), 0.0, None)
    assert _active(am, al.END_OF_TRACK)                                 # 50 s


def test_a_tick_without_guidance_or_heading_keeps_the_alarms():
    ta, am = _alarms()
    _hold(ta, 0.0, S.xte_delay + 1.0, _cmd(xte=2 * S.xte_limit_m), 0.0, 5.0)
    assert _active(am, al.CROSS_TRACK)
    ta.update(10.0, None, 0.0, 5.0)                 # no command this tick
    ta.update(11.0, _cmd(xte=2 * S.xte_limit_m), None, 5.0)   # no heading
    assert _active(am, al.CROSS_TRACK)


def test_the_wheel_over_ends_the_early_indication_at_that_tick():
    ta, am = _alarms()
    ta.update(1.0, _cmd(dist_wop=500.0), 0.0, 10.0)
    ta.update(2.0, _cmd(events=("wheel_over",)), 0.0, 10.0)
    assert _events(am, al.EARLY_COURSE_CHANGE) == [(1.0, "raised"), (2.0, "cleared")]


def test_a_legs_own_limit_holds_on_the_first_leg_too():
    ta, _ = _alarms((40.0, None))
    assert ta.limit(0) == 40.0 and ta.limit(1) == S.xte_limit_m and ta.limit(5) == S.xte_limit_m


def test_an_alarm_is_listed_as_raised_once_per_raising():
    ta, am = _alarms()
    far, near = _cmd(xte=2 * S.xte_limit_m), _cmd()
    _hold(ta, 0.0, 20.0, far, 0.0, 5.0)
    _hold(ta, 21.0, 25.0, near, 0.0, 5.0)
    _hold(ta, 26.0, 40.0, far, 0.0, 5.0)
    assert ta.raised == [(S.xte_delay, al.TEXTS[al.CROSS_TRACK]),
                         (26.0 + S.xte_delay, al.TEXTS[al.CROSS_TRACK])]


def test_confirming_the_wheel_over_acknowledges_it_alone_at_that_time():
    ta, am = _alarms()
    assert not ta.confirm(0.5) and ta.late_predicted is None   # nothing waiting, no warning yet
    _hold(ta, 0.0, S.xte_delay, _cmd(xte=2 * S.xte_limit_m), 0.0, 5.0)
    ta.update(10.0, _cmd(xte=2 * S.xte_limit_m, events=("wheel_over",)), 0.0, 5.0)
    assert ta.confirm(12.0)
    assert not am.alerts[al.CROSS_TRACK].acknowledged
    assert _events(am, al.WHEEL_OVER) == [(10.0, "raised"), (12.0, "acknowledged"),
                                          (12.0, "cleared")]


@pytest.mark.parametrize("stopped", [True, False])
def test_a_stop_drops_a_waiting_confirmation(stopped):
    ta, am = _alarms()
    ta.update(1.0, _cmd(events=("wheel_over",)), 0.0, 5.0)
    if stopped:
        ta.stop(2.0)
    assert ta.confirm(3.0) is not stopped


# ---------------------------------------------------------------- TrackAlarms.positions
def test_lost_track_data_and_a_lost_monitor_are_named_in_the_alarm_texts():
    ta, am = _alarms()
    for k in range(3):
        ta.positions(float(k), ((0.0, 0.0), float(k)), ((0.0, 0.0), float(k)))
    ta.positions(3.0, ((0.0, 0.0), 3.0), (None, None), track_data_lost=True)
    assert am.alerts[al.POSITION_FAIL].text == al.TEXTS[al.POSITION_FAIL] + ": NO TRACK DATA"
    for k in range(4, 8):
        ta.positions(float(k), ((0.0, 0.0), float(k)), (None, None))
    assert am.alerts[al.POSITION_MONITOR].text == (al.TEXTS[al.POSITION_MONITOR]
                                                   + ": SOURCE LOST")


def test_a_failed_position_is_its_own_cause_and_is_not_compared_with_the_monitor():
    """The primary source fails (silent past the timeout): POSITION SENSOR FAIL names no
    lost track data even when the plotter's data go too, and the monitor, still coming and
    far from the last good fix, raises no POSITION MONITOR (there is nothing to compare)."""
    ta, am = _alarms()
    for k in range(3):
        ta.positions(float(k), ((0.0, 0.0), float(k)), ((0.0, 0.0), float(k)))
    for k in range(3, 30):
        ta.positions(float(k), None, ((500.0, 0.0), float(k)), track_data_lost=True)
    assert am.alerts[al.POSITION_FAIL].text == al.TEXTS[al.POSITION_FAIL]
    assert not _active(am, al.POSITION_MONITOR) and ta.monitor.diff is None


def test_a_monitor_far_off_is_named_without_source_lost():
    ta, am = _alarms()
    for k in range(int(S.monitor_delay) + 5):
        ta.positions(float(k), ((0.0, 0.0), float(k)), ((100.0, 0.0), float(k)))
    assert am.alerts[al.POSITION_MONITOR].text == al.TEXTS[al.POSITION_MONITOR]


# ---------------------------------------------------------------- PositionSensor.sample
def test_the_first_fixes_are_counted_and_lock_at_the_third():
    ps = PositionSensor(S)
    kinds = [ps.sample(float(k), (0.0, 0.0)) for k in range(S.recover_fixes + 2)]
    assert kinds == ["ok"] * (S.recover_fixes + 2) and ps.counts["ok"] == S.recover_fixes + 2
    fresh = PositionSensor(S)
    for k in range(S.recover_fixes - 1):
        fresh.sample(float(k), (0.0, 0.0))
    assert fresh.ne is None


def test_a_jump_restarts_the_count_of_fixes_that_end_a_failure():
    ps = _locked()
    for k in range(3, 7):
        ps.sample(float(k), None)
        ps.update(float(k))
    for t, ne in [(7.0, (1.0, 0.0)), (8.0, (2.0, 0.0)), (9.0, (9000.0, 0.0)), (10.0, (3.0, 0.0)),
                  (11.0, (4.0, 0.0))]:
        ps.sample(t, ne)
        assert ps.failed, t
    ps.sample(12.0, (5.0, 0.0))
    assert not ps.failed


# ---------------------------------------------------------------- TrackAlarmSettings
RANGES = [("xte_limit_m", 5.0, 1e4), ("course_diff_limit", 5 * DEG, 90 * DEG),
          ("early_warning_s", 60.0, 600.0), ("min_speed", 0.0, 20 * KNOT),
          ("monitor_limit_m", 1.0, 1e4), ("end_warning_s", 0.0, 3600.0)]


@pytest.mark.parametrize("name, lo, hi", RANGES)
def test_each_limited_setting_takes_its_range_ends_and_refuses_beyond_naming_it(name, lo, hi):
    """The accepted range (docs/track.md; the error states it) includes both ends."""
    for v in (lo, hi):
        assert getattr(TrackAlarmSettings(**{name: v}), name) == v
    for v in (lo - 1e-6 * max(1.0, abs(lo)), hi * (1 + 1e-6)):
        with pytest.raises(ConfigError, match=rf"{name} = .*: accepted {lo:g}\.\.{hi:g} "
                                               r"\(SI units\)"):
            TrackAlarmSettings(**{name: v})


@pytest.mark.parametrize("name", ["xte_delay", "course_diff_delay", "low_speed_delay",
                                  "position_timeout", "max_speed", "monitor_delay",
                                  "dr_error_speed"])
def test_each_delay_and_speed_setting_must_be_positive_and_finite(name):
    assert getattr(TrackAlarmSettings(**{name: 1e-3}), name) == 1e-3
    for v in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ConfigError, match=rf"{name} = .*: must be > 0"):
            TrackAlarmSettings(**{name: v})


def test_recover_fixes_is_an_integer_of_at_least_one():
    assert TrackAlarmSettings(recover_fixes=1).recover_fixes == 1
    for v in (0, 2.5):
        with pytest.raises(ConfigError, match="recover_fixes = .*: integer >= 1"):
            TrackAlarmSettings(recover_fixes=v)


def test_a_jump_near_the_track_restarts_the_count_even_for_a_fix_that_agrees_with_it():
    """With the motion over ground known (north at 5 m/s) a fix 60 m off the dead-reckoned
    track 1 s after the last good one is a jump (beyond 50 m + 1 kn x 1 s); the next, 40 m
    off, is plausible and agrees with the jumped one (20 m apart) but the count of fixes that
    end the failure starts again at it: three more good fixes, not two."""
    ps = PositionSensor(S)
    ground = (5.0, 0.0)
    for k in range(S.recover_fixes):
        ps.sample(float(k), (5.0 * k, 0.0), ground)
    for k in range(3, 7):
        ps.sample(float(k), None, ground)
        ps.update(float(k))
    assert ps.failed and ps.t_good == 2.0
    # the dead-reckoned position at t is (5 t, 0): the fixes below are off it by the east value
    fixes = [(7.0, 0.0, "ok"), (8.0, 0.0, "ok"), (9.0, 60.0 + 0.51 * 7, "jump"),
             (10.0, 40.0, "ok"), (11.0, 40.0, "ok")]
    for t, east, kind in fixes:
        assert ps.sample(t, (5.0 * t, east), ground) == kind, t
        assert ps.failed, t
    ps.sample(12.0, (60.0, 40.0), ground)
    assert not ps.failed
