"""Pins for track.alarms.PositionSensor that mutation testing (make mutate on track/alarms.py)
found unpinned: the dead-reckoned expected position (north = sog cos cog, east = sog sin cog)
and the fix counters (each fix counted, not set to one)."""
import math

import pytest

from coursekeeper.track.alarms import PositionSensor, TrackAlarmSettings


def _locked(ne=(0.0, 0.0), t=0.0):
    s = TrackAlarmSettings()
    ps = PositionSensor(s)
    for k in range(s.recover_fixes):
        ps.sample(t + k, ne)
    assert ps.ne == ne
    return ps, t + s.recover_fixes - 1


@pytest.mark.parametrize("cog_deg", [30.0, 90.0, 200.0])
def test_the_expected_position_is_dead_reckoned_on_course_over_ground(cog_deg):
    ps, t0 = _locked((100.0, -50.0))
    sog, cog = 5.0, math.radians(cog_deg)
    ps.ground = (sog, cog)
    n, e = ps.expected(t0 + 10.0)
    assert n == pytest.approx(100.0 + 50.0 * math.cos(cog), abs=1e-9)
    assert e == pytest.approx(-50.0 + 50.0 * math.sin(cog), abs=1e-9)


def test_every_invalid_and_unconfirmed_fix_is_counted():
    ps = PositionSensor(TrackAlarmSettings())
    for k in range(3):
        assert ps.sample(float(k), None) == "invalid"
    assert ps.counts["invalid"] == 3
    far = 1e6      # each candidate far from the one before: none agrees
    for k in range(3):
        ps.sample(10.0 + k, (far * (k + 1), 0.0))
    assert ps.counts["unconfirmed"] == 2 and ps.ne is None
