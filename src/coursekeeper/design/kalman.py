"""Steady-state Kalman filter for the Nomoto yaw model: the modern (LQG) baseline for Lee's
functional observer.

Model (discretised with zero-order hold at the autopilot period ``dt``)::

    X_(k+1) = Phi X_k + Gamma (delta_k + w_k),    y_k = C X_k + v_k

``w`` is a white equivalent-rudder disturbance (the weather enters like the rudder, van
Amerongen), ``v`` the heading (and optionally rate) sensor noise.  The steady-state gain comes
from :func:`scipy.linalg.solve_discrete_are`; the continuous version from
:func:`scipy.linalg.solve_continuous_are`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike

from ..discrete import van_loan, zoh
from ..errors import DesignError

__all__ = ["KalmanDesign", "kalman_discrete", "kalman_discrete_qr", "kalman_continuous",
           "posterior_covariance", "wave_filter_model", "zoh", "van_loan"]


@dataclass(frozen=True)
class KalmanDesign:
    """Steady-state (discrete) Kalman filter.

    Attributes
    ----------
    Phi, Gamma, C : ndarray
        Discrete model at ``dt``.
    L : (n, r) ndarray
        Measurement-update gain: ``x_post = x_prior + L (y - C x_prior)``.
    P : (n, n) ndarray
        Steady-state prior error covariance.
    dt : s
    """

    Phi: np.ndarray
    Gamma: np.ndarray
    C: np.ndarray
    L: np.ndarray
    P: np.ndarray
    dt: float

    @property
    def poles(self) -> np.ndarray:
        """Continuous-equivalent poles (1/s) of the estimation error ``log(eig)/dt``."""
        n = self.Phi.shape[0]
        z = np.linalg.eigvals((np.eye(n) - self.L @ self.C) @ self.Phi)
        return np.log(z.astype(complex)) / self.dt


def _steady_state(Phi: np.ndarray, Gam: np.ndarray, C: np.ndarray, Qd: np.ndarray,
                  Rd: np.ndarray, dt: float) -> KalmanDesign:
    """The steady-state filter of the discrete model: the prior covariance ``P`` of the
    discrete Riccati equation (:func:`scipy.linalg.solve_discrete_are`, ``Qd`` regularised by
    ``1e-15 I``; ``P`` made exactly symmetric) and the measurement-update gain
    ``L = P C' (C P C' + Rd)^-1``.  The one Riccati-and-gain step of both designs."""
    try:
        P = sla.solve_discrete_are(Phi.T, C.T, Qd + 1e-15 * np.eye(len(Phi)), Rd)
    except (np.linalg.LinAlgError, ValueError) as e:
        raise DesignError(f"Kalman: no steady-state solution ({e})") from None
    P = 0.5 * (P + P.T)
    L = P @ C.T @ np.linalg.inv(C @ P @ C.T + Rd)
    return KalmanDesign(Phi, Gam, C, L, P, float(dt))


def kalman_discrete(A: ArrayLike, B: ArrayLike, C: ArrayLike, dt: float, sigma_w: float,
                    sigma_v: ArrayLike) -> KalmanDesign:
    """Steady-state Kalman filter of the ZOH-discretised model.

    Parameters
    ----------
    A, B, C : ndarray
        Continuous yaw model (Lee eq 16); ``B`` also carries the disturbance.
    dt : s
        Sample period.
    sigma_w : rad
        Standard deviation of the equivalent-rudder disturbance per sample.
    sigma_v : rad (heading) [, rad/s (rate)] per measured output

    Returns
    -------
    KalmanDesign
        The discrete model, the measurement-update gain ``L`` and the steady-state prior
        covariance ``P``.

    Raises
    ------
    DesignError
        If ``dt`` or a noise level is not positive, or no steady state exists.

    Examples
    --------
    A random walk ``x_(k+1) = x_k + w_k`` seen through unit noise has the known steady
    state ``P = (1 + sqrt 5)/2`` (the golden ratio: ``P = P - P^2/(P + 1) + 1``) and the
    gain ``L = P/(P + 1)``:

    >>> import numpy as np
    >>> kf = kalman_discrete([[0.0]], [[1.0]], [[1.0]], dt=1.0, sigma_w=1.0, sigma_v=1.0)
    >>> bool(np.isclose(kf.P[0, 0], (1 + np.sqrt(5)) / 2)), bool(np.isclose(kf.L[0, 0], 0.618034))
    (True, True)

    On FUJI's model with a gyro of 0.1 deg the estimation error is stable:

    >>> from coursekeeper.models import get_ship
    >>> from coursekeeper.design import design_model
    >>> from coursekeeper.units import DEG
    >>> A, B, C = design_model(get_ship("fuji"))
    >>> kf = kalman_discrete(A, B, C, dt=0.5, sigma_w=1 * DEG, sigma_v=0.1 * DEG)
    >>> kf.L.shape, bool(np.all(kf.poles.real < 0))
    ((3, 1), True)
    """
    if not (dt > 0):
        raise DesignError(f"Kalman: dt = {dt}: must be > 0 s")
    sv = np.atleast_1d(np.asarray(sigma_v, float))
    C = np.atleast_2d(np.asarray(C, float))
    if sv.size != C.shape[0] or not np.all(sv > 0) or not (sigma_w > 0):
        raise DesignError(f"Kalman: sigma_w = {sigma_w}, sigma_v = {sv}: need positive noise "
                          f"levels, one sigma_v per output ({C.shape[0]})")
    Phi, Gam = zoh(A, B, dt)
    Qd = (Gam * sigma_w) @ (Gam * sigma_w).T
    Rd = np.diag(sv ** 2)
    return _steady_state(Phi, Gam, C, Qd, Rd, dt)


def kalman_continuous(A: ArrayLike, G: ArrayLike, C: ArrayLike, Qw: ArrayLike, Rv: ArrayLike
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Continuous steady-state Kalman-Bucy gain ``(L, P)``, ``L = P C' Rv^-1``.

    Parameters
    ----------
    G : (n, q) disturbance input, Qw : (q, q) its intensity, Rv : (r, r) measurement intensity.

    Returns
    -------
    L : (n, r) ndarray
        Observer gain of ``x_hat' = A x_hat + L (y - C x_hat)`` (+ the known inputs).
    P : (n, n) ndarray
        Steady-state error covariance, ``A P + P A' - P C' Rv^-1 C P + G Qw G' = 0``.

    Raises
    ------
    DesignError
        If the Riccati equation has no stabilising solution.

    Examples
    --------
    A continuous random walk of unit intensity seen through unit noise: ``P = 1``, ``L = 1``
    (``0 = 1 - P^2``).

    >>> L, P = kalman_continuous([[0.0]], [[1.0]], [[1.0]], 1.0, 1.0)
    >>> round(float(L[0, 0]), 12), round(float(P[0, 0]), 12)
    (1.0, 1.0)
    """
    A, G, C = (np.atleast_2d(np.asarray(M, float)) for M in (A, G, C))
    Qw, Rv = np.atleast_2d(np.asarray(Qw, float)), np.atleast_2d(np.asarray(Rv, float))
    try:
        P = sla.solve_continuous_are(A.T, C.T, G @ Qw @ G.T, Rv)
    except (np.linalg.LinAlgError, ValueError) as e:
        raise DesignError(f"Kalman-Bucy: no steady-state solution ({e})") from None
    return P @ C.T @ np.linalg.inv(Rv), P


def kalman_discrete_qr(A: ArrayLike, B: ArrayLike, G: ArrayLike, C: ArrayLike, dt: float,
                       Qc: ArrayLike, Rd: ArrayLike) -> KalmanDesign:
    """Steady-state Kalman filter of ``x' = A x + B u + G w``, ``y_k = C x_k + v_k``.

    Parameters
    ----------
    A, B, G, C : ndarray
        Continuous model; ``u`` is held over a sample (ZOH), ``w`` is continuous white noise.
    dt : s
    Qc : (q, q) intensity of ``w`` (unit^2 s);  Rd : (r, r) covariance of ``v_k`` per sample.

    Returns
    -------
    KalmanDesign
        Its ``P`` is the prior (predicted) error covariance of the discrete Riccati equation;
        :func:`posterior_covariance` gives the filtered one.

    Raises
    ------
    DesignError
        If ``dt`` is not positive or ``Rd`` not positive definite.

    Examples
    --------
    Continuous white noise of intensity 1 integrated over ``dt = 1 s`` is the discrete
    random walk of unit variance (Van Loan: ``Qd = Qc dt``), so the golden ratio again:

    >>> import numpy as np
    >>> kf = kalman_discrete_qr([[0.0]], [[1.0]], [[1.0]], [[1.0]], 1.0, [[1.0]], [[1.0]])
    >>> bool(np.isclose(kf.P[0, 0], (1 + np.sqrt(5)) / 2))
    True
    """
    if not (dt > 0):
        raise DesignError(f"Kalman: dt = {dt}: must be > 0 s")
    C = np.atleast_2d(np.asarray(C, float))
    Rd = np.atleast_2d(np.asarray(Rd, float))
    if Rd.shape != (C.shape[0],) * 2 or np.linalg.eigvalsh(0.5 * (Rd + Rd.T)).min() <= 0:
        raise DesignError(f"Kalman: Rd must be a positive definite {C.shape[0]}x{C.shape[0]} "
                          "matrix")
    Phi, Qd = van_loan(A, G, Qc, dt)
    _, Gam = zoh(A, B, dt)
    return _steady_state(Phi, Gam, C, Qd, Rd, dt)


def posterior_covariance(kf: KalmanDesign, Rd: ArrayLike) -> np.ndarray:
    """Filtered error covariance ``(I - L C) P`` of a steady-state design (Joseph form).

    Returns
    -------
    (n, n) ndarray
        ``(I - L C) P (I - L C)' + L Rd L'``.

    Examples
    --------
    For one state the filtered variance is ``P Rd / (P + Rd)``: the prior and the
    measurement combined (golden-ratio filter: ``1/P = 0.618``).

    >>> import numpy as np
    >>> kf = kalman_discrete([[0.0]], [[1.0]], [[1.0]], dt=1.0, sigma_w=1.0, sigma_v=1.0)
    >>> P = kf.P[0, 0]
    >>> bool(np.isclose(posterior_covariance(kf, [[1.0]])[0, 0], P / (P + 1)))
    True
    """
    n = kf.P.shape[0]
    IKC = np.eye(n) - kf.L @ kf.C
    Rd = np.atleast_2d(np.asarray(Rd, float))
    return IKC @ kf.P @ IKC.T + kf.L @ Rd @ kf.L.T


def wave_filter_model(A: ArrayLike, B: ArrayLike, w0: float, lam: float, K_w: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Ship + wave + bias model of Fossen's wave-filter Kalman filter (Fossen 2021, ch. 13,
    heading autopilot with wave filtering; Fossen & Perez 2009 for the linear wave model)::

        ship   X' = A X + B (delta + b) + B w_s          (Lee eq 16 realisation)
        waves  xi' = psi_w,  psi_w' = -w0^2 xi - 2 lam w0 psi_w + K_w w_w
        bias   b' = w_b                                   (slowly varying rudder offset: wind)
        y = psi + psi_w

    State ``(X..., xi, psi_w, b)``.

    Returns
    -------
    Aa : (n + 3, n + 3) ndarray
    Ba : (n + 3, 1) ndarray
        The rudder order's input.
    Ga : (n + 3, 3) ndarray
        The inputs of ``(w_s, w_w, w_b)``.
    Ca : (1, n + 3) ndarray
        The measured heading ``psi + psi_w``.

    Examples
    --------
    The wave states add the poles of ``s^2 + 2 lam w0 s + w0^2`` and the bias an integrator
    to the ship's own:

    >>> import numpy as np
    >>> from coursekeeper.models import get_ship
    >>> from coursekeeper.design import design_model
    >>> A, B, C = design_model(get_ship("fuji"))
    >>> Aa, Ba, Ga, Ca = wave_filter_model(A, B, w0=0.8, lam=0.1, K_w=0.01)
    >>> Aa.shape, Ga.shape, Ca.tolist()
    ((6, 6), (6, 3), [[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]])
    >>> wave = np.roots([1.0, 2 * 0.1 * 0.8, 0.8 ** 2])
    >>> eig = np.linalg.eigvals(Aa)
    >>> all(bool(np.isclose(eig, z).any()) for z in wave)
    True
    """
    A, B = np.atleast_2d(np.asarray(A, float)), np.atleast_2d(np.asarray(B, float))
    n = A.shape[0]
    N = n + 3
    Aa = np.zeros((N, N))
    Aa[:n, :n] = A
    Aa[:n, N - 1:] = B
    Aa[n, n + 1] = 1.0
    Aa[n + 1, n] = -w0 * w0
    Aa[n + 1, n + 1] = -2.0 * lam * w0
    Ba = np.zeros((N, 1))
    Ba[:n] = B
    Ga = np.zeros((N, 3))
    Ga[:n, 0:1] = B
    Ga[n + 1, 1] = K_w
    Ga[N - 1, 2] = 1.0
    Ca = np.zeros((1, N))
    Ca[0, 0] = 1.0
    Ca[0, n + 1] = 1.0
    return Aa, Ba, Ga, Ca
