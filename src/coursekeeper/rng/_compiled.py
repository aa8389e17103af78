"""The counter-based normals of :mod:`coursekeeper.rng`, compiled (numba, ``cache=True``):
the same integer and IEEE operations, in the same order, as the plain-Python definition
:func:`coursekeeper.rng.normal_at` (``exp`` and ``log1p`` from the platform's libm, as
Python's :mod:`math`), so that both give the same numbers bit for bit.  The kernel draws one
sample of every run with :func:`draws`, the numpy path fills blocks with :func:`fill` (the
same function row by row).

:func:`draws` takes two passes over the runs: the table path of every run (integer and IEEE
operations without a branch the vectoriser cannot turn into a select: LLVM vectorises it,
gathers from the tables included), then the few runs whose word missed the table (~1.5 %)
one by one through :func:`slow`.  ``error_model="numpy"``: no Python zero-division checks
(their early exits would stop the vectoriser; nothing here divides)."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._tables import GOLDEN, MASK52, MIX1, MIX2, ZIG_FI, ZIG_KI, ZIG_R, ZIG_WI

_G = np.uint64(GOLDEN)
_M1 = np.uint64(MIX1)
_M2 = np.uint64(MIX2)
_MASK52 = np.uint64(MASK52)
_KI = ZIG_KI.copy()
_WI = ZIG_WI.copy()
_FI = ZIG_FI.copy()
_INV_R = 1.0 / ZIG_R
_U53 = 1.0 / 9007199254740992.0
#: below this many runs the kernel draws run by run (the call and the two passes of
#: :func:`draws` cost more than they save; a single run's step)
FEW = 8


@njit(cache=True, inline="always", error_model="numpy")
def mix(z):
    z = z ^ (z >> np.uint64(30))
    z = z * _M1
    z = z ^ (z >> np.uint64(27))
    z = z * _M2
    return z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always", error_model="numpy")
def fast(base, j):
    """Draw ``j`` of the run with key ``base`` on the ziggurat's table path: ``(x, word,
    ok)``; ``ok`` False: finish it with :func:`slow`."""
    w = mix(base + (np.uint64(j) + np.uint64(1)) * _G)
    idx = np.intp(w & np.uint64(0xFF))
    rabs = (w >> np.uint64(9)) & _MASK52
    x = np.float64(rabs) * _WI[idx]
    if (w & np.uint64(0x100)) != np.uint64(0):
        x = -x
    return x, w, rabs < _KI[idx]


@njit(cache=True, error_model="numpy")
def _uniform(w):
    return np.float64(w >> np.uint64(11)) * _U53


@njit(cache=True, error_model="numpy")
def slow(w, base2, j):
    """The rare path of draw ``j`` whose first word ``w`` missed the table (rng._slow)."""
    a = np.uint64(0)
    jj = np.uint64(j) << np.uint64(16)
    while True:
        idx = np.intp(w & np.uint64(0xFF))
        neg = (w & np.uint64(0x100)) != np.uint64(0)
        rabs = (w >> np.uint64(9)) & _MASK52
        x = np.float64(rabs) * _WI[idx]
        if neg:
            x = -x
        if rabs < _KI[idx]:
            return x
        if idx == 0:
            while True:
                a += np.uint64(1)
                u1 = _uniform(mix(base2 + (jj + a) * _G))
                a += np.uint64(1)
                u2 = _uniform(mix(base2 + (jj + a) * _G))
                xx = -_INV_R * math.log1p(-u1)
                yy = -math.log1p(-u2)
                if yy + yy > xx * xx:
                    return -(ZIG_R + xx) if neg else ZIG_R + xx
        f0 = _FI[idx - 1]
        f1 = _FI[idx]
        a += np.uint64(1)
        u = _uniform(mix(base2 + (jj + a) * _G))
        if (f0 - f1) * u + f1 < math.exp(-0.5 * x * x):
            return x
        a += np.uint64(1)
        w = mix(base2 + (jj + a) * _G)


@njit(cache=True, error_model="numpy")
def draws(K, j, out, miss):
    """Draw ``j`` of every run into ``out``; ``K``: the runs' keys (row 0) and retry keys
    (row 1), uint64 ``(2, n_runs)``; ``miss``: a boolean scratch array as long as ``out``.
    The table path of all runs vectorised, then the runs that missed it (a few runs are
    cheaper run by run, :func:`fast` and :func:`slow`: the kernel does so below :data:`FEW`)."""
    N = out.shape[0]
    jg = (np.uint64(j) + np.uint64(1)) * _G
    n_miss = 0
    for i in range(N):          # the table path, vectorised
        w = mix(K[0, i] + jg)
        idx = np.intp(w & np.uint64(0xFF))
        rabs = (w >> np.uint64(9)) & _MASK52
        x = np.float64(rabs) * _WI[idx]
        out[i] = -x if (w & np.uint64(0x100)) != np.uint64(0) else x
        m = rabs >= _KI[idx]
        miss[i] = m
        n_miss += m
    if n_miss:
        for i in range(N):      # the wedges and the tail
            if miss[i]:
                out[i] = slow(mix(K[0, i] + jg), K[1, i], j)


@njit(cache=True, error_model="numpy")
def fill(K, j0, out):
    """Draws ``j0 .. j0 + out.shape[0] - 1`` of the runs with keys ``K`` (as :func:`draws`)
    into ``out`` (time-major ``(n, n_runs)``)."""
    n, N = out.shape
    miss = np.empty(N, np.bool_)
    for b in range(n):
        draws(K, j0 + b, out[b], miss)
