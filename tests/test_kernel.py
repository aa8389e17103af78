"""The compiled kernel equals the numpy path (the reference), run by run and in batches.

Signals of the 1-DOF ships (no trigonometric function on the way: heading direction carried as
states) are compared bit for bit; the Mariner's (libm's cos/sin against numpy's) and every
metric to 1e-12 relative, a signed integral (the track offset) relative to the largest value it
took.  Which path ran is the result's ``kernel`` field; runs without a compiled form fall back.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coursekeeper.autopilots import PID, StateFeedback
from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.engine import Scenario, simulate, simulate_batch
from coursekeeper.errors import ConfigError
from coursekeeper.metrics import compute_metrics
from coursekeeper.models import Env, get_ship
from coursekeeper.sensors import Sensor, heading_sensor, rate_sensor
from coursekeeper.steering import SteeringGear
from coursekeeper.units import DEG

SC = Scenario(duration=150.0, course_changes=((0.0, 0.0), (10.0, 30 * DEG), (90.0, 5 * DEG)),
              heading_sensor=heading_sensor(0.5), rate_sensor=rate_sensor(0.05))

CASES = {
    "fuji-pid": ("fuji", lambda s: make_autopilot("pid", s), SC),
    "fuji-sf": ("fuji", lambda s: StateFeedback([0.5, 0.586, 12.35]), SC),
    "fuji-lqr-integral": ("fuji", lambda s: make_autopilot("lqr", s, {"integral": True}), SC),
    "fuji1-pid-filter-noref": ("fuji1", lambda s: PID.for_ship(s, ref=False, Tf=2.0), SC),
    "frigate-pid": ("frigate", lambda s: make_autopilot("pid", s), SC),
    "mariner-pid": ("mariner", lambda s: make_autopilot("pid", s), SC),
    # sensors with bias, quantum and periods, a log every 3rd step, a gear with a dead band,
    # a constant equivalent-rudder disturbance and a current; autopilot at 0.2 s
    "fuji-pid-sensors-gear-env": ("fuji", lambda s: make_autopilot("pid", s, {"dt": 0.2}),
                                  dataclasses.replace(
        SC, heading_sensor=Sensor(0.4 * DEG, 0.3 * DEG, 0.1 * DEG, 0.4),
        rate_sensor=Sensor(0.05 * DEG, 0.01 * DEG, 0.0, 0.6), log_every=3,
        steering=SteeringGear(30 * DEG, 3 * DEG, 1.5, 0.2 * DEG),
        env=Env(delta_w=1.5 * DEG, cx=0.4, cy=-0.3))),
    "mariner-sf-current": ("mariner", lambda s: StateFeedback([1.2, 40.0]),
                           dataclasses.replace(SC, env=Env(delta_w=-1 * DEG, cx=0.3))),
    "fuji-lqg-integral": ("fuji", lambda s: make_autopilot("lqg", s, {"integral": True}), SC),
    "fuji-lqg-wave-filter": ("fuji", lambda s: make_autopilot("lqg", s, {"wave_filter": True}),
                             SC),
    "fuji-observer": ("fuji", lambda s: make_autopilot("lqr-observer", s), SC),
    "fuji-observer-full-integral-z0": ("fuji", lambda s: make_autopilot(
        "lqr-observer", s, {"order": 3, "integral": True, "z0": "zero"}), SC),
    "mariner-lqg": ("mariner", lambda s: make_autopilot("lqg", s, {"rho": 4.0}), SC),
    # a start off the set course with the rudder over, a 90 deg change without a reference
    # model: the PID saturates (anti-windup), the metrics' first sample is not zero
    "fuji-pid-saturating-start": ("fuji", lambda s: PID.for_ship(s, ref=False),
                                  dataclasses.replace(SC, psi0=0.2, delta0=0.05,
                                                      course_changes=((0.0, 0.0),
                                                                      (10.0, 90 * DEG)))),
    # a run shorter than a noise block (the kernel draws only what it needs)
    "fuji-pid-short": ("fuji", lambda s: make_autopilot("pid", s),
                       dataclasses.replace(SC, duration=12.0)),
}

#: metrics compared to another value than their own: a signed integral to its largest size
SCALE = {"track_offset_m": "track_offset_max_m"}


def _rel(a, b, scale=None):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    ref = np.abs(b) if scale is None else np.broadcast_to(np.abs(np.asarray(scale, float)), b.shape)
    ok = ~np.isnan(b)
    return float(np.max(np.abs(a[ok] - b[ok]) / np.maximum(ref[ok], 1e-300), initial=0.0))


def _metrics_close(m, ref, i=None):
    pick = (lambda v: v) if i is None else (lambda v: np.asarray(v)[i])
    for k, v in ref.items():
        if k in ("legs", "final", "kernel", "band_deg"):
            continue
        scale = pick(ref[SCALE[k]]) if k in SCALE else None
        assert _rel(pick(m[k]), v if i is None else pick(v), scale) <= 1e-12, k
    assert len(m["legs"]) == len(ref["legs"]) >= 2
    for a, b in zip(m["legs"], ref["legs"]):
        for f in b:
            assert _rel(pick(a[f]), pick(b[f])) <= 1e-12, f


@pytest.mark.parametrize("case", list(CASES))
def test_kernel_run_equals_the_numpy_run(case):
    name, make, sc = CASES[case]
    ship = get_ship(name)
    ref = simulate(ship, make(ship), sc, seed=5, kernel="numpy")
    got = simulate(ship, make(ship), sc, seed=5)
    assert got.meta["kernel"] == "numba" and ref.meta["kernel"].startswith("numpy")
    assert list(got.signals) == list(ref.signals) and got.units == ref.units
    np.testing.assert_array_equal(got.t, ref.t)
    for k in ref.signals:
        if name == "mariner":
            assert _rel(got[k], ref[k], np.max(np.abs(ref[k]))) <= 1e-12, k
        else:
            np.testing.assert_array_equal(got[k], ref[k], err_msg=k)
    # metrics while simulating equal those of the numpy path, and of the finished log
    m = simulate(ship, make(ship), sc, seed=5, metrics_only=True)
    m_ref = simulate(ship, make(ship), sc, seed=5, metrics_only=True, kernel="numpy")
    assert m["kernel"] == "numba"
    _metrics_close(m, m_ref)
    _metrics_close(m, compute_metrics(ref))
    for k, v in m_ref["final"].items():
        assert m["final"][k] == pytest.approx(v, rel=1e-12, abs=1e-12), k


@pytest.mark.parametrize("case", ["fuji-pid", "mariner-pid", "fuji-pid-sensors-gear-env"])
def test_kernel_batch_members_equal_their_single_runs_and_the_numpy_batch(case):
    name, make, sc = CASES[case]
    ship = get_ship(name)
    seeds = [2, 9, 31]
    mb = simulate_batch(ship, make(ship), sc, seeds=seeds, metrics_only=True, max_bytes=2e4)
    mb_ref = simulate_batch(ship, make(ship), sc, seeds=seeds, metrics_only=True,
                            kernel="numpy")
    lb = simulate_batch(ship, make(ship), sc, seeds=seeds)
    assert mb["kernel"] == lb.meta["kernel"] == "numba"
    _metrics_close(mb, mb_ref)
    for i, s in enumerate(seeds):
        one = simulate(ship, make(ship), sc, seed=s)
        for k in one.signals:   # the same code on one run: bit for bit
            np.testing.assert_array_equal(lb[k][i], one[k], err_msg=k)
        m1 = simulate(ship, make(ship), sc, seed=s, metrics_only=True)
        for k in ("J", "delta_T_s", "heading_rms_deg", "rudder_travel_deg", "track_offset_m",
                  "rudder_reversals", "settling_s", "overshoot_deg"):
            np.testing.assert_array_equal(np.asarray(mb[k])[i], m1[k], err_msg=k)


def test_runs_without_a_compiled_form_fall_back_and_say_why():
    ship = get_ship("fuji")
    sc = dataclasses.replace(SC, duration=20.0)
    kb = make_autopilot("kb", ship)
    seaway_sc = dataclasses.replace(sc, disturbance=_Calm())
    cases = [(ship, kb, sc, "autopilot"), (ship, make_autopilot("pid", ship), seaway_sc,
                                           "disturbance"),
             (ship, make_autopilot("pid", ship), dataclasses.replace(sc, log_states=True),
              "log_states"),
             (ship, make_autopilot("pid", ship, {"schedule": True}), sc, "speed-scheduled")]
    for s, ap, scn, why in cases:
        res = simulate(s, ap, scn, seed=1)
        assert res.meta["kernel"].startswith("numpy (") and why.split()[0] in res.meta["kernel"]
        with pytest.raises(ConfigError, match="no compiled form"):
            simulate(s, ap, scn, seed=1, kernel="numba")
    m = simulate(ship, kb, sc, metrics_only=True)
    assert m["kernel"] == "numpy (autopilot KBHybrid has no compiled form)"
    with pytest.raises(ConfigError, match="kernel = 'fast'"):
        simulate(ship, kb, sc, kernel="fast")


def test_the_environment_switch_turns_the_kernel_off(monkeypatch):
    ship = get_ship("fuji")
    sc = dataclasses.replace(SC, duration=20.0)
    monkeypatch.setenv("COURSEKEEPER_KERNEL", "0")
    res = simulate(ship, make_autopilot("pid", ship), sc)
    assert res.meta["kernel"] == "numpy (switched off (COURSEKEEPER_KERNEL=0))"


def test_metrics_take_the_last_samples_when_the_log_interval_does_not_divide_the_run():
    ship = get_ship("fuji")
    sc = dataclasses.replace(SC, duration=100.0, log_every=7)   # 1000 steps, last logged 994
    full = simulate(ship, make_autopilot("pid", ship), sc, seed=3, kernel="numpy")
    assert full.t[-1] == pytest.approx(99.4)
    ref = compute_metrics(full)
    for kernel in ("numpy", "numba"):
        m = simulate(ship, make_autopilot("pid", ship), sc, seed=3, metrics_only=True,
                     kernel=kernel)
        _metrics_close(m, ref)
        assert m["final"]["t"] == full.t[-1]


def test_progress_is_reported_by_the_kernel(monkeypatch):
    from coursekeeper import engine
    monkeypatch.setattr(engine, "PROGRESS_STEPS", 100)
    seen: list = []
    ship = get_ship("fuji")
    m = engine.simulate(ship, make_autopilot("pid", ship), dataclasses.replace(SC, duration=100.0),
                        metrics_only=True, progress=seen.append)
    assert m["kernel"] == "numba"
    assert len(seen) == 11 and seen == sorted(seen) and seen[-1] == 1.0


class _Calm:
    """A disturbance that is calm water (the kernel takes no time-varying environment)."""

    uses_state = False

    def reset(self, seeds, dt, n_steps):
        pass

    def env(self, k, t, x=None):
        return Env()
