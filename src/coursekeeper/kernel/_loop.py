"""The compiled loop (numba): plant, steering gear, sensors, autopilot and metrics of many runs.

Steps outer, runs inner (the state is an array ``(n_states, n_runs)`` whose rows are
contiguous over runs, so LLVM vectorises the inner loops); the heading wrap is the library's
``a - 2 pi floor((a + pi) / 2 pi)`` (:func:`coursekeeper.units.wrap_pi`); every formula
performs the same IEEE operations in the same order as the numpy path of the engine
(``fastmath`` off), so that a run equals its numpy run bit for bit where libm's ``sin``/``cos``
agree with numpy's.  The sensor noise is computed where it is read: the counter-based
normals of :mod:`coursekeeper.rng` (draw ``j`` of a run is a function of its key and ``j``),
the numpy path's numbers bit for bit.

Integer codes of ships and autopilots, and the layout of the state arrays, are those of the
driver (constants below).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..rng._compiled import FEW, draws, fast, slow

TWO_PI = 2.0 * math.pi
INV_2PI = 1.0 / TWO_PI
PI = math.pi
EPS_SCHEDULE = 1e-9
EPS_LEG = 1e-9

# ships
NOMOTO1, NOMOTO2, NORRBIN, MARINER = 1, 2, 3, 4
# autopilots
PID, STATE_FEEDBACK, LQR, LQG, OBSERVER = 1, 2, 3, 4, 5

# integer state I
I_TICK, I_IC, I_IH, I_IR, I_NLOG, I_INIT, I_NBLK, I_FIRSTBLK, I_LEG = range(9)
# float state F
F_PSI_SET, F_T_NEXT = 0, 1
# metrics rows M
(M_E2, M_D2, M_SIG, M_EX, M_MU, M_MUMAX, M_EMAX, M_DMAX, M_TRAVEL,
 M_RD, M_REXT, M_RLO, M_RHI, M_RN,
 M_SE2, M_SD2, M_SSIG, M_SEX, M_CMU, M_STR, M_BMU,
 M_PE2, M_PD2, M_PSIG, M_PEX, M_PMU, M_PD,
 M_LE2, M_LD2, M_LSIG, M_LEX, M_MUCUR,
 M_E, M_U, M_SIN, M_COS, M_D, M_F0) = range(38)
# rows M_F0 .. M_F0 + 7: the last sample's psi, psi_set, delta, u, r, x, y, then its y_mu
N_FINAL_ROWS = 8
N_METRIC_ROWS = M_F0 + N_FINAL_ROWS
#: the width of the metrics array ``M`` of a chunk of up to MW_RUNS runs: off a power of two
#: (rows 2 kB apart share the cache's sets: measured 4x slower at 256 runs) and a constant
#: (rows at constant distances: the vectorised loop needs no runtime alias checks)
MW_RUNS = 256
MW = MW_RUNS + 8
# leg rows
L_SEEN, L_TURN, L_OVER, L_LASTOUT, L_ENDOUT, L_T0 = range(6)
N_LEG_ROWS = 6


@njit(cache=True, error_model="numpy")
def wrap_pi(a):
    return a - TWO_PI * math.floor((a + PI) * INV_2PI)


@njit(cache=True, error_model="numpy")
def wrap_2pi(a):
    return a - TWO_PI * math.floor(a * INV_2PI)


@njit(cache=True, error_model="numpy")
def sat(x, lim):
    return -lim if x < -lim else (lim if x > lim else x)


@njit(cache=True, error_model="numpy")
def sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else (0.0 if x == 0 else x))


@njit(cache=True, error_model="numpy")
def servo(order, d, GP):
    """SteeringGear.servo: rate for an order within the angle limit."""
    e = order - d
    db = GP[3]
    if db != 0.0:
        e = sign(e) * max(abs(e) - db, 0.0)
    v = e / GP[2]
    rmax = GP[1]
    return rmax if v > rmax else (-rmax if v < -rmax else v)


@njit(cache=True, error_model="numpy")
def tail(r, d, u, c, s, SP):
    """OneDofTail._tail: surge, kinematics and heading direction of the 1-DOF models."""
    du = SP[0] - SP[1] * u
    if SP[5] != 0.0:
        du = du - SP[3] * d * d
    if SP[4] != 0.0:
        du = du - SP[2] * r * r
    dx = u * c
    dy = u * s
    if SP[8] != 0.0:
        dx = dx + SP[9]
    if SP[10] != 0.0:
        dy = dy + SP[11]
    return du, dx, dy, -(s * r), c * r


@njit(cache=True, error_model="numpy")
def with_dw(delta, SP):
    return delta + SP[7] if SP[6] != 0.0 else delta


@njit(cache=True, error_model="numpy")
def rhs_nomoto1(z0, z1, z2, z3, z4, z5, z6, delta, SP):
    r = z1
    d = with_dw(delta, SP)
    du, dx, dy, dc, ds = tail(r, d, z2, z5, z6, SP)
    return r, (SP[12] * d - r) / SP[13], du, dx, dy, dc, ds


@njit(cache=True, error_model="numpy")
def rhs_norrbin(z0, z1, z2, z3, z4, z5, z6, delta, SP):
    r = z1
    d = with_dw(delta, SP)
    h = (SP[15] * r * r + SP[14]) * r
    du, dx, dy, dc, ds = tail(r, d, z2, z5, z6, SP)
    return r, (SP[12] * d - h) / SP[13], du, dx, dy, dc, ds


@njit(cache=True, error_model="numpy")
def rhs_nomoto2(z0, z1, z2, z3, z4, z5, z6, z7, delta, SP):
    r = z1
    d = with_dw(delta, SP)
    du, dx, dy, dc, ds = tail(r, d, z3, z6, z7, SP)
    return (r, SP[12] * r + z2 + SP[13] * d, SP[14] * r + SP[15] * d, du, dx, dy, dc, ds)


@njit(cache=True, error_model="numpy")
def mariner_forces(du, v, r, d, k):
    vv = v * v
    dd = d * d
    uu = du * du
    X = (k[0] * du + k[1] * uu + k[2] * uu * du + k[3] * vv + k[4] * r * r + k[5] * r * v
         + k[6] * dd + k[7] * du * dd + k[8] * v * d + k[9] * du * v * d)
    Y = (k[10] * v + k[11] * r + k[12] * vv * v + k[13] * vv * r + k[14] * v * du
         + k[15] * r * du + k[16] * d + k[17] * dd * d + k[18] * du * d + k[19] * uu * d
         + k[20] * v * dd + k[21] * vv * d + k[22] + k[23] * du + k[24] * uu)
    N = (k[25] * v + k[26] * r + k[27] * vv * v + k[28] * vv * r + k[29] * v * du
         + k[30] * r * du + k[31] * d + k[32] * dd * d + k[33] * du * d + k[34] * uu * d
         + k[35] * v * dd + k[36] * vv * d + k[37] + k[38] * du + k[39] * uu)
    return X, Y, N


@njit(cache=True, error_model="numpy")
def rhs_mariner(u, v, r, x, y, psi, delta, SP, k):
    # SP: 7 delta_w, 9 cx, 11 cy, 12 L, 13 U0, 14 m11, 15 i22, 16 i23, 17 i32, 18 i33
    L = SP[12]
    U = math.sqrt(u * u + v * v)
    d = -(delta + SP[7])
    X, Y, N = mariner_forces((u - SP[13]) / U, v / U, r * L / U, d, k)
    q = U * U / L
    c = math.cos(psi)
    s = math.sin(psi)
    return (X * q / SP[14], (SP[15] * Y + SP[16] * N) * q, (SP[17] * Y + SP[18] * N) * q / L,
            u * c - v * s + SP[9], u * s + v * c + SP[11], r)


@njit(cache=True, error_model="numpy")
def plant_step(ship, S, DCS, h, SP, MK, GP):
    """One RK4 step (integrate.rk4_step) of every run, the order ``DCS`` held (``SP``, ``MK``,
    ``GP``: tuples of the ship's, the Mariner's and the gear's parameters)."""
    if ship == NOMOTO2:
        _step_nomoto2(S, DCS, h, SP, GP)
    elif ship == NOMOTO1 or ship == NORRBIN:
        _step_1dof(ship == NORRBIN, S, DCS, h, SP, GP)
    else:
        _step_mariner(S, DCS, h, SP, MK, GP)


@njit(cache=True, error_model="numpy")
def _step_nomoto2(S, DCS, h, SP, GP):
    N = S.shape[1]
    hh = 0.5 * h
    h6 = h / 6.0
    for i in range(N):
        x0, x1, x2, x3, x4, x5, x6, x7, x8 = (S[0, i], S[1, i], S[2, i], S[3, i], S[4, i],
                                              S[5, i], S[6, i], S[7, i], S[8, i])
        o = DCS[i]
        a0, a1, a2, a3, a4, a5, a6, a7 = rhs_nomoto2(x0, x1, x2, x3, x4, x5, x6, x7, x8, SP)
        a8 = servo(o, x8, GP)
        b0, b1, b2, b3, b4, b5, b6, b7 = rhs_nomoto2(
            x0 + hh * a0, x1 + hh * a1, x2 + hh * a2, x3 + hh * a3, x4 + hh * a4,
            x5 + hh * a5, x6 + hh * a6, x7 + hh * a7, x8 + hh * a8, SP)
        b8 = servo(o, x8 + hh * a8, GP)
        c0, c1, c2, c3, c4, c5, c6, c7 = rhs_nomoto2(
            x0 + hh * b0, x1 + hh * b1, x2 + hh * b2, x3 + hh * b3, x4 + hh * b4,
            x5 + hh * b5, x6 + hh * b6, x7 + hh * b7, x8 + hh * b8, SP)
        c8 = servo(o, x8 + hh * b8, GP)
        d0, d1, d2, d3, d4, d5, d6, d7 = rhs_nomoto2(
            x0 + h * c0, x1 + h * c1, x2 + h * c2, x3 + h * c3, x4 + h * c4,
            x5 + h * c5, x6 + h * c6, x7 + h * c7, x8 + h * c8, SP)
        d8 = servo(o, x8 + h * c8, GP)
        S[0, i] = x0 + h6 * (a0 + 2.0 * (b0 + c0) + d0)
        S[1, i] = x1 + h6 * (a1 + 2.0 * (b1 + c1) + d1)
        S[2, i] = x2 + h6 * (a2 + 2.0 * (b2 + c2) + d2)
        S[3, i] = x3 + h6 * (a3 + 2.0 * (b3 + c3) + d3)
        S[4, i] = x4 + h6 * (a4 + 2.0 * (b4 + c4) + d4)
        S[5, i] = x5 + h6 * (a5 + 2.0 * (b5 + c5) + d5)
        S[6, i] = x6 + h6 * (a6 + 2.0 * (b6 + c6) + d6)
        S[7, i] = x7 + h6 * (a7 + 2.0 * (b7 + c7) + d7)
        S[8, i] = x8 + h6 * (a8 + 2.0 * (b8 + c8) + d8)


@njit(cache=True, error_model="numpy")
def _step_1dof(nor, S, DCS, h, SP, GP):
    """Nomoto 1st order or (``nor``) Norrbin."""
    N = S.shape[1]
    hh = 0.5 * h
    h6 = h / 6.0
    for i in range(N):
        x0, x1, x2, x3, x4, x5, x6, x7 = (S[0, i], S[1, i], S[2, i], S[3, i], S[4, i],
                                          S[5, i], S[6, i], S[7, i])
        o = DCS[i]
        if nor:
            a0, a1, a2, a3, a4, a5, a6 = rhs_norrbin(x0, x1, x2, x3, x4, x5, x6, x7, SP)
        else:
            a0, a1, a2, a3, a4, a5, a6 = rhs_nomoto1(x0, x1, x2, x3, x4, x5, x6, x7, SP)
        a7 = servo(o, x7, GP)
        y0, y1, y2, y3, y4, y5, y6, y7 = (x0 + hh * a0, x1 + hh * a1, x2 + hh * a2,
                                          x3 + hh * a3, x4 + hh * a4, x5 + hh * a5,
                                          x6 + hh * a6, x7 + hh * a7)
        if nor:
            b0, b1, b2, b3, b4, b5, b6 = rhs_norrbin(y0, y1, y2, y3, y4, y5, y6, y7, SP)
        else:
            b0, b1, b2, b3, b4, b5, b6 = rhs_nomoto1(y0, y1, y2, y3, y4, y5, y6, y7, SP)
        b7 = servo(o, y7, GP)
        y0, y1, y2, y3, y4, y5, y6, y7 = (x0 + hh * b0, x1 + hh * b1, x2 + hh * b2,
                                          x3 + hh * b3, x4 + hh * b4, x5 + hh * b5,
                                          x6 + hh * b6, x7 + hh * b7)
        if nor:
            c0, c1, c2, c3, c4, c5, c6 = rhs_norrbin(y0, y1, y2, y3, y4, y5, y6, y7, SP)
        else:
            c0, c1, c2, c3, c4, c5, c6 = rhs_nomoto1(y0, y1, y2, y3, y4, y5, y6, y7, SP)
        c7 = servo(o, y7, GP)
        y0, y1, y2, y3, y4, y5, y6, y7 = (x0 + h * c0, x1 + h * c1, x2 + h * c2,
                                          x3 + h * c3, x4 + h * c4, x5 + h * c5,
                                          x6 + h * c6, x7 + h * c7)
        if nor:
            d0, d1, d2, d3, d4, d5, d6 = rhs_norrbin(y0, y1, y2, y3, y4, y5, y6, y7, SP)
        else:
            d0, d1, d2, d3, d4, d5, d6 = rhs_nomoto1(y0, y1, y2, y3, y4, y5, y6, y7, SP)
        d7 = servo(o, y7, GP)
        S[0, i] = x0 + h6 * (a0 + 2.0 * (b0 + c0) + d0)
        S[1, i] = x1 + h6 * (a1 + 2.0 * (b1 + c1) + d1)
        S[2, i] = x2 + h6 * (a2 + 2.0 * (b2 + c2) + d2)
        S[3, i] = x3 + h6 * (a3 + 2.0 * (b3 + c3) + d3)
        S[4, i] = x4 + h6 * (a4 + 2.0 * (b4 + c4) + d4)
        S[5, i] = x5 + h6 * (a5 + 2.0 * (b5 + c5) + d5)
        S[6, i] = x6 + h6 * (a6 + 2.0 * (b6 + c6) + d6)
        S[7, i] = x7 + h6 * (a7 + 2.0 * (b7 + c7) + d7)


@njit(cache=True, error_model="numpy")
def _step_mariner(S, DCS, h, SP, MK, GP):
    """The Mariner: (u, v, r, x, y, psi, delta)."""
    N = S.shape[1]
    hh = 0.5 * h
    h6 = h / 6.0
    for i in range(N):
        x0, x1, x2, x3, x4, x5, x6 = (S[0, i], S[1, i], S[2, i], S[3, i], S[4, i],
                                      S[5, i], S[6, i])
        o = DCS[i]
        a0, a1, a2, a3, a4, a5 = rhs_mariner(x0, x1, x2, x3, x4, x5, x6, SP, MK)
        a6 = servo(o, x6, GP)
        b0, b1, b2, b3, b4, b5 = rhs_mariner(
            x0 + hh * a0, x1 + hh * a1, x2 + hh * a2, x3 + hh * a3, x4 + hh * a4,
            x5 + hh * a5, x6 + hh * a6, SP, MK)
        b6 = servo(o, x6 + hh * a6, GP)
        c0, c1, c2, c3, c4, c5 = rhs_mariner(
            x0 + hh * b0, x1 + hh * b1, x2 + hh * b2, x3 + hh * b3, x4 + hh * b4,
            x5 + hh * b5, x6 + hh * b6, SP, MK)
        c6 = servo(o, x6 + hh * b6, GP)
        d0, d1, d2, d3, d4, d5 = rhs_mariner(
            x0 + h * c0, x1 + h * c1, x2 + h * c2, x3 + h * c3, x4 + h * c4,
            x5 + h * c5, x6 + h * c6, SP, MK)
        d6 = servo(o, x6 + h * c6, GP)
        S[0, i] = x0 + h6 * (a0 + 2.0 * (b0 + c0) + d0)
        S[1, i] = x1 + h6 * (a1 + 2.0 * (b1 + c1) + d1)
        S[2, i] = x2 + h6 * (a2 + 2.0 * (b2 + c2) + d2)
        S[3, i] = x3 + h6 * (a3 + 2.0 * (b3 + c3) + d3)
        S[4, i] = x4 + h6 * (a4 + 2.0 * (b4 + c4) + d4)
        S[5, i] = x5 + h6 * (a5 + 2.0 * (b5 + c5) + d5)
        S[6, i] = x6 + h6 * (a6 + 2.0 * (b6 + c6) + d6)


@njit(cache=True, error_model="numpy")
def sensor(x, n, p0, p1, p2):
    """Sensor.apply: ``Q(x + sigma n + bias)`` with sigma, bias, quantum ``p0, p1, p2``."""
    y = x + p0 * n if p0 != 0.0 else x
    if p1 != 0.0:
        y = y + p1
    if p2 > 0.0:
        y = np.rint(y / p2) * p2
    return y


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


@njit(cache=True, error_model="numpy")
def reversal(rd, ext, lo, hi, n, d, th):
    """metrics._reversals, one sample ``d``: direction, extreme, low, high, count."""
    up, dn, still = rd > 0, rd < 0, rd == 0
    ext = max(ext, d) if up else (min(ext, d) if dn else ext)
    rev_up = up and (ext - d > th)
    rev_dn = dn and (d - ext > th)
    lo = min(lo, d)
    hi = max(hi, d)
    start_up = still and (d - lo > th)
    start_dn = still and (hi - d > th)
    if rev_up or rev_dn:
        n = n + 1.0
    if rev_up or start_dn:
        rd = -1.0
    elif rev_dn or start_up:
        rd = 1.0
    if rev_up or rev_dn or start_up or start_dn:
        ext = d
    return rd, ext, lo, hi, n


@njit(cache=True, error_model="numpy")
def metrics_sample(M, LEGS, I, t, psi_set, S, ix, h_log, band, th, U0, tch, blk, last):
    """Feed one logged sample of every run to the streaming metrics (MetricsAccumulator with
    blocks of ``blk`` samples: the same sums, in the same order, as its batch path).

    In passes over the runs, so that all but one vectorise: the sample's values into rows of
    ``M`` (the heading error, speed, the last values ``M_F0..``); the sines and cosines (libm
    calls, one by one); the first sample of a run or of a leg (rare); then every sum, extreme
    and reversal, and the leg's values (selects, no branches).  The sums' loop reads and writes
    ``M`` alone; when ``M`` is :data:`MW` wide, its rows lie at constant distances, so LLVM
    proves them independent without runtime alias checks (too many for it) and vectorises."""
    ip, iu, idl, one_dof, ir, ixx, iyy = ix[0], ix[1], ix[2], ix[3], ix[4], ix[5], ix[6]
    n = S.shape[1]
    nb = I[I_NBLK]
    first_block = I[I_FIRSTBLK] == 1
    lp = I[I_LEG]
    while lp + 1 < tch.shape[0] and t >= tch[lp + 1] - EPS_LEG:
        lp += 1
    I[I_LEG] = lp
    _row(M, M_F0, S, ip)
    _row(M, M_D, S, idl)
    _row(M, M_F0 + 4, S, ir)
    _row(M, M_F0 + 5, S, ixx)
    _row(M, M_F0 + 6, S, iyy)
    if one_dof:
        _row(M, M_U, S, iu)
    else:
        for i in range(n):
            M[M_U, i] = math.sqrt(S[0, i] * S[0, i] + S[1, i] * S[1, i])
    for i in range(n):
        M[M_E, i] = wrap_pi(M[M_F0, i] - psi_set)
        M[M_F0 + 1, i] = psi_set
    for i in range(n):
        M[M_SIN, i] = math.sin(M[M_E, i])
        M[M_COS, i] = math.cos(M[M_E, i])
    if first_block and nb == 0:
        _metrics_first(M, n, U0)
    if LEGS[lp, L_SEEN, 0] == 0.0:
        for i in range(n):
            LEGS[lp, L_TURN, i] = wrap_pi(psi_set - M[M_F0, i])
            LEGS[lp, L_OVER, i] = 0.0
            LEGS[lp, L_LASTOUT, i] = np.nan
            LEGS[lp, L_SEEN, i] = 1.0
            LEGS[lp, L_T0, i] = t
    _metrics_sums(M, n, nb == 0, first_block, h_log, U0, th)
    _metrics_leg(M, LEGS, n, lp, t, band)
    I[I_NBLK] = nb + 1
    if nb + 1 == blk or last:
        metrics_flush(M, I, h_log)


@njit(cache=True, error_model="numpy")
def _row(M, r, S, q):
    """Row ``q`` of the state into row ``r`` of ``M``."""
    for i in range(S.shape[1]):
        M[r, i] = S[q, i]


@njit(cache=True, error_model="numpy")
def _metrics_first(M, n, U0):
    """The run's very first sample: the previous values of the integrals are its own."""
    for i in range(n):
        d = M[M_D, i]
        e = M[M_E, i]
        u = M[M_U, i]
        M[M_PE2, i], M[M_PD2, i], M[M_PSIG, i] = e * e, d * d, 1.0 - u / U0
        M[M_PEX, i] = u * (1.0 - M[M_COS, i])
        M[M_PMU, i], M[M_PD, i] = u * M[M_SIN, i], d
        M[M_RD, i], M[M_REXT, i], M[M_RLO, i], M[M_RHI, i], M[M_RN, i] = 0.0, d, d, d, 0.0
        M[M_F0 + 2, i] = d


@njit(cache=True, error_model="numpy")
def _metrics_sums(M, n, new_block, first_block, h_log, U0, th):
    """The sums of the block, the extremes, the track offset and the reversals of a sample
    (runs ``0 .. n - 1``); the sample's values for the end of the block (rows ``M_L*`` and
    ``M_F0 + 2, 3, 7``).  The same loop twice: for ``M`` :data:`MW` wide (a constant row
    distance once LLVM propagates the test: vectorised), and for any other width."""
    if M.shape[1] == MW:
        _sums(M, n, new_block, first_block, h_log, U0, th)
    else:
        _sums(M, n, new_block, first_block, h_log, U0, th)


@njit(cache=True, inline="always", error_model="numpy")
def _sums(M, n, new_block, first_block, h_log, U0, th):
    for i in range(n):
        d = M[M_D, i]
        e = M[M_E, i]
        u = M[M_U, i]
        c_e2 = e * e
        c_d2 = d * d
        c_sig = 1.0 - u / U0
        y_mu = u * M[M_SIN, i]
        c_ex = u * (1.0 - M[M_COS, i])
        M[M_EMAX, i] = max(M[M_EMAX, i], abs(e))
        M[M_DMAX, i] = max(M[M_DMAX, i], abs(d))
        step_d = abs(d - M[M_F0 + 2, i])
        M[M_SE2, i] = c_e2 if new_block else M[M_SE2, i] + c_e2
        M[M_SD2, i] = c_d2 if new_block else M[M_SD2, i] + c_d2
        M[M_SSIG, i] = c_sig if new_block else M[M_SSIG, i] + c_sig
        M[M_SEX, i] = c_ex if new_block else M[M_SEX, i] + c_ex
        M[M_CMU, i] = y_mu if new_block else M[M_CMU, i] + y_mu
        M[M_STR, i] = step_d if new_block else M[M_STR, i] + step_d
        # the track offset at this sample (cumsum within the block)
        mu = M[M_MU, i] + h_log * (M[M_CMU, i] - 0.5 * y_mu + 0.5 * M[M_PMU, i])
        mu_first = mu - h_log * 0.5 * (M[M_PMU, i] + M[M_PMU, i])
        mu = mu_first if first_block else mu
        M[M_BMU, i] = abs(mu) if new_block else max(M[M_BMU, i], abs(mu))
        M[M_MUCUR, i] = mu
        M[M_RD, i], M[M_REXT, i], M[M_RLO, i], M[M_RHI, i], M[M_RN, i] = reversal(
            M[M_RD, i], M[M_REXT, i], M[M_RLO, i], M[M_RHI, i], M[M_RN, i], d, th)
        # the last values of this block
        M[M_LE2, i], M[M_LD2, i], M[M_LSIG, i], M[M_LEX, i] = c_e2, c_d2, c_sig, c_ex
        M[M_F0 + 2, i], M[M_F0 + 3, i], M[M_F0 + 7, i] = d, u, y_mu


@njit(cache=True, error_model="numpy")
def _metrics_leg(M, LEGS, n, lp, t, band):
    """Overshoot and settling of the sample's leg ``lp``."""
    for i in range(n):
        e = M[M_E, i]
        LEGS[lp, L_OVER, i] = max(LEGS[lp, L_OVER, i], sign(LEGS[lp, L_TURN, i]) * e)
        out = abs(e) > band
        LEGS[lp, L_LASTOUT, i] = t if out else LEGS[lp, L_LASTOUT, i]
        LEGS[lp, L_ENDOUT, i] = 1.0 if out else 0.0


@njit(cache=True, error_model="numpy")
def metrics_flush(M, I, h):
    """The end of a block: MetricsAccumulator.update's integrals of the block."""
    N = M.shape[1]   # the padding too (zeros: harmless)
    first = I[I_FIRSTBLK] == 1
    for i in range(N):
        for (ri, si, pi, li) in ((M_E2, M_SE2, M_PE2, M_LE2), (M_D2, M_SD2, M_PD2, M_LD2),
                                 (M_SIG, M_SSIG, M_PSIG, M_LSIG), (M_EX, M_SEX, M_PEX, M_LEX)):
            v = M[ri, i] + h * (M[si, i] - 0.5 * M[li, i] + 0.5 * M[pi, i])
            if first:
                # the run's very first sample has no interval before it; prev == first sample
                v = v - h * 0.5 * (M[pi, i] + M[pi, i])
            M[ri, i] = v
            M[pi, i] = M[li, i]
        M[M_MU, i] = M[M_MUCUR, i]
        M[M_MUMAX, i] = max(M[M_MUMAX, i], M[M_BMU, i])
        M[M_TRAVEL, i] = M[M_TRAVEL, i] + M[M_STR, i]
        M[M_PMU, i] = M[M_F0 + 7, i]
        M[M_PD, i] = M[M_F0 + 2, i]
    I[I_NBLK] = 0
    I[I_FIRSTBLK] = 0


# CFG (int64): what the driver fixes for a run
(C_MCTRL, C_PH, C_PR, C_EVERY, C_NOISY_H, C_NOISY_R, C_MODE, C_BLK, C_NSTEPS,
 C_IP, C_IR, C_IU, C_IX, C_IY, C_IDL, C_ONEDOF) = range(16)
MODE_LOG, MODE_METRICS = 0, 1
# FP (float64)
P_H, P_HLOG, P_BAND, P_TH, P_U0, P_DMAX = range(6)


@njit(cache=True, error_model="numpy")
def _read(S, row, KEYS, j, noisy, PS, o, OUT, heading, NZ, MISS):
    """A sensor's sample of every run; the noise is draw ``j`` of each run's counter-based
    normals (``KEYS``: the runs' keys and retry keys, :mod:`coursekeeper.rng`): for FEW runs
    or more drawn for all runs first into ``NZ`` (``MISS``: its scratch), else run by run."""
    N = S.shape[1]
    p0, p1, p2 = PS[o], PS[o + 1], PS[o + 2]
    if noisy and N >= FEW:
        draws(KEYS, j, NZ, MISS)
        for i in range(N):
            y = sensor(S[row, i], NZ[i], p0, p1, p2)
            OUT[i] = wrap_2pi(y) if heading else y
        return
    for i in range(N):
        n = 0.0
        if noisy:
            x, w, ok = fast(KEYS[0, i], j)
            n = x if ok else slow(w, KEYS[1, i], j)
        y = sensor(S[row, i], n, p0, p1, p2)
        OUT[i] = wrap_2pi(y) if heading else y


@njit(cache=True, error_model="numpy")
def _record(LOG, nlog, S, ix, psi_set, DC, PSIM, RM, A, IVX):
    N = S.shape[1]
    ip, ir, iu, ixx, iyy, idl, one_dof = ix[0], ix[1], ix[2], ix[3], ix[4], ix[5], ix[6]
    for i in range(N):
        LOG[0, i, nlog] = S[ip, i]
        LOG[1, i, nlog] = psi_set
        LOG[2, i, nlog] = S[ir, i]
        LOG[3, i, nlog] = S[idl, i]
        LOG[4, i, nlog] = DC[i]
        LOG[5, i, nlog] = S[iu, i] if one_dof else math.sqrt(S[0, i] * S[0, i]
                                                            + S[1, i] * S[1, i])
        LOG[6, i, nlog] = S[ixx, i]
        LOG[7, i, nlog] = S[iyy, i]
        LOG[8, i, nlog] = PSIM[i]
        LOG[9, i, nlog] = RM[i]
        for j in range(IVX.shape[0]):
            LOG[10 + j, i, nlog] = A[IVX[j], i]


@njit(cache=True, error_model="numpy")
def advance(k, k_stop, ship, ap, CFG, FP, I, F, S, A, PSIM, RM, DC, DCS, SP, MK, GP, PS,
            AP, APW, APX, IVX, ts, courses, KH, KR, LOG, M, LEGS, tch):
    """Run plant steps ``k .. k_stop - 1`` (the engine's loop: set course, sensors and
    autopilot at its ticks, the log or the metrics, then the plant step); returns
    ``k_stop``.  ``KH``, ``KR``: the runs' noise keys of the heading and rate sensors."""
    m_ctrl, p_h, p_r, every = CFG[C_MCTRL], CFG[C_PH], CFG[C_PR], CFG[C_EVERY]
    noisy_h, noisy_r = CFG[C_NOISY_H] != 0, CFG[C_NOISY_R] != 0
    mode, blk, n_steps = CFG[C_MODE], CFG[C_BLK], CFG[C_NSTEPS]
    ix = np.empty(7, np.int64)   # psi, r, u, x, y, delta, one_dof
    ix[0], ix[1], ix[2], ix[3], ix[4] = CFG[C_IP], CFG[C_IR], CFG[C_IU], CFG[C_IX], CFG[C_IY]
    ix[5], ix[6] = CFG[C_IDL], CFG[C_ONEDOF]
    mix = np.empty(7, np.int64)  # psi, u, delta, one_dof, r, x, y (metrics_sample)
    mix[0], mix[1], mix[2], mix[3] = ix[0], ix[2], ix[5], ix[6]
    mix[4], mix[5], mix[6] = ix[1], ix[3], ix[4]
    h = FP[P_H]
    NZ = np.empty(S.shape[1])
    MISS = np.empty(S.shape[1], np.bool_)
    # parameters as tuples of values: arrays could alias the state, and would be re-read
    # after every store (no vectorisation)
    SPt = (SP[0], SP[1], SP[2], SP[3], SP[4], SP[5], SP[6], SP[7], SP[8], SP[9], SP[10],
           SP[11], SP[12], SP[13], SP[14], SP[15], SP[16], SP[17], SP[18])
    GPt = (GP[0], GP[1], GP[2], GP[3])
    MKt = (MK[0], MK[1], MK[2], MK[3], MK[4], MK[5], MK[6], MK[7], MK[8], MK[9], MK[10],
           MK[11], MK[12], MK[13], MK[14], MK[15], MK[16], MK[17], MK[18], MK[19], MK[20],
           MK[21], MK[22], MK[23], MK[24], MK[25], MK[26], MK[27], MK[28], MK[29], MK[30],
           MK[31], MK[32], MK[33], MK[34], MK[35], MK[36], MK[37], MK[38], MK[39])
    if I[I_INIT] == 0:   # the sensors' first samples, the values of tick 0; autopilot reset
        _read(S, ix[0], KH, I[I_IH], noisy_h, PS, 0, PSIM, True, NZ, MISS)
        _read(S, ix[1], KR, I[I_IR], noisy_r, PS, 3, RM, False, NZ, MISS)
        if noisy_h:
            I[I_IH] += 1
        if noisy_r:
            I[I_IR] += 1
        autopilot_reset(ap, A, PSIM, RM, F[F_PSI_SET], AP, APW)
        I[I_INIT] = 1
    while k < k_stop:
        if k % m_ctrl == 0:
            tick = I[I_TICK]
            read_h = tick > 0 and tick % p_h == 0
            read_r = tick > 0 and tick % p_r == 0
            t = k * h
            if t >= F[F_T_NEXT]:
                ic = I[I_IC]
                while ic + 1 < ts.shape[0] and t >= ts[ic + 1] - EPS_SCHEDULE:
                    ic += 1
                I[I_IC] = ic
                F[F_PSI_SET] = courses[ic]
                F[F_T_NEXT] = ts[ic + 1] - EPS_SCHEDULE if ic + 1 < ts.shape[0] else np.inf
            if read_h:
                _read(S, ix[0], KH, I[I_IH], noisy_h, PS, 0, PSIM, True, NZ, MISS)
                if noisy_h:
                    I[I_IH] += 1
            if read_r:
                _read(S, ix[1], KR, I[I_IR], noisy_r, PS, 3, RM, False, NZ, MISS)
                if noisy_r:
                    I[I_IR] += 1
            autopilot_step(ap, A, S, PSIM, RM, F[F_PSI_SET], DC, DCS, FP[P_DMAX], AP, APW, APX)
            I[I_TICK] = tick + 1
        if k % every == 0:
            if mode == MODE_LOG:
                _record(LOG, I[I_NLOG], S, ix, F[F_PSI_SET], DC, PSIM, RM, A, IVX)
                I[I_NLOG] += 1
            else:
                last = k + every > n_steps
                metrics_sample(M, LEGS, I, k * h, F[F_PSI_SET], S, mix, FP[P_HLOG],
                               FP[P_BAND], FP[P_TH], FP[P_U0], tch, blk, last)
        if k < n_steps:
            plant_step(ship, S, DCS, h, SPt, MKt, GPt)
        k += 1
    return k
