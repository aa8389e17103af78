"""Lee's surge model fitted to a speed log: the speed-loss coefficient ``k_sigma`` of one
manoeuvre with its 95 % interval (Lee eq 7, ``T0 u' + u = u0 (1 - k_sigma delta^2)``; eq 10
gives ``sigma = 1 - u/u0 ~ k_sigma delta^2``, eq 14 the travel-time weight ``rho = 2 k_sigma``).

The adaptive autopilot (:mod:`coursekeeper.autopilots.adaptive`) fits it on line to the speed
and rudder it logs over each manoeuvre, and designs at ``2 k_sigma`` once a fit is determined.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..units import DEG, KNOT

#: the fewest blocks a fit takes (the adaptive autopilot's ``MIN_UPDATES``)
MIN_BLOCKS = 20
#: the two-sided 95 % point of the standard normal
Z95 = 1.959963984540054
#: the speed log's resolution (m/s; NMEA VHW: 0.01 kn): the floor of the surge fit's residual
#: (its quantisation, ``res / sqrt(12)``), so that a constant speed log determines nothing
SPEED_RESOLUTION = 0.01 * KNOT
#: the scale of the surge fit's ``delta^2`` regressor (rad^2): (10 deg)^2
Q_SCALE = (10 * DEG) ** 2


@dataclass(frozen=True)
class SurgeSeen:
    """One manoeuvre's fit of Lee's surge model: ``k_sigma`` (1/rad^2) with its 95 % interval,
    the surge time constant ``T0`` (s) and approach speed ``u0`` (m/s), the blocks used, and
    ``determined`` (the interval excludes 0 and its half width is at most half the value)."""

    k_sigma: float
    ci95: tuple[float, float]
    T0: float
    u0: float
    n: int
    determined: bool


def surge_fit(u: np.ndarray, q: np.ndarray, h: float) -> SurgeSeen | None:
    """Lee's surge model (eq 7, ``T0 u' + u = u0 (1 - k_sigma delta^2)``) fitted to one
    manoeuvre's speed log: ``u`` (m/s) at the ends of blocks of ``h`` seconds, ``q`` the mean
    ``delta^2`` (rad^2) over each block (``len(q) == len(u) - 1``).  The zero-order-hold
    discretisation::

        u[k+1] = a u[k] + c0 + c1 q[k],   a = exp(-h/T0),  c0 = (1 - a) u0,  c1 = -c0 k_sigma

    is linear in ``a, c0, c1`` (least squares on ``u/u[0]`` and ``q/``:data:`Q_SCALE`).
    ``k_sigma = -c1/c0``; its interval: the delta method on ``s^2 (A^T A)^-1``, the residual
    variance ``s^2`` at least the speed log's quantisation (:data:`SPEED_RESOLUTION`) and
    widened for the residuals' lag-1 autocorrelation (AR(1): ``(1 + r1)/(1 - r1)``).  None:
    fewer than :data:`MIN_BLOCKS` blocks, or a fit with no surge lag (``a`` outside (0, 1)).

    Examples
    --------
    >>> h, T0, u0, k = 5.0, 100.0, 7.7, 2.0
    >>> q = np.repeat([0.0, 0.1, 0.0, 0.05, 0.0], 10)
    >>> a = math.exp(-h / T0)
    >>> u = [u0]
    >>> for x in q:
    ...     u.append(a * u[-1] + (1 - a) * u0 * (1 - k * x))
    >>> f = surge_fit(np.array(u), q, h)
    >>> round(f.k_sigma, 3), round(f.T0, 1), f.determined
    (2.0, 100.0, True)
    """
    u, q = np.asarray(u, float), np.asarray(q, float)
    n = q.size
    if n < MIN_BLOCKS or u.size != n + 1 or not u[0] > 0:
        return None
    s = float(u[0])
    A = np.column_stack([u[:-1] / s, np.ones(n), q / Q_SCALE])
    y = u[1:] / s
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    a, c0, c1 = (float(x) for x in coef)
    if not (0 < a < 1) or c0 <= 0:
        return None
    res = y - A @ coef
    s2 = max(float(res @ res) / (n - 3), (SPEED_RESOLUTION / s) ** 2 / 12.0)
    r1 = float(np.corrcoef(res[:-1], res[1:])[0, 1]) if np.std(res) > 0 else 0.0
    r1 = min(max(r1, 0.0), 0.99)
    k = -c1 / (c0 * Q_SCALE)
    g = np.array([0.0, c1 / (c0 * c0 * Q_SCALE), -1.0 / (c0 * Q_SCALE)])
    cov = np.linalg.pinv(A.T @ A) * s2 * (1.0 + r1) / (1.0 - r1)
    half = Z95 * math.sqrt(max(0.0, float(g @ cov @ g)))
    return SurgeSeen(k, (k - half, k + half), -h / math.log(a), c0 / (1 - a) * s, n,
                     bool(k - half > 0 and half <= 0.5 * k))
