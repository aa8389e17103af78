"""Benchmark `kernel`: the compiled kernel against a plain numpy and a plain numba reference.

Run: ``python bench/kernel.py [N_RUNS] [ROUNDS]`` (default 10 000 runs, 3 rounds);
``python bench/kernel.py N ROUNDS --scaling``: only the 1 -> 2 core scaling (below), ROUNDS
times; ``--no-scaling``: all but the scaling.

Workload: FUJI (Lee's Nomoto-2 with surge and kinematics, 8 states + rudder), its steering gear,
gyro noise 0.5 deg and rate noise 0.05 deg/s, the PID of ``make_autopilot("pid")`` (Fossen's
gains, 3rd-order reference model), RK4 at 0.1 s, 3 600 steps, a 20 deg course change at 10 s,
metrics only.  Measured with CPU time (``time.process_time``), the implementations interleaved
in every round, medians and ranges printed:

* **numpy reference** -- a plain numpy batch of the same work written for it (arrays over runs,
  component form), metrics ∫e², ∫δ²; its noise in time-major blocks of 512 draws per run,
  timed twice: from the engine's counter-based per-run streams (``coursekeeper.rng``: the
  same numbers as the engine, for the agreement check) and from one numpy
  ``Generator(PCG64)`` per run (plain numpy).  The ratio is taken against the faster.
* **numba reference** -- the same loop in numba, steps outer and runs inner, in chunks of the
  engine's 256 runs: the noise computed in the loop run by run from the engine's
  counter-based streams, or filled for 64 steps of the chunk at a time by the compiled fill
  (the same numbers) and read from that block, both compiled as numba does by default
  (``error_model="python"``: a zero check at every float division, which stops LLVM's
  vectoriser); and the loop written for the vectoriser (``error_model="numpy"``: IEEE
  division, as the kernel; selects instead of branches; one state array at a constant width;
  noise pre-drawn).  The ratio is taken against the fastest of the three.
* **engine, kernel** -- ``simulate_batch(..., metrics_only=True)``: the compiled kernel with the
  engine's full metrics (heading/rudder RMS and max, travel, reversals, ΔT, J, track offset,
  extra distance, settling and overshoot per leg).
* **engine, numpy path** -- the same call with ``kernel="numpy"`` (timed on a tenth of the runs).

Then the Mariner (nonlinear 3-DOF) with the same PID and scenario, the engine's two paths;
the 1 -> 2 core scaling of the kernel (wall and CPU time of two processes of N/2 runs at once
against one of N: meaningful only on an otherwise idle machine, the load average is printed);
and the
compile time of the kernel in a fresh process with an empty cache, then with the cache.
"""
from __future__ import annotations

import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
from numba import njit  # noqa: E402

from coursekeeper.autopilots.registry import make_autopilot  # noqa: E402
from coursekeeper.engine import KERNEL_CHUNK_RUNS, Scenario, simulate_batch  # noqa: E402
from coursekeeper.models import get_ship  # noqa: E402
from coursekeeper.rng import NormalBlocks, retry_key, run_key, stream  # noqa: E402
from coursekeeper.rng._compiled import fast, slow  # noqa: E402
from coursekeeper.sensors import heading_sensor, rate_sensor  # noqa: E402
from coursekeeper.units import DEG  # noqa: E402

N_STEPS = 3_600
BLOCK = 512
#: steps of noise drawn at once per chunk of runs (the numba reference, noise pre-drawn)
DRAW_BLOCK = 64
TWO_PI = 2.0 * math.pi


def scenario() -> Scenario:
    return Scenario(duration=N_STEPS * 0.1, dt=0.1, course_changes=((0.0, 0.0), (10.0, 20 * DEG)),
                    heading_sensor=heading_sensor(0.5), rate_sensor=rate_sensor(0.05))


def _params(ship, ap):
    ref = ap.ref
    return dict(a22=ship._a22, a32=ship._a32, b2=ship._b2, b3=ship._b3, cu0=ship._c_u0,
                cit0=ship._c_it0, ck2=ship._c_k2, dmax=ship.steering.delta_max,
                rmax=ship.steering.delta_rate_max, Td=ship.steering.T_delta, Kp=ap.Kp, Kd=ap.Kd,
                Ki=ap.Ki, K=ap.K, T=ap.T, w=ref.omega, z2=2 * ref.zeta + 1, r_lim=ref.r_max,
                a_lim=ref.a_max, sh=0.5 * DEG, sr=0.05 * DEG, h=0.1)


class Noise:
    """Sensor noise of every run, time-major blocks of BLOCK draws.

    ``kind="rng"``: the engine's counter-based per-run streams (coursekeeper.rng, the same
    numbers as the engine: the agreement check); ``kind="pcg64"``: plain numpy, one
    ``Generator(PCG64)`` per run (``coursekeeper.rng.stream``) -- per-run streams as plain numpy
    makes them.  The numpy reference is timed with both and the faster counts."""

    def __init__(self, n, name, kind="rng"):
        self.kind = kind
        if kind == "rng":
            self.nb = NormalBlocks(range(n), name, block=BLOCK)
        else:
            self.g = [stream(s, name) for s in range(n)]
            self.rm = np.empty((n, BLOCK))

    def block(self):
        if self.kind == "rng":
            self.nb.i = self.nb.block
            self.nb.next()
            return self.nb.time_major
        for j, g in enumerate(self.g):
            g.standard_normal(out=self.rm[j])
        return np.ascontiguousarray(self.rm.T)


def numpy_reference(n, P, noise="rng"):
    """Plain numpy: arrays over runs, component form; returns (∫e², ∫δ²) per run."""
    h, hh, h6 = P["h"], 0.5 * P["h"], P["h"] / 6.0
    z = np.zeros(n)
    psi, r, x3, x, y, d = z.copy(), z.copy(), z.copy(), z.copy(), z.copy(), z.copy()
    u, c, s = z + get_ship("fuji").U0, z + 1.0, z.copy()
    nh, nr = Noise(n, "heading", noise), Noise(n, "rate", noise)
    H, R, j = nh.block(), nr.block(), 0

    def f(psi, r, x3, u, x, y, c, s, d, o):
        du = P["cu0"] - P["cit0"] * u - P["ck2"] * d * d
        dd = np.clip((o - d) / P["Td"], -P["rmax"], P["rmax"])
        return (r, P["a22"] * r + x3 + P["b2"] * d, P["a32"] * r + P["b3"] * d, du, u * c, u * s,
                -(s * r), c * r, dd)

    def wrap(a):
        return a - TWO_PI * np.floor((a + math.pi) / TWO_PI)

    psi_m = (psi + P["sh"] * H[0]) % TWO_PI
    r_m = r + P["sr"] * R[0]
    j = 1
    pd, rd, ad, zi = psi_m.copy(), r_m.copy(), z.copy(), z.copy()
    ie2, id2, pe2, pd2 = z.copy(), z.copy(), None, None
    for k in range(N_STEPS + 1):
        t = k * h
        psi_set = 20 * DEG if t >= 10.0 - 1e-9 else 0.0
        if k:
            if j == BLOCK:
                H, R, j = nh.block(), nr.block(), 0
            psi_m = (psi + P["sh"] * H[j]) % TWO_PI
            r_m = r + P["sr"] * R[j]
            j += 1
        w = P["w"]
        jerk = w * w * w * wrap(psi_set - pd) - P["z2"] * w * w * rd - P["z2"] * w * ad
        pd = pd + h * rd
        rd = np.clip(rd + h * ad, -P["r_lim"], P["r_lim"])
        ad = np.clip(ad + h * jerk, -P["a_lim"], P["a_lim"])
        e = wrap(psi_m - pd)
        uu = (P["T"] * ad + rd) / P["K"] - (P["Kp"] * e + P["Kd"] * (r_m - rd) + P["Ki"] * zi)
        us = np.clip(uu, -P["dmax"], P["dmax"])
        zi = zi + h * e * ((us == uu) | ((uu > 0) == (e > 0)))
        o = np.clip(us, -P["dmax"], P["dmax"])
        et = wrap(psi - psi_set)
        e2, d2 = et * et, d * d
        if pe2 is not None:
            ie2 = ie2 + hh * (e2 + pe2)
            id2 = id2 + hh * (d2 + pd2)
        pe2, pd2 = e2, d2
        if k == N_STEPS:
            break
        X = (psi, r, x3, u, x, y, c, s, d)
        k1 = f(*X, o)
        k2 = f(*[a + hh * b for a, b in zip(X, k1)], o)
        k3 = f(*[a + hh * b for a, b in zip(X, k2)], o)
        k4 = f(*[a + h * b for a, b in zip(X, k3)], o)
        psi, r, x3, u, x, y, c, s, d = [a + h6 * (b1 + 2.0 * (b2 + b3) + b4)
                                        for a, b1, b2, b3, b4 in zip(X, k1, k2, k3, k4)]
    return ie2, id2


@njit(cache=True, inline="always")
def _f(psi, r, x3, u, x, y, c, s, d, o, p):
    a22, a32, b2, b3, cu0, cit0, ck2, dmax, rmax, Td = p[:10]
    dv = min(max((o - d) / Td, -rmax), rmax)
    return (r, a22 * r + x3 + b2 * d, a32 * r + b3 * d, cu0 - cit0 * u - ck2 * d * d, u * c,
            u * s, -(s * r), c * r, dv)


@njit(cache=True, inline="always")
def _rk4(psi, r, x3, u, x, y, c, s, d, us, p):
    """One RK4 step of the plant, the order ``us`` held: the new state."""
    h = p[-1]
    hh, h6 = 0.5 * h, h / 6.0
    k1_ = _f(psi, r, x3, u, x, y, c, s, d, us, p)
    k2_ = _f(psi + hh * k1_[0], r + hh * k1_[1], x3 + hh * k1_[2], u + hh * k1_[3],
             x + hh * k1_[4], y + hh * k1_[5], c + hh * k1_[6], s + hh * k1_[7],
             d + hh * k1_[8], us, p)
    k3_ = _f(psi + hh * k2_[0], r + hh * k2_[1], x3 + hh * k2_[2], u + hh * k2_[3],
             x + hh * k2_[4], y + hh * k2_[5], c + hh * k2_[6], s + hh * k2_[7],
             d + hh * k2_[8], us, p)
    k4_ = _f(psi + h * k3_[0], r + h * k3_[1], x3 + h * k3_[2], u + h * k3_[3],
             x + h * k3_[4], y + h * k3_[5], c + h * k3_[6], s + h * k3_[7],
             d + h * k3_[8], us, p)
    X = (psi, r, x3, u, x, y, c, s, d)
    return (X[0] + h6 * (k1_[0] + 2.0 * (k2_[0] + k3_[0]) + k4_[0]),
            X[1] + h6 * (k1_[1] + 2.0 * (k2_[1] + k3_[1]) + k4_[1]),
            X[2] + h6 * (k1_[2] + 2.0 * (k2_[2] + k3_[2]) + k4_[2]),
            X[3] + h6 * (k1_[3] + 2.0 * (k2_[3] + k3_[3]) + k4_[3]),
            X[4] + h6 * (k1_[4] + 2.0 * (k2_[4] + k3_[4]) + k4_[4]),
            X[5] + h6 * (k1_[5] + 2.0 * (k2_[5] + k3_[5]) + k4_[5]),
            X[6] + h6 * (k1_[6] + 2.0 * (k2_[6] + k3_[6]) + k4_[6]),
            X[7] + h6 * (k1_[7] + 2.0 * (k2_[7] + k3_[7]) + k4_[7]),
            X[8] + h6 * (k1_[8] + 2.0 * (k2_[8] + k3_[8]) + k4_[8]))


@njit(cache=True, inline="always")
def _wrap(a):
    """The angle ``a`` wrapped to [-pi, pi)."""
    return a - TWO_PI * math.floor((a + math.pi) / TWO_PI)


@njit(cache=True, inline="always")
def _pid_step(psi_m, r_m, psi_set, pd, rd, ad, zi, p):
    """One step of the reference model and the PID with its feed-forward and anti-windup, as
    both numba references take it: ``(order, pd, rd, ad, zi)`` after the step."""
    Kp, Kd, Ki, K, T, w, z2, r_lim, a_lim = p[10:19]
    h = p[-1]
    jerk = w * w * w * _wrap(psi_set - pd) - z2 * w * w * rd - z2 * w * ad
    pd = pd + h * rd
    rd = min(max(rd + h * ad, -r_lim), r_lim)
    ad = min(max(ad + h * jerk, -a_lim), a_lim)
    e = _wrap(psi_m - pd)
    uu = (T * ad + rd) / K - (Kp * e + Kd * (r_m - rd) + Ki * zi)
    dmax = p[7]
    us = min(max(uu, -dmax), dmax)
    free = 1.0 if (us == uu) or ((uu > 0) == (e > 0)) else 0.0
    return us, pd, rd, ad, zi + h * e * free


@njit(cache=True, inline="always")
def _draw(K, i, j, B, jb):
    """Noise of run i, draw j: computed in the loop from the run's keys K (counter-based, as
    the engine), or row jb of the pre-drawn block B when K is empty."""
    if K.shape[1] == 0:
        return B[jb, i]
    x, w, ok = fast(K[0, i], j)
    return x if ok else slow(w, K[1, i], j)


def _steps(k0, k1, S, A, M, H, R, KH, KR, j0, p):
    """The numba reference: steps k0..k1-1, runs inner; noise rows from j0 (draw k)."""
    sh, sr, h = p[19:22]
    hh = 0.5 * h
    n = S.shape[1]
    j = j0
    for k in range(k0, k1):
        t = k * h
        psi_set = 20.0 * math.pi / 180.0 if t >= 10.0 - 1e-9 else 0.0
        for i in range(n):
            psi, r, x3, u, x, y, c, s, d = (S[0, i], S[1, i], S[2, i], S[3, i], S[4, i],
                                            S[5, i], S[6, i], S[7, i], S[8, i])
            psi_m = psi + sh * _draw(KH, i, k, H, j)
            psi_m = psi_m - TWO_PI * math.floor(psi_m / TWO_PI)
            r_m = r + sr * _draw(KR, i, k, R, j)
            if k == 0:
                A[0, i], A[1, i], A[2, i], A[3, i] = psi_m, r_m, 0.0, 0.0
            us, A[0, i], A[1, i], A[2, i], A[3, i] = _pid_step(
                psi_m, r_m, psi_set, A[0, i], A[1, i], A[2, i], A[3, i], p)
            et = _wrap(psi - psi_set)
            e2, d2 = et * et, d * d
            if k > 0:
                M[0, i] += hh * (e2 + M[2, i])
                M[1, i] += hh * (d2 + M[3, i])
            M[2, i], M[3, i] = e2, d2
            if k == N_STEPS:
                continue
            X = _rk4(psi, r, x3, u, x, y, c, s, d, us, p)
            for q in range(9):
                S[q, i] = X[q]
        j += 1
    return j


#: the numba reference as numba compiles it by default (``error_model="python"``: every float
#: division checks for zero and may raise, an early exit that keeps LLVM from vectorising)
_numba_steps = njit(cache=True)(_steps)


@njit(cache=True, error_model="numpy")
def _numba_steps_v(k0, k1, X, H, R, p):
    """:func:`_steps_v`; for chunks of KERNEL_CHUNK_RUNS runs with the width a constant (once
    LLVM propagates the test, the rows of each array lie at constant distances: no runtime
    alias checks, too many for it otherwise), as the kernel's sums."""
    if X.shape[1] == KERNEL_CHUNK_RUNS and H.shape[1] == KERNEL_CHUNK_RUNS \
            and R.shape[1] == KERNEL_CHUNK_RUNS:
        _steps_v(k0, k1, X, H, R, p)
    else:
        _steps_v(k0, k1, X, H, R, p)


@njit(cache=True, inline="always", error_model="numpy")
def _steps_v(k0, k1, X, H, R, p):
    """The numba reference written for LLVM's vectoriser (fast-kernel.md's SIMD layout): the
    loop of :func:`_steps` on pre-drawn noise (rows ``k - k0`` of ``H``, ``R``), IEEE division
    (``error_model="numpy"``), no branch in the runs' loop (selects), one state array ``X``
    (rows: the 9 plant states, the reference model and integral, the 4 metric values), so
    that its rows lie at known distances (no runtime alias checks)."""
    sh, sr, h = p[19:22]
    hh = 0.5 * h
    for k in range(k0, k1):
        psi_set = 20.0 * math.pi / 180.0 if k * h >= 10.0 - 1e-9 else 0.0
        first, last = k == 0, k == N_STEPS
        for i in range(X.shape[1]):
            psi, r, x3, u, x, y, c, s, d = (X[0, i], X[1, i], X[2, i], X[3, i], X[4, i],
                                            X[5, i], X[6, i], X[7, i], X[8, i])
            psi_m = psi + sh * H[k - k0, i]
            psi_m = psi_m - TWO_PI * math.floor(psi_m / TWO_PI)
            r_m = r + sr * R[k - k0, i]
            pd = psi_m if first else X[9, i]
            rd = r_m if first else X[10, i]
            ad = 0.0 if first else X[11, i]
            zi = 0.0 if first else X[12, i]
            us, X[9, i], X[10, i], X[11, i], X[12, i] = _pid_step(psi_m, r_m, psi_set, pd, rd,
                                                                  ad, zi, p)
            et = _wrap(psi - psi_set)
            e2, d2 = et * et, d * d
            X[13, i] = X[13, i] if first else X[13, i] + hh * (e2 + X[15, i])
            X[14, i] = X[14, i] if first else X[14, i] + hh * (d2 + X[16, i])
            X[15, i], X[16, i] = e2, d2
            Y = (psi, r, x3, u, x, y, c, s, d)
            Z = _rk4(psi, r, x3, u, x, y, c, s, d, us, p)
            for q in range(9):   # the state after the last step is not used: kept
                X[q, i] = Y[q] if last else Z[q]


def _keys(n, name):
    ks = [run_key(s, name) for s in range(n)]
    return np.array([ks, [retry_key(k) for k in ks]], np.uint64)


def numba_reference(n, P, inloop=True, vec=False):
    """The numba reference, in chunks of the engine's KERNEL_CHUNK_RUNS runs (a step's arrays
    stay in the cache); ``inloop``: noise computed in the loop, run by run (the engine's
    counter-based normals), else filled for a block of ``DRAW_BLOCK`` steps of the chunk by
    the compiled fill (``NormalBlocks``, the same numbers) and read from it; ``vec``: the loop
    written for the vectoriser (:func:`_numba_steps_v`, noise pre-drawn)."""
    U0 = get_ship("fuji").U0
    p = tuple(float(v) for v in P.values())
    none = np.zeros((2, 0), np.uint64)
    KH, KR, z = _keys(n, "heading"), _keys(n, "rate"), np.zeros((1, 1))
    J = np.empty((2, n))
    for a in range(0, n, KERNEL_CHUNK_RUNS):
        b = min(n, a + KERNEL_CHUNK_RUNS)
        X = np.zeros((17, b - a))
        X[3], X[6] = U0, 1.0
        S, A, M = X[:9].copy(), X[9:13].copy(), X[13:].copy()
        if inloop:
            _numba_steps(0, N_STEPS + 1, S, A, M, z, z, KH[:, a:b].copy(), KR[:, a:b].copy(),
                         0, p)
        else:
            nh = NormalBlocks(range(a, b), "heading", block=DRAW_BLOCK)
            nr = NormalBlocks(range(a, b), "rate", block=DRAW_BLOCK)
            for k in range(0, N_STEPS + 1, DRAW_BLOCK):
                for nb in (nh, nr):
                    nb.i = nb.block
                    nb.next()
                k1 = min(N_STEPS + 1, k + DRAW_BLOCK)
                if vec:
                    _numba_steps_v(k, k1, X, nh.time_major, nr.time_major, p)
                else:
                    _numba_steps(k, k1, S, A, M, nh.time_major, nr.time_major, none, none, 0,
                                 p)
        J[:, a - 0:b] = X[13:15] if vec else M[:2]
    return J[0], J[1]


def cpu(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def fmt(label, n, ts):
    rates = sorted(n * N_STEPS / t / 1e6 for t in ts)
    return (f"  {label:<44} {statistics.median(rates):6.2f} M run-steps/s per core "
            f"(range {rates[0]:.2f}-{rates[-1]:.2f}; CPU s {', '.join(f'{t:.2f}' for t in ts)})")


_SCALING_CHILD = """
import sys, time
sys.path.insert(0, 'src'); sys.path.insert(0, 'bench')
from kernel import scenario
from coursekeeper.engine import simulate_batch
from coursekeeper.models import get_ship
from coursekeeper.autopilots.registry import make_autopilot
s = get_ship('fuji'); a = make_autopilot('pid', s)
simulate_batch(s, a, scenario(), seeds=range(4), metrics_only=True)   # kernel from the cache
print('ready', flush=True)
sys.stdin.readline()
w0, t0 = time.time(), time.process_time()
m = simulate_batch(s, a, scenario(), seeds=range(int(sys.argv[1]), int(sys.argv[2])),
                   metrics_only=True)
assert m["kernel"] == "numba"
print(time.process_time() - t0, w0, time.time())
"""

#: the machine's own 1 -> 2 core scaling, measured in the same rounds: a compiled loop of
#: independent multiply-adds over an array that stays in L1 (vectorised, no memory traffic, no
#: allocation), sized to about the kernel's CPU time for the same N.  What the kernel cannot
#: beat on this machine; a kernel well below it would be limited by its own memory or Python.
_SCALING_REFERENCE = """
import sys, time
import numpy as np
from numba import njit
@njit(error_model="numpy")
def work(a, reps):
    for _ in range(reps):
        for i in range(a.size):
            a[i] = a[i] * 0.999999 + 1e-7
    return a.sum()
a = np.ones(2048)
work(a, 1)
print('ready', flush=True)
sys.stdin.readline()
w0, t0 = time.time(), time.process_time()
work(a, 1400 * (int(sys.argv[2]) - int(sys.argv[1])))
print(time.process_time() - t0, w0, time.time())
"""


def scaling(n, child=_SCALING_CHILD):
    """One process of n runs, then two processes of n/2 at once (the kernel, FUJI/PID, or the
    machine reference ``_SCALING_REFERENCE`` of about the same work):
    ``(wall_one, wall_two, cpu_one, cpu_two_sum)``.  Each process loads the kernel, says it
    is ready and waits; all are started together; wall time from the first start to the
    last end of the batches (imports and loading excluded), CPU as each measured its batch."""
    root = Path(__file__).resolve().parents[1]

    def run(ranges):
        ps = [subprocess.Popen([sys.executable, "-c", child, str(a), str(b)], cwd=root,
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
              for a, b in ranges]
        for q in ps:
            if q.stdout.readline().strip() != "ready":
                raise RuntimeError("a scaling process failed to start")
        for q in ps:
            q.stdin.write("go\n")
            q.stdin.flush()
        outs = [q.communicate()[0].split() for q in ps]
        if any(q.returncode for q in ps):
            raise RuntimeError("a scaling process failed")
        cpu_s = sum(float(o[0]) for o in outs)
        return max(float(o[2]) for o in outs) - min(float(o[1]) for o in outs), cpu_s

    one, c1 = run([(0, n)])
    two, c2 = run([(0, n // 2), (n // 2, n)])
    return one, two, c1, c2


def print_scaling(n, rounds):
    """The 1 -> 2 core scaling, rounds interleaved (kernel, then the machine reference, in
    every round): speed-up of the wall time (the work of one core spread over two) and the CPU
    time of the two halves against the whole."""
    res, ref = [], []
    for _ in range(rounds):
        res.append(scaling(n))
        ref.append(scaling(n, _SCALING_REFERENCE))
    print(f"scaling (kernel, FUJI/PID, {n} runs x {N_STEPS} steps): one process of {n} runs "
          f"vs two of {n // 2} at once; {rounds} rounds, each followed by the machine reference "
          f"(a compiled L1-resident multiply-add loop of about the same CPU time)")
    for (one, two, c1, c2), (r1, r2, _, _) in zip(res, ref):
        print(f"  wall {one:.2f} s vs {two:.2f} s ({one / two:.2f}x); CPU {c1:.2f} s vs "
              f"{c2:.2f} s (sum of two); reference wall {r1:.2f} s vs {r2:.2f} s ({r1 / r2:.2f}x)")
    for label, rs in (("kernel", res), ("machine reference", ref)):
        sp = sorted(one / two for one, two, _, _ in rs)
        cr = sorted(c2 / c1 for _, _, c1, c2 in rs)
        print(f"  {label}: speed-up 1 -> 2 cores (wall) median {statistics.median(sp):.2f}x "
              f"(range {sp[0]:.2f}-{sp[-1]:.2f}; goal >= 1.8); CPU two halves / one whole "
              f"median {statistics.median(cr):.2f}")
    print(f"  load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (a clean "
          f"measurement needs an otherwise idle machine)")


def compile_times():
    """CPU seconds of a first kernel run in a fresh process: empty cache, then warm cache."""
    root = Path(__file__).resolve().parents[1]
    code = ("import time; t0 = time.process_time(); import sys; sys.path.insert(0, 'src');"
            "from coursekeeper.engine import simulate, Scenario;"
            "from coursekeeper.models import get_ship;"
            "from coursekeeper.autopilots.registry import make_autopilot;"
            "s = get_ship('fuji'); simulate(s, make_autopilot('pid', s), Scenario(duration=10.0),"
            " metrics_only=True, kernel='numba'); print(time.process_time() - t0)")
    out = []
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        for _ in range(2):
            r = subprocess.run([sys.executable, "-c", code], cwd=root, env=env, check=True,
                               capture_output=True, text=True)
            out.append(float(r.stdout.split()[-1]))
    return out


REFS = {"numpy reference (noise: engine's streams)": lambda n, P: numpy_reference(n, P, "rng"),
        "numpy reference (noise: PCG64 per run)": lambda n, P: numpy_reference(n, P, "pcg64"),
        "numba reference (noise in the loop)": lambda n, P: numba_reference(n, P, True),
        "numba reference (noise pre-drawn)": lambda n, P: numba_reference(n, P, False),
        "numba reference, vectorised (noise pre-drawn)":
            lambda n, P: numba_reference(n, P, False, True)}


def fuji_rounds(n, n_np, rounds, ship, ap, sc, P):
    times = {k: [] for k in list(REFS) + ["engine, kernel", "engine, numpy path"]}
    out = {"loads": []}
    for _ in range(rounds):
        out["loads"].append(os.getloadavg())
        for k, fn in REFS.items():
            t, out[k] = cpu(lambda fn=fn: fn(n, P))
            times[k].append(t)
        t, out["engine, kernel"] = cpu(lambda: simulate_batch(ship, ap, sc, seeds=range(n),
                                                              metrics_only=True))
        times["engine, kernel"].append(t)
        t, out["engine, numpy path"] = cpu(lambda: simulate_batch(
            ship, ap, sc, seeds=range(n_np), metrics_only=True, kernel="numpy"))
        times["engine, numpy path"].append(t)
    return times, out


def report_fuji(n, n_np, rounds, times, out):
    m, m_np = out["engine, kernel"], out["engine, numpy path"]
    assert m["kernel"] == "numba", m["kernel"]
    print(f"kernel: FUJI + PID (reference model), noise, RK4 0.1 s, {n} runs x {N_STEPS} steps, "
          f"metrics only; {rounds} rounds interleaved, CPU time; load average (1/5/15 min) "
          f"at the start of each round: " + ", ".join("/".join(f"{v:.2f}" for v in ld)
                                                      for ld in out["loads"])
          + f"; now {os.getloadavg()[0]:.2f}")
    for k, ts in times.items():
        print(fmt(k, n_np if k == "engine, numpy path" else n, ts))
    med = {k: statistics.median(ts) / (n_np if k == "engine, numpy path" else n)
           for k, ts in times.items()}
    kern = med["engine, kernel"]
    np_ref = min(v for k, v in med.items() if k.startswith("numpy reference"))
    nb_ref = min(v for k, v in med.items() if k.startswith("numba reference"))
    per_round = sorted(min(times[k][r] for k in times if k.startswith("numpy reference"))
                       / times["engine, kernel"][r] for r in range(rounds))
    print(f"  engine kernel / numpy reference (the faster), per round: min/median/max "
          f"{per_round[0]:.2f}/{statistics.median(per_round):.2f}/{per_round[-1]:.2f}x")
    print(f"  engine kernel / numpy reference (the faster) = {np_ref / kern:.2f}x   (goal >= 2);"
          f" / numba reference (the faster) = {nb_ref / kern:.2f}x; / engine numpy path = "
          f"{med['engine, numpy path'] / kern:.2f}x")
    rho = 4.0
    J = {k: 0.5 * (v[0] + rho * v[1]) for k, v in out.items() if k in REFS}
    rel = lambda a, b: float(np.max(np.abs(np.asarray(a) - b) / np.abs(b)))
    ref = J["numpy reference (noise: engine's streams)"]
    print("  agreement (J relative to the numpy reference on the engine's streams): " + "; ".join(
        f"{k} {rel(v, ref):.1e}" for k, v in J.items()
        if k != "numpy reference (noise: engine's streams)" and "PCG64" not in k)
        + f"; engine kernel {rel(m['J'], ref):.1e}; engine kernel vs numpy path (first "
        f"{n_np} runs) {rel(m['J'][:n_np], np.asarray(m_np['J'])):.1e}")


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    n = int(args[0]) if args else 10_000
    rounds = int(args[1]) if len(args) > 1 else 3
    if "--scaling" in sys.argv:
        print_scaling(n, rounds)
        return
    sc = scenario()
    ship = get_ship("fuji")
    ap = make_autopilot("pid", ship)
    P = _params(ship, ap)
    simulate_batch(ship, ap, sc, seeds=range(4), metrics_only=True)   # compile / load
    for inloop, vec in ((True, False), (False, False), (False, True)):
        numba_reference(4, P, inloop, vec)
    n_np = min(n, max(1000, n // 10))
    times, out = fuji_rounds(n, n_np, rounds, ship, ap, sc, P)
    report_fuji(n, n_np, rounds, times, out)
    # the Mariner
    mar = get_ship("mariner")
    ap_m = make_autopilot("pid", mar)
    simulate_batch(mar, ap_m, sc, seeds=range(4), metrics_only=True)
    tk, tn = [], []
    for _ in range(rounds):
        tk.append(cpu(lambda: simulate_batch(mar, ap_m, sc, seeds=range(n),
                                             metrics_only=True))[0])
        tn.append(cpu(lambda: simulate_batch(mar, ap_m, sc, seeds=range(n_np), metrics_only=True,
                                             kernel="numpy"))[0])
    print(f"mariner (nonlinear 3-DOF) + PID, the same scenario; load average "
          f"{'/'.join(f'{v:.2f}' for v in os.getloadavg())}:")
    print(fmt("engine, kernel", n, tk))
    print(fmt("engine, numpy path", n_np, tn))
    ratio = statistics.median(tn) / n_np / (statistics.median(tk) / n)
    print(f"  kernel / numpy path = {ratio:.2f}x")
    if "--no-scaling" not in sys.argv:
        print_scaling(n, 1)
    cold, warm = compile_times()
    print(f"first call in a fresh process (import + kernel + 100 steps), CPU s: empty cache "
          f"{cold:.2f}, cache on disk {warm:.2f}")


if __name__ == "__main__":
    main()
