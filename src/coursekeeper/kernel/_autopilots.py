"""The compiled autopilots: the reset and one sample of every run's PID (with its reference
model), state feedback, full-state LQR, and the estimating laws (LQG with its Kalman filter,
the observer-based LQR), as :mod:`coursekeeper.autopilots` computes them, operation for
operation.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ._layout import (
    LQG,
    OBSERVER,
    PID,
    STATE_FEEDBACK,
)
from ._scalar import sat, wrap_pi


@njit(cache=True, error_model="numpy")
def autopilot_reset(ap, A, PSIM, RM, psi_set, AP, APW):
    N = A.shape[1]
    if ap == PID:   # rows: z, e, ref psi_d, ref r_d, ref a_d, psi_d, r_d, r_f
        for i in range(N):
            A[0, i] = 0.0
            A[1, i] = 0.0
            A[2, i] = PSIM[i]
            A[3, i] = RM[i]
            A[4, i] = 0.0
            A[5, i] = psi_set
            A[6, i] = 0.0
            A[7, i] = RM[i]
    else:           # state feedback: e; lqr: e, xi; estimators: e, xi, omega, psi_set, x
        for j in range(A.shape[0]):
            for i in range(N):
                A[j, i] = 0.0
        if ap == LQG or ap == OBSERVER:
            p = int(AP[0])
            o = p * p
            for i in range(N):
                A[3, i] = psi_set
                e0 = wrap_pi(PSIM[i] - psi_set)
                if ap == LQG:
                    A[4, i] = e0
                elif AP[7] != 0.0:   # observer, z0 = "measured": z = T[:, 0] e0
                    for j in range(p):
                        A[4 + j, i] = 0.0 + APW[o + 3 * p + j] * e0


@njit(cache=True, error_model="numpy")
def autopilot_step(ap, A, S, PSIM, RM, psi_set, DC, DCS, dmax_gear, AP, APW, APX):
    """One sample of the autopilot of every run: orders ``DC`` and ``DCS`` (within the gear's
    angle limit)."""
    N = S.shape[1]
    if ap == PID:
        # AP: Kp Kd Ki dmax has_ref omega z2 r_max a_max K T a_f dt integrate
        Kp, Kd, Ki, dmax, has_ref = AP[0], AP[1], AP[2], AP[3], AP[4]
        w, z2, rmx, amx, K, T, a_f, dt = AP[5], AP[6], AP[7], AP[8], AP[9], AP[10], AP[11], AP[12]
        integ = AP[13] != 0.0
        for i in range(N):
            if has_ref != 0.0:
                rp, rr, ra = A[2, i], A[3, i], A[4, i]
                jerk = w * w * w * wrap_pi(psi_set - rp) - z2 * w * w * rr - z2 * w * ra
                rp = rp + dt * rr
                rr = sat(rr + dt * ra, rmx)
                ra = sat(ra + dt * jerk, amx)
                A[2, i], A[3, i], A[4, i] = rp, rr, ra
                psi_d, r_d, a_d = rp, rr, ra
            else:
                psi_d, r_d, a_d = psi_set, 0.0, 0.0
            e = wrap_pi(PSIM[i] - psi_d)
            ff = 0.0 if has_ref == 0.0 else (T * a_d + r_d) / K
            r = RM[i]
            if a_f != 1.0:
                r = A[7, i] + a_f * (r - A[7, i])
                A[7, i] = r
            z = A[0, i]
            u = ff - (Kp * e + Kd * (r - r_d) + Ki * z)
            us = sat(u, dmax)
            if integ:
                free = 1.0 if (us == u) or ((u > 0) == (e > 0)) else 0.0
                A[0, i] = z + dt * e * free
            A[1, i], A[5, i], A[6, i] = e, psi_d, r_d
            DC[i] = us
            DCS[i] = sat(us, dmax_gear)
    elif ap == STATE_FEEDBACK:   # at most two true states (the driver checks)
        nw = APW.shape[0]
        w0, w1 = APW[0], APW[1]
        w2 = APW[2] if nw > 2 else 0.0
        w3 = APW[3] if nw > 3 else 0.0
        j2, j3 = APX[0], APX[1]
        for i in range(N):
            e = wrap_pi(PSIM[i] - psi_set)
            u = w0 * e + w1 * RM[i]
            if nw > 2:
                u = u + w2 * S[j2, i]
            if nw > 3:
                u = u + w3 * S[j3, i]
            A[0, i] = e
            DC[i] = -u
            DCS[i] = sat(-u, dmax_gear)
    elif ap == LQG or ap == OBSERVER:
        estimator_step(ap, A, PSIM, psi_set, DC, DCS, dmax_gear, AP, APW)
    else:  # LQR full state; AP: has_WI W_I lim dt
        nw = APW.shape[0]
        has_wi, W_I, lim, dt = AP[0], AP[1], AP[2], AP[3]
        w0, w1 = APW[0], APW[1]
        w2 = APW[2] if nw > 2 else 0.0
        w3 = APW[3] if nw > 3 else 0.0
        j2, j3 = APX[0], APX[1]
        for i in range(N):
            e = wrap_pi(PSIM[i] - psi_set)
            u = -(w0 * e + w1 * RM[i])
            if nw > 2:
                u = u - w2 * S[j2, i]
            if nw > 3:
                u = u - w3 * S[j3, i]
            if has_wi != 0.0:
                xi = A[1, i]
                u = u - W_I * xi
                xi = xi + dt * e
                A[1, i] = -lim if xi < -lim else (lim if xi > lim else xi)
            A[0, i] = e
            DC[i] = u
            DCS[i] = sat(u, dmax_gear)


@njit(cache=True, error_model="numpy")
def estimator_step(ap, A, PSIM, psi_set, DC, DCS, dmax_gear, AP, APW):
    """LQG (steady-state Kalman filter, with or without the wave filter's states) and the
    observer-based LQR (functional or Luenberger observer), as autopilots.lqr: the estimate
    moves with a set-course jump, then the innovation / observer update, ``-W x_hat`` with the
    integral, and the time update with the order within the rudder limit.

    A rows: e, xi, omega, the last set course, then the estimator state; AP: p, has_WI, W_I,
    lim, dt, delta_max, V, z0_measured.  APW (LQG): Phi, L, c, Wx, Gam; (observer): Phi, gE,
    gF, P0, T[:, 0]."""
    N = A.shape[1]
    p = int(AP[0])
    has_wi, W_I, lim, dt, dmax, V = AP[1], AP[2], AP[3], AP[4], AP[5], AP[6]
    o = p * p
    X = np.empty(p)
    jumped = psi_set != A[3, 0]
    jump = wrap_pi(psi_set - A[3, 0])
    for i in range(N):
        A[3, i] = psi_set
        if ap == LQG:
            if jumped:
                A[4, i] = A[4, i] - jump
            y = wrap_pi(PSIM[i] - psi_set)
            s = APW[o + p] * A[4, i]
            for j in range(1, p):
                s = s + APW[o + p + j] * A[4 + j, i]
            inn = y - s
            for j in range(p):
                X[j] = A[4 + j, i] + APW[o + j] * inn
            omega = APW[o + 2 * p] * X[0]
            for j in range(1, p):
                omega = omega + APW[o + 2 * p + j] * X[j]
        else:
            if jumped:
                for j in range(p):
                    A[4 + j, i] = A[4 + j, i] - APW[o + 3 * p + j] * (jump + 0.0 * A[4, i])
            y = wrap_pi(PSIM[i] - psi_set)
            for j in range(p):
                X[j] = A[4 + j, i]
            omega = APW[o + 2 * p] * X[0]
            for j in range(1, p):
                omega = omega + APW[o + 2 * p + j] * X[j]
            omega = omega + V * y
        u = -omega
        if has_wi != 0.0:
            xi = A[1, i]
            u = u - W_I * xi
            xi = xi + dt * y
            A[1, i] = -lim if xi < -lim else (lim if xi > lim else xi)
        d = -dmax if u < -dmax else (dmax if u > dmax else u)
        for j in range(p):
            m = APW[j * p] * X[0]
            for q in range(1, p):
                m = m + APW[j * p + q] * X[q]
            if ap == LQG:
                A[4 + j, i] = m + APW[o + 3 * p + j] * d
            else:
                A[4 + j, i] = (m + APW[o + j] * y) + APW[o + p + j] * d
        A[0, i] = y
        A[2, i] = omega
        DC[i] = u
        DCS[i] = sat(u, dmax_gear)
