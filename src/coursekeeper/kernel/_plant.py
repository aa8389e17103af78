"""The compiled plant: the steering gear's servo, the ships' right-hand sides and one RK4 step of
every run.

Each formula performs the same IEEE operations in the same order as the numpy path
(``SteeringGear.servo``, the ships' ``rhs``, ``integrate.rk4_step``), so that a run equals its
numpy run bit for bit; the steps loop over the runs, the state's rows contiguous over runs,
so that LLVM vectorises them.
"""
from __future__ import annotations

import math

from numba import njit

from ._layout import (
    NOMOTO1,
    NOMOTO2,
    NORRBIN,
)
from ._scalar import sign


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
