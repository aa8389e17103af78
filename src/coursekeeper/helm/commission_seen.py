"""What a commissioning zig-zag saw of the ship beside its heading response: the steering gear
(its rate and lag, from the rudder's swings; SOLAS II-1/29 when they cannot be observed) and
the speed loss in the turns (Lee eqs 7-10, from the zig-zag's speed log).
:mod:`coursekeeper.helm.commission` re-exports these names.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..units import DEG
from .commission_program import ZigZagProgram

#: SOLAS II-1/29 main gear: 35 deg one side to 30 deg the other in 28 s, the least rate a
#: compliant gear has (rad/s); written when the trial could not observe the rate
SOLAS_RATE = 65.0 * DEG / 28.0
#: a swing counts for the gear's rate when its order step is at least this (rad)
SWING_MIN = 2.0 * DEG


@dataclass(frozen=True)
class GearSeen:
    """What the zig-zag showed of the steering gear (SI).

    ``rate``: the value for the ship file (rad/s): the lower end of the 95 % interval of the
    swings' rates (never above what the gear did), or :data:`SOLAS_RATE` when not observed;
    ``mean``, ``ci95``: the swings' mean rate and its interval (None: fewer than 2 swings);
    ``swings``: the rate of each swing (20 % to 80 % of its way, rad/s); ``rudder_max``: the
    largest rudder angle seen (the gear's limit is at least this); ``limited``: every swing
    moved at a constant rate (its first and second half within 15 %: the rate limit, not the
    gear's lag, set the time); ``warnings``."""

    rate: float
    mean: float | None
    ci95: tuple[float, float] | None
    swings: tuple[float, ...]
    rudder_max: float
    limited: bool
    warnings: tuple[str, ...]


def _crossing(t: np.ndarray, d: np.ndarray, level: float, sign: float) -> float | None:
    """First time the rudder ``d`` (moving in direction ``sign``) reaches ``level``, linearly
    interpolated between samples (None: it does not)."""
    x = sign * (d - level)
    k = np.nonzero(x >= 0)[0]
    if k.size == 0 or k[0] == 0:
        return None
    i = int(k[0])
    return float(t[i - 1] + (t[i] - t[i - 1]) * (-x[i - 1]) / (x[i] - x[i - 1]))


def _swing_rates(samples: list) -> tuple[list[float], bool]:
    """Per order step of at least :data:`SWING_MIN`: the rudder's mean rate from 20 % to 80 % of
    the way (fresh RSA only), and whether all swings moved at a constant rate."""
    t = np.array([x.t for x in samples])
    o = np.array([x.order for x in samples])
    d = np.array([np.nan if x.delta is None else x.delta for x in samples])
    steps = [0] + [i for i in range(1, t.size) if abs(o[i] - o[i - 1]) > 1e-9] + [t.size]
    rates, limited = [], True
    for a, b in zip(steps[:-1], steps[1:]):
        seg = slice(max(a - 1, 0), b)
        ts, ds = t[seg], d[seg]
        ok = np.isfinite(ds)
        ts, ds = ts[ok], ds[ok]
        if ts.size < 4 or a == 0:
            continue
        way = o[a] - ds[0]
        if abs(way) < SWING_MIN:
            continue
        sg = 1.0 if way > 0 else -1.0
        c20, c50, c80 = (_crossing(ts, ds, ds[0] + f * way, sg) for f in (0.2, 0.5, 0.8))
        if c20 is None or c50 is None or c80 is None or not c20 < c50 < c80:
            continue
        rates.append(0.6 * abs(way) / (c80 - c20))
        r1, r2 = 0.3 * abs(way) / (c50 - c20), 0.3 * abs(way) / (c80 - c50)
        limited = limited and bool(abs(r1 - r2) <= 0.15 * 0.5 * (r1 + r2))
    return rates, limited


def gear_seen(program: "ZigZagProgram", limit: float) -> GearSeen:
    """The gear's rate and limit as the zig-zag showed them (:class:`GearSeen`); ``limit``
    (rad) is the pilot's rudder limit, written as the gear's limit (a zig-zag of +-a cannot
    show a larger one)."""
    from scipy import stats

    s = [x for x in program.samples]
    seen = [abs(x.delta) for x in s if x.delta is not None]
    rudder_max = max(seen) if seen else 0.0
    warn = []
    if rudder_max < limit - 0.5 * DEG:
        warn.append(f"the gear's limit was not observed (the rudder reached "
                    f"{rudder_max / DEG:.1f} deg): delta_max_deg = {limit / DEG:g} is the "
                    "pilot's rudder limit (--rudder-limit), not a measurement")
    if not seen:
        warn.append(f"no rudder angle (RSA): the gear's rate was not observed; the ship file has "
                    f"the SOLAS minimum {SOLAS_RATE / DEG:.2f} deg/s")
        return GearSeen(SOLAS_RATE, None, None, (), 0.0, False, tuple(warn))
    rates, limited = _swing_rates(s)
    if not rates:
        warn.append(f"no rudder swing of at least {SWING_MIN / DEG:g} deg: the gear's rate was "
                    f"not observed; the ship file has the SOLAS minimum "
                    f"{SOLAS_RATE / DEG:.2f} deg/s")
        return GearSeen(SOLAS_RATE, None, None, (), rudder_max, False, tuple(warn))
    mean = float(np.mean(rates))
    if len(rates) < 2:
        ci, rate = None, min(rates)
        warn.append("one rudder swing only: the gear's rate has no interval")
    else:
        half = float(stats.t.ppf(0.975, len(rates) - 1)) * float(np.std(rates, ddof=1)) \
            / math.sqrt(len(rates))
        ci = (mean - half, mean + half)
        rate = max(ci[0], min(rates))
    if not limited:
        warn.append(f"the rudder did not swing at a constant rate (the gear's lag, not its rate "
                    f"limit, set the time): its rate limit is at least {mean / DEG:.2f} deg/s")
    return GearSeen(rate, mean, ci, tuple(rates), rudder_max, limited, tuple(warn))


@dataclass(frozen=True)
class SpeedLossSeen:
    """Lee's speed loss (eq 7, ``T0 u' + u = u0 (1 - k_sigma delta^2)``) fitted to the
    zig-zag's speed log: ``k_sigma`` (1/rad^2) with its 95 % interval (Student t on the
    residuals, widened for their lag-1 autocorrelation), ``T0`` (s, the best of a grid),
    ``u0`` (m/s, the approach speed), ``rho = 2 k_sigma`` (eq 14), the residual rms (m/s) and
    the speed lost at the end of the record, ``determined`` (the interval excludes 0 and its
    half width is at most half the value)."""

    k_sigma: float
    ci95: tuple[float, float]
    T0: float
    u0: float
    rms: float
    widen: float
    determined: bool

    @property
    def rho(self) -> float:
        return 2.0 * self.k_sigma


#: surge time constants tried by :func:`speed_loss_seen`, s
T0_GRID = tuple(float(x) for x in np.geomspace(10.0, 1000.0, 41))


def _lag(x: np.ndarray, dt: float, T0: float) -> np.ndarray:
    """``T0 y' + y = x``, ``y(0) = 0``, exact for ``x`` held over each step:
    ``y[i] = a y[i-1] + (1 - a) x[i-1]``, ``a = exp(-dt / T0)`` (scipy's ``lfilter``)."""
    from scipy.signal import lfilter

    a = math.exp(-dt / T0)
    return np.asarray(lfilter([0.0, 1.0 - a], [1.0, -a], np.asarray(x, float)))


def speed_loss_seen(log: Any) -> SpeedLossSeen | None:
    """Fit Lee's eq 7 to the trial's speed and rudder (None: no speed log).  For each ``T0`` of
    :data:`T0_GRID` the regressor ``x = lag_T0(delta^2)`` makes ``u = u0 - u0 k_sigma x`` linear
    in the approach speed ``u0`` and ``u0 k_sigma`` (least squares, as eq 10 but with ``u0``
    fitted rather than read from one noisy sample); the ``T0`` with the smallest residual is
    kept.  ``k_sigma``'s interval: Student t on the residuals (``n - 2`` degrees of freedom),
    widened for their lag-1 autocorrelation, divided by ``u0``."""
    from scipy import stats

    if log.u is None or log.t.size < 10:
        return None
    u = np.asarray(log.u, float)
    best = None
    for T0 in T0_GRID:
        A = np.column_stack([np.ones_like(u), _lag(log.delta ** 2, log.dt, T0)])
        if float(A[:, 1] @ A[:, 1]) <= 0:
            continue
        coef, *_ = np.linalg.lstsq(A, u, rcond=None)
        res = u - A @ coef
        sse = float(res @ res)
        if best is None or sse < best[0]:
            best = (sse, T0, coef, A, res)
    if best is None:
        return None
    sse, T0, (u0, c), A, res = best
    u0 = float(u0)
    k = -float(c) / u0
    n = res.size
    r1 = float(np.corrcoef(res[:-1], res[1:])[0, 1]) if np.std(res) > 0 else 0.0
    r1 = min(max(r1, 0.0), 0.99)
    widen = math.sqrt((1.0 + r1) / (1.0 - r1))
    cov = np.linalg.inv(A.T @ A) * (sse / (n - 2))
    half = float(stats.t.ppf(0.975, n - 2)) * math.sqrt(float(cov[1, 1])) * widen / u0
    det = k - half > 0 and half <= 0.5 * k
    return SpeedLossSeen(k, (k - half, k + half), T0, u0, math.sqrt(sse / n), widen, bool(det))
