"""Internal yaw models of the knowledge base: ``r' = f(r) + b delta`` (Borkowski §2.1, §2.4).

The knowledge base needs a computer model of the ship's yaw dynamics to fill its tables
(:mod:`coursekeeper.kb.tables`).  Its design model is the Norrbin form (docs/borkowski.md §4)::

    psi' = r,     r' = f(r) + b delta,     f(r) = -H(r)/T,  H(r) = n3 r^3 + n1 r,  b = K/T

with ``f`` unknown and approximated by Gaussian base functions (radial basis functions)
``f(r) ~ theta^T xi(r)``, ``xi_m(r) = exp(-(r - c_m)^2 / (2 sigma^2))`` — the "approximators
utilising base functions" of the paper's §2.4.  Three sources of such a model:

* :func:`yaw_model_of` — exact for a 1-DOF ship of the library (Norrbin, Nomoto 1);
* :func:`fit_rbf` — least squares on a recorded log (trial data);
* :class:`WindowRLS` — recursive least squares on the window rows (kept for studies);
* :class:`PEIdentifier` — an on-line identifier of ``f`` and ``b``: forgetting, and a
  persistent-excitation check so that the model moves only in the directions the data
  determine (``id_model=full``);
* :class:`ScaleIdentifier` — the hybrid's default on-line identifier, its one-parameter
  variant: the prior's shape kept, only a time scale ``c`` (``f, b -> c f, c b``) identified,
  with a 95 % interval (docs/borkowski.md §8).

All functions take and return SI units (rad, rad/s, s).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np

from ..autopilots.base import Value
from ..errors import ConfigError, DataError
from ..models.norrbin import norrbin_H
from ..units import DEG


class YawModel:
    """``r' = f(r) + b delta`` (rad/s^2); ``f`` vectorised over numpy arrays.

    Subclasses implement :meth:`f`; ``b`` (1/s^2) is an attribute.
    """

    b: float = 0.0

    def f(self, r: Value) -> Any:
        """Drift term ``f(r)`` (rad/s^2) for yaw rate ``r`` (rad/s)."""
        raise NotImplementedError

    def rdot(self, r: Value, delta: Value) -> Any:
        """Yaw acceleration (rad/s^2) for yaw rate ``r`` (rad/s) and rudder ``delta`` (rad)."""
        return self.f(r) + self.b * delta

    def steady_rate(self, delta: float, r_max: float = 2 * DEG, n: int = 4001) -> float:
        """Steady turn rate (rad/s) at rudder ``delta`` (rad): the root of ``f(r) + b delta`` on
        the rudder's side nearest to zero within ``[-r_max, r_max]`` (nan if none)."""
        r = np.linspace(-r_max, r_max, n)
        g = self.rdot(r, delta)
        i = np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]
        if delta != 0:      # a turn to the side of the rudder (b > 0)
            i = i[np.sign(r[i] + r[i + 1]) == np.sign(delta)]
        if i.size == 0:
            return float("nan")
        i = i[np.argmin(np.abs(r[i]))]
        return float(r[i] - g[i] * (r[i + 1] - r[i]) / (g[i + 1] - g[i]))


@dataclass
class NorrbinYaw(YawModel):
    """Norrbin yaw model ``T r' + n3 r^3 + n1 r = K delta`` as ``f(r) + b delta``, with
    ``f(r) = -H(r)/T`` from :func:`coursekeeper.models.norrbin.norrbin_H`.

    Parameters
    ----------
    K : 1/s
    T : s
    n1 : -
    n3 : s^2
    """

    K: float
    T: float
    n1: float = 1.0
    n3: float = 0.0

    def __post_init__(self):
        if not (self.T > 0 and self.K > 0):
            raise ConfigError(f"Norrbin yaw model K={self.K}, T={self.T}: need K > 0, T > 0")
        self.b = self.K / self.T

    def f(self, r: Value) -> Any:
        return -norrbin_H(r, self.n1, self.n3) / self.T


def rbf_centres(r_span: float = 1.0 * DEG, m: int = 11) -> np.ndarray:
    """``m`` evenly spaced centres on ``[-r_span, r_span]`` (rad/s) (docs/borkowski.md §4)."""
    if m < 2 or not (r_span > 0):
        raise ConfigError(f"RBF centres m={m}, r_span={r_span}: need m >= 2 and r_span > 0")
    return np.linspace(-r_span, r_span, m)


def rbf_features(r: Value, centres: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian base functions ``xi_m(r) = exp(-(r - c_m)^2 / (2 sigma^2))``.

    Parameters
    ----------
    r : rad/s, scalar or array of shape (n,)
    centres : rad/s, shape (m,)
    sigma : rad/s

    Returns
    -------
    array of shape (m,) for scalar ``r``, else (n, m).
    """
    d = (np.asarray(r, dtype=float)[..., None] - centres) / sigma
    return np.exp(-0.5 * d * d)


@dataclass
class RBFYaw(YawModel):
    """``f(r) = theta^T xi(r)`` with Gaussian base functions (Borkowski §2.4; docs/borkowski.md §4).

    Beyond the outermost centres the Gaussians fade out; ``f`` is extended linearly there
    (slope of the last interval) so that the model stays course-stable in extrapolation.

    Parameters
    ----------
    centres : rad/s, shape (m,)
    sigma : rad/s
    theta : rad/s^2, shape (m,)
    b : 1/s^2, > 0
    """

    centres: np.ndarray
    sigma: float
    theta: np.ndarray
    b: float = 0.0

    def __post_init__(self):
        self.centres = np.asarray(self.centres, dtype=float)
        self.theta = np.asarray(self.theta, dtype=float).copy()
        if self.theta.shape != self.centres.shape:
            raise ConfigError(f"RBF theta shape {self.theta.shape} != centres {self.centres.shape}")
        if not (self.sigma > 0):
            raise ConfigError(f"RBF sigma = {self.sigma}: must be > 0 rad/s")

    @classmethod
    def zeros(cls, b: float, r_span: float = 1.0 * DEG, m: int = 11) -> "RBFYaw":
        c = rbf_centres(r_span, m)
        return cls(c, float(c[1] - c[0]), np.zeros(m), b)

    def _core(self, r):
        return rbf_features(r, self.centres, self.sigma) @ self.theta

    def f(self, r: Value) -> Any:
        r = np.asarray(r, dtype=float)
        lo, hi = self.centres[0], self.centres[-1]
        rc = np.clip(r, lo, hi)
        out = self._core(rc)
        if np.any(r != rc):
            eps = 0.05 * (self.centres[1] - self.centres[0])
            s_hi = (self._core(hi) - self._core(hi - eps)) / eps
            s_lo = (self._core(lo + eps) - self._core(lo)) / eps
            out = (out + np.where(r > hi, s_hi * (r - hi), 0.0)
                   + np.where(r < lo, s_lo * (r - lo), 0.0))
        return out

    def params(self) -> np.ndarray:
        """``[theta..., b]`` as one vector (for change detection)."""
        return np.append(self.theta, self.b)

    def copy(self) -> "RBFYaw":
        return RBFYaw(self.centres.copy(), self.sigma, self.theta.copy(), self.b)


def yaw_model_of(ship: Any) -> YawModel:
    """The exact ``f(r) + b delta`` form of a 1-DOF library ship (Norrbin or Nomoto 1).

    Raises
    ------
    ConfigError
        For ships whose yaw rate is not a function of ``(r, delta)`` alone (3-DOF models such
        as the Mariner): identify a model from a trial log with :func:`fit_rbf` instead.
    """
    kind = getattr(ship, "model", "")
    if kind == "norrbin":
        return NorrbinYaw(ship.K, ship.T, ship.n1, ship.n3)
    if kind == "nomoto1" and ship.T > 0:
        return NorrbinYaw(ship.K, ship.T, 1.0, 0.0)
    raise ConfigError(f"ship {ship.name!r} ({kind}): no exact r' = f(r) + b delta form; build the "
                      "knowledge base from a trial log (fit_rbf / --from-log)")


def window_regressors(r: np.ndarray, delta: np.ndarray, h: float, n_win: int,
                      centres: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Regression rows of ``(r(t+T) - r(t))/T = theta^T mean(xi(r)) + b mean(delta)``.

    Differencing over a window ``T = n_win h`` instead of one step keeps rate-sensor noise
    out of the derivative (its effect drops by ``1/n_win``).

    Parameters
    ----------
    r : rad/s, shape (n,)
    delta : rad, shape (n,) (measured rudder angle)
    h : s, sample period of the log
    n_win : int, samples per window

    Returns
    -------
    X : shape (n_rows, m + 1), y : rad/s^2, shape (n_rows,)
    """
    r = np.asarray(r, float)
    delta = np.asarray(delta, float)
    n = r.size
    if n <= n_win:
        raise DataError(f"log of {n} samples is shorter than one window of {n_win}")
    xi = rbf_features(r, centres, sigma)
    X = np.column_stack([window_means(xi, n_win), window_means(delta, n_win)])
    y = (r[n_win:] - r[:-n_win]) / (n_win * h)
    return X, y


def window_means(a: np.ndarray, n_win: int) -> np.ndarray:
    """Trapezoidal means of ``a`` (shape (n,) or (n, k)) over every window of ``n_win`` sample
    intervals (the regressors of :func:`window_regressors`), via cumulative sums."""
    a = np.asarray(a, float)
    c = np.concatenate([np.zeros((1,) + a.shape[1:]), np.cumsum(0.5 * (a[1:] + a[:-1]), axis=0)])
    return (c[n_win:] - c[:-n_win]) / n_win


def ridge_ls(X: np.ndarray, y: np.ndarray, ridge: float = 1e-6) -> np.ndarray:
    """Least squares ``X w ~ y`` on column-scaled regressors with a Tikhonov weight ``ridge``
    relative to the data scale (keeps directions without data at 0)."""
    scale = np.sqrt(np.mean(X * X, axis=0)) + 1e-30
    Xs = X / scale
    A = Xs.T @ Xs + ridge * len(y) * np.eye(X.shape[1])
    return np.linalg.solve(A, Xs.T @ y) / scale


def fit_rbf(r: np.ndarray, delta: np.ndarray, h: float, window_s: float = 2.0,
            r_span: float = 1.0 * DEG, m: int = 11,
            ridge: float = 1e-6) -> RBFYaw:
    """Least-squares fit of ``r' = theta^T xi(r) + b delta`` to a recorded log.

    Parameters
    ----------
    r : rad/s, shape (n,)
        Yaw-rate samples at period ``h``.
    delta : rad, shape (n,)
        Measured rudder angle samples.
    h : s
    window_s : s
        Differencing window (see :func:`window_regressors`).
    r_span : rad/s
        Centres on ``[-r_span, r_span]``.
    m : int
        Number of base functions.
    ridge : -
        Tikhonov weight relative to the data scale (keeps unvisited centres at 0).
    """
    c = rbf_centres(r_span, m)
    sigma = float(c[1] - c[0])
    n_win = max(1, int(round(window_s / h)))
    X, y = window_regressors(r, delta, h, n_win, c, sigma)
    w = ridge_ls(X, y, ridge)
    if not (w[-1] > 0):
        raise DataError(f"fitted rudder gain b = {w[-1]:.3g} 1/s^2 is not positive: the log does "
                        "not excite the rudder enough (use a zig-zag or random-step trial)")
    return RBFYaw(c, sigma, w[:-1], float(w[-1]))


class _Windows:
    """What the window identifiers share: a sample buffer cut into windows of ``n_win``
    samples, the recent rows for validation, and :meth:`residual`.  Needs ``prior, h,
    window_s, forget, n_keep`` and ``model``."""

    prior: RBFYaw
    h: float
    window_s: float
    forget: float
    n_keep: int

    def _setup(self):
        if not (0 < self.forget <= 1):
            raise ConfigError(f"identifier forget = {self.forget}: accepted 0 < forget <= 1")
        self.n_win = max(1, int(round(self.window_s / self.h)))

    def _clear(self):
        self.model = self.prior.copy()
        self._sc = np.append(np.ones(self.prior.centres.size), 0.1)   # features O(1), 0.1 rad
        self._buf_r: list[float] = []
        self._buf_d: list[float] = []
        self._rows: list[tuple] = []    # recent (regressor, target) windows, for validation
        self.n_updates = 0

    def _row(self, r: float, delta: float):
        """Buffer one sample; at the end of a window its row ``(xm, y)``, else None."""
        self._buf_r.append(float(r))
        self._buf_d.append(float(delta))
        if len(self._buf_r) <= self.n_win:
            return None
        ra, da = np.asarray(self._buf_r), np.asarray(self._buf_d)
        self._buf_r, self._buf_d = [float(r)], [float(delta)]   # windows share their ends
        row = window_row(ra, da, self.h, self.model.centres, self.model.sigma)
        self._keep(row)
        return row

    def _keep(self, row: tuple) -> None:
        """Keep a window's ``(regressor, target)`` among the last ``n_keep``."""
        self._rows.append(row)
        if len(self._rows) > self.n_keep:
            del self._rows[0]

    @property
    def model_u0(self) -> RBFYaw:
        """The identified model at the design speed (for these models: :attr:`model`)."""
        return self.model

    def residual(self, model: RBFYaw) -> float:
        """RMS one-window prediction error (rad/s^2) of ``model`` on the recent windows (nan if
        none): the identifier's model must beat the knowledge base's on fresh data before the
        tables are rebuilt from it."""
        if not self._rows:
            return float("nan")
        X = np.array([x for x, _ in self._rows])
        y = np.array([v for _, v in self._rows])
        return float(np.sqrt(np.mean((X @ model.params() - y) ** 2)))


@dataclass
class WindowRLS(_Windows):
    """On-line identifier of ``r' = theta^T xi(r) + b delta``.

    Borkowski §2.4; the base functions of docs/borkowski.md §4.

    Recursive least squares with exponential forgetting on the window regressors of
    :func:`window_regressors`, fed sample by sample.  Starts from a prior model whose
    confidence is set by ``p0``.

    Parameters
    ----------
    prior : RBFYaw
        Initial estimate (and the basis).
    h : s
        Sample period of :meth:`update`.
    window_s : s
        Differencing window.
    forget : -
        Forgetting factor per window (0 < forget <= 1).
    p0 : -
        Initial covariance (in scaled units; larger = weaker prior).
    b_min : 1/s^2
        Lower bound of the gain estimate (projection).
    n_keep : int
        Recent windows kept for :meth:`residual` (validation of a model on fresh data).
    """

    prior: RBFYaw
    h: float
    window_s: float = 2.0
    forget: float = 0.998
    p0: float = 0.05
    b_min: float = 1e-5
    n_keep: int = 60
    model: RBFYaw = field(init=False)

    def __post_init__(self):
        self._setup()
        self.reset()

    def reset(self) -> None:
        self._clear()
        self._w = self.model.params()
        self._P = self.p0 * np.eye(self.prior.centres.size + 1)

    def update(self, r: float, delta: float, u: float | None = None) -> None:
        """Feed one sample: yaw rate ``r`` (rad/s) and measured rudder angle ``delta`` (rad)
        (the speed ``u``, m/s, is not used by this model)."""
        row = self._row(r, delta)
        if row is None:
            return
        xm, y = row          # one window; forgetting per window
        phi = xm * self._sc
        P = self._P
        Pphi = P @ phi
        g = Pphi / (self.forget + phi @ Pphi)
        ws = self._w / self._sc
        ws = ws + g * (y - phi @ ws)
        self._P = (P - np.outer(g, Pphi)) / self.forget
        w = ws * self._sc
        w[-1] = max(w[-1], self.b_min)
        self._w = w
        self.model.theta[:] = w[:-1]
        self.model.b = float(w[-1])
        self.n_updates += 1



@dataclass
class PEIdentifier(_Windows):
    """On-line identifier of ``r' = theta^T xi(r) + b delta`` that moves the model only where
    the data determine it (Borkowski §2.4: identification on line, on the data of every mode).

    Every window of ``window_s`` seconds gives one regression row ``(phi, y)`` as in
    :func:`window_regressors`.  The identifier keeps the exponentially forgotten information
    matrix and vector (regressors ``phi = xm / sc``, parameters ``w sc``)::

        R <- forget R + phi phi^T,      z <- forget z + phi y

    and, after each window, takes one iterated-ridge step towards the least-squares fit,
    ``w <- w + (R + ridge I)^-1 (z - R w)``: a well-excited direction reaches its fit at once,
    a weakly excited one creeps, one without information keeps its value (no covariance
    wind-up: forgetting only discounts old data; a direction whose information has faded is
    frozen, not forgotten).
    The model moves only while the data *determine* the rudder gain ``b``: its conditional
    information (the Schur complement ``1 / (R^-1)_bb``, the information on ``b`` left once
    ``theta`` explains what it can) is at least ``pe_min`` and the relative standard error of
    ``b`` (residual variance of the least-squares fit times ``(R^-1)_bb``) at most
    ``b_sd_max``: noise raises the excitation needed.  Otherwise nothing moves: with
    ``b`` held at a wrong value, ``theta`` would absorb its error.  On a steady turn (constant
    ``r`` and ``delta``) the data fix only ``f(r) + b delta = 0`` and the model stays put.

    Parameters
    ----------
    prior : RBFYaw
        Initial estimate (and the basis).
    h : s
        Sample period of :meth:`update`.
    window_s : s
        Differencing window (one regression row per window).
    forget : -
        Forgetting factor per window, 0 < forget <= 1 (memory ~ window_s / (1 - forget)).
    pe_min : -
        Persistent-excitation threshold: least conditional information on ``b`` (in units of
        windows of full-scale regressor: features O(1), rudder per 0.1 rad).
    b_sd_max : -
        Largest relative standard error of ``b`` at which the model moves.
    ridge : -
        Weight of the last estimate in each step (iterated ridge regression): a direction of
        information ``ev`` moves ``ev / (ev + ridge)`` of the way to its fit per window.
    b_min : 1/s^2
        Lower bound of the gain estimate.
    n_keep : int
        Recent windows kept for :meth:`residual`.
    """

    prior: RBFYaw
    h: float
    window_s: float = 2.0
    forget: float = 0.995
    pe_min: float = 2.0
    b_sd_max: float = 0.03
    ridge: float = 0.5
    b_min: float = 1e-5
    n_keep: int = 60
    model: RBFYaw = field(init=False)

    def __post_init__(self):
        self._setup()
        if not (self.ridge > 0):
            raise ConfigError(f"identifier ridge = {self.ridge}: must be > 0")
        if not (self.pe_min > 0):
            raise ConfigError(f"identifier pe_min = {self.pe_min}: must be > 0")
        self.reset()

    def reset(self) -> None:
        self._clear()               # n_updates: windows that moved the model
        self._reset_info(self.prior.centres.size + 1)

    def _reset_info(self, n: int) -> None:
        """No data in memory, for ``n`` parameters."""
        self._R = np.zeros((n, n))
        self._z = np.zeros(n)
        self._yy = self._n = 0.0
        self.n_windows = 0
        self.b_info = 0.0           # conditional information on b (PE figure of merit)
        self.b_sd = float("inf")    # relative standard error of b from the data in memory
        self.n_excited = 0          # excited directions of R

    @property
    def b_determined(self) -> bool:
        """The data in memory determine ``b``: conditional information >= ``pe_min`` and
        relative standard error <= ``b_sd_max``."""
        return self.b_info >= self.pe_min and self.b_sd <= self.b_sd_max

    def f_info(self, r: np.ndarray) -> np.ndarray:
        """Information on ``f(r)`` (``1 / (u^T R^-1 u)``, ``u = [xi(r), 0]``) at the rates ``r``
        (rad/s, array): how well the data in memory determine the drift term there."""
        n = self._R.shape[0]
        ev, V = np.linalg.eigh(self._R)
        U = np.zeros((np.size(r), n))
        U[:, :-1] = self._f_features(np.atleast_1d(r))
        q = np.einsum("ij,ij->i", U @ V, (U @ V) / (ev + 1e-9))
        return 1.0 / q

    def determines_f(self, r: np.ndarray, info_min: float) -> bool:
        """The data in memory determine ``b``, and ``f`` at every rate of ``r`` (rad/s) with
        information >= ``info_min``: e.g. turns to both sides before the tables for both
        sides are rebuilt."""
        return self.b_determined and bool(np.all(self.f_info(r) >= info_min))

    def update(self, r: float, delta: float, u: float | None = None) -> None:
        """Feed one sample: yaw rate ``r`` (rad/s) and measured rudder angle ``delta`` (rad)
        (the speed ``u``, m/s, is not used by this model)."""
        row = self._row(r, delta)
        if row is None:
            return
        xm, y = row
        self._absorb(xm / self._sc, y)

    def _absorb(self, phi: np.ndarray, y: float) -> None:
        """One window's scaled regressor ``phi`` and slope ``y`` into the forgotten
        information, then the step (:meth:`_solve`)."""
        lam = self.forget
        self._R = lam * self._R + np.outer(phi, phi)
        self._z = lam * self._z + phi * y
        self._yy = lam * self._yy + y * y
        self._n = lam * self._n + 1.0
        self.n_windows += 1
        self._solve()

    def _solve(self):
        R, z = self._R, self._z
        w = self._params() * self._sc              # scaled parameters: phi^T w = xm^T params
        n = w.size
        ev, V = np.linalg.eigh(R)
        inv = V @ np.diag(1.0 / (ev + 1e-9)) @ V.T
        self.b_info = float(1.0 / inv[-1, -1]) if inv[-1, -1] > 0 else 0.0
        # residual variance at the least-squares fit (noise and model error, not the estimate's)
        w_ls = inv @ z
        var = max(self._yy - z @ w_ls, 0.0) / max(self._n - n, 1.0)
        self.b_sd = float(np.sqrt(var * inv[-1, -1]) / max(abs(w_ls[-1]), 1e-30))
        keep = ev >= self.pe_min
        self.n_excited = int(keep.sum())
        if not self.b_determined:           # f and b not separated: nothing moves
            return
        # one iterated-ridge step towards the least-squares fit: a direction of information
        # ev moves by ev / (ev + ridge) of its distance per window, one without none
        w = w + V @ ((V.T @ (z - R @ w)) / (ev + self.ridge))
        w = w / self._sc
        w[-1] = max(w[-1], self.b_min)
        self._set_params(w)
        self.n_updates += 1

    def _params(self) -> np.ndarray:
        """The identified parameters the regression rows are linear in."""
        return self.model.params()

    def _set_params(self, w: np.ndarray) -> None:
        self.model.theta[:] = w[:-1]
        self.model.b = float(w[-1])

    def _f_features(self, r) -> np.ndarray:
        """Rows ``u`` with ``f(r) = u^T params[:-1]`` at the rates ``r`` (rad/s, 1-D)."""
        return rbf_features(r, self.model.centres, self.model.sigma)


@dataclass
class ScaleIdentifier(_Windows):
    """On-line identifier of one time scale ``c``: ``r' = c (f_prior(r) + b_prior delta)``, the
    prior's steady-turn map ``f/b`` kept (the halved and doubled models of the adaptation
    experiments differ from the trial fit by just that).  Same interface as
    :class:`PEIdentifier` (``update, model, b_determined, determines_f, residual``).

    Each window of ``window_s`` seconds gives ``x = xm^T p_prior`` (the prior's prediction of
    the window's slope) and the measured slope ``y``; forgotten sums give the least-squares
    ``c = Sxy / Sxx``.  The model is ``c`` times the prior while the data determine ``c``: at
    least ``n_min`` windows in memory (forgotten count), information ``Sxx / (0.1 b_prior)^2
    >= pe_min`` (windows of a full-scale regressor, as for :class:`PEIdentifier`'s ``b``) and
    the relative standard error of ``c`` at most ``b_sd_max``.  One parameter misfits a ship
    whose map is not the prior's: on the Mariner's closed-loop data its relative standard error
    over the 400 s memory is 8-12 % (docs/borkowski.md §8), hence the looser default bound.

    **Interval** (:meth:`interval`): the 95 % interval of ``c`` from the same forgotten sums,
    Student t on the forgotten window count, widened by ``sqrt((1 + a) / (1 - a))`` for the
    lag-1 autocorrelation ``a`` of the window residuals (AR(1) residuals; forgotten lag-1
    sums, so no window is kept): a model that misfits the ship leaves slow, correlated
    residuals, and the plain interval would be far too narrow (on the Mariner a ≈ 0.98).

    Parameters: ``prior, h, window_s, forget, pe_min, n_keep`` as :class:`PEIdentifier`;
    ``b_sd_max`` (the bound on ``c``'s relative standard error) and ``n_min``.
    """

    prior: RBFYaw
    h: float
    window_s: float = 2.0
    forget: float = 0.995
    pe_min: float = 2.0
    b_sd_max: float = 0.15
    n_min: float = 50.0
    n_keep: int = 60
    model: RBFYaw = field(init=False)

    def __post_init__(self):
        self._setup()
        if not (self.pe_min > 0) or not (self.b_sd_max > 0):
            raise ConfigError(f"identifier pe_min = {self.pe_min}, b_sd_max = {self.b_sd_max}: "
                              "both must be > 0")
        self.reset()

    def reset(self) -> None:
        self._clear()
        self._p0 = self.prior.params().copy()
        self._x_unit = (0.1 * self.prior.b) ** 2     # a full-scale (0.1 rad) rudder's slope^2
        self._sxx = self._sxy = self._syy = self._n = 0.0
        # forgotten lag-1 sums of successive windows: x_k x_k-1, x_k y_k-1 + y_k x_k-1, y_k y_k-1
        self._lxx = self._lxy = self._lyy = 0.0
        self._last: tuple[float, float] | None = None
        self.c = 1.0
        self.n_windows = 0
        self.b_info = 0.0           # information on c (PE figure of merit)
        self.b_sd = float("inf")    # relative standard error of c

    @property
    def b_determined(self) -> bool:
        """The data in memory determine ``c`` (hence ``b``)."""
        return (self._n >= self.n_min and self.b_info >= self.pe_min
                and self.b_sd <= self.b_sd_max)

    def determines_f(self, r: np.ndarray, info_min: float) -> bool:
        """``f`` is the prior's shape times ``c``: determined wherever ``c`` is."""
        return self.b_determined

    @property
    def c_ls(self) -> float:
        """The forgotten least-squares scale of the data in memory (nan before any data); the
        model's ``c`` is it whenever the data determine it."""
        return self._sxy / self._sxx if self._sxx > 0 else float("nan")

    def lag1(self) -> float:
        """Lag-1 autocorrelation of the window residuals ``y - c_ls x`` in memory (forgotten
        sums; nan before three windows)."""
        c = self.c_ls
        sse = self._syy - 2.0 * c * self._sxy + c * c * self._sxx
        if not (self.n_windows >= 3 and sse > 0):
            return float("nan")
        return float((self._lyy - c * self._lxy + c * c * self._lxx) / sse)

    def interval(self, widen: bool = True) -> tuple[float, float]:
        """95 % interval of the model's scale ``c`` (relative to the prior): ``c +- t s``,
        ``s`` the standard error of the least-squares scale (residual variance over the
        forgotten count minus one, over ``Sxx``), ``t`` Student's on that many degrees of
        freedom, times ``sqrt((1 + a) / (1 - a))`` with ``widen`` (``a`` = :meth:`lag1`,
        clipped to [0, 0.99]).  ``(nan, nan)`` before two windows."""
        from scipy import stats
        c = self.c_ls
        dof = self._n - 1.0
        if not (self._sxx > 0 and dof > 0):
            return (float("nan"), float("nan"))
        var = max(self._syy - c * self._sxy, 0.0) / dof
        half = float(stats.t.ppf(0.975, dof)) * math.sqrt(var / self._sxx)
        if widen:
            half *= ar1_widening(self.lag1())
        return (self.c - half, self.c + half)

    def update(self, r: float, delta: float, u: float | None = None) -> None:
        """Feed one sample: yaw rate ``r`` (rad/s) and measured rudder angle ``delta`` (rad)
        (the speed ``u``, m/s, is not used by this model)."""
        row = self._row(r, delta)
        if row is None:
            return
        xm, y = row
        x, lam = float(xm @ self._p0), self.forget
        self._sxx = lam * self._sxx + x * x
        self._sxy = lam * self._sxy + x * y
        self._syy = lam * self._syy + y * y
        if self._last is not None:
            x1, y1 = self._last
            self._lxx = lam * self._lxx + x * x1
            self._lxy = lam * self._lxy + x * y1 + y * x1
            self._lyy = lam * self._lyy + y * y1
        self._last = (x, float(y))
        self._n = lam * self._n + 1.0
        self.n_windows += 1
        if not (self._sxx > 0):
            return
        c = self._sxy / self._sxx
        var = max(self._syy - c * self._sxy, 0.0) / max(self._n - 1.0, 1.0)
        self.b_info = self._sxx / self._x_unit
        self.b_sd = float(np.sqrt(var / self._sxx) / max(abs(c), 1e-30))
        if self.b_determined and c > 0:
            self.c = float(c)
            self.model = self.prior.copy()
            self.model.theta *= self.c
            self.model.b *= self.c
            self.n_updates += 1


#: rate scale of the speed-normalised model's quadratic term (rad/s): f = a0 + a1 r + a2 r|r|/R
R_REF = 1.0 * DEG


@dataclass
class PolyYaw(YawModel):
    """``f(r) = a0 + a1 r + a2 r|r| / R_REF`` (rad/s^2), ``r' = f(r) + b delta``: three base
    functions — a rudder bias, a linear damping, and Norrbin's quadratic damping ``r|r|``
    (Fossen 2021, §7.1; the form of Bech's and Norrbin's steady-turn maps).

    Parameters
    ----------
    a : shape (3,), ``[rad/s^2, 1/s, rad/s^2]``
    b : 1/s^2, > 0
    """

    a: np.ndarray
    b: float = 0.0

    def __post_init__(self):
        self.a = np.asarray(self.a, dtype=float).copy()
        if self.a.shape != (3,):
            raise ConfigError(f"PolyYaw a shape {self.a.shape}: expected (3,)")

    def f(self, r: Value) -> Any:
        r = np.asarray(r, dtype=float)
        return self.a[0] + self.a[1] * r + self.a[2] * r * np.abs(r) / R_REF

    def params(self) -> np.ndarray:
        return np.append(self.a, self.b)

    def copy(self) -> "PolyYaw":
        return PolyYaw(self.a.copy(), self.b)

    @staticmethod
    def features(r: Value) -> np.ndarray:
        """``[1, r, r|r| / R_REF]`` per rate (shape (n, 3) for an array ``r``)."""
        r = np.asarray(r, dtype=float)
        return np.stack([np.ones_like(r), r, r * np.abs(r) / R_REF], axis=-1)


_Basis = TypeVar("_Basis", "RBFYaw", "PolyYaw")


def project(model: YawModel, basis: _Basis, r_span: float, n: int = 201) -> _Basis:
    """``basis`` (a :class:`PolyYaw` or :class:`RBFYaw`, whose coefficients are replaced) with
    the least-squares fit of ``model.f`` on ``[-r_span, r_span]`` and ``model``'s ``b``."""
    rr = np.linspace(-r_span, r_span, n)
    if isinstance(basis, PolyYaw):
        X = PolyYaw.features(rr)
    else:
        X = rbf_features(rr, basis.centres, basis.sigma)
    out = basis.copy()
    w = np.linalg.lstsq(X, np.asarray(model.f(rr)), rcond=None)[0]
    if isinstance(out, PolyYaw):
        out.a = w
    else:
        out.theta = w
    out.b = float(model.b)
    return out


class _AtSpeed(YawModel):
    def __init__(self, model: YawModel, q: float):
        self.m, self.q, self.b = model, float(q), q * q * model.b

    def f(self, r):
        return self.q * self.q * self.m.f(np.asarray(r, dtype=float) / self.q)


def at_speed_ratio(model: YawModel, q: float) -> YawModel:
    """``model`` (at ``U0``) at the speed ``q U0``: ``f_q(r) = q^2 f(r / q)``, ``b_q = q^2 b``
    (:func:`froude_rows`)."""
    return _AtSpeed(model, q)


def froude_rows(r: np.ndarray, delta: np.ndarray, q: np.ndarray, h: float, n_win: int,
                centres: np.ndarray | None = None,
                sigma: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Window rows of the speed-normalised model ``r' = q^2 (F(r / q) + b delta)``, ``q = U /
    U0`` (Froude scaling at constant length: ``K ~ U/L, T ~ L/U``, so ``f`` and ``b`` scale
    with ``q^2`` and rates with ``q``; Fossen 2021, §7.1).  With ``centres`` the RBF form,
    ``[q^2 xi(r / q), q^2 delta]``; without, the :class:`PolyYaw` form ``[q^2, q r, r|r| /
    R_REF, q^2 delta]``.  Trapezoidal window means as :func:`window_regressors`; ``y`` the
    window slopes (rad/s^2)."""
    r, delta, q = (np.asarray(a, dtype=float) for a in (r, delta, q))
    q2 = (q * q)[:, None]
    if centres is None:
        F = PolyYaw.features(r / q) * q2
    else:
        F = rbf_features(r / q, centres, sigma) * q2
    X = window_means(np.column_stack([F, q2[:, 0] * delta]), n_win)
    return X, (r[n_win:] - r[:-n_win]) / (n_win * h)


def fit_froude(r: np.ndarray, delta: np.ndarray, u: np.ndarray, h: float, U0: float,
               window_s: float = 2.0,
               r_span: float = 1.0 * DEG, m: int = 11, ridge: float = 1e-6) -> RBFYaw:
    """Least-squares fit of the speed-normalised :class:`PolyYaw` model (:func:`froude_rows`) to
    a log with speed ``u`` (m/s), the model at ``U0``, as an RBF model on ``m`` centres over
    ``[-r_span, r_span]`` (the knowledge base's and the FL's basis)."""
    n_win = max(1, int(round(window_s / h)))
    X, y = froude_rows(r, delta, np.asarray(u, float) / U0, h, n_win)
    w = ridge_ls(X, y, ridge)
    if not (w[-1] > 0):
        raise DataError(f"fitted rudder gain b = {w[-1]:.3g} 1/s^2 is not positive: the log does "
                        "not excite the rudder enough (use a zig-zag or random-step trial)")
    return project(PolyYaw(w[:-1], float(w[-1])), RBFYaw.zeros(1.0, r_span, m), r_span)


@dataclass
class FroudeIdentifier(PEIdentifier):
    """:class:`PEIdentifier` on the speed-normalised three-function model (``id_model=froude``):
    ``r' = q^2 (F(r / q) + b delta)``, ``F`` a :class:`PolyYaw`, ``q = u / U0`` from the
    measured speed (:func:`froude_rows`).  The same forgetting, iterated-ridge step and
    excitation check (on ``b``), on four parameters instead of the RBF model's twelve.

    Why (docs/borkowski.md §8): in closed loop the rudder follows the yaw rate, and twelve free
    parameters let the fit trade ``f`` against ``b`` (the Mariner's closed-loop RBF fit had a
    course-unstable ``f`` near r = 0); and the ship slows in its turns (the Mariner by 18 %),
    which a model at one speed reads as a weaker rudder.  ``model`` is the identified ``F`` at
    ``U0`` projected on the prior's RBF basis, for the tables; :meth:`residual` judges models
    on Froude-normalised rows.

    Parameters: those of :class:`PEIdentifier`, and ``U0`` (m/s), the speed of the model (the
    knowledge base's build speed).
    """

    U0: float = 1.0

    def __post_init__(self):
        if not (self.U0 > 0):
            raise ConfigError(f"identifier U0 = {self.U0}: must be > 0 m/s")
        self.r_span = float(max(abs(self.prior.centres[0]), abs(self.prior.centres[-1])))
        super().__post_init__()

    def reset(self) -> None:
        self._clear()
        self.poly = project(self.prior, PolyYaw(np.zeros(3), self.prior.b), self.r_span)
        self._sc = np.array([1.0, R_REF, R_REF, 0.1])      # regressors O(1), rudder per 0.1 rad
        self._reset_info(4)
        self._buf_q: list[float] = []
        self._sq = 0.0              # forgotten sum of the windows' mean speed ratios
        self.q_mean = 1.0           # the data's speed ratio: the tables' model is F at it

    def _params(self) -> np.ndarray:
        return self.poly.params()

    def _set_params(self, w: np.ndarray) -> None:
        self.poly = PolyYaw(w[:-1], float(w[-1]))
        self.model = project(at_speed_ratio(self.poly, self.q_mean), self.model, self.r_span)

    def _f_features(self, r) -> np.ndarray:
        return PolyYaw.features(r)

    @property
    def model_u0(self) -> RBFYaw:
        """The identified ``F`` (at ``U0``) on the prior's RBF basis."""
        return project(self.poly, self.model, self.r_span)

    def update(self, r: float, delta: float, u: float | None = None) -> None:
        """Feed one sample: yaw rate ``r`` (rad/s), measured rudder angle ``delta`` (rad) and
        speed through the water ``u`` (m/s; None or not positive: ``U0``)."""
        q = float(u) / self.U0 if (u is not None and u > 0) else 1.0
        self._buf_q.append(q)
        self._buf_r.append(float(r))
        self._buf_d.append(float(delta))
        if len(self._buf_r) <= self.n_win:
            return
        ra, da, qa = (np.asarray(b) for b in (self._buf_r, self._buf_d, self._buf_q))
        self._buf_r, self._buf_d, self._buf_q = [float(r)], [float(delta)], [q]
        X, ys = froude_rows(ra, da, qa, self.h, self.n_win)
        Xr, _ = froude_rows(ra, da, qa, self.h, self.n_win, self.model.centres, self.model.sigma)
        y = float(ys[0])
        self._keep((Xr[0], y))
        # the data's mean speed ratio, forgotten as the information is (before the step: the
        # tables' model is F at it)
        lam = self.forget
        self._sq = lam * self._sq + float(qa.mean())
        self.q_mean = self._sq / (lam * self._n + 1.0)
        self._absorb(X[0] / self._sc, y)


def window_row(r: np.ndarray, delta: np.ndarray, h: float, centres: np.ndarray,
               sigma: float) -> tuple[np.ndarray, float]:
    """One regression row of a window of samples ``r`` (rad/s), ``delta`` (rad) at period
    ``h`` (s): trapezoidal means of ``[xi(r), delta]`` and the slope ``(r_end - r_0)/T``."""
    xi = rbf_features(r, centres, sigma)
    n_win = r.size - 1
    xm = np.append(0.5 * (xi[0] + xi[-1]) + xi[1:-1].sum(0),
                   0.5 * (delta[0] + delta[-1]) + delta[1:-1].sum()) / n_win
    return xm, (r[-1] - r[0]) / (n_win * h)


def f_error(model: YawModel, ref: YawModel, r_span: float, n: int = 201) -> float:
    """Relative RMS difference of ``f`` over ``[-r_span, r_span]`` (rad/s):
    ``||f - f_ref|| / ||f_ref||`` (the figure the adaptation targets are stated in)."""
    rr = np.linspace(-r_span, r_span, n)
    fr = np.asarray(ref.f(rr))
    return float(np.linalg.norm(np.asarray(model.f(rr)) - fr)
                 / max(float(np.linalg.norm(fr)), 1e-30))


def ar1_widening(a: float) -> float:
    """Factor on a 95 % half width for residuals with lag-1 autocorrelation ``a`` (AR(1)): the
    variance of a mean grows by ``(1 + a) / (1 - a)``, so the half width by its root; ``a``
    clipped to [0, 0.99], nan read as 0 (white)."""
    a = min(max(a, 0.0), 0.99) if math.isfinite(a) else 0.0
    return math.sqrt((1.0 + a) / (1.0 - a))


def fit_scale(r: np.ndarray, delta: np.ndarray, h: float, prior: RBFYaw, window_s: float = 2.0,
              step: int | None = None, forget: float = 1.0) -> float:
    """Batch least-squares time scale ``c`` of ``r' = c (f_prior(r) + b_prior delta)`` on a log
    (:class:`ScaleIdentifier`'s model class): ``c = sum w x y / sum w x^2`` over windows of
    ``window_s`` seconds, ``x`` the prior's mean predicted slope (trapezoid, as
    :func:`window_means`) and ``y`` the measured one.  ``step`` (samples, default one window):
    the windows' spacing, so that by default they are the identifier's, sharing their end
    samples from the first; ``forget`` weighs window ``k`` of ``n`` by ``forget^(n-1-k)`` (1:
    all alike; the identifier's factor: its forgotten sums).

    Parameters
    ----------
    r : rad/s, shape (n,)
    delta : rad, shape (n,) (measured rudder angle)
    h : s, the log's sample period
    """
    r, delta = np.asarray(r, float), np.asarray(delta, float)
    n_win = max(1, int(round(window_s / h)))
    if r.size <= n_win:
        raise DataError(f"log of {r.size} samples is shorter than one window of {n_win}")
    X, y = window_regressors(r, delta, h, n_win, prior.centres, prior.sigma)
    k = np.arange(0, y.size, n_win if step is None else int(step))
    x, y = X[k] @ prior.params(), y[k]
    w = float(forget) ** np.arange(k.size - 1, -1, -1)
    sxx = float(np.sum(w * x * x))
    if not (sxx > 0):
        raise DataError("the log does not excite the prior's prediction (x = 0 in every window)")
    return float(np.sum(w * x * y) / sxx)
