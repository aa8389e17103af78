"""Discretisation of linear continuous-time models: the one home of the zero-order hold and of
Van Loan's method.

* :func:`zoh` -- ``x' = A x + B u`` with ``u`` held over a sample (scipy's
  :func:`scipy.signal.cont2discrete`, ``method="zoh"``): the Kalman filters, the functional
  observer and the wave filter's ship model use it.
* :func:`van_loan` -- ``x' = A x + G w`` with continuous white noise ``w``: the transition
  matrix and the covariance the noise adds over a sample (C. F. Van Loan 1978, "Computing
  integrals involving the matrix exponential", IEEE Trans. Automatic Control 23(3)): the
  Kalman filter's process noise and the wave model's shaping filter use it.

Pure numerics on numpy arrays (foundation layer, docs/architecture.md, "Layers"); nothing runs
inside the simulation loop.
"""
from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg as sla

__all__ = ["zoh", "van_loan"]


def zoh(A: Any, B: Any, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of ``x' = A x + B u`` at the sample period ``dt`` (s).

    Returns
    -------
    Phi, Gamma : ndarray
        ``x_(k+1) = Phi x_k + Gamma u_k`` with ``Phi = e^(A dt)``,
        ``Gamma = int_0^dt e^(A s) ds B``.

    Examples
    --------
    >>> Phi, Gam = zoh([[-0.5]], [[1.0]], 2.0)     # x' = -x/2 + u
    >>> round(float(Phi[0, 0]), 6), round(float(Gam[0, 0]), 6)   # e^-1, 2 (1 - e^-1)
    (0.367879, 1.264241)
    """
    A, B = np.atleast_2d(np.asarray(A, float)), np.atleast_2d(np.asarray(B, float))
    C, D = np.zeros((1, A.shape[0])), np.zeros((1, B.shape[1]))
    from scipy.signal import cont2discrete  # scipy.signal costs ~1 s to import: on first use

    Phi, Gam, _, _, _ = cont2discrete((A, B, C, D), dt, method="zoh")
    return Phi, Gam


def van_loan(A: Any, G: Any, Qc: Any, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of ``x' = A x + G w``, ``w`` white with intensity ``Qc``, over
    ``dt`` (s), by one matrix exponential (Van Loan 1978).

    Returns
    -------
    Phi, Qd : ndarray
        ``Phi = e^(A dt)`` and the covariance the noise adds over one sample,
        ``Qd = int_0^dt e^(A s) G Qc G' e^(A' s) ds`` (made exactly symmetric).

    Examples
    --------
    >>> Phi, Qd = van_loan([[-1.0]], [[1.0]], [[2.0]], 0.5)   # Qd = (1 - e^(-2 dt)) Qc / 2
    >>> round(float(Qd[0, 0]), 6), round(1 - float(np.exp(-1.0)), 6)
    (0.632121, 0.632121)
    """
    A, G = np.atleast_2d(np.asarray(A, float)), np.atleast_2d(np.asarray(G, float))
    Qc = np.atleast_2d(np.asarray(Qc, float))
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n], M[:n, n:], M[n:, n:] = -A, G @ Qc @ G.T, A.T
    E = sla.expm(M * dt)
    Phi = E[n:, n:].T
    Qd = Phi @ E[:n, n:]
    return Phi, 0.5 * (Qd + Qd.T)
