"""The compiled kernel of the engine: which runs it takes, and its driver.

:func:`plan` says whether every block of a run has a compiled form -- the ship (Nomoto 1st
and 2nd order, Norrbin with constant coefficients, the Mariner), its steering gear, the
sensors, the autopilot (PID with or without its reference model and rate filter, state
feedback, the full-state LQR, the observer-based LQR and the LQG with or without its wave
filter, each with or without integral action) and the metrics -- and
returns a :class:`Plan`, or the reason why not (the engine then runs its numpy path, which
stays the reference, and says so in the result's ``kernel`` field).  :func:`run_log` and
:func:`run_metrics` run the plan for a list of seeds (one run is a batch of one); the loop
computes the sensor noise itself, draw by draw, from the same counter-based per-run streams as
the numpy path (:mod:`coursekeeper.rng`), so that the numbers do not depend on the path or on
the batch.

The loop itself is :mod:`coursekeeper.kernel._loop` (numba, ``cache=True``: compiled once
per machine and kept in numba's cache, ``NUMBA_CACHE_DIR`` or ``__pycache__`` next to the
module).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from ..autopilots.base import Autopilot
from ..autopilots.lqr import LQG, LQGWaveFilter, LQRFullState, LQRObserver
from ..autopilots.pid import PID
from ..autopilots.statefeedback import StateFeedback
from ..metrics import REVERSAL_DEG, MetricsAccumulator
from ..models.base import ShipModel
from ..models.mariner import Mariner
from ..models.nomoto import Nomoto1, Nomoto2
from ..models.norrbin import Norrbin
from ..reference import SCHEDULE_EPS, ReferenceModel3, index_at
from ..rng import run_keys
from ..steering import SteeringGear
from ..units import DEG

#: samples per metrics block (the numpy batch path's: engine._Log)
METRICS_BLOCK = 32
#: plant steps per call of the loop between progress reports
CALL_STEPS = 100_000

#: environment variable that switches the kernel off (``0``): every run takes the numpy path
ENV_SWITCH = "COURSEKEEPER_KERNEL"

_MARINER_KEYS = ("Xu Xuu Xuuu Xvv Xrr Xrv Xdd Xudd Xvd Xuvd "
                 "Yv Yr Yvvv Yvvr Yvu Yru Yd Yddd Yud Yuud Yvdd Yvvd Y0 Y0u Y0uu "
                 "Nv Nr Nvvv Nvvr Nvu Nru Nd Nddd Nud Nuud Nvdd Nvvd N0 N0u N0uu").split()


@dataclass
class Plan:
    """What the loop needs of one scenario (plain arrays); made by :func:`plan`."""

    ship: int
    ap: int
    s0: list
    SP: np.ndarray
    MK: np.ndarray
    GP: np.ndarray
    PS: np.ndarray
    AP: np.ndarray
    APW: np.ndarray
    APX: np.ndarray
    IVX: np.ndarray
    n_ap_rows: int
    ix: tuple
    m_ctrl: int
    p_h: int
    p_r: int
    every: int
    n_steps: int
    h: float
    ts: np.ndarray
    courses: np.ndarray
    noisy_h: bool
    noisy_r: bool
    dmax: float


def enabled() -> bool:
    """False if the environment variable ``COURSEKEEPER_KERNEL=0`` switches the kernel off."""
    return os.environ.get(ENV_SWITCH, "1") not in ("0", "no", "off", "false")


def _floats(*vals: Any) -> bool:
    return all(np.ndim(v) == 0 for v in vals)


def _ship(ship: Any, sc: Any) -> tuple[int, np.ndarray, np.ndarray] | str:
    """``(code, SP, MK)`` of a built-in ship model, or why it has none."""
    env = sc.env
    dw, cx, cy = env.delta_w, env.cx, env.cy
    if not _floats(*env):
        return "environment values are arrays over runs"
    if env.psi_w != 0.0 or env.r_w != 0.0:
        return "a constant first-order wave motion in Scenario.env"
    flag = lambda v: 0.0 if (v.__class__ is float and v == 0.0) else 1.0
    SP = np.zeros(60)
    SP[6:12] = (flag(dw), float(dw), flag(cx), float(cx), flag(cy), float(cy))
    kind = type(ship)
    if kind in (Nomoto1, Nomoto2, Norrbin):
        if kind is Norrbin and ship.follow_speed:
            return "a Norrbin ship whose coefficients follow its speed"
        if env.X_w != 0.0 or env.Y_w != 0.0 or env.N_w != 0.0:
            return "body-frame environmental forces on a 1-DOF ship"
        vals = [ship._c_u0, ship._c_it0, ship._c_k1, ship._c_k2, float(ship._has_k1),
                float(ship._has_k2)]
        if kind is Nomoto1:
            model, code = [ship.K, ship.T], 1
        elif kind is Nomoto2:
            model, code = [ship._a22, ship._b2, ship._a32, ship._b3], 2
        else:
            model, code = [ship.K, ship.T, ship.n1, ship.n3], 3
        if not _floats(*vals, *model):
            return "ship parameters vary over runs"
        SP[0:6] = vals
        SP[12:12 + len(model)] = model
        return code, SP, np.zeros(1)
    if kind is Mariner:
        if env.X_w != 0.0 or env.Y_w != 0.0 or env.N_w != 0.0:
            return "body-frame environmental forces (wind) on the Mariner"
        SP[12:19] = (ship.L_m, ship.U0, ship.m11, ship._i22, ship._i23, ship._i32, ship._i33)
        return 4, SP, np.array([ship.coef[k] for k in _MARINER_KEYS], dtype=float)
    return f"ship model {kind.__name__} has no compiled form"


def _autopilot(ap: Any, ship: ShipModel) -> tuple | str:
    """``(code, AP, APW, APX, IVX, rows)`` of a built-in autopilot, or why it has none."""
    kind = type(ap)
    if kind is PID:
        if ap.schedule is not None:
            return "a speed-scheduled PID"
        if ap.kf is not None:
            return "a PID on a Kalman filter's estimates"
        ref: Any = ap.ref
        if ref is not None and type(ref) is not ReferenceModel3:
            return f"a PID with the reference {type(ref).__name__}"
        has = ref is not None
        w = z2 = r_mx = a_mx = T = 0.0
        K = 1.0
        if ref is not None:
            w, z2, r_mx, a_mx = ref.omega, 2.0 * ref.zeta + 1.0, ref.r_max, ref.a_max
            K, T = ap.K, ap.T
        vals = [ap.Kp, ap.Kd, ap.Ki, ap.delta_max, float(has), w, z2, r_mx, a_mx, K, T,
                ap._a_f, ap.dt, float(ap.Ki > 0.0)]
        if not _floats(*vals):
            return "PID parameters vary over runs"
        return (1, np.array(vals, float), np.zeros(1), np.zeros(1, np.int64),
                np.array([1, 0, 5, 6], np.int64), 8)
    if kind is StateFeedback:
        if len(ap.W) > 4:
            return "state feedback on more than two true states"
        return (2, np.zeros(1), np.asarray(ap.W, float), _index2(ap.extra),
                np.array([0], np.int64), 1)
    if kind is LQRFullState:
        if ap.schedule is not None or ap.ref is not None:
            return "a scheduled LQR or one with a preset rate of turn"
        W = np.asarray(ap.W, float)
        if len(ap.x_index) != len(W) - 2 or len(W) > 4:
            return "LQR gains that are not (e, r, true states)"
        has = ap.W_I is not None
        W_I = float(ap.W_I) if has else 0.0
        lim = ap.delta_max / abs(ap.W_I) if has else 0.0
        return (3, np.array([float(has), W_I, lim, ap.dt]), W, _index2(ap.x_index),
                np.array([0, 1], np.int64), 2)
    if kind in (LQG, LQGWaveFilter, LQRObserver):
        return _estimator(ap, kind)
    return f"autopilot {kind.__name__} has no compiled form"


def _estimator(ap: Any, kind: type) -> tuple | str:
    """LQG (with or without the wave filter) and the observer-based LQR: their matrices."""
    if ap.schedule is not None or ap.ref is not None:
        return f"a scheduled {ap.name} or one with a preset rate of turn"
    has = ap.W_I is not None
    W_I = float(ap.W_I) if has else 0.0
    lim = ap.delta_max / abs(ap.W_I) if has else 0.0
    if kind is LQRObserver:
        Phi = np.asarray(ap.Phi, float)
        vecs = [ap.gE, ap.gF, ap.P0, np.asarray(ap.T, float)[:, 0]]
        V, measured, code = float(ap.V), float(ap.z0 == "measured"), 5
    else:
        Phi = np.asarray(ap.Phi_k, float)
        vecs = [ap.L, ap.c, ap.Wx, ap.Gam]
        V, measured, code = 0.0, 0.0, 4
    p = Phi.shape[0]
    if Phi.shape != (p, p) or any(np.shape(v) != (p,) for v in vecs):
        return f"{ap.name} matrices that vary over runs"
    APW = np.concatenate([Phi.ravel()] + [np.asarray(v, float) for v in vecs])
    AP = np.array([p, float(has), W_I, lim, ap.dt, ap.delta_max, V, measured])
    ivx = [0, 1, 2]
    if kind is LQGWaveFilter:
        ivx += [4 + ap.i_psi_w, 4 + ap.i_b]
    return code, AP, APW, np.zeros(2, np.int64), np.array(ivx, np.int64), 4 + p


def _index2(ix: Sequence[int]) -> np.ndarray:
    """Up to two state indices, padded (the loop reads two)."""
    return np.array((list(ix) + [0, 0])[:2], np.int64)


def _multiple(a: float, b: float) -> int | None:
    m = int(round(a / b))
    return m if m >= 1 and abs(m * b - a) <= 1e-9 * max(1.0, a) else None


def plan(ship: ShipModel, ap: Autopilot, sc: Any) -> Plan | str:
    """The kernel's plan of a run of ``ship`` with ``ap`` in scenario ``sc``, or the reason
    (a short sentence) why the run takes the numpy path."""
    if not enabled():
        return f"switched off ({ENV_SWITCH}=0)"
    if sc.disturbance is not None:
        return "a time-varying disturbance (seaway, wind)"
    if sc.course_source is not None:
        return "a course source (track guidance)"
    if sc.log_states:
        return "log_states"
    if not _floats(sc.psi0, sc.r0, sc.u0 if sc.u0 is not None else 0.0, sc.delta0):
        return "initial conditions vary over runs"
    if sc.n_steps // sc.log_every < 2:
        return "fewer than three logged samples"
    s = _ship(ship, sc)
    if isinstance(s, str):
        return s
    a = _autopilot(ap, ship)
    if isinstance(a, str):
        return a
    gear = sc.steering or SteeringGear.of(ship)
    m_ctrl = _multiple(ap.dt, sc.dt)
    hs, rs = sc.heading_sensor, sc.rate_sensor
    p_h = _multiple(hs.period, ap.dt) if hs.period > 0 else 1
    p_r = _multiple(rs.period, ap.dt) if rs.period > 0 else 1
    if m_ctrl is None or p_h is None or p_r is None:
        return "sample periods that are not whole multiples (the engine names them)"
    ship_code, SP, MK = s
    ap_code, AP, APW, APX, IVX, rows = a
    n = ship.n_states
    one_dof = type(ship).speed is ShipModel.speed
    ix = (ship.i_psi, ship.i_r, ship.i_u, ship.i_x, ship.i_y, n, int(one_dof))
    s0 = [float(v) for v in ship.initial_state(sc.psi0, sc.r0, sc.u0)] + [float(sc.delta0)]
    return Plan(ship_code, ap_code, s0, SP, MK,
                np.array([gear.delta_max, gear.delta_rate_max, gear.T_delta, gear.dead_band]),
                np.array([hs.sigma, hs.bias, hs.quantum, rs.sigma, rs.bias, rs.quantum], float),
                AP, APW, APX, IVX, rows, ix, m_ctrl, p_h, p_r, sc.log_every, sc.n_steps,
                float(sc.dt), np.array([float(t) for t, _ in sc.course_changes]),
                np.array([float(p) for _, p in sc.course_changes]), hs.noisy, rs.noisy,
                float(gear.delta_max))


def _keys(seeds: Sequence[int], name: str, on: bool) -> np.ndarray:
    """The runs' keys (row 0) and retry keys (row 1) of a sensor's counter-based normals
    (:func:`coursekeeper.rng.run_key`), uint64 ``(2, n_runs)``; ``(2, 1)`` when it has no
    noise."""
    if not on:
        return np.zeros((2, 1), np.uint64)
    return np.array(run_keys(seeds, name), np.uint64)


def _setup(p: Plan, seeds: Sequence[int]) -> dict:
    from . import _loop as L
    N = len(seeds)
    S = np.empty((len(p.s0), N))
    for j, v in enumerate(p.s0):
        S[j] = v
    I = np.zeros(9, np.int64)
    ic = index_at(list(p.ts), 0.0)
    F = np.array([p.courses[ic], p.ts[ic + 1] - SCHEDULE_EPS if ic + 1 < len(p.ts) else np.inf])
    I[L.I_IC] = ic
    I[L.I_FIRSTBLK] = 1
    return dict(N=N, S=S, I=I, F=F, A=np.zeros((p.n_ap_rows, N)), PSIM=np.zeros(N),
                RM=np.zeros(N), DC=np.zeros(N), DCS=np.zeros(N),
                kh=_keys(seeds, "heading", p.noisy_h), kr=_keys(seeds, "rate", p.noisy_r))


def _drive(p: Plan, st: dict, mode: int, LOG: np.ndarray, M: np.ndarray, LEGS: np.ndarray,
           blk: int, FP: np.ndarray,
           progress: Callable[[float], None] | None, chunk: int) -> None:
    from . import _loop as L
    ix = p.ix
    CFG = np.array([p.m_ctrl, p.p_h, p.p_r, p.every, int(p.noisy_h), int(p.noisy_r), mode, blk,
                    p.n_steps, ix[0], ix[1], ix[2], ix[3], ix[4], ix[5], ix[6]], np.int64)
    I = st["I"]
    k, end = 0, p.n_steps + 1
    while k < end:
        k_stop = min(end, (k // chunk + 1) * chunk)
        k = L.advance(k, k_stop, p.ship, p.ap, CFG, FP, I, st["F"], st["S"], st["A"],
                      st["PSIM"], st["RM"], st["DC"], st["DCS"], p.SP, p.MK, p.GP, p.PS, p.AP,
                      p.APW, p.APX, p.IVX, p.ts, p.courses, st["kh"], st["kr"], LOG, M, LEGS,
                      np.asarray(st.get("tch", p.ts)))
        if progress is not None:
            progress(min(1.0, k_stop / end))


def run_log(p: Plan, seeds: Sequence[int], n_sig: int,
            progress: Callable[[float], None] | None = None,
            chunk: int = CALL_STEPS) -> np.ndarray:
    """The log of the runs: ``(n_sig, n_runs, n_t)`` (signals in the engine's order:
    PLANT_SIGNALS, then the autopilot's internals; ``LOG[j]`` is signal ``j`` of every run,
    as a result holds it: no copy)."""
    st = _setup(p, seeds)
    n_t = p.n_steps // p.every + 1
    LOG = np.empty((n_sig, st["N"], n_t))
    FP = np.array([p.h, p.every * p.h, 0.0, 0.0, 1.0, p.dmax])
    z = np.zeros((1, 1))
    _drive(p, st, 0, LOG, z, np.zeros((1, 1, 1)), METRICS_BLOCK, FP, progress, chunk)
    return LOG


def run_metrics(p: Plan, seeds: Sequence[int], acc: MetricsAccumulator, single: bool,
                progress: Callable[[float], None] | None = None,
                chunk: int = CALL_STEPS) -> tuple:
    """Fill the metrics accumulator ``acc`` (set up for the run's schedule, band, rho, U0) as
    if it had been fed the logged samples; returns the last logged sample ``(t, psi, psi_set,
    delta, u, r, x, y)`` of the first run."""
    from . import _loop as L
    st = _setup(p, seeds)
    N = st["N"]
    tch = np.array(acc.t_changes, float)
    st["tch"] = tch
    M = np.zeros((L.N_METRIC_ROWS, L.MW if N <= L.MW_RUNS else N))
    LEGS = np.zeros((len(tch), L.N_LEG_ROWS, N))
    h_log = (p.every * p.h) - 0.0
    FP = np.array([p.h, h_log, acc.band, REVERSAL_DEG * DEG, acc.U0, p.dmax])
    _drive(p, st, 1, np.zeros((1, 1, 1)), M, LEGS, METRICS_BLOCK, FP, progress, chunk)
    M = M[:, :N]
    one = (lambda a: float(a[0])) if single else (lambda a: a.copy())
    acc.t_first, acc.h = 0.0, h_log
    k_last = (p.n_steps // p.every) * p.every
    acc.t_last = k_last * p.h
    acc.n = p.n_steps // p.every + 1
    acc.i_e2, acc.i_d2 = one(M[L.M_E2]), one(M[L.M_D2])
    acc.i_sig, acc.i_extra = one(M[L.M_SIG]), one(M[L.M_EX])
    acc.mu, acc.mu_max = one(M[L.M_MU]), one(M[L.M_MUMAX])
    acc.e_max, acc.d_max, acc.travel = one(M[L.M_EMAX]), one(M[L.M_DMAX]), one(M[L.M_TRAVEL])
    n_rev: Any = int(M[L.M_RN, 0]) if single else M[L.M_RN].copy()
    acc.rev = (one(M[L.M_RD]), one(M[L.M_REXT]), one(M[L.M_RLO]), one(M[L.M_RHI]), n_rev)
    legs: list = []
    for li in range(len(tch)):
        if LEGS[li, L.L_SEEN, 0] == 0.0:
            legs.append(None)
            continue
        end_out = LEGS[li, L.L_ENDOUT] != 0.0
        legs.append({"t0": float(LEGS[li, L.L_T0, 0]), "turn": one(LEGS[li, L.L_TURN]),
                     "over": one(LEGS[li, L.L_OVER]), "last_out": one(LEGS[li, L.L_LASTOUT]),
                     "end_out": bool(end_out[0]) if single else end_out})
    acc.legs = legs
    return (acc.t_last,) + tuple(float(v) for v in M[L.M_F0:L.M_F0 + 7, 0])
