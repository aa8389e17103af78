"""Self-commissioning at the helm: an automatic zig-zag around the present heading, run through
the Helm's RUDDER mode, with its abort rules, and the Nomoto identification of what it
recorded (docs/helm.md, "Commissioning").

Pure logic, no clock and no socket.  Three modules: the program and its record as a trial log
(:mod:`~coursekeeper.helm.commission_program`: :class:`ZigZagPlan`, :class:`ZigZagProgram`,
:class:`Commissioning`, :func:`trial_log`), what the zig-zag saw of the steering gear and the
speed loss (:mod:`~coursekeeper.helm.commission_seen`: :func:`gear_seen`,
:func:`speed_loss_seen`), and, here, the identification of the ship from the record: the
Nomoto fits, the rule that chooses between them (:func:`choose`) and the commissioned ship
with its PID (:func:`identify`).  Every name is importable from here as before the split
(``from coursekeeper.helm.commission import Commissioning, ZigZagPlan, identify``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError
from ..units import DEG
from .commission_program import (  # noqa: F401  (re-exported: importable here as before)
    Commissioning,
    Sample,
    ZigZagPlan,
    ZigZagProgram,
    trial_log,
)
from .commission_seen import (  # noqa: F401  (re-exported: importable here as before)
    SOLAS_RATE,
    SWING_MIN,
    T0_GRID,
    GearSeen,
    SpeedLossSeen,
    gear_seen,
    speed_loss_seen,
)


def widening(fit: Any) -> float:
    """Factor on the fit's 95 % half widths for residuals correlated in time: with the largest
    lag-1 autocorrelation ``a`` of its channels (AR(1) residuals), the variance of a mean
    grows by ``(1 + a) / (1 - a)``, so the half widths by its root (1 for white residuals)."""
    a = min(max(max(fit.lag1.values()), 0.0), 0.99)
    return math.sqrt((1.0 + a) / (1.0 - a))


def determined(fit: Any, rel: float = 0.25, widen: float = 1.0) -> dict[str, bool]:
    """Per model parameter: its 95 % interval, its half width times ``widen``, excludes 0 and
    the half width is at most ``rel`` of the value (the fit's own rule for "poorly
    resolved")."""
    out = {}
    for k, v in fit.model_parameters().items():
        lo, hi = fit.ci95[k]
        half = 0.5 * (hi - lo) * widen
        out[k] = bool(math.isfinite(lo) and math.isfinite(hi) and abs(v) > half
                      and half <= rel * abs(v))
    return out


def intervals_valid(fit: Any) -> bool:
    """The 95 % intervals assume white residuals: False when a channel's lag-1
    autocorrelation exceeds 0.5 (the fit's own warning: model error or coloured noise)."""
    return max(abs(v) for v in fit.lag1.values()) <= 0.5


#: ship-file keys of the model parameters (README, "Ship files")
FILE_KEYS = {"K": "K_1_s", "T": "T_s", "T1": "T1_s", "T2": "T2_s", "T3": "T3_s"}


def choose(fit1: Any, fit2: Any | None) -> tuple[Any, str]:
    """The model written to the ship file and why: the second-order fit when each of K, T1, T2,
    T3 is :func:`determined` on intervals widened for correlated residuals (:func:`widening`)
    and the interval of T2 - T3, widened alike, excludes 0; else the first-order one."""
    if fit2 is None:
        return fit1, "order 1: the second-order fit failed"
    if fit2.explains_nothing:
        return fit1, "order 1: the second-order fit explains less than half of the data"
    w = widening(fit2)
    det = determined(fit2, widen=w)
    d23 = fit2["T2"] - fit2["T3"]
    half23 = 0.5 * w * ((fit2.ci95["T2"][1] - fit2.ci95["T2"][0])
                        + (fit2.ci95["T3"][1] - fit2.ci95["T3"][0]))
    how = (f"95 % intervals widened x{w:.2f} for the residuals' lag-1 autocorrelation "
           f"{max(fit2.lag1.values()):.2f}" if w > 1.0 + 1e-9 else "95 % intervals")
    und = [k for k, ok in det.items() if not ok]
    if und:
        return fit1, (f"order 1: the zig-zag does not determine the second-order "
                      f"{', '.join(und)} ({how}: half width over 25 % of the value)")
    if abs(d23) <= half23 or abs(d23) <= 0.01 * abs(fit2["T1"]):
        return fit1, (f"order 1: the second-order T2 and T3 cancel (T2 - T3 = {d23:.3g} s "
                      f"+- {half23:.3g} s, {how})")
    return fit2, (f"order 2: K, T1, T2, T3 each determined ({how}: half widths at most 25 % of "
                  f"the value) and T2 - T3 = {d23:.3g} s +- {half23:.3g} s does not cancel")


def nominal_ship(L_m: float, U: float, delta_max: float = 35 * DEG) -> Any:
    """The design model of the autopilot that holds the heading and brings the ship back, from
    the length and speed alone: ``K' = 3``, ``T' = 2`` (merchant ships lie around K' 1.5-4,
    T' 0.5-6 - FUJI 2.6 / 0.5, the Mariner 3.9 / 5.1 - and a high K' gives low gains)."""
    from ..autopilots.adaptive import prior_ship

    return prior_ship(L_m, U, delta_max=delta_max, name="nominal", K_prime=3.0, T_prime=2.0)


# ---- identification and design ------------------------------------------------------------
@dataclass
class Commissioned:
    """What the trial gave: both fits, the one chosen, the ship, the designs (SI)."""

    fit1: Any
    fit2: Any | None
    fit: Any
    ship: Any
    U: float
    gear: GearSeen
    warnings: list[str]
    pid: Any
    lqr: Any
    rho: float
    why: str = ""
    speed_loss: SpeedLossSeen | None = None
    speed_loss_written: bool = False
    #: ``(Kp, Kd, Ki)`` of the PID with Lee's LQR gains on the Nomoto-1 model at ``rho``
    #: (:func:`~coursekeeper.autopilots.pid.lqr_gains`; ``pid --option gains=lqr``)
    pid_lqr: tuple[float, float, float] | None = None


def identify(program: ZigZagProgram, L_m: float, U: float | None = None,
             name: str = "commissioned", delta_max: float = 35 * DEG) -> Commissioned:
    """Nomoto 1 and 2 (:func:`~coursekeeper.identification.fit_nomoto`) on the zig-zag, the
    model chosen by :func:`choose`, the gear as seen (:func:`gear_seen`), the speed loss from
    the zig-zag's speed log (:func:`speed_loss_seen`, Lee eqs 7-10), the ship, and the PID
    (Fossen's rule; and Lee's LQR gains on the Nomoto-1 model at the same ``rho``) and
    travel-time LQR (Lee eqs 14-19, ``rho = 2 k_sigma``, or
    :data:`~coursekeeper.metrics.RHO_NO_SPEED_LOSS` when the log does not determine it)
    designed on it.  ``U`` (m/s): the speed; default the mean of
    the speed heard at the start of the zig-zag (the approach speed, as a trial reports it).
    Raises DataError when no model explains the data."""
    from ..autopilots.pid import PID, lqr_gains
    from ..design.lqr import lqr_for_ship
    from ..errors import DataError, DesignError
    from ..identification import fit_nomoto
    from ..metrics import RHO_NO_SPEED_LOSS
    from ..models import SpeedLoss, SteeringLimits

    log, notes = trial_log(program)
    if U is None:
        if log.u is None:
            raise ConfigError("no speed heard during the trial (VHW or RMC): give --speed-kn")
        U = float(log.u[0])  # the approach speed (the speed drops in the zig-zag)
    if not U > 0:
        raise ConfigError(f"speed {U:g} m/s: the ship must make way for a zig-zag")
    fit1 = fit_nomoto(log, 1)
    if fit1.explains_nothing:
        why = next(w for w in fit1.warnings if w.startswith("the model explains only"))
        raise DataError(f"{log.source}: {why}; nothing written")
    try:
        fit2 = fit_nomoto(log, 2)
    except DataError as e:
        fit2 = None
        notes.append(f"second-order fit failed: {e}")
    fit, why = choose(fit1, fit2)
    warnings = list(notes)
    if fit2 is not None:
        warnings += [f"order 2: {w}" for w in fit2.warnings]
        if fit is fit1:
            warnings.append(f"the ship file has the first-order model - {why}")
    warnings += [f"order 1: {w}" for w in fit1.warnings]
    gear = gear_seen(program, delta_max) if log.columns.get("delta") == "RSA" else \
        GearSeen(SOLAS_RATE, None, None, (), 0.0, False,
                 ("no rudder angle (RSA): the gear's rate was not observed; the ship file has "
                  f"the SOLAS minimum {SOLAS_RATE / DEG:.2f} deg/s",))
    warnings += list(gear.warnings)
    loss = speed_loss_seen(log)
    if loss is None:
        warnings.append("no speed log in the trial: no speed loss, the LQR family needs rho")
    elif not loss.determined:
        warnings.append(f"the zig-zag's speed log does not determine the speed loss (k_sigma "
                        f"{loss.k_sigma:.3g} [{loss.ci95[0]:.3g}, {loss.ci95[1]:.3g}] 1/rad^2): "
                        "no [speed_loss] written, the LQR family needs rho")
    elif loss.widen > 3.0:
        warnings.append(f"the speed log follows Lee's eq 7 only roughly (residuals' lag-1 "
                        f"autocorrelation widens the interval x{loss.widen:.1f}): k_sigma "
                        f"{loss.k_sigma:.3g} 1/rad^2 is this zig-zag's; another zig-zag may "
                        "give a value outside its interval")
    sl = SpeedLoss(loss.T0, 0.0, loss.k_sigma) if loss is not None and loss.determined else None
    steering = SteeringLimits(delta_max, gear.rate, 1.0)
    ship = fit.ship(name, L_m, U, steering=steering, speed_loss=sl)
    pid = PID.for_ship(ship, dt=program.dt)
    rho = loss.rho if loss is not None and sl is not None else RHO_NO_SPEED_LOSS
    lqr = lqr_for_ship(ship, rho=rho)
    K1, T1 = ship.nomoto1()
    try:
        gains: tuple[float, float, float] | None = lqr_gains(float(K1), float(T1), rho)
    except DesignError:   # no stabilising LQR on this first-order model: none listed
        gains = None
    return Commissioned(fit1, fit2, fit, ship, U, gear, warnings, pid, lqr, rho, why, loss,
                        sl is not None, gains)
