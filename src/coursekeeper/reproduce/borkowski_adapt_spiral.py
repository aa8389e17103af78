"""The steady turn in Borkowski's adaptation experiments (§2.4): what a closed-loop log shows of
the steady turning characteristic, the spiral of a ship and of a model of the identifiers'
class (its neutral rudder and steady rates), the best model of that class and the scatter of
the trial fits. :mod:`coursekeeper.reproduce.borkowski_adapt` re-exports these names.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable

import numpy as np

from ..kb.model import RBFYaw, f_error
from ..kb.trial import identified_model
from ..models.base import ShipModel
from ..results import SimResult
from ..steering import SteeringGear
from ..units import DEG

F_SPAN = 0.5 * DEG          #: f errors over |r| <= 0.5 deg/s, the rates the alterations visit

#: quasi-steady windows of :func:`coverage`: this long (s), the rate within RATE_BAND (rad/s) and
#: the rudder within RUDDER_BAND (rad) over it
STEADY_WIN_S, RATE_BAND, RUDDER_BAND = 20.0, 0.01 * DEG, 0.5 * DEG


def coverage(res: SimResult, t_end: float) -> dict:
    """What a closed-loop log up to ``t_end`` (s) shows of the steady turning characteristic:
    the share of time per band of rudder angle, the largest rate, and the quasi-steady windows
    (``STEADY_WIN_S`` with the rate within ``RATE_BAND`` and the rudder within
    ``RUDDER_BAND``), on course (|r| < 0.05 deg/s) and in turns, with their mean rate and
    rudder."""
    m = res.t < t_end - 1e-9
    r, d = np.asarray(res["r"])[m], np.asarray(res["delta"])[m]
    dt = float(res.t[1] - res.t[0])
    bands = ((0, 2), (2, 5), (5, 10), (10, 20), (20, 40))
    share = {f"{lo}-{hi}": float(np.mean((np.abs(d) >= lo * DEG) & (np.abs(d) < hi * DEG)))
             for lo, hi in bands}
    n = int(round(STEADY_WIN_S / dt))
    from numpy.lib.stride_tricks import sliding_window_view as win
    rw, dw = win(r, n + 1)[::5], win(d, n + 1)[::5]
    ok = (np.ptp(rw, axis=1) < RATE_BAND) & (np.ptp(dw, axis=1) < RUDDER_BAND)
    rm, dm = rw[ok].mean(axis=1), dw[ok].mean(axis=1)
    on = np.abs(rm) < 0.05 * DEG
    out = {"rudder_share": share, "r_max_deg_s": float(np.max(np.abs(r))) / DEG,
           "steady_on_course": int(on.sum()), "steady_in_turns": int((~on).sum()),
           "steady_rudder_on_course_deg": float(dm[on].mean()) / DEG if on.any() else math.nan}
    if (~on).any():
        out["steady_turn_rates_deg_s"] = [float(x) / DEG for x in rm[~on]]
    return out


def shifted(m: RBFYaw, neutral_deg: float) -> RBFYaw:
    """``m`` with its steady-turn map moved along the rudder axis so that its neutral rudder
    is ``neutral_deg`` (what a rudder bias, e.g. the KB's integral state, does to it):
    ``f -> f + b d`` with ``d`` the neutral rudder's change, exactly, through a constant base
    function (the Gaussians' least-squares fit of the constant would not be exact)."""
    d = (model_spiral(m)["neutral_deg"] - neutral_deg) * DEG
    return _Biased(m.centres, m.sigma, m.theta, m.b, d)


class _Biased(RBFYaw):
    """:class:`RBFYaw` plus ``b d``: the same model with the rudder ``delta + d``."""

    def __init__(self, centres, sigma, theta, b, d):
        super().__init__(centres, sigma, theta, b)
        self.d = float(d)

    def f(self, r):
        return super().f(r) + self.b * self.d


def best_in_class(ship: ShipModel, basis: RBFYaw, max_deg: float = 20.0) -> RBFYaw:
    """The model of the identifiers' class (``f`` on ``basis``' base functions, its ``b``)
    fitted directly to ``ship``'s exact spiral: on a steady turn ``f(r) = -b delta``, so ``f``
    is the least-squares fit of ``-b delta`` at the steady rates of 41 rudder angles within
    ``+-max_deg`` (deg)."""
    from ..kb.model import rbf_features
    ds = np.linspace(-max_deg, max_deg, 41) * DEG
    rs = np.array([ship.steady_turn_rate(x) for x in ds])
    X = rbf_features(rs, basis.centres, basis.sigma)
    th = np.linalg.lstsq(X, -basis.b * ds, rcond=None)[0]
    return RBFYaw(basis.centres, basis.sigma, th, basis.b)


#: rudder angles of target (b), deg: the spiral test from neutral, 5-20 deg
SPIRAL_DEG = (5.0, 10.0, 15.0, 20.0)
#: targets (issue 18): steady rate within this of the ship's (%), neutral rudder within (deg),
#: int |e| dt per alteration within this of the correct-model KB's (%), overshoot at most (deg)
TARGET_RATE_PCT, TARGET_NEUTRAL_DEG, TARGET_IAE_PCT, TARGET_OVERSHOOT_DEG = 10.0, 0.2, 5.0, 1.0


def neutral_rudder(rate_of: Callable[[float], float], lo: float = -5 * DEG, hi: float = 5 * DEG,
                   n: int = 30) -> float:
    """The rudder (rad) of zero steady turn rate, by bisection on ``rate_of(delta)``."""
    a, b = lo, hi
    fa = rate_of(a)
    for _ in range(n):
        m = 0.5 * (a + b)
        fm = rate_of(m)
        if (fm > 0) == (fa > 0):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


def spiral(ship: ShipModel) -> dict:
    """The ship's spiral test: steady turn rate (deg/s) at :data:`SPIRAL_DEG` to starboard and
    port, and its neutral rudder (deg)."""
    rates = {f"{sg * d:g}": ship.steady_turn_rate(sg * d * DEG) / DEG
             for d in SPIRAL_DEG for sg in (1, -1)}
    return {"rate_deg_s": rates, "neutral_deg": neutral_rudder(ship.steady_turn_rate) / DEG}


def model_spiral(m: RBFYaw) -> dict:
    """The same for a model ``r' = f(r) + b delta`` (its steady rates, its neutral rudder
    ``-f(0)/b``)."""
    rates = {f"{sg * d:g}": m.steady_rate(sg * d * DEG) / DEG for d in SPIRAL_DEG
             for sg in (1, -1)}
    return {"rate_deg_s": rates, "neutral_deg": -float(m.f(np.array([0.0]))[0]) / m.b / DEG}


def spiral_error(m: dict, ship_sp: dict) -> tuple[float, float]:
    """(largest |steady rate error| in % over the spiral's angles, neutral rudder error deg)."""
    errs = [100.0 * abs(m["rate_deg_s"][k] / v - 1.0) if np.isfinite(m["rate_deg_s"][k])
            else math.inf for k, v in ship_sp["rate_deg_s"].items()]
    return max(errs), m["neutral_deg"] - ship_sp["neutral_deg"]


def trial_scatter(ship: ShipModel, gear: SteeringGear,
                  seeds: Iterable[int] = range(6)) -> list:
    """The random-step trial fit (:func:`identified_model`) for each seed: b relative to seed
    0's, f's error against seed 0's, and its spiral against the ship's."""
    fits = [identified_model(ship, gear, seed=s) for s in seeds]
    ref = fits[0]
    sp = spiral(ship)
    out = []
    for s, m in zip(seeds, fits):
        ms = model_spiral(m)
        rate_err, neutral_err = spiral_error(ms, sp)
        out.append({"seed": int(s), "b_rel": m.b / ref.b,
                    "f_err_pct": 100.0 * f_error(m, ref, F_SPAN), "spiral": ms,
                    "rate_err_pct": rate_err, "neutral_err_deg": neutral_err})
    return out
