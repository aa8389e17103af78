"""The linear design model of a nonlinear ship: its sway-yaw linearisation as Nomoto 2nd order.

For the ships whose sources publish no Nomoto fit (KVLCC2, the container ship, the Esso Osaka),
``nomoto2()`` is computed from the model itself: a central-difference Jacobian of the ship's own
``rhs`` in the sway and yaw states ``(v, r)`` and the rudder, about a straight course at its
nominal speed (the other states - surge, roll, shaft speed - held at that equilibrium), gives

    [v'; r'] = A [v; r] + b delta,   r/delta = (b2 s + a21 b1 - a11 b2) / (s^2 - tr(A) s + det A)

so ``K = (a21 b1 - a11 b2) / det A``, ``T3 = b2 / (a21 b1 - a11 b2)`` and ``T1, T2`` the negative
reciprocals of the eigenvalues of ``A`` (Fossen 2011, §7.1: Nomoto's second-order model from
the linear sway-yaw equations).  ``T1`` is the one of larger magnitude; it is negative for a
course-unstable ship.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..ops import SCALAR
from .base import CALM, ShipModel


def sway_yaw_nomoto2(ship: ShipModel, x0: Sequence[float], i_v: int, i_r: int,
                     eps: float = 1e-6) -> tuple[float, float, float, float]:
    """``(K [1/s], T1, T2, T3 [s])`` of ``r/delta`` linearised about the state ``x0``."""
    def f(x: list, d: float) -> np.ndarray:
        xd = ship.rhs(x, d, CALM, SCALAR)
        return np.array([float(xd[i_v]), float(xd[i_r])])

    A = np.zeros((2, 2))
    for j, i in enumerate((i_v, i_r)):
        scale = eps * max(1.0, abs(x0[i]))
        xp, xm = list(x0), list(x0)
        xp[i] += scale
        xm[i] -= scale
        A[:, j] = (f(xp, 0.0) - f(xm, 0.0)) / (2 * scale)
    b = (f(list(x0), eps) - f(list(x0), -eps)) / (2 * eps)
    (a11, _a12), (a21, _a22) = A
    num0 = a21 * b[0] - a11 * b[1]
    K = num0 / np.linalg.det(A)
    T3 = b[1] / num0
    lam = np.linalg.eigvals(A)
    if np.any(np.abs(lam.imag) > 1e-12 * np.abs(lam.real).max()):
        raise ValueError(f"ship {ship.name!r}: complex sway-yaw eigenvalues {lam}: "
                         "no Nomoto 2nd-order fit")
    T1, T2 = sorted((-1.0 / lam.real).tolist(), key=abs, reverse=True)
    return float(K), float(T1), float(T2), float(T3)
