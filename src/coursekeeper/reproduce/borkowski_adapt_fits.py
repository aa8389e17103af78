"""A study of Borkowski's adaptation (not in the report): which fit of the closed-loop data gives
the model the knowledge base needs.  Batch fits of the logs of the 90/90 experiment (state-
variable filter, one time scale, a lead, output error) against the trial fit, each fit's KB
steering the same experiment; ``python -m coursekeeper.reproduce.borkowski_adapt`` prints the
table (docs/borkowski.md).
"""
from __future__ import annotations

import math

import numpy as np

from ..engine import simulate
from ..kb.autopilots import default_reference
from ..kb.factories import make_fl_adaptive, make_kb_hybrid
from ..kb.model import RBFYaw, f_error, fit_rbf
from ..kb.trial import identified_model
from ..models import get_ship
from ..units import DEG
from .borkowski_adapt_report import _f
from .borkowski_adapt_runs import _kb, _run, _scaled, _scenario, _settle
from .borkowski_adapt_spiral import F_SPAN


def _lowpass(u, tau: float, h: float, n: int = 1):
    """``u`` (along axis 0) through ``n`` first-order lags ``1/(1 + tau s)`` (exact for an
    input held over each sample period ``h``)."""
    from scipy.signal import lfilter
    a = math.exp(-h / tau)
    for _ in range(n):
        u = lfilter([1.0 - a], [1.0, -a], u, axis=0)
    return u


def svf_fit(r: np.ndarray, d: np.ndarray, h: float, basis: RBFYaw, tau: float,
            n: int) -> RBFYaw:
    """Idea (a): the state-variable-filter fit, ``L r' = theta^T L xi(r) + b L delta`` with
    ``L = 1/(1 + tau s)^n`` on every signal (``L r' = (L_{n-1} r - L_n r)/tau``): the
    equation error weighted towards the frequencies below ``1/tau``."""
    from ..kb.model import rbf_features, ridge_ls
    y = ((_lowpass(r, tau, h, n - 1) if n > 1 else r) - _lowpass(r, tau, h, n)) / tau
    X = np.column_stack([_lowpass(rbf_features(r, basis.centres, basis.sigma), tau, h, n),
                         _lowpass(d, tau, h, n)])
    k = int(5 * n * tau / h)            # the filters' start-up
    w = ridge_ls(X[k:], y[k:])
    return RBFYaw(basis.centres, basis.sigma, w[:-1], float(w[-1]))


def _scale_fit(r, d, h, prior: RBFYaw) -> RBFYaw:
    """Idea (b), the static map kept: ``r' = c (f_prior(r) + b_prior delta)``, one time scale
    ``c`` fitted (the halved and doubled models differ from the trial fit by just that)."""
    from ..kb.model import window_regressors
    X, y = window_regressors(r, d, h, max(1, int(round(2.0 / h))), prior.centres, prior.sigma)
    x = X @ prior.params()
    return _scaled(prior, float(x @ y / (x @ x)))


def _lead_fit(r, d, h, Tn: float, Td: float) -> RBFYaw:
    """Idea (c): the rudder through the lead-lag ``(1 + Tn s)/(1 + Td s)`` before the fit, so
    that a Nomoto-2 ship (``Tn = T3, Td = T2``) looks first order from it."""
    return fit_rbf(r, Tn / Td * d + (1.0 - Tn / Td) * _lowpass(d, Td, h), h)


def _free_lead_fit(r, d, h, basis: RBFYaw, Td: float) -> RBFYaw:
    """Idea (b'), a second rudder regressor: ``r' = theta^T xi + b1 delta + b2 L delta`` with
    ``L = 1/(1 + Td s)``; the KB gets the low-frequency gain ``b1 + b2``."""
    from ..kb.model import ridge_ls, window_means, window_regressors
    n_win = max(1, int(round(2.0 / h)))
    X, y = window_regressors(r, d, h, n_win, basis.centres, basis.sigma)
    w = ridge_ls(np.column_stack([X, window_means(_lowpass(d, Td, h), n_win)]), y)
    return RBFYaw(basis.centres, basis.sigma, w[:-2], float(w[-2] + w[-1]))


def _oe_fit(r, d, h, prior: RBFYaw, horizon_s: float = 20.0, every_s: float = 10.0) -> RBFYaw:
    """Output error: ``theta, b`` that best simulate ``r`` over ``horizon_s`` from every
    ``every_s`` (Euler at ``h``, measured rudder), from the prior (scipy least_squares)."""
    from scipy.optimize import least_squares

    from ..kb.model import rbf_features
    N = int(horizon_s / h)
    starts = np.arange(0, r.size - N - 1, int(every_s / h))
    meas = r[starts[None, :] + np.arange(N)[:, None]]
    sc = 1e-3

    def resid(p):
        th, b = p[:-1] * sc, p[-1] * sc
        rh, out = r[starts].copy(), np.empty((N, starts.size))
        for k in range(N):
            out[k] = rh
            rh = rh + h * (rbf_features(rh, prior.centres, prior.sigma) @ th + b * d[starts + k])
        return ((out - meas) / DEG).ravel()

    w = least_squares(resid, prior.params() / sc, max_nfev=60).x * sc
    return RBFYaw(prior.centres, prior.sigma, w[:-1], float(w[-1]))


def id_variants(n_legs: int = 4) -> dict:
    """Fits of the Mariner's closed-loop data by several identification ideas (issue 9 item 3),
    each against the trial fit: b and f errors on the logs of the 90/90 experiment steered by
    KBs on the trial fit ×1 / ×0.5 / ×2 (identification off, no dither), and the gains of a KB
    built on the fit of the correct-model KB's log.  Batch fits: what an on-line identifier
    with the same regression converges to over its memory.  Measured once for
    docs/borkowski.md §8 (``python -m coursekeeper.reproduce.borkowski_adapt``)."""
    from ..steering import SteeringGear
    ship = get_ship("mariner")
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    trial = identified_model(ship, gear, seed=0)
    fl_opts = {"ref": default_reference()}
    sc = _scenario(gear, n_legs)
    fl_s = _settle(simulate(ship, make_fl_adaptive(ship, {"gear": gear, **fl_opts}), sc), n_legs)

    def gains(model):
        return _run(ship, gear, model, sc, fl_s, n_legs, fl_opts=fl_opts,
                    identify=False)["gain_pct"]

    logs = {}
    for fac in (1.0, 0.5, 2.0):
        m = _scaled(trial, fac)
        ap = make_kb_hybrid(ship, {"gear": gear, "kb": _kb(m, gear), "model": m,
                                   "identify": False, **fl_opts})
        res = simulate(ship, ap, sc)
        logs[fac] = (np.asarray(res["r"]), np.asarray(res["delta"]), float(res.t[1] - res.t[0]))
    K, T1, T2, T3 = ship.nomoto2()
    ideas = {
        "window 2 s (the identifier's regression)": lambda r, d, h: fit_rbf(r, d, h),
        "window 20 s": lambda r, d, h: fit_rbf(r, d, h, window_s=20.0),
        "(a) low-pass 1/(1+20s)^2 on r, xi, delta": lambda r, d, h: svf_fit(r, d, h, trial,
                                                                              20.0, 2),
        "(a) low-pass 1/(1+40s)^3": lambda r, d, h: svf_fit(r, d, h, trial, 40.0, 3),
        "(b) static map kept, time scale fitted": lambda r, d, h: _scale_fit(r, d, h, trial),
        "(b') second rudder regressor, lag 4 s": lambda r, d, h: _free_lead_fit(r, d, h, trial,
                                                                                4.0),
        f"(c) lead-lag (1+T3 s)/(1+T2 s), published T3 {T3} s, T2 {T2} s":
            lambda r, d, h: _lead_fit(r, d, h, T3, T2),
        "(c) lead-lag with 0.8 T3": lambda r, d, h: _lead_fit(r, d, h, 0.8 * T3, T2),
        "output error, 20 s horizon": lambda r, d, h: _oe_fit(r, d, h, trial),
    }
    rows = {"trial fit (reference)": {"b_err_pct": [0.0] * 3, "f_err_pct": 0.0,
                                      "gain_pct": gains(trial)}}
    for name, fit in ideas.items():
        ms = {fac: fit(*logs[fac]) for fac in logs}
        rows[name] = {"b_err_pct": [100.0 * (ms[f].b / trial.b - 1.0) for f in logs],
                      "f_err_pct": 100.0 * f_error(ms[1.0], trial, F_SPAN),
                      "gain_pct": gains(ms[1.0])}
    return {"fl_settling_s": fl_s, "rows": rows}


def id_variants_table(V: dict) -> str:
    """Markdown table of :func:`id_variants`."""
    ref = V["rows"]["trial fit (reference)"]["gain_pct"]
    L = ["| fit of the closed-loop data | b error [%] on the logs of the KB ×1 / ×0.5 / ×2 "
         "| f error [%] (×1) | gain of its KB per alteration [%] (pp from the trial fit's) |",
         "|---|---|---|---|"]
    for name, row in V["rows"].items():
        g = " / ".join(f"{_f(x)}" for x in row["gain_pct"])
        dg = " / ".join(f"{_f(x - y)}" for x, y in zip(row["gain_pct"], ref))
        L.append(f"| {name} | " + " / ".join(f"{_f(b, 0)}" for b in row["b_err_pct"])
                 + f" | {_f(row['f_err_pct'], 0)} | {g} ({dg}) |")
    return "\n".join(L) + "\n"
