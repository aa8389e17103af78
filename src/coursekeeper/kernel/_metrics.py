"""The compiled streaming metrics: every logged sample of every run fed to the sums, extremes,
reversals, track offset and legs of :class:`coursekeeper.metrics.MetricsAccumulator` (blocks
of samples, the same sums in the same order as its batch path), and the end of a block.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._layout import (
    EPS_LEG,
    I_FIRSTBLK,
    I_LEG,
    I_NBLK,
    L_ENDOUT,
    L_LASTOUT,
    L_OVER,
    L_SEEN,
    L_T0,
    L_TURN,
    M_BMU,
    M_CMU,
    M_COS,
    M_D,
    M_D2,
    M_DMAX,
    M_E,
    M_E2,
    M_EMAX,
    M_EX,
    M_F0,
    M_LD2,
    M_LE2,
    M_LEX,
    M_LSIG,
    M_MU,
    M_MUCUR,
    M_MUMAX,
    M_PD,
    M_PD2,
    M_PE2,
    M_PEX,
    M_PMU,
    M_PSIG,
    M_RD,
    M_REXT,
    M_RHI,
    M_RLO,
    M_RN,
    M_SD2,
    M_SE2,
    M_SEX,
    M_SIG,
    M_SIN,
    M_SSIG,
    M_STR,
    M_TRAVEL,
    M_U,
    MW,
)
from ._scalar import sign, wrap_pi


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
