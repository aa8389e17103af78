"""Travel-time LQR of Lee, "Optimal Design of Automatic Steering System of Ships at Sea".

The cost is the increase of travel time (eqs 11-14)::

    Delta T ~ int (I_c + sigma) dt = 1/2 int (theta^2 + rho delta^2) dt = J,   rho = 2 k_sigma

so ``J`` is itself a time (s, with theta and delta in rad).  The optimal law is
``delta = -W X`` with ``W = R^-1 B' P`` and ``P`` from the Riccati equation (eqs 17-18),
``Q = diag(1, 0, 0)``, ``R = rho``.  Integral action (eqs 25-29) augments the state with
``xi = mu/U`` (``xi' = theta``, drift neglected) and adds ``(mu/U)^2`` to the cost (eq 27 is
printed ``(mu - U)^2``: read as ``(mu/U)^2``).

The Riccati equation is solved by :func:`scipy.linalg.solve_continuous_are`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike

from ..errors import ConfigError, DesignError
from ..models.base import ShipModel, speed_loss_rho
from ..models.nomoto import lee_state_space

#: Default weight (1/s^2) of ``(mu/U)^2`` in the integral-action cost.  Eq 27 puts 1 there;
#: on FUJI that gives W = (4.6, 8.2, 34), a loop that the real steering gear (2.5 deg/s)
#: cannot follow: heading errors above ~3 deg end in a limit cycle at full rudder.  0.01
#: (a 10 s time scale on the offset) keeps the loop stable up to > 30 deg; ``q_int = 1`` is
#: the literal eq 27.
DEFAULT_Q_INT = 0.01


@dataclass(frozen=True)
class LQRDesign:
    """Result of a (travel-time) LQR design.

    Attributes
    ----------
    A, B, C : ndarray
        Design model (without the integral state), Lee eq 16.
    Q, R : ndarray
        Weights of the (possibly augmented) problem.
    P : ndarray
        Stabilising solution of the Riccati equation (eq 18), augmented if ``integral``.
    W : ndarray, shape (n,)
        State gain on ``X = (theta, r, x3)`` (eq 17; with integral action the ``W`` of eq 29).
    W_I : float or None
        Integral gain on ``xi = mu/U`` [rad s] (eq 29), None without integral action.
    poles : ndarray of complex
        Closed-loop poles (eigenvalues of ``A - B W``, eq 19, augmented if ``integral``), 1/s.
    rho : float
        Rudder weight (1/rad^2 relative to the heading weight 1).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    P: np.ndarray
    W: np.ndarray
    W_I: float | None
    poles: np.ndarray
    rho: float

    @property
    def integral(self) -> bool:
        return self.W_I is not None

    @property
    def gain(self) -> np.ndarray:
        """The full gain row ``(W, W_I)`` (or ``W``) on the (augmented) state."""
        return self.W if self.W_I is None else np.append(self.W, self.W_I)

    def cost(self, x0: ArrayLike) -> float:
        """Optimal cost ``J = 1/2 x0' P x0`` (eq 14) from the (augmented) initial state ``x0``."""
        x0 = np.asarray(x0, dtype=float)
        return 0.5 * float(x0 @ self.P @ x0)

    def as_dict(self) -> dict:
        """JSON-ready dictionary (the ``design lqr --json`` contract)."""
        d = {"W": self.W.tolist(), "closed_loop_poles": [[p.real, p.imag] for p in self.poles],
             "P": self.P.tolist(), "rho": self.rho}
        if self.W_I is not None:
            d["W_I"] = self.W_I
        return d


def check_rho(rho: Any) -> float:
    """``rho`` as a float, or :class:`DesignError` if it is not a finite positive number."""
    try:
        rho = float(rho)
    except (TypeError, ValueError):
        raise DesignError(f"rho = {rho!r}: must be a number") from None
    if not (math.isfinite(rho) and rho > 0):
        raise DesignError(f"rho = {rho!r}: the rudder weight must be finite and > 0 "
                          "(R = rho must be positive definite)")
    return rho


def _pbh_unstable(A, M, side: str, tol=1e-9):
    """Eigenvalues of A with Re >= 0 that fail the PBH rank test with M (B or C)."""
    n = A.shape[0]
    bad = []
    for lam in np.linalg.eigvals(A):
        if lam.real < -tol:
            continue
        blk = (np.hstack([A - lam * np.eye(n), M]) if side == "B"
               else np.vstack([A - lam * np.eye(n), M]))
        s = np.linalg.svd(blk, compute_uv=False)
        if s[-1] <= tol * max(1.0, s[0]):  # rank deficient: the mode is not reached/seen
            bad.append(lam)
    return bad


def lqr(A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike
        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous LQR: ``(K, P, poles)`` with ``K = R^-1 B' P`` (Lee eqs 17-19).

    Parameters
    ----------
    A : (n, n) ndarray
    B : (n, m) ndarray
    Q : (n, n) ndarray, symmetric positive semi-definite
    R : (m, m) ndarray, symmetric positive definite

    Returns
    -------
    K : (m, n) ndarray
        State-feedback gain of ``u = -K x``.
    P : (n, n) ndarray
        Stabilising solution of ``A' P + P A - P B R^-1 B' P + Q = 0`` (symmetric).
    poles : (n,) ndarray of complex
        Closed-loop poles, the eigenvalues of ``A - B K`` (1/s).

    Raises
    ------
    DesignError
        If the weights are invalid, ``(A, B)`` is not stabilisable, ``(A, Q)`` not detectable,
        or the Riccati equation has no stabilising solution.

    Examples
    --------
    The double integrator with unit weights has the known gain ``K = (1, sqrt 3)``:

    >>> import numpy as np
    >>> A, B = [[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]]
    >>> K, P, poles = lqr(A, B, np.eye(2), [[1.0]])
    >>> np.allclose(K, [[1.0, np.sqrt(3.0)]]), bool(np.all(poles.real < 0))
    (True, True)
    >>> res = np.array(A).T @ P + P @ A - P @ np.array(B) @ np.array(B).T @ P + np.eye(2)
    >>> bool(np.abs(res).max() < 1e-12)                 # P solves the Riccati equation
    True
    """
    A, B, Q, R = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, Q, R))
    n = A.shape[0]
    if A.shape != (n, n) or B.shape[0] != n or Q.shape != (n, n) or R.shape != (B.shape[1],) * 2:
        raise DesignError(f"LQR: inconsistent shapes A{A.shape} B{B.shape} Q{Q.shape} R{R.shape}")
    for name, M in (("A", A), ("B", B), ("Q", Q), ("R", R)):
        if not np.all(np.isfinite(M)):
            raise DesignError(f"LQR: {name} has non-finite entries")
    if not np.allclose(Q, Q.T) or np.linalg.eigvalsh(0.5 * (Q + Q.T)).min() < -1e-12:
        raise DesignError("LQR: Q must be symmetric positive semi-definite")
    if not np.allclose(R, R.T) or np.linalg.eigvalsh(0.5 * (R + R.T)).min() <= 0:
        raise DesignError("LQR: R must be symmetric positive definite (rho > 0)")
    bad = _pbh_unstable(A, B, "B")
    if bad:
        raise DesignError("LQR: (A, B) is not stabilisable: the mode(s) at "
                          f"{', '.join(f'{z:.4g}' for z in bad)} 1/s cannot be moved by the rudder")
    # detectability of (A, Q^1/2): modes with Re >= 0 must be seen by the cost
    w, v = np.linalg.eigh(0.5 * (Q + Q.T))
    Qh = (v * np.sqrt(np.clip(w, 0, None))) @ v.T
    bad = _pbh_unstable(A, Qh, "C")
    if bad:
        raise DesignError("LQR: (A, Q) is not detectable: the mode(s) at "
                          f"{', '.join(f'{z:.4g}' for z in bad)} 1/s are not weighted by Q")
    try:
        P = sla.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as e:
        raise DesignError(f"LQR: the Riccati equation has no stabilising solution ({e})") from None
    P = 0.5 * (P + P.T)
    K = np.linalg.solve(R, B.T @ P)
    poles = np.linalg.eigvals(A - B @ K)
    if not np.all(poles.real < 0):
        raise DesignError(f"LQR: closed loop not stable, poles {poles}")
    return K, P, poles


def design_model(ship: ShipModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C)`` of the linear (or linearised) yaw model of ``ship`` (Lee eq 16).

    Uses ``ship.nomoto2() -> (K, T1, T2, T3)``; ``T2 = T3 = 0`` gives the 2-state model
    ``(psi, r)``.

    Returns
    -------
    A : (n, n) ndarray
    B : (n, 1) ndarray
        Input: the rudder angle (rad).
    C : (1, n) ndarray
        Output: the heading (rad); the state is ``(psi, r, x3)`` (``n = 3``) or ``(psi, r)``.

    Raises
    ------
    DesignError
        If the ship has no usable linear yaw model.

    Examples
    --------
    FUJI's Nomoto model ``K (1 + T3 s) / (s (1 + T1 s)(1 + T2 s))``, ``T1 = 10 s``,
    ``T2 = 4 s``: the poles of ``A`` are ``0, -1/T1, -1/T2``.

    >>> import numpy as np
    >>> from coursekeeper.models import get_ship
    >>> A, B, C = design_model(get_ship("fuji"))
    >>> A.shape, B.shape, C.shape
    ((3, 3), (3, 1), (1, 3))
    >>> np.allclose(np.sort(np.linalg.eigvals(A).real), [-0.25, -0.1, 0.0])
    True
    """
    try:
        K, T1, T2, T3 = (float(v) for v in ship.nomoto2())
    except NotImplementedError:
        raise DesignError(f"ship {getattr(ship, 'name', ship)!r} has no linear yaw model "
                          "(nomoto2)") from None
    if not all(math.isfinite(v) for v in (K, T1, T2, T3)) or T1 == 0 or K == 0:
        raise DesignError(f"ship {ship.name!r}: linear model K={K}, T1={T1}, T2={T2}, T3={T3} "
                          "is not usable (need finite values, K != 0, T1 != 0)")
    if T2 == 0.0 and T3 != 0.0:
        raise DesignError(f"ship {ship.name!r}: T2 = 0 with T3 = {T3} is not a proper Nomoto model")
    return lee_state_space(K, T1, T2, T3)


def travel_time_lqr(A: ArrayLike, B: ArrayLike, C: ArrayLike, rho: float, integral: bool = False,
                    q_int: float = DEFAULT_Q_INT) -> LQRDesign:
    """Lee's travel-time LQR: ``Q = C' C`` (= diag(1, 0, 0)), ``R = rho`` (eqs 14, 17-19).

    Parameters
    ----------
    A, B, C : ndarray
        Yaw model, state ``(theta [rad], r [rad/s], x3 ...)``, output ``theta``.
    rho : 1/rad^2 (relative weight)
        Rudder weight, ``rho = 2 k_sigma`` (eq 14); 4.0 for FUJI.
    integral : bool
        Augment with ``xi = mu/U`` (``xi' = theta``, eq 25) and weight ``q_int xi^2`` (eq 27,
        read as ``(mu/U)^2``); the law becomes ``delta = -W X - W_I xi`` (eq 29).
    q_int : 1/s^2
        Weight of ``xi^2``; 1 in eq 27, :data:`DEFAULT_Q_INT` = 0.01 by default (see there).

    Returns
    -------
    LQRDesign
        Gains ``W`` (and ``W_I`` with integral action), the Riccati solution ``P``, the
        closed-loop poles and the weights.

    Raises
    ------
    DesignError
        If ``rho`` or ``q_int`` is not finite and positive, or :func:`lqr` fails.

    Examples
    --------
    The heading is the integral of the rate and the rudder does not enter it, so the
    (1,1) Riccati equation gives the heading gain ``W_theta = 1/sqrt(rho)`` for any ship:

    >>> import numpy as np
    >>> from coursekeeper.models import get_ship
    >>> A, B, C = design_model(get_ship("fuji"))
    >>> d = travel_time_lqr(A, B, C, rho=4.0)
    >>> round(float(d.W[0]), 12), bool(np.all(d.poles.real < 0))
    (0.5, True)
    >>> x0 = np.array([0.1, 0.0, 0.0])                  # 0.1 rad off course, at rest
    >>> round(d.cost(x0), 6) == round(0.5 * float(x0 @ d.P @ x0), 6)   # J = x0' P x0 / 2
    True
    >>> di = travel_time_lqr(A, B, C, rho=4.0, integral=True)
    >>> di.W_I is not None and bool(np.all(di.poles.real < 0)), len(di.poles)
    (True, 4)
    """
    rho = check_rho(rho)
    A, B, C = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, C))
    n = A.shape[0]
    if integral:
        if not (math.isfinite(q_int) and q_int > 0):
            raise DesignError(f"q_int = {q_int}: must be finite and > 0")
        Aa = np.block([[A, np.zeros((n, 1))], [C[:1], np.zeros((1, 1))]])
        Ba = np.vstack([B, [[0.0]]])
        Qa = np.zeros((n + 1, n + 1))
        Qa[:n, :n] = C[:1].T @ C[:1]
        Qa[n, n] = q_int
        K, P, poles = lqr(Aa, Ba, Qa, [[rho]])
        return LQRDesign(A, B, C, Qa, np.array([[rho]]), P, K[0, :n].copy(), float(K[0, n]),
                         poles, rho)
    Q = C[:1].T @ C[:1]
    K, P, poles = lqr(A, B, Q, [[rho]])
    return LQRDesign(A, B, C, Q, np.array([[rho]]), P, K[0].copy(), None, poles, rho)


def rho_of_ship(ship: ShipModel) -> float:
    """``rho = 2 k_sigma`` (eq 14) from the ship's rudder speed-loss coefficient ``K2``.

    Returns
    -------
    float
        The rudder weight (1/rad^2).

    Raises
    ------
    ConfigError
        If the ship has none (give ``rho`` or trials then).

    Examples
    --------
    >>> from coursekeeper.models import get_ship
    >>> rho_of_ship(get_ship("fuji"))                   # K2 = 2 1/rad^2
    4.0
    """
    rho = speed_loss_rho(ship)
    if rho is None:
        raise ConfigError(f"ship {ship.name!r} has no rudder speed-loss coefficient "
                          "(speed_loss.K2 = 0): give rho, or trials to measure it (Lee eq 10)")
    return rho


def lqr_for_ship(ship: ShipModel, rho: float | None = None, integral: bool = False,
                 q_int: float = DEFAULT_Q_INT) -> LQRDesign:
    """Travel-time LQR for a ship's linear yaw model; ``rho`` defaults to ``2 K2`` of the ship.

    Returns
    -------
    LQRDesign
        :func:`travel_time_lqr` on :func:`design_model` of ``ship``.

    Examples
    --------
    >>> from coursekeeper.models import get_ship
    >>> d = lqr_for_ship(get_ship("fuji"))
    >>> d.rho, round(float(d.W[0]), 12)                # rho = 2 K2, W_theta = 1/sqrt(rho)
    (4.0, 0.5)
    """
    A, B, C = design_model(ship)
    return travel_time_lqr(A, B, C, rho_of_ship(ship) if rho is None else rho, integral, q_int)


# ---- trajectory costs (eqs 13-14) ------------------------------------------------------------

def quadratic_cost(t: ArrayLike, theta: ArrayLike, delta: ArrayLike, rho: float
                   ) -> float | np.ndarray:
    """``J = 1/2 int (theta^2 + rho delta^2) dt`` (eq 14), trapezoidal rule.

    Parameters
    ----------
    t : (n_t,) s
    theta : (..., n_t) rad
        Heading deviation (wrap it with :func:`coursekeeper.units.wrap_pi` first).
    delta : (..., n_t) rad
        Rudder angle.
    rho : 1/rad^2

    Returns
    -------
    float or ndarray
        ``J`` (s, for ``theta`` and ``delta`` in rad), one per leading index.

    Examples
    --------
    A constant 0.1 rad off course for 10 s with the rudder amidships:
    ``J = 1/2 0.1^2 10 = 0.05 s``.

    >>> import numpy as np
    >>> t = np.linspace(0.0, 10.0, 101)
    >>> round(float(quadratic_cost(t, np.full(101, 0.1), np.zeros(101), 4.0)), 12)
    0.05
    """
    theta, delta = np.asarray(theta, float), np.asarray(delta, float)
    return 0.5 * np.trapezoid(theta ** 2 + rho * delta ** 2, np.asarray(t, float), axis=-1)


def travel_time_increase(t: ArrayLike, theta: ArrayLike, delta: ArrayLike | None = None,
                         k_sigma: float | None = None, u: ArrayLike | None = None,
                         U0: float | None = None, exact: bool = True) -> float | np.ndarray:
    """Increase of travel time ``Delta T`` (s), Lee eq 13.

    ``Delta T = int ((1 + I_c)/(1 - sigma) - 1) dt``: the ship covers ``(1 + I_c)`` times the
    along-track distance at ``(1 - sigma)`` times the nominal speed.

    Parameters
    ----------
    t : (n_t,) s
    theta : (..., n_t) rad
        Heading deviation from the track direction.
    delta : (..., n_t) rad, optional
        Rudder angle; with ``k_sigma`` gives ``sigma = k_sigma delta^2`` (eq 10).
    k_sigma : 1/rad^2, optional
    u, U0 : m/s, optional
        Simulated surge speed and nominal speed: ``sigma = 1 - u/U0`` (used if given, so the
        surge lag ``T0`` of eq 7 is included).
    exact : bool
        True: ``I_c = 1/cos(theta) - 1`` (eq 11 without approximation) and the exact ratio;
        False: the small-angle form ``int (theta^2/2 + sigma) dt`` (eqs 12-13 right), which
        with ``sigma = k_sigma delta^2`` equals ``J`` of eq 14 for ``rho = 2 k_sigma``.

    Returns
    -------
    float or ndarray
        ``Delta T`` (s), one per leading index.

    Raises
    ------
    ConfigError
        Without ``u`` and ``U0``, or ``delta`` and ``k_sigma``.

    Examples
    --------
    The small-angle form is ``J`` of eq 14 with ``rho = 2 k_sigma``; the exact one is a
    little larger (``1/cos`` and ``1/(1 - sigma)`` grow faster than their expansions):

    >>> import numpy as np
    >>> t = np.linspace(0.0, 100.0, 1001)
    >>> theta, delta = 0.1 * np.sin(0.1 * t), 0.05 * np.cos(0.1 * t)
    >>> small = travel_time_increase(t, theta, delta, k_sigma=2.0, exact=False)
    >>> bool(np.isclose(small, quadratic_cost(t, theta, delta, rho=4.0), rtol=1e-12))
    True
    >>> exact = travel_time_increase(t, theta, delta, k_sigma=2.0)
    >>> bool(small < exact < 1.01 * small)
    True
    """
    theta = np.asarray(theta, float)
    t = np.asarray(t, float)
    if u is not None:
        if U0 is None:
            raise ConfigError("travel_time_increase: u needs U0")
        sigma = 1.0 - np.asarray(u, float) / float(U0)
    elif delta is not None and k_sigma is not None:
        sigma = float(k_sigma) * np.asarray(delta, float) ** 2
    else:
        raise ConfigError("travel_time_increase: give u and U0, or delta and k_sigma")
    if exact:
        Ic = 1.0 / np.cos(theta) - 1.0
        f = (1.0 + Ic) / (1.0 - sigma) - 1.0
    else:
        f = 0.5 * theta ** 2 + sigma
    return np.trapezoid(f, t, axis=-1)
