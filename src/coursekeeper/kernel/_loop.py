"""The compiled loop (numba): plant, steering gear, sensors, autopilot and metrics of many runs.

Steps outer, runs inner (the state is an array ``(n_states, n_runs)`` whose rows are
contiguous over runs, so LLVM vectorises the inner loops); the heading wrap is the library's
``a - 2 pi floor((a + pi) / 2 pi)`` (:func:`coursekeeper.units.wrap_pi`); every formula
performs the same IEEE operations in the same order as the numpy path of the engine
(``fastmath`` off), so that a run equals its numpy run bit for bit where libm's ``sin``/``cos``
agree with numpy's.  The sensor noise is computed where it is read: the counter-based
normals of :mod:`coursekeeper.rng` (draw ``j`` of a run is a function of its key and ``j``),
the numpy path's numbers bit for bit.

This module holds the loop itself (:func:`advance`: the course schedule, the sensors' samples,
the autopilot's ticks, the log or the metrics, the plant step) and the driver's configuration
rows; its stages are modules of their own: the plant (:mod:`._plant`), the autopilots
(:mod:`._autopilots`), the streaming metrics (:mod:`._metrics`), the scalar rules
(:mod:`._scalar`).  Integer codes of ships and autopilots, and the layout of the state arrays,
are those of the driver (:mod:`._layout`; the rows the driver reads are re-exported here).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..rng._compiled import FEW, draws, fast, slow
from ._autopilots import autopilot_reset, autopilot_step
from ._layout import (
    EPS_SCHEDULE,
    F_PSI_SET,
    F_T_NEXT,
    I_FIRSTBLK,
    I_IC,
    I_IH,
    I_INIT,
    I_IR,
    I_NLOG,
    I_TICK,
    L_ENDOUT,
    L_LASTOUT,
    L_OVER,
    L_SEEN,
    L_T0,
    L_TURN,
    M_D2,
    M_DMAX,
    M_E2,
    M_EMAX,
    M_EX,
    M_F0,
    M_MU,
    M_MUMAX,
    M_RD,
    M_REXT,
    M_RHI,
    M_RLO,
    M_RN,
    M_SIG,
    M_TRAVEL,
    MW,
    MW_RUNS,
    N_LEG_ROWS,
    N_METRIC_ROWS,
)
from ._metrics import metrics_sample
from ._plant import plant_step
from ._scalar import wrap_2pi

#: the loop and the rows of the layout that the driver reads
__all__ = ["advance", "I_FIRSTBLK", "I_IC", "L_ENDOUT", "L_LASTOUT", "L_OVER", "L_SEEN", "L_T0",
           "L_TURN", "MW", "MW_RUNS", "M_D2", "M_DMAX", "M_E2", "M_EMAX", "M_EX", "M_F0", "M_MU",
           "M_MUMAX", "M_RD", "M_REXT", "M_RHI", "M_RLO", "M_RN", "M_SIG", "M_TRAVEL",
           "N_LEG_ROWS", "N_METRIC_ROWS"]


@njit(cache=True, error_model="numpy")
def sensor(x, n, p0, p1, p2):
    """Sensor.apply: ``Q(x + sigma n + bias)`` with sigma, bias, quantum ``p0, p1, p2``."""
    y = x + p0 * n if p0 != 0.0 else x
    if p1 != 0.0:
        y = y + p1
    if p2 > 0.0:
        y = np.rint(y / p2) * p2
    return y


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
