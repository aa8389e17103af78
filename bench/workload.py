"""The benchmark workload of the foundation issue, and a plain-Python loop written for exactly it.

FUJI (Lee's Nomoto-2 realisation), state feedback ``W = (0.5, 0.586, 12.35)`` on
(heading error, r, x3), rudder 35 deg / 2.5 deg/s (T_delta = 1 s), gyro noise 0.5 deg and
rate noise 0.05 deg/s, RK4 at 0.1 s, set course a +-40 deg square wave of period 1200 s.
The plain loop draws the same noise (coursekeeper.rng) so the two must agree.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from coursekeeper.autopilots import StateFeedback  # noqa: E402
from coursekeeper.engine import Scenario  # noqa: E402
from coursekeeper.models import get_ship  # noqa: E402
from coursekeeper.rng import normals  # noqa: E402
from coursekeeper.sensors import heading_sensor, rate_sensor  # noqa: E402
from coursekeeper.units import DEG  # noqa: E402

W = (0.5, 0.586, 12.35)


def scenario(n_steps: int) -> Scenario:
    dt = 0.1
    T = n_steps * dt
    changes = tuple((600.0 * k, (40.0 if k % 2 == 0 else -40.0) * DEG)
                    for k in range(int(T // 600) + 1))
    return Scenario(duration=T, dt=dt, course_changes=changes,
                    heading_sensor=heading_sensor(0.5), rate_sensor=rate_sensor(0.05))


def ship_and_pilot():
    return get_ship("fuji"), StateFeedback(W, dt=0.1)


def plain_loop(n_steps: int, seed: int):
    """Hand-written loop of the same workload: floats, inlined model, lists for the log."""
    ship = get_ship("fuji")
    K, T1, T2, T3 = ship.nomoto2()
    a22, a32 = -(T1 + T2) / (T1 * T2), -1.0 / (T1 * T2)
    b2, b3 = K * T3 / (T1 * T2), K / (T1 * T2)
    U0, T0, K2 = ship.U0, ship.speed_loss.T0, ship.speed_loss.K2
    dmax, rmax, Td = 35 * DEG, 2.5 * DEG, 1.0
    w0, w1, w2 = W
    h = 0.1
    nh = normals(seed, "heading", n_steps + 1).tolist()
    nr = normals(seed, "rate", n_steps + 1).tolist()
    sh, sr = 0.5 * DEG, 0.05 * DEG
    two_pi, pi = 2 * math.pi, math.pi

    def f(psi, r, x3, u, x, y, d, dc):
        dcs = dmax if dc > dmax else (-dmax if dc < -dmax else dc)
        dd = (dcs - d) / Td
        dd = rmax if dd > rmax else (-rmax if dd < -rmax else dd)
        return (r, a22 * r + x3 + b2 * d, a32 * r + b3 * d, (U0 * (1 - K2 * d * d) - u) / T0,
                u * math.cos(psi), u * math.sin(psi), dd)

    psi = r = x3 = x = y = d = 0.0
    u = U0
    log = ([], [], [], [], [], [], [], [])
    for k in range(n_steps + 1):
        t = k * h
        psi_set = (40.0 if int(t // 600.0 + 1e-9) % 2 == 0 else -40.0) * DEG
        psi_m = (psi + sh * nh[k]) % two_pi
        r_m = r + sr * nr[k]
        e = (psi_m - psi_set + pi) % two_pi - pi
        dc = -(w0 * e + w1 * r_m + w2 * x3)
        for lg, v in zip(log, (psi, psi_set, r, d, dc, u, x, y)):
            lg.append(v)
        if k == n_steps:
            break
        k1 = f(psi, r, x3, u, x, y, d, dc)
        s = [a + 0.5 * h * b for a, b in zip((psi, r, x3, u, x, y, d), k1)]
        k2 = f(*s, dc)
        s = [a + 0.5 * h * b for a, b in zip((psi, r, x3, u, x, y, d), k2)]
        k3 = f(*s, dc)
        s = [a + h * b for a, b in zip((psi, r, x3, u, x, y, d), k3)]
        k4 = f(*s, dc)
        psi, r, x3, u, x, y, d = [a + h / 6 * (b + 2 * (c + dd) + e_) for a, b, c, dd, e_
                                  in zip((psi, r, x3, u, x, y, d), k1, k2, k3, k4)]
    return dict(zip(("psi", "psi_set", "r", "delta", "delta_c", "u", "x", "y"), log))


def pvs_pattern_loop(n_steps: int, seed: int):
    """The same workload written in the pattern of Fossen's Python Vehicle Simulator main loop
    (``mainLoop.simulate``, ``vehicles/frigate.py``): 6-vectors ``eta``, ``nu`` as small numpy
    arrays per step, forward Euler, ``np.vstack`` of the log every step.  Our own code of that
    pattern, not PVS itself (PVS has no FUJI model and is not a dependency); it shows the cost
    of the pattern, per step, on this machine.
    """
    import numpy as np

    ship = get_ship("fuji")
    K, T1, T2, T3 = ship.nomoto2()
    a22, a32 = -(T1 + T2) / (T1 * T2), -1.0 / (T1 * T2)
    b2, b3 = K * T3 / (T1 * T2), K / (T1 * T2)
    dmax, rmax = 35 * DEG, 2.5 * DEG
    h = 0.1
    nh = normals(seed, "heading", n_steps + 1)
    nr = normals(seed, "rate", n_steps + 1)
    eta = np.zeros(6)
    nu = np.array([ship.U0, 0, 0, 0, 0, 0], float)
    x3 = 0.0
    u_actual = np.array([0.0])
    sim = np.empty((0, 14))
    for k in range(n_steps + 1):
        t = k * h
        psi_set = (40.0 if int(t // 600.0 + 1e-9) % 2 == 0 else -40.0) * DEG
        e = (eta[5] + 0.5 * DEG * nh[k] - psi_set + math.pi) % (2 * math.pi) - math.pi
        u_control = np.array([-(W[0] * e + W[1] * (nu[5] + 0.05 * DEG * nr[k]) + W[2] * x3)], float)
        signals = np.append(np.append(np.append(eta, nu), u_control), u_actual)
        sim = np.vstack([sim, signals])
        delta = u_actual[0]
        if abs(delta) >= dmax:
            delta = np.sign(delta) * dmax
        ddot = min(max(u_control[0], -dmax), dmax) - delta
        if abs(ddot) >= rmax:
            ddot = np.sign(ddot) * rmax
        r = nu[5]
        nu_dot = np.array([0, 0, 0, 0, 0, a22 * r + x3 + b2 * delta], float)
        x3 = x3 + h * (a32 * r + b3 * delta)
        nu = nu + h * nu_dot
        u_actual = np.array([delta + h * ddot], float)
        c, s = math.cos(eta[5]), math.sin(eta[5])
        eta = eta + h * np.array([c * nu[0] - s * nu[1], s * nu[0] + c * nu[1], 0, 0, 0, nu[5]])
    return sim
