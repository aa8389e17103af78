"""Figures of speed scheduling (docs/scheduling.md): the frigate from 12 to 6 m/s.

Run: ``python bench/scheduling.py``.  For each model-based law (PID, LQR, LQR through the
full-order observer, LQG; the LQR family with Lee's integral action, rho = 1), fixed gains
designed at 12 m/s against gains scheduled on the measured speed: the 20 deg course change at
12 m/s (the design), at 6 m/s, and on the frigate slowing from 12 to 6 m/s (its K, T, n3
follow its speed; the change at 400 s, ~6.1 m/s).  Then the closed-loop damping ratio of the
LQR at 6 m/s, and the cost of a step of one run: fixed and scheduled law in the same run.
"""
from __future__ import annotations

import time

import numpy as np

from coursekeeper.autopilots.base import Measurement
from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.engine import Scenario, simulate
from coursekeeper.metrics import compute_metrics
from coursekeeper.models import BUILTIN
from coursekeeper.units import DEG

frigate = BUILTIN["frigate"]
STEP = Scenario(duration=400.0, course_changes=((0.0, 0.0), (10.0, 20 * DEG)))
SLOWING = Scenario(duration=800.0, u0=12.0, course_changes=((0.0, 0.0), (400.0, 20 * DEG)))
LAWS = (("pid", {}), ("lqr", {"rho": 1.0, "integral": True}),
        ("lqr-observer", {"rho": 1.0, "integral": True, "order": 2}),
        ("lqg", {"rho": 1.0, "integral": True}))


def metrics(ship, ap, sc):
    m = compute_metrics(simulate(ship, ap, sc))
    return m["overshoot_deg"], m["settling_s"], m["rudder_travel_deg"]


def damping(A, B, g):
    p = np.linalg.eigvals(A - np.outer(B, g))
    p = p[np.argmax(np.abs(p.imag))]
    return -p.real / abs(p)


def main():
    design = frigate(12.0)
    slow = frigate(6.0, follow_speed=True)
    print("law           gains      U (m/s)   overshoot_deg  settling_s  rudder_travel_deg")
    for name, o in LAWS:
        for sched in (False, True):
            ap = make_autopilot(name, design, dict(o, schedule=True) if sched else o)
            label = "scheduled" if sched else "fixed"
            for what, ship, sc in (("12", frigate(12.0), STEP), ("6", frigate(6.0), STEP),
                                   ("12 -> 6", slow, SLOWING)):
                ov, ts, tr = metrics(ship, ap, sc)
                print(f"{name:13s} {label:10s} {what:9s} {ov:13.2f} {ts:11.1f} {tr:18.1f}")
    lqr = make_autopilot("lqr", design, dict(LAWS[1][1], schedule=True))
    fixed = make_autopilot("lqr", design, LAWS[1][1])
    for U in (12.0, 9.0, 6.0):
        K, T = design.at_speed(U).nomoto1()
        A = np.array([[0.0, 1.0, 0.0], [0.0, -1.0 / T, 0.0], [1.0, 0.0, 0.0]])
        B = np.array([0.0, K / T, 0.0])
        zs = damping(A, B, np.append(lqr.schedule.at("W", U), lqr.schedule.at("W_I", U)))
        zf = damping(A, B, np.append(fixed.W, fixed.W_I))
        print(f"LQR damping ratio at {U:4.1f} m/s: scheduled {zs:.3f}, fixed (12 m/s) {zf:.3f}")
    n = 20_000
    for name, o in LAWS:
        costs = []
        for sched in (False, True):
            ap = make_autopilot(name, design, dict(o, schedule=True) if sched else o)
            m = Measurement(0.0, 0.0, 0.0, 12.0, [0.0, 0.0, 12.0])
            ap.reset(meas0=m, psi_set0=0.0)
            t0 = time.perf_counter()
            for k in range(n):
                ap.step(0.1 * k, Measurement(0.01, 0.0, 0.0, 12.0 - 6e-4 * (k % 10000),
                                             m.state), 0.1)
            costs.append((time.perf_counter() - t0) / n * 1e6)
        print(f"{name:13s} one step: fixed {costs[0]:6.1f} us, scheduled {costs[1]:6.1f} us")


if __name__ == "__main__":
    main()
