"""Ship identification from trials: Nomoto models by output error, Norrbin from the spiral.

**Nomoto (output error).**  In the spirit of Åström & Källström (1976, "Identification of ship
steering dynamics", Automatica 12), cited by Lee for the FUJI model: the recorded rudder angle
drives a candidate linear model, whose heading (and yaw rate, when logged) is compared with the
measured ones; ``scipy.optimize.least_squares`` minimises the weighted sum of squares

    V(theta) = sum_k  wrap_pi(psi_m,k - psi_k(theta))^2 / s_psi^2  +  (r_m,k - r_k(theta))^2 / s_r^2

over ``theta = (K, T [, T1, T2, T3], b, psi0, r0 [, rdot0])``: the Nomoto parameters, a rudder
offset ``b`` (the model sees ``delta + b``) and the initial state.  With Gaussian white
measurement noise this is the maximum-likelihood estimate when the weights are the noise
standard deviations; they are not known, so they are re-estimated from the residuals of each
channel and the fit repeated (a diagonal-covariance ML iteration).

The model is simulated *exactly* between samples for a rudder that is linear between samples
(first-order hold, ``scipy.signal.cont2discrete(method="foh")``), and the discrete recursion
runs in C through ``scipy.signal.lfilter``: one simulation of 4000 samples costs ~0.3 ms, so
the forward-difference Jacobian of ``least_squares(method="lm")`` (MINPACK) needs no
vectorisation over parameter sets; the matrix exponential is cached per set of time
constants, so the columns of K, the offset and the initial state reuse it.

**Confidence intervals.**  From the Jacobian ``J`` of the weighted residuals at the optimum:
``cov = s^2 (J^T J)^-1`` with ``s^2 = V / (m - p)`` (``m`` residuals, ``p`` parameters), and the
95 % interval ``theta_i +- t_{0.975, m-p} sqrt(cov_ii)``.  They are valid if the residuals are
white (a correct model and white sensor noise); the lag-1 autocorrelation of the residuals is
reported so that coloured residuals (wave yaw, a wrong model order) - which make the intervals
too narrow - can be seen.

**Second order.**  ``T1 T2 r'' + (T1 + T2) r' + r = K (delta + T3 delta')`` has a pole at
``-1/T2`` close to a zero at ``-1/T3`` for most ships: T2 and T3 are strongly correlated and
poorly determined separately, while ``T = T1 + T2 - T3`` is well determined (Tzeng & Chen 1999,
"Identification of ship steering dynamics by the 2nd order Nomoto model").  The fit reports the
correlation of T2 and T3, the condition number of the scaled normal matrix, the interval of
``T1 + T2 - T3``, and warnings when T2/T3 are not resolved.  Starting values come from a
first-order fit (itself started by an equation-error ARX fit), with six splits of T into
T1, T2, T3, each explored for 25 iterations; the best is refined.

**Norrbin (spiral).**  Steady turns obey ``n3 r^3 + n1 r = K (delta + b)``; with Norrbin's
normalisation ``|n1| = 1`` the linear least-squares fit of ``delta = a1 r + a3 r^3 - b`` gives
``K = 1/|a1|``, ``n1 = sign a1``, ``n3 = a3/|a1|`` (the rudder angle is the regressand: the
steady ``r`` is measured precisely and ``delta(r)`` is single valued even on the hysteresis loop
of a course-unstable ship).  T is not in the spiral: :func:`norrbin_time_constant` takes it from
a zig-zag, given the spiral's ``K, n1, n3``.

SI units and radians inside; degrees only in files, on the command line and in plots.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from .errors import DataError
from .trials import _num, _rows
from .units import DEG, KNOT, wrap_pi

#: heading / rate columns of a log, by preference (the sensors' reading first)
HEADING_COLUMNS = {"measured": ("psi_m_deg", "psi_deg"), "true": ("psi_deg",)}
RATE_COLUMNS = {"measured": ("r_m_deg_s", "r_deg_s"), "true": ("r_deg_s",)}
SPEED_COLUMNS = (("u_m_s", 1.0), ("u_kn", KNOT))


# ---- logs ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class TrialLog:
    """A rudder/heading record on a uniform time grid (SI).

    Attributes
    ----------
    t : (n,) s
    psi : (n,) rad, unwrapped (continuous)
    delta : (n,) rad, rudder angle (the actual angle, not the order)
    r : (n,) rad/s or None (no rate logged)
    u : (n,) m/s or None
    source : str
    columns : dict
        Which file columns gave ``psi``, ``r``, ``delta`` (for the report).
    """

    t: np.ndarray
    psi: np.ndarray
    delta: np.ndarray
    r: np.ndarray | None = None
    u: np.ndarray | None = None
    source: str = ""
    columns: dict = field(default_factory=dict)

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    def rate(self) -> np.ndarray:
        """The logged yaw rate (rad/s), or the heading's Savitzky-Golay derivative (2nd-order
        polynomial over ~2 s) when no rate was logged."""
        if self.r is not None:
            return self.r
        from scipy.signal import savgol_filter

        n = self.t.size
        w = min(max(5, int(round(2.0 / self.dt)) | 1), n if n % 2 else n - 1)
        return savgol_filter(self.psi, w, 2, deriv=1, delta=self.dt)

    def window(self, t_start=None, t_end=None) -> "TrialLog":
        """The samples with ``t_start <= t <= t_end`` (s; None: no limit)."""
        m = np.ones(self.t.size, bool)
        if t_start is not None:
            m &= self.t >= t_start - 1e-9
        if t_end is not None:
            m &= self.t <= t_end + 1e-9
        if m.sum() < 10:
            raise DataError(f"{self.source}: {int(m.sum())} samples in the window "
                            f"[{t_start}, {t_end}] s; need at least 10")
        sub = lambda a: None if a is None else a[m]
        return TrialLog(self.t[m], self.psi[m], self.delta[m], sub(self.r), sub(self.u),
                        self.source, self.columns)


def _check_grid(t, where, lines):
    d = np.diff(t)
    if d.size == 0:
        raise DataError(f"{where}: a single sample; need at least 10")
    bad = np.flatnonzero(~(d > 0))
    if bad.size:
        i = int(bad[0]) + 1
        raise DataError(f"{where}:{lines[i]}: field t_s = {t[i]:g} does not increase")
    h = float(np.median(d))
    bad = np.flatnonzero(np.abs(d - h) > 1e-3 * h)
    if bad.size:
        i = int(bad[0]) + 1
        raise DataError(f"{where}:{lines[i]}: field t_s = {t[i]:g}: the log must be sampled "
                        f"uniformly (step {h:g} s; this step is {d[i - 1]:g} s); resample it")


def read_log(path, signals: str = "measured") -> TrialLog:
    """Read a rudder/heading log: a ``coursekeeper simulate --out`` / ``maneuver --out``
    trajectory, or a trial log in the documented format (``docs/identification.md``).

    Required columns ``t_s`` (uniform steps), ``psi_deg`` (heading, any wrapping) and
    ``delta_deg`` (rudder angle, positive to starboard); optional ``r_deg_s`` (rate of turn) and
    ``u_kn`` or ``u_m_s`` (speed).  Other columns are ignored.  ``signals="measured"`` takes the
    sensor columns ``psi_m_deg``/``r_m_deg_s`` of a coursekeeper log when present (what a
    gyro and a rate gyro would have recorded), ``"true"`` the plant's ``psi_deg``/``r_deg_s``.

    Raises
    ------
    DataError
        Naming the file, the line and the field.
    """
    if signals not in HEADING_COLUMNS:
        raise DataError(f"read_log signals = {signals!r}: accepted measured, true")
    header, rows, _ = _rows(path)

    def pick(cands):
        return next((c for c in cands if c in header), None)

    c_psi, c_r = pick(HEADING_COLUMNS[signals]), pick(RATE_COLUMNS[signals])
    for need, have in (("t_s", "t_s" in header), ("psi_deg", c_psi), ("delta_deg",
                                                                    "delta_deg" in header)):
        if not have:
            raise DataError(f"{path}:1: missing column {need} (log format: t_s, psi_deg, "
                            "delta_deg [, r_deg_s] [, u_kn])")
    c_u = next(((c, f) for c, f in SPEED_COLUMNS if c in header), None)
    if len(rows) < 10:
        raise DataError(f"{path}: {len(rows)} samples; need at least 10")
    cols = [("t_s", 1.0), (c_psi, DEG), ("delta_deg", DEG)]
    if c_r:
        cols.append((c_r, DEG))
    if c_u:
        cols.append(c_u)
    data = np.array([[_num(path, i, c, r[c]) * f for c, f in cols] for i, r in rows])
    lines = [i for i, _ in rows]
    t = data[:, 0]
    _check_grid(t, str(path), lines)
    r = data[:, 3] if c_r else None
    u = data[:, -1] if c_u else None
    return TrialLog(t, np.unwrap(data[:, 1]), data[:, 2], r, u, str(path),
                    {"psi": c_psi, "r": c_r, "delta": "delta_deg"})


def log_from_result(res, signals: str = "measured", source: str = "simulation") -> TrialLog:
    """A :class:`TrialLog` from a single-run :class:`~coursekeeper.results.SimResult`."""
    p, r = ("psi_m", "r_m") if signals == "measured" and "psi_m" in res else ("psi", "r")
    return TrialLog(np.asarray(res.t, float), np.unwrap(res[p]), np.asarray(res["delta"]),
                    np.asarray(res[r]), np.asarray(res["u"]), source,
                    {"psi": p, "r": r, "delta": "delta"})


# ---- the model -----------------------------------------------------------------------------
def nomoto_matrices(K, T1, T2=0.0, T3=0.0):
    """``(A, B)`` of the yaw model in the state ``(psi, r)`` (first order, ``T2 = T3 = 0``) or
    Lee's ``(psi, r, x3)`` (eq 16), as :func:`coursekeeper.models.lee_state_space`."""
    from .models import lee_state_space

    A, B, _ = lee_state_space(K, T1, T2, T3)
    return A, B


def foh_matrices(A, B, h) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Ad, Bd, M)`` of ``x' = A x + B u`` (single input) for an input linear between
    samples: ``xi_{k+1} = Ad xi_k + Bd u_k`` in the state ``xi = x - M u``.

    The formula of ``scipy.signal.cont2discrete(method="foh")`` (one ``scipy.linalg.expm`` of
    ``[[A h, B h, 0], [0, 0, I], [0, 0, 0]]``), written out because the wrapper costs ~1 ms a
    call against ~50 us for the exponential.
    """
    from scipy.linalg import expm

    n = A.shape[0]
    em = np.zeros((n + 2, n + 2))
    em[:n, :n] = A * h
    em[:n, n] = np.asarray(B, float).reshape(n) * h
    em[n, n + 1] = 1.0
    ms = expm(em)
    Ad, M = ms[:n, :n], ms[:n, n + 1]
    return Ad, ms[:n, n] - M + Ad @ M, M


@lru_cache(maxsize=64)
def _nomoto_foh(T1, T2, T3, h):
    """:func:`foh_matrices` of the Nomoto model with ``K = 1`` (B, Bd and M scale with K), cached:
    the Jacobian columns of K, the rudder offset and the initial state reuse one exponential."""
    A, B = nomoto_matrices(1.0, T1, T2, T3)
    return (A, B) + foh_matrices(A, B, h)


def linear_response(A, B, h, u, x0) -> np.ndarray:
    """Heading and yaw rate ``(psi_k, r_k)`` (shape ``(n_t, 2)``) of the yaw model
    ``x' = A x + B u`` with ``x = (psi, r, ...)`` at ``t_k = k h``, exact for an input ``u``
    linear between samples (first-order hold, :func:`foh_matrices`), from ``x(0) = x0``.

    ``A`` must have the structure of the Nomoto realisations: the heading is the integral of
    the states after it (first column zero).
    """
    return _propagate(*foh_matrices(A, B, h), u, x0)


def _propagate(Ad, Bd, M, u, x0):
    """The recursion of :func:`linear_response`.  The yaw subsystem (states after the heading;
    poles ``exp(-h/T_i)``) runs through ``scipy.signal.lfilter`` (numerators as
    ``scipy.signal.ss2tf``: ``poly(Ad - b c_i) - poly(Ad)``; the free part as the response to
    an impulse one step earlier) and the heading is its cumulative sum.  Keeping the
    integrator's pole ``z = 1`` out of the transfer functions matters: with it, rounding in the
    polynomial coefficients reaches 1e-8 of the response after 4000 steps and spoils the
    finite-difference Jacobian; without it the response is smooth to ~1e-13.
    """
    from scipy.signal import lfilter

    n = Ad.shape[0]
    xi0 = np.asarray(x0, float) - M * u[0]
    As, bs, z0 = Ad[1:, 1:], Bd[1:], xi0[1:]
    m = n - 1
    xs = np.empty((u.size, m))
    if m == 1:
        lam = As[0, 0]
        xs[:, 0] = lfilter([0.0, bs[0]], [1.0, -lam], u) + z0[0] * lam ** np.arange(u.size)
    else:
        den = np.poly(As)
        imp = np.zeros(u.size + 1)
        imp[0] = 1.0
        for i in range(m):
            c = np.zeros(m)
            c[i] = 1.0
            num_f = np.poly(As - np.outer(bs, c)) - den
            num_0 = np.poly(As - np.outer(z0, c)) - den
            xs[:, i] = lfilter(num_f, den, u) + lfilter(num_0, den, imp)[1:]
    # xi_psi,k+1 = xi_psi,k + Ad[0, 1:] xi_s,k + Bd[0] u_k
    inc = xs @ Ad[0, 1:] + Bd[0] * u
    psi = np.empty(u.size)
    psi[0] = xi0[0]
    np.cumsum(inc[:-1], out=psi[1:])
    psi[1:] += xi0[0]
    out = np.empty((u.size, 2))
    out[:, 0] = psi + M[0] * u
    out[:, 1] = xs[:, 0] + M[1] * u
    return out


#: parameter names of the fits, by order (SI: 1/s, s, rad, rad, rad/s, rad/s^2)
PARAMS = {1: ("K", "T", "b", "psi0", "r0"), 2: ("K", "T1", "T2", "T3", "b", "psi0", "r0", "rdot0")}


def simulate_nomoto(theta, order, t, delta):
    """Heading and yaw rate (rad, rad/s) of the Nomoto model ``theta`` (see :data:`PARAMS`)
    driven by the rudder ``delta`` (rad) on the uniform grid ``t`` (s)."""
    theta = np.asarray(theta, float)
    if order == 1:
        K, T, b, psi0, r0 = theta
        A, B, Ad, Bd, M = _nomoto_foh(float(T), 0.0, 0.0, float(t[1] - t[0]))
        x0: tuple = (psi0, r0)
    else:
        K, T1, T2, T3, b, psi0, r0, rdot0 = theta
        A, B, Ad, Bd, M = _nomoto_foh(float(T1), float(T2), float(T3), float(t[1] - t[0]))
        # x3 = r' - a22 r - K b2 (delta + b): rdot0 is the initial rate of change of the yaw rate
        x0 = (psi0, r0, rdot0 - A[1, 1] * r0 - K * B[1, 0] * (delta[0] + b))
    x = _propagate(Ad, K * Bd, K * M, delta + b, x0)
    return x[:, 0], x[:, 1]


# ---- the fit -------------------------------------------------------------------------------
@dataclass
class NomotoFit:
    """Result of :func:`fit_nomoto` (SI).

    Attributes
    ----------
    order : 1 or 2
    names : parameter names (:data:`PARAMS`)
    theta : (p,) estimates
    cov : (p, p) covariance (see the module docstring)
    ci95 : dict name -> (lo, hi)
    rmse_psi : rad;  rmse_r : rad/s or None
        Root mean square of the heading (rate) residuals.
    sigma_psi, sigma_r : the noise standard deviations used as weights (rad, rad/s)
    corr : (p, p) correlation matrix
    cond : condition number of the column-scaled normal matrix ``J^T J``
    lag1 : dict channel -> lag-1 autocorrelation of the residuals
    psi_sim, r_sim : the fitted model's response
    warnings : list of str
    explained : dict channel -> fraction of the channel's variance the model explains,
        ``1 - sum(e^2) / sum((y - mean y)^2)`` (``psi``, and ``r`` if logged)
    """

    order: int
    names: tuple
    theta: np.ndarray
    cov: np.ndarray
    ci95: dict
    rmse_psi: float
    rmse_r: float | None
    sigma_psi: float
    sigma_r: float | None
    corr: np.ndarray
    cond: float
    lag1: dict
    dof: int
    log: TrialLog = field(repr=False)
    psi_sim: np.ndarray = field(repr=False)
    r_sim: np.ndarray = field(repr=False)
    n_eval: int = 0
    warnings: list = field(default_factory=list)
    explained: dict = field(default_factory=dict)

    @property
    def explains_nothing(self) -> bool:
        """True when the model explains less than :data:`MIN_EXPLAINED` of the variance of
        the heading (wrapped, about its circular mean): the channel an autopilot steers, so a
        model that misses it is no model of this ship's response to its rudder - a fitted rate
        does not save it (a spiral's rate fit 76 % with the heading 93 deg off)."""
        return bool(self.explained) and self.explained.get(
            "psi", max(self.explained.values())) < MIN_EXPLAINED

    def __getitem__(self, name) -> float:
        return float(self.theta[self.names.index(name)])

    @property
    def K(self) -> float:
        return self["K"]

    @property
    def T_equiv(self) -> float:
        """First-order equivalent time constant ``T`` (order 1) or ``T1 + T2 - T3`` (s)."""
        return self["T"] if self.order == 1 else self["T1"] + self["T2"] - self["T3"]

    @property
    def T_equiv_ci95(self) -> tuple:
        if self.order == 1:
            return self.ci95["T"]
        g = np.zeros(len(self.names))
        g[[1, 2, 3]] = (1.0, 1.0, -1.0)
        half = self._t * math.sqrt(max(float(g @ self.cov @ g), 0.0))
        return (self.T_equiv - half, self.T_equiv + half)

    @property
    def _t(self) -> float:
        from scipy import stats
        return float(stats.t.ppf(0.975, max(self.dof, 1)))

    def model_parameters(self) -> dict:
        """``{"K": .., "T": ..}`` or ``{"K": .., "T1": .., "T2": .., "T3": ..}`` (SI)."""
        keys = ("K", "T") if self.order == 1 else ("K", "T1", "T2", "T3")
        return {k: self[k] for k in keys}

    def ship(self, name, L_m, U0, steering=None, speed_loss=None, source=""):
        """The identified ship as a :class:`Nomoto1` / :class:`Nomoto2` model."""
        from .models import Nomoto1, Nomoto2, SpeedLoss, SteeringLimits

        steering = steering or SteeringLimits(35 * DEG, 2.5 * DEG, 1.0)
        speed_loss = speed_loss or SpeedLoss()
        src = source or f"identified from {self.log.source} (output error, order {self.order})"
        cls = Nomoto1 if self.order == 1 else Nomoto2
        return cls(name, **self.model_parameters(), L_m=L_m, U0=U0, steering=steering,
                   speed_loss=speed_loss, source=src)

    def as_dict(self) -> dict:
        """JSON-ready, degrees at the edge (the ``identify nomoto --json`` contract)."""
        d = {"order": self.order, "source": self.log.source}
        for k, v in self.model_parameters().items():
            d[k] = v
            d[f"{k}_ci95"] = list(self.ci95[k])
        d["T_equiv_s"] = self.T_equiv
        d["T_equiv_ci95"] = list(self.T_equiv_ci95)
        people = {"b": ("delta_bias_deg", DEG), "psi0": ("psi0_deg", DEG),
                  "r0": ("r0_deg_s", DEG), "rdot0": ("rdot0_deg_s2", DEG)}
        for k, (nm, f) in people.items():
            if k in self.names:
                d[nm] = self[k] / f
                d[nm + "_ci95"] = [v / f for v in self.ci95[k]]
        d["rmse_deg"] = self.rmse_psi / DEG
        d["rmse_r_deg_s"] = None if self.rmse_r is None else self.rmse_r / DEG
        d["sigma_psi_deg"] = self.sigma_psi / DEG
        d["sigma_r_deg_s"] = None if self.sigma_r is None else self.sigma_r / DEG
        d["residual_lag1_autocorr"] = dict(self.lag1)
        d["n_samples"] = int(self.log.t.size)
        d["dt_s"] = self.log.dt
        d["columns"] = dict(self.log.columns)
        d["parameters"] = list(self.names)
        d["correlation"] = self.corr.tolist()
        d["cond"] = self.cond
        if self.order == 2:
            i, j = self.names.index("T2"), self.names.index("T3")
            d["corr_T2_T3"] = float(self.corr[i, j])
        d["ci_method"] = ("95 % = estimate +- t(0.975, m-p) sqrt(diag(s^2 (J^T J)^-1)), J the "
                          "Jacobian of the weighted residuals at the optimum, s^2 = SSR/(m-p); "
                          "valid for white residuals")
        d["n_eval"] = self.n_eval
        d["explained_variance"] = {k: float(v) for k, v in self.explained.items()}
        d["warnings"] = list(self.warnings)
        return d


def _arx_start(log: TrialLog):
    """Equation-error start ``r_{k+1} = a r_k + beta (u_k + u_{k+1})/2 + c`` (linear LS)."""
    h = log.dt
    r = log.rate()
    u = 0.5 * (log.delta[1:] + log.delta[:-1])
    X = np.column_stack([r[:-1], u, np.ones(u.size)])
    (a, beta, c), *_ = np.linalg.lstsq(X, r[1:], rcond=None)
    if not (0.0 < a < 1.5) or abs(a - 1.0) < 1e-9 or beta == 0.0:
        K, T = max(np.std(r), 1e-4) / max(np.std(log.delta), 1e-3), 10.0
        b = 0.0
    else:
        T = -h / math.log(a)
        K = beta / (1.0 - a)
        b = c / beta
        if abs(T) > 1e4 or not math.isfinite(K):
            K, T, b = max(np.std(r), 1e-4) / max(np.std(log.delta), 1e-3), 10.0, 0.0
    return np.array([K, T, b, log.psi[0], r[0]])


#: below this fraction of explained variance on every channel the fit is refused by the CLI
MIN_EXPLAINED = 0.5
#: below this fraction on every channel: a warning
WARN_EXPLAINED = 0.9
#: T1 and T3 closer than this fraction of the larger: a pole-zero cancellation warning
CANCEL_REL = 0.1
#: heading and rate residuals below this (deg, deg/s): the data carry no noise
NOISE_FREE_DEG = 1e-3
CHANNEL = {"psi": "heading", "r": "rate of turn"}
EXPLAINS_NOTHING = ("the model explains only {pct:.0f} % of the data's variance ({what}; the "
                    "heading wrapped about its mean): the log is not a response of a ship to "
                    "its rudder this model can follow (or the wrong columns)")


def _explained(e: np.ndarray, y: np.ndarray) -> float:
    """Fraction of the variance of ``y`` explained by a fit with residuals ``e``."""
    sst = float(np.sum((y - np.mean(y)) ** 2))
    return 1.0 - float(np.sum(e ** 2)) / sst if sst > 0 else 0.0


def _heading_spread(psi: np.ndarray) -> np.ndarray:
    """The heading's deviations from its circular mean, wrapped (rad): what a heading residual,
    itself wrapped into [-pi, pi), is measured against.  The unwrapped heading of a spiral or a
    turning circle spans thousands of degrees, so its variance would make any residual - even
    one of 90 deg, no better than a guess - look like a perfect fit."""
    mean = math.atan2(float(np.mean(np.sin(psi))), float(np.mean(np.cos(psi))))
    return wrap_pi(psi - mean)


#: a Nomoto fit needs the rudder moved to both sides, as in a zig-zag: fewer changes of side
#: than this (beyond :data:`SIDE_DEG`; a spiral has 2, an IMO zig-zag at least 3) and the log
#: is not the manoeuvre the fit needs
MIN_SIDE_CHANGES = 3
SIDE_DEG = 0.5
NOT_A_ZIGZAG = ("the rudder changes side {n} time(s) and the heading turns through {turn:.0f} "
                "deg: this log is not a zig-zag (a spiral or turning circle holds the rudder, "
                "where a linear Nomoto model is not the ship's steady turn); identify Nomoto "
                "from a zig-zag (maneuver zigzag) and Norrbin from a spiral")


def rudder_side_changes(delta: np.ndarray, about: float = 0.0, band: float = SIDE_DEG * DEG
                        ) -> int:
    """How often ``delta`` (rad) goes from beyond ``about + band`` to beyond ``about - band``
    or back (a zig-zag 10/10 of 5 overshoots: 10; a spiral sweep: 1; a turning circle: 0)."""
    side = np.sign(np.where(np.abs(delta - about) > band, delta - about, 0.0))
    side = side[side != 0]
    return int(np.count_nonzero(np.diff(side))) if side.size else 0


def _lag1(e):
    e = e - e.mean()
    den = float(e @ e)
    return float(e[1:] @ e[:-1]) / den if den > 0 else 0.0


def fit_nomoto(log: TrialLog, order: int = 2, bias: bool = True, passes: int = 3,
               start=None) -> NomotoFit:
    """Output-error fit of a Nomoto model of ``order`` 1 or 2 to ``log``.

    Parameters
    ----------
    log : TrialLog
    order : 1 (K, T) or 2 (K, T1, T2, T3)
    bias : bool
        Estimate a rudder offset ``b`` (rad; the model sees ``delta + b``); else ``b = 0``.
    passes : int
        Fits with the noise weights re-estimated from the residuals (ML iteration).
    start : sequence or None
        Starting values in the order of :data:`PARAMS` (SI); default: ARX, then the
        first-order fit for order 2.

    Raises
    ------
    DataError
        The rudder never moves (nothing to identify), or the fit fails.
    """
    from scipy.optimize import least_squares

    if order not in (1, 2):
        raise DataError(f"Nomoto order = {order!r}: accepted 1, 2")
    for nm, a in (("heading", log.psi), ("rudder", log.delta), ("rate", log.r)):
        if a is not None and not np.all(np.isfinite(a)):
            raise DataError(f"{log.source}: the {nm} has non-finite samples")
    if np.ptp(log.delta) < 0.1 * DEG:
        raise DataError(f"{log.source}: the rudder moves by {np.ptp(log.delta) / DEG:.3g} deg; "
                        "the log does not excite the ship (give a zig-zag or other manoeuvre)")
    names = PARAMS[order]
    p = len(names)
    i_b = names.index("b")
    has_r = log.r is not None
    n_eval = [0]

    def residuals(th, s_psi, s_r):
        th = np.asarray(th, float)
        if not bias:
            th = th.copy()
            th[i_b] = 0.0
        n_eval[0] += 1
        with np.errstate(all="ignore"):
            try:
                psi, r = simulate_nomoto(th, order, log.t, log.delta)
            except (np.linalg.LinAlgError, ValueError, ZeroDivisionError):
                # a degenerate candidate (e.g. T1 T2 = 0): far from every log
                psi = r = np.full(log.t.size, np.nan)
            out = [wrap_pi(log.psi - psi) / s_psi]
            if has_r:
                out.append((log.r - r) / s_r)
            e = np.concatenate(out)
        return np.where(np.isfinite(e), e, 1e6)

    def solve(th0, s_psi, s_r, iterations=200):
        # Levenberg-Marquardt (MINPACK); no bounds: a negative T2 or T3 is reported, not hidden.
        # max_nfev counts the finite-difference evaluations too: p + 1 per iteration
        return least_squares(residuals, th0, method="lm", x_scale="jac",
                             args=(s_psi, s_r), xtol=1e-10, ftol=1e-10, gtol=1e-10,
                             max_nfev=iterations * (p + 1))

    # ---- starting values
    if start is not None:
        starts = [np.asarray(start, float)]
    elif order == 1:
        starts = [_arx_start(log)]
    else:
        f1 = fit_nomoto(log, 1, bias, passes=1)
        K, T, b, psi0, r0 = f1.theta
        aT = abs(T)
        starts = []
        for f in (0.05, 0.15, 0.4):
            for g in (1.6, 0.6):
                T2, T3 = f * aT, g * f * aT
                starts.append(np.array([K, T - T2 + T3, T2, T3, b, psi0, r0, 0.0]))
    if not bias:
        for s in starts:
            s[i_b] = 0.0

    s_psi, s_r = 1.0 * DEG, 0.1 * DEG  # first-pass weights
    best = None
    for th0 in starts:  # a short exploration from each start, then the best is refined
        if not np.all(np.isfinite(th0)):
            continue
        try:
            sol = solve(th0, s_psi, s_r, iterations=25 if len(starts) > 1 else 200)
        except (ValueError, np.linalg.LinAlgError):
            continue
        if best is None or sol.cost < best.cost:
            best = sol
    if best is None:
        raise DataError(f"{log.source}: the output-error fit failed from every start")
    if len(starts) > 1:
        best = solve(best.x, s_psi, s_r)
    n = log.t.size
    for _ in range(max(passes, 1) - 1):
        e = best.fun
        s_psi = max(float(np.sqrt(np.mean((e[:n] * s_psi) ** 2))), 1e-12)
        if has_r:
            s_r = max(float(np.sqrt(np.mean((e[n:] * s_r) ** 2))), 1e-12)
        best = solve(best.x, s_psi, s_r)

    th = best.x.copy()
    J = best.jac.copy()
    keep = np.ones(p, bool)
    if not bias:
        th[i_b] = 0.0
        keep[i_b] = False
    if order == 2 and abs(th[2]) > abs(th[1]):  # T1 and T2 enter symmetrically: T1 the larger
        th[[1, 2]] = th[[2, 1]]
        J[:, [1, 2]] = J[:, [2, 1]]
    m = best.fun.size
    dof = m - int(keep.sum())
    s2 = 2.0 * best.cost / max(dof, 1)
    cov = np.zeros((p, p))
    Jk = J[:, keep]
    scale = np.linalg.norm(Jk, axis=0)
    scale[scale == 0] = 1.0
    if not (np.all(np.isfinite(Jk)) and np.isfinite(best.cost)):
        raise DataError(f"{log.source}: the output-error fit diverged (the model's response "
                        "is not finite at the estimate); a strongly course-unstable ship or a "
                        "log the model cannot follow - try a shorter window (--from/--to)")
    U, S, Vt = np.linalg.svd(Jk / scale, full_matrices=False)
    cond = float((S[0] / S[-1]) ** 2) if S[-1] > 0 else math.inf
    Sinv = np.where(S > S[0] * 1e-14, 1.0 / np.where(S > 0, S, 1.0), 0.0)
    ck = (Vt.T * Sinv ** 2) @ Vt / np.outer(scale, scale) * s2
    cov[np.ix_(keep, keep)] = ck
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    from scipy import stats
    tq = float(stats.t.ppf(0.975, max(dof, 1)))
    ci = {nm: (float(th[i] - tq * sd[i]), float(th[i] + tq * sd[i])) for i, nm in enumerate(names)}
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr = np.where(np.outer(sd, sd) > 0, corr, 0.0)
    np.fill_diagonal(corr, np.where(sd > 0, 1.0, 0.0))

    psi_sim, r_sim = simulate_nomoto(th, order, log.t, log.delta)
    e_psi = wrap_pi(log.psi - psi_sim)
    e_r = (log.r - r_sim) if has_r else None
    lag1 = {"psi": _lag1(e_psi)}
    if has_r:
        lag1["r"] = _lag1(e_r)
    warns = []
    if order == 2:
        i2, i3 = 2, 3
        c23 = corr[i2, i3]
        rel = [tq * sd[i] / abs(th[i]) if th[i] != 0 else math.inf for i in (i2, i3)]
        if max(rel) > 0.25:
            warns.append(f"T2 and T3 are poorly resolved (correlation {c23:+.3f}, 95 % half "
                         f"widths {100 * rel[0]:.0f} % and {100 * rel[1]:.0f} %): the pole "
                         "-1/T2 nearly cancels the zero -1/T3 (Tzeng & Chen 1999); "
                         "T1 + T2 - T3 is the well-determined combination")
        grad = np.zeros(p)   # of T2 - T3 with respect to the parameters
        grad[2], grad[3] = 1.0, -1.0
        d23, h23 = th[2] - th[3], tq * math.sqrt(max(float(grad @ cov @ grad), 0.0))
        big = max(abs(th[2]), abs(th[3]))
        if abs(d23) <= h23 or abs(d23) < 0.01 * big or big < 0.01 * abs(th[1]):
            warns.append(f"T2 = {th[2]:.3g} s, T3 = {th[3]:.3g} s (T2 - T3 95 % half width "
                         f"{h23:.2g} s): the pole cancels the zero or both are negligible, the "
                         "data are first order (use --order 1)")
        grad = np.zeros(p)   # of T1 - T3
        grad[1], grad[3] = 1.0, -1.0
        d13, h13 = th[1] - th[3], tq * math.sqrt(max(float(grad @ cov @ grad), 0.0))
        if th[3] > 0 and (abs(d13) <= h13 or abs(d13) < CANCEL_REL * max(abs(th[1]), abs(th[3]))):
            warns.append(f"T1 = {th[1]:.3g} s and T3 = {th[3]:.3g} s nearly cancel (a pole-zero "
                         f"cancellation: T1 - T3 = {d13:.2g} s, 95 % half width {h13:.2g} s): "
                         "the response is K / (s (1 + T2 s)); T1 and T3 alone mean little "
                         "(try --order 1)")
        if th[2] <= 0 or th[3] <= 0:
            warns.append("T2 or T3 is not positive: the log does not support a second-order "
                         "model of a ship (use --order 1)")
    if cond > 1e10:
        warns.append(f"the normal matrix is ill-conditioned (cond {cond:.2g}): intervals are "
                     "unreliable")
    if max(abs(v) for v in lag1.values()) > 0.5 and np.sqrt(np.mean(e_psi ** 2)) > 1e-3 * DEG:
        warns.append("residuals are strongly correlated in time (lag-1 autocorrelation "
                     + ", ".join(f"{k} {v:.2f}" for k, v in lag1.items())
                     + "): model error or coloured noise; the intervals are too narrow")
    if not best.success:
        warns.append(f"least squares did not converge: {best.message}")
    rmse_psi = float(np.sqrt(np.mean(e_psi ** 2)))
    rmse_r = None if e_r is None else float(np.sqrt(np.mean(e_r ** 2)))
    explained = {"psi": _explained(e_psi, _heading_spread(log.psi))}
    if e_r is not None and log.r is not None:   # has_r
        explained["r"] = _explained(e_r, log.r)
    n_side = rudder_side_changes(log.delta)
    if n_side < MIN_SIDE_CHANGES:
        warns.append(NOT_A_ZIGZAG.format(n=n_side, turn=float(np.ptp(log.psi)) / DEG))
    worst = min(explained, key=lambda ch: explained[ch])
    if explained[worst] < WARN_EXPLAINED:
        warns.append(EXPLAINS_NOTHING.format(
            pct=100 * max(explained[worst], 0.0),
            what=" and ".join(f"{CHANNEL[k]} {100 * max(v, 0.0):.0f} %"
                              for k, v in explained.items())))
    if rmse_psi < NOISE_FREE_DEG * DEG and (rmse_r is None or rmse_r < NOISE_FREE_DEG * DEG):
        warns.append(f"residual rms {rmse_psi / DEG:.2g} deg: noise-free data (a simulation?); "
                     "the 95 % intervals then measure numerical error, not uncertainty - they "
                     "mean nothing about a real ship")
    return NomotoFit(order=order, names=names, theta=th, cov=cov, ci95=ci,
                     rmse_psi=rmse_psi, rmse_r=rmse_r, explained=explained,
                     sigma_psi=s_psi, sigma_r=s_r if has_r else None, corr=corr, cond=cond,
                     lag1=lag1, dof=dof, log=log, psi_sim=psi_sim, r_sim=r_sim,
                     n_eval=n_eval[0], warnings=warns)


def plot_fit(fit: NomotoFit, path) -> Path:
    """Measured vs simulated heading and yaw rate, and the residuals (degrees), as a PNG."""
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    lg = fit.log
    t = lg.t
    rows = 3 if lg.r is not None else 2
    fig, ax = plt.subplots(rows, 1, figsize=(9, 2.6 * rows), sharex=True)
    ax[0].plot(t, lg.psi / DEG, lw=0.8, label="measured")
    ax[0].plot(t, fit.psi_sim / DEG, lw=1.2, ls="--", label="model")
    ax[0].plot(t, lg.delta / DEG, lw=0.8, color="0.6", label="rudder delta")
    ax[0].set_ylabel("heading, rudder [deg]")
    pars = ", ".join(f"{k} = {v:.4g}" for k, v in fit.model_parameters().items())
    ax[0].set_title(f"Nomoto order {fit.order}: {pars}  (rms {fit.rmse_psi / DEG:.3g} deg)")
    ax[0].legend(loc="best", fontsize=8)
    i = 1
    if lg.r is not None:
        ax[1].plot(t, lg.r / DEG, lw=0.8, label="measured")
        ax[1].plot(t, fit.r_sim / DEG, lw=1.2, ls="--", label="model")
        ax[1].set_ylabel("yaw rate [deg/s]")
        ax[1].legend(loc="best", fontsize=8)
        i = 2
    ax[i].plot(t, wrap_pi(lg.psi - fit.psi_sim) / DEG, lw=0.7, label="heading [deg]")
    if lg.r is not None:
        ax[i].plot(t, (lg.r - fit.r_sim) / DEG, lw=0.7, label="rate [deg/s]")
    ax[i].set_ylabel("residual")
    ax[i].set_xlabel("t [s]")
    ax[i].legend(loc="best", fontsize=8)
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


# ---- Norrbin from the spiral ---------------------------------------------------------------
@dataclass
class NorrbinFit:
    """Least-squares fit of the steady-turn relation ``n3 r^3 + n1 r = K (delta + b)``.

    Attributes
    ----------
    K : 1/s;  n1 : +-1;  n3 : s^2/rad^2;  b : rad (rudder offset, 0 if not fitted)
    ci95 : dict name -> (lo, hi) (``K``, ``n3``, ``b``; delta method from the covariance of
        ``delta = a1 r + a3 r^3 - b``)
    rmse_delta : rad, residual of the rudder angle
    delta, r : the points used (rad, rad/s)
    """

    K: float
    n1: float
    n3: float
    b: float
    ci95: dict
    rmse_delta: float
    delta: np.ndarray = field(repr=False)
    r: np.ndarray = field(repr=False)
    cov_a: np.ndarray | None = field(repr=False, default=None)
    source: str = ""

    @property
    def n_points(self) -> int:
        return int(self.r.size)

    def as_dict(self) -> dict:
        d = {"source": self.source, "K": self.K, "K_ci95": list(self.ci95["K"]), "n1": self.n1,
             "n3": self.n3, "n3_ci95": list(self.ci95["n3"]),
             "delta_bias_deg": self.b / DEG,
             "delta_bias_deg_ci95": [v / DEG for v in self.ci95["b"]],
             "rmse_delta_deg": self.rmse_delta / DEG, "n_points": self.n_points,
             "K_linear": self.K / self.n1,
             "note": "n1 normalised to +-1 (Norrbin); T is not in the spiral (--zigzag: "
                     "norrbin_time_constant)",
             "units": {"K": "1/s", "n3": "s^2/rad^2"}}
        return d


def fit_norrbin(delta, r, offset: bool = True, source: str = "") -> NorrbinFit:
    """Norrbin ``K, n1, n3`` (and a rudder offset) from steady spiral points (rad, rad/s).

    Linear least squares ``delta_i = a1 r_i + a3 r_i^3 - b`` (``numpy.linalg.lstsq``),
    ``K = 1/|a1|``, ``n1 = sign a1``, ``n3 = a3/|a1|``; 95 % intervals from
    ``s^2 (X^T X)^-1`` (Student t, ``n - k`` degrees of freedom) by the delta method.
    Non-finite points (unsettled spiral angles) are dropped.
    """
    from scipy import stats

    delta, r = np.asarray(delta, float), np.asarray(r, float)
    m = np.isfinite(delta) & np.isfinite(r)
    delta, r = delta[m], r[m]
    k = 3 if offset else 2
    if delta.size < k + 1:
        raise DataError(f"{source or 'spiral'}: {delta.size} settled spiral point(s); need at "
                        f"least {k + 1}")
    if np.ptp(r) <= 0:
        raise DataError(f"{source or 'spiral'}: every point has the same yaw rate")
    X = np.column_stack([r, r ** 3] + ([-np.ones(r.size)] if offset else []))
    coef, *_ = np.linalg.lstsq(X, delta, rcond=None)
    res = delta - X @ coef
    dof = delta.size - k
    s2 = float(res @ res) / dof
    cov = s2 * np.linalg.inv(X.T @ X)
    a1, a3 = coef[0], coef[1]
    b = float(coef[2]) if offset else 0.0
    if a1 == 0:
        raise DataError(f"{source or 'spiral'}: no linear term in delta(r); cannot normalise n1")
    K, n1, n3 = 1.0 / abs(a1), float(np.sign(a1)), a3 / abs(a1)
    tq = float(stats.t.ppf(0.975, max(dof, 1)))
    gK = np.zeros(k)
    gK[0] = -n1 / a1 ** 2          # d(1/|a1|)/da1
    gn3 = np.zeros(k)
    gn3[0], gn3[1] = -a3 * n1 / a1 ** 2, 1.0 / abs(a1)
    hw = lambda g: tq * math.sqrt(max(float(g @ cov @ g), 0.0))
    K, n3 = float(K), float(n3)
    ci = {"K": (K - hw(gK), K + hw(gK)), "n3": (n3 - hw(gn3), n3 + hw(gn3))}
    hb = tq * math.sqrt(float(cov[2, 2])) if offset else 0.0
    ci["b"] = (b - hb, b + hb)
    return NorrbinFit(K=float(K), n1=n1, n3=float(n3), b=b, ci95=ci,
                      rmse_delta=float(np.sqrt(np.mean(res ** 2))), delta=delta, r=r,
                      cov_a=cov, source=source)


def norrbin_time_constant(log: TrialLog, fit: NorrbinFit, window: float = 5.0) -> dict:
    """Norrbin ``T`` (s) from a zig-zag or other log, with ``K, n1, n3, b`` of a spiral fit.

    Integral equation error over consecutive windows ``[t_j, t_j + window]``:
    ``T (r(t_j + window) - r(t_j)) = integral of (K (delta + b) - n1 r - n3 r^3) dt``
    (trapezoidal rule), a line through the origin fitted by least squares; the windows do not
    overlap, so their errors are roughly independent and the 95 % interval (Student t) holds
    for white rate noise.  ``r`` is the logged rate, or the Savitzky-Golay derivative of the
    heading.  Noise on ``r`` inside ``n3 r^3`` biases T by ``~3 n3 sigma_r^2`` relative (tiny
    for a rate gyro).  Returns ``{"T", "T_ci95", "n_windows", "explained", "rmse_deg_s"}``;
    ``explained`` is the fraction of the windows' integral the model explains: near 1 when the
    spiral and the log are of one ship (0.99999 for the frigate-unstable's own spiral run), low
    when not (0.30 for a FUJI zig-zag against the frigate's spiral).
    """
    from scipy import stats
    from scipy.integrate import cumulative_trapezoid
    h = log.dt
    r = log.rate()
    f = fit.K * (log.delta + fit.b) - fit.n1 * r - fit.n3 * r ** 3
    F = cumulative_trapezoid(f, log.t, initial=0.0)
    m = max(1, int(round(window / h)))
    idx = np.arange(0, log.t.size, m)
    if idx.size < 4:
        raise DataError(f"{log.source}: {idx.size} windows of {window:g} s; need at least 4")
    x, y = np.diff(r[idx]), np.diff(F[idx])
    sxx = float(x @ x)
    if sxx <= 0:
        raise DataError(f"{log.source}: the yaw rate does not change; T cannot be identified")
    T = float(x @ y) / sxx
    res = y - T * x
    dof = x.size - 1
    half = float(stats.t.ppf(0.975, dof)) * math.sqrt(float(res @ res) / dof / sxx)
    return {"T": T, "T_ci95": [T - half, T + half], "n_windows": int(x.size),
            "explained": _explained(res, y),
            "window_s": m * h, "rmse_deg_s": math.sqrt(float(res @ res) / x.size) / max(T, 1e-12)
            / DEG}


def spiral_points(sp):
    """``(delta, r)`` (rad, rad/s) of both branches of a :class:`coursekeeper.maneuvers.Spiral`."""
    return (np.concatenate([sp.delta_down, sp.delta_up]), np.concatenate([sp.r_down, sp.r_up]))


def read_spiral(path):
    """Steady spiral points ``(delta, r)`` (rad, rad/s) from a CSV (``delta_deg, r_deg_s``, one
    row per steady point; other columns ignored) or the ``result.json`` that
    ``coursekeeper maneuver spiral --out`` writes."""
    path = Path(path)
    if path.suffix.lower() == ".json":
        try:
            doc = json.loads(path.read_text())
        except OSError as e:
            raise DataError(f"{path}: cannot read: {e.strerror}") from None
        except UnicodeDecodeError:
            raise DataError(f"{path}: not a UTF-8 text file") from None
        except json.JSONDecodeError as e:
            raise DataError(f"{path}:{e.lineno}: not valid JSON: {e.msg}") from None
        if not isinstance(doc, dict):
            raise DataError(f"{path}: expected a JSON object (the result.json of 'coursekeeper "
                            "maneuver spiral --out')")
        d, r = [], []
        for kd, kr in (("delta_down_deg", "r_down_deg_s"), ("delta_up_deg", "r_up_deg_s")):
            if kd not in doc or kr not in doc:
                raise DataError(f"{path}: missing field {kd if kd not in doc else kr} (expected "
                                "the result.json of 'coursekeeper maneuver spiral --out')")
            if not isinstance(doc[kd], list) or not isinstance(doc[kr], list):
                raise DataError(f"{path}: fields {kd} and {kr} must be lists of numbers")
            if len(doc[kd]) != len(doc[kr]):
                raise DataError(f"{path}: fields {kd} and {kr} differ in length")
            for i, (a, b) in enumerate(zip(doc[kd], doc[kr])):
                if a is None:
                    raise DataError(f"{path}: field {kd}[{i}] is null")
                try:
                    d.append(float(a) * DEG)
                    r.append(math.nan if b is None else float(b) * DEG)
                except (TypeError, ValueError):
                    raise DataError(f"{path}: field {kd}[{i}] or {kr}[{i}] is not a number "
                                    f"({a!r}, {b!r})") from None
                if not math.isfinite(d[-1]):
                    raise DataError(f"{path}: field {kd}[{i}] = {a!r}: must be finite")
        return np.array(d), np.array(r)
    header, rows, _ = _rows(path)
    if "t_s" in header:
        raise DataError(f"{path}: a time log (column t_s, {len(rows)} rows), not steady spiral "
                        "points: a Norrbin fit needs one row per rudder angle after the rate "
                        "settled (delta_deg, r_deg_s), e.g. the result.json of 'coursekeeper "
                        "maneuver spiral --out'; a zig-zag log goes to --zigzag (T) or to "
                        "'identify nomoto'")
    for need in ("delta_deg", "r_deg_s"):
        if need not in header:
            raise DataError(f"{path}:1: missing column {need} (spiral format: delta_deg, "
                            "r_deg_s, one row per steady point)")
    return (np.array([_num(path, i, "delta_deg", row["delta_deg"]) * DEG for i, row in rows]),
            np.array([_num(path, i, "r_deg_s", row["r_deg_s"]) * DEG for i, row in rows]))


def ship_of(path) -> str | None:
    """The ship a coursekeeper output names: ``"ship"`` of a ``result.json``, or of the
    ``# coursekeeper trajectory; meta: {...}`` line of a ``trajectory.csv`` (None: not said)."""
    path = Path(path)
    try:
        with path.open(encoding="utf-8") as fh:
            if path.suffix.lower() == ".json":
                doc = json.load(fh)
                name = doc.get("ship") if isinstance(doc, dict) else None
            else:
                line = fh.readline()
                tag = "# coursekeeper trajectory; meta:"
                name = json.loads(line[len(tag):]).get("ship") if line.startswith(tag) else None
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        return None
    return name if isinstance(name, str) else None


# ---- ship files ----------------------------------------------------------------------------
def ship_toml(fit: NomotoFit, name: str, L_m: float, U0: float, k_sigma: float | None = None,
              T0: float = 100.0, steering=None, source: str = "") -> str:
    """The identified ship as a ship TOML (README, "Ship files"); ``U0`` in m/s."""
    st = steering
    lines = [f'name = "{name}"', f'model = "nomoto{fit.order}"', f"L_m = {L_m:.6g}",
             f"U_kn = {U0 / KNOT:.6g}"]
    for k, v in fit.model_parameters().items():
        key = {"K": "K_1_s", "T": "T_s", "T1": "T1_s", "T2": "T2_s", "T3": "T3_s"}[k]
        lines.append(f"{key} = {v:.6g}")
    if st is not None:
        lines += [f"delta_max_deg = {st.delta_max / DEG:.6g}",
                  f"delta_rate_max_deg_s = {st.delta_rate_max / DEG:.6g}",
                  f"T_delta_s = {st.T_delta:.6g}"]
    src = source or (f"identified from {fit.log.source} (output error, order {fit.order}, "
                     f"rms {fit.rmse_psi / DEG:.3g} deg)")
    lines.append("source = " + json.dumps(src))
    if k_sigma is not None:
        lines += ["", "[speed_loss]", f"T0_s = {T0:.6g}", f"K2 = {k_sigma:.6g}"]
    return "\n".join(lines) + "\n"
