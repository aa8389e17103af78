"""Pins of coursekeeper.track that `make mutate` found unpinned (docs/testing.md lists the
survivors shown equivalent instead).

The operator's relock of a jumped position (PositionSensor.relock) takes the latest fix only
while fixes still come, by the same rule as the failure itself (a fix exactly
``position_timeout`` old still counts), only after a *jump* failure, and takes that fix as it
is; the track alarms' events carry the tick's time when a warning is raised and when track
control ends."""
from __future__ import annotations

from coursekeeper import alerts as al
from coursekeeper.track.alarms import PositionSensor, TrackAlarms, TrackAlarmSettings
from coursekeeper.track.guidance import TrackCommand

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
