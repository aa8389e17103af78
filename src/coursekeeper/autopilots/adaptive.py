"""The adaptive autopilot: an LQG (or PID) that identifies its ship on line and redesigns
itself.

It needs no design model.  It starts from a conservative Nomoto-1 guess made from the ship's
length ``L`` and speed ``U`` alone (or from a model file, e.g. the one ``commission`` writes),
identifies a discrete Nomoto-1 model of the rate of turn from the rudder angle while it steers,
and redesigns its law on that model when the model is determined well enough: the ``lqg`` of
:mod:`~coursekeeper.autopilots.lqr` (integral action, the turn reference) by default, or the
PID by Fossen's pole placement (:meth:`~coursekeeper.autopilots.pid.PID.for_ship`).

**Rudder weight.**  The LQG's ``rho`` is Lee's travel-time weight ``2 k_sigma`` (Lee eq 14):
the rudder's share of the speed lost, ``sigma = 1 - u/u0 ~ k_sigma delta^2`` (eq 10), a
property of the hull, not of the sea.  From a model with a speed loss (a ``commission`` file,
measured in its zig-zag) it is that model's, for the start law and every design.  A cold
start (or a model without one) does not know ``k_sigma``: its designs take ``2 k_sigma`` of
the stated prior ``k_sigma`` = :data:`K_SIGMA_PRIOR` (2, Lee's FUJI: rho = 4) until its own
speed log determines it (:func:`surge_fit`: Lee's surge model, eq 7, fitted to the speed and
rudder of each manoeuvre; adopted only when its 95 % interval excludes 0 and is within half
the value; a newly adopted weight redesigns the law).  Its start law, on the conservative
guess, runs at :data:`RHO_START` = 1 whatever ``rho`` (``rho_start`` overrides).  A given
``rho`` is kept (no speed-log estimate).  On the Mariner in sea state 4
(``bench/sil_commissioned.py``) a cold start designing at rho = 1 held the true heading
1.11-1.37x worse than the LQG at rho = 4 on the published fit (seeds 1-5), evenly over the
window, and that LQG at rho = 1 itself 1.17-1.29x: the weight, not the identified model, made
the excess (higher gains pass the sensors' wave yaw to the rudder); at rho = 4 from the start
the guess corrected the first deviation too slowly (RMS 1.2 deg still over 100-400 s).
docs/helm.md has the default's measurements and what a wrong prior costs.

**Model.**  The rate of turn and the rudder angle pass the same low-pass filter (two
first-order stages of time constant ``id_dt``: wave yaw rate and sensor noise are kept out, and
the filtered signals obey the same model) and are sampled every ``id_dt`` seconds (the rudder
as its block mean); between samples::

    r[k+1] = a r[k] + b delta[k] + c,     a = exp(-h/T),  b = K (1 - a),  h = id_dt

(the zero-order-hold discretisation of ``T r' + r = K (delta - delta_0)``; ``c`` takes the
neutral rudder ``delta_0 = -c/b`` of wind, current or asymmetry).  The parameters are
estimated by recursive least squares with exponential forgetting (Åström & Wittenmark,
*Adaptive Control*, 2nd ed., eqs 2.21 and 2.23) on regressors scaled to O(1).

**Persistent excitation.**  The windowed covariance of the rate of turn and the rudder angle
(about their means, window ``pe_window``), scaled by ``pe_rate_deg_s`` and ``pe_rudder_deg``, is
kept; the estimate moves only while its smallest eigenvalue is at least 1, i.e. while the
rudder and the rate of turn have varied, not in proportion to each other, by more than the
thresholds.  Without excitation nothing is updated and nothing
is forgotten, so the covariance does not blow up on a steady course (no "bursting").

**When.**  By default (``identify = "manoeuvres"``) blocks go to the identifier only within
``id_window_s`` of the start or of a set-course change: on a steady course in a seaway the
rudder answers the disturbance, and a least-squares fit in closed loop is then biased (on the
Mariner in sea state 5 with wind, K came out at half its calm-water value taking every block).

**Bounds.**  An update whose model leaves ``K' = K L/U`` or ``T' = T U/L`` in
``[NONDIM_MIN, NONDIM_MAX]`` (course-stable ships only) is rejected and counted.

**Redesign.** After at least :data:`MIN_UPDATES` updates, when the 95 % intervals of K and T
(delta method on ``sigma^2 P``) are within ``ci_rel`` of the estimate, the estimate differs from
the design model by more than ``redesign_rel`` and at least ``redesign_min_s`` passed since the
last design, the law is redesigned on the new K, T. The new law first runs in the shadow for
``warmup_s`` (its filter settles on the same measurements) and takes over on a steady course
only; the change is bumpless: its integrator takes the difference of the two orders, so the
order is continuous and the neutral rudder carries over. LQG by default: it needs only the two
parameters identified (its noise model is the fixed default of ``lqg``), and its Kalman filter
keeps wave yaw out of the rudder, which the PID's rate feedback passes on (docs/helm.md, "The
adaptive autopilot", has the figures).

**Speed.**  Between redesigns the law follows the measured speed (``Measurement.u``, through a
:data:`SPEED_TAU` filter): at every :data:`SPEED_STEP` of change it is re-solved on its design
model scaled by Nomoto's rule (``K ~ U/L``, ``T ~ L/U``, the turn reference's rate ``~ U``;
:mod:`~coursekeeper.autopilots.scheduling` tabulates instead, but refuses the turn reference)
and takes over at once with its states (Kalman filter, integrator, reference) carried over and
the order difference in its integrator.  The identified model is re-referred to the new speed
the same way, with a :data:`SPEED_CI_REL` uncertainty, and must be determined again from
:data:`MIN_UPDATES` fresh updates; a redesign compares identified and design model at one
speed.  ``schedule = false`` keeps the law of the design speed.

**Order.**  Nomoto 1 only (``adaptation()["order"]`` is 1): a second-order difference equation
on these filtered blocks fits the filter's own lag as a spurious T2 (docs/helm.md).

The 95 % intervals assume white equation errors; wave yaw makes them coloured, so in a
seaway they are optimistic.  One run only (``vectorized = False``): ``simulate_batch``
refuses it with a clear error.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..models.base import SPEED_RANGE_FRACTIONS, SteeringLimits
from ..models.nomoto import Nomoto1, from_prime, speed_scaled
from ..ops import SCALAR, Ops
from ..units import DEG, KNOT, wrap_pi
from .base import Autopilot, Measurement, Value
from .pid import PID
from .surge import Z95, SurgeSeen, surge_fit

#: the conservative start (nondimensional Nomoto-1, Fossen 2021 §7.2: merchant ships have
#: K' ~ 1..6, T' ~ 1..6): a large K' and a small T' give low gains
K_PRIME_START = 4.0
T_PRIME_START = 2.0
#: accepted range of K' and T' of an identified model
NONDIM_MIN, NONDIM_MAX = 0.2, 30.0
#: the course-change reference turns at this fraction of the rate of turn on a circle of
#: TURN_RADIUS_L ship lengths (a sluggish ship's steady turn at full rudder: the Mariner's is
#: 4.4 L): the reference never asks for a turn a ship of that size cannot make
TURN_RADIUS_L = 5.0
R_MAX_FRACTION = 0.7
#: "on a steady course": heading error and rate of turn below these (rad, rad/s); a new
#: design starts and takes over only then, never in the middle of a course change
ON_COURSE = 1.0 * DEG
ON_COURSE_RATE = 0.05 * DEG
#: updates before the model can count as determined
MIN_UPDATES = 20
#: when the identifier takes data: ``manoeuvres`` (from a set-course change, or the start, for
#: ``id_window_s``), ``always``
IDENTIFY = ("manoeuvres", "always")
#: the default block length of the identification: this fraction of the start's T (the
#: Mariner from L/U: 8.3 s; blocks of 4 s let the first-order wave yaw of a sea state 5 bias
#: K and T by half, docs/helm.md)
ID_DT_FRACTION = 0.2
#: speed scheduling: the speed filter's time constant (s), the relative speed change that
#: re-schedules the law and re-refers the identified model, and the relative 1-sigma
#: uncertainty the model is given at such a change (Nomoto's scaling is not exact)
SPEED_TAU = 10.0
SPEED_STEP = 0.05
SPEED_CI_REL = 0.3
#: the attributes of a law that hold its gains (LQG and PID): what a re-scheduled law takes
#: from a fresh design; its states (filter, integrator, reference) carry over
GAIN_ATTRS = ("design", "W", "W_I", "L", "Phi_k", "Gam", "Wx", "c", "kf", "g_x", "g_r",
              "g_a", "Kp", "Kd", "Ki", "K", "T", "_design_gains")
#: the rudder weight of a cold start's start law (from L and U, no speed loss known), on the
#: conservative guess, whatever ``rho`` the laws designed on the identified model take
#: (:func:`make_adaptive`; ``Adaptive`` itself takes ``rho`` unless ``rho_start`` is given)
RHO_START = 1.0
#: the speed-loss coefficient (1/rad^2, Lee eq 10) a pilot assumes until its speed log
#: determines the ship's: Lee's FUJI value, ``rho = 2 k_sigma = 4`` (the commissioned Mariner's
#: zig-zag gave 2.04); docs/helm.md has what a prior of 1 or 4 costs
K_SIGMA_PRIOR = 2.0
def prior_ship(L_m: float, U: float, K: float | None = None, T: float | None = None,
               delta_max: float = 35 * DEG, name: str = "adaptive-start",
               K_prime: float = K_PRIME_START, T_prime: float = T_PRIME_START) -> Nomoto1:
    """A conservative Nomoto-1 design model from the length and speed alone: ``K = K' U/L``,
    ``T = T' L/U`` unless ``K``, ``T`` (1/s, s) are given.  The adaptive autopilot starts from
    it (:data:`K_PRIME_START`, :data:`T_PRIME_START`); commissioning holds and returns the
    ship with it (``K' = 3``)."""
    if not (L_m > 0 and U > 0):
        raise ConfigError(f"{name}: L_m = {L_m}, U = {U} m/s: must be > 0")
    K0, T0 = from_prime(K_prime, T_prime, L_m, U)
    K, T = K0 if K is None else K, T0 if T is None else T
    return Nomoto1(name, K, T, L_m, U, SteeringLimits(delta_max, 2.5 * DEG),
                   source=f"nominal K' = {K_prime:g}, T' = {T_prime:g} at L = {L_m:g} m, "
                          f"U = {U:g} m/s")


@dataclass(frozen=True)
class AdaptiveConfig:
    """The options of an :class:`Adaptive` autopilot (SI unless the name says otherwise; the
    ``adaptive`` factory's options have the same names).

    Attributes
    ----------
    dt : s
        Sample period.
    id_dt : s
        Block length of the identification (default :data:`ID_DT_FRACTION` of the start's T).
    forget_s : s
        Memory of the forgetting, ``lambda = exp(-id_dt/forget_s)`` (default 600 s).
    pe_window : s
        Window of the excitation check (default 120 s).
    pe_rudder_deg, pe_rate_deg_s : deg, deg/s
        Excitation thresholds (defaults 0.1 deg, 0.01 deg/s).
    identify, id_window_s : str, s
        When the identifier takes data: ``"manoeuvres"`` (default: within ``id_window_s``,
        default 300 s, of the start or of a set-course change) or ``"always"``.  On a steady
        course in a seaway the rudder answers the disturbance, which biases a least-squares
        fit in closed loop; in a course change the set course drives rudder and rate.
    ci_rel : -
        Redesign when both 95 % half-intervals are within this fraction (default 0.5: the
        start from L, U alone may be off by a factor 2 to 4, a model known within +-50 % is
        better than it).
    redesign_rel, redesign_min_s : -, s
        Minimum model change and time between designs (defaults 0.1, 300 s).
    zeta, Tf : -, s
        PID damping and rate-filter time constant (:class:`PID`; defaults 1, 0).
    start_ci_rel : -
        Relative 1-sigma uncertainty of the start (default 1: a weak prior).
    source : str
        Where the start came from (``L/U``, ``model NAME``), for people.
    law : ``"lqg"`` or ``"pid"``
        The law designed on the model (default lqg).
    rho : 1/rad^2 or None
        The rudder weight of the LQGs designed on the identified model, kept as given
        (default None: Lee's ``2 k_sigma``, eq 14, of ``k_sigma``, replaced by the speed
        log's when it determines one and ``learn_k_sigma``).
    k_sigma : 1/rad^2
        The speed-loss coefficient (Lee eq 10) assumed until the speed log determines it
        (default :data:`K_SIGMA_PRIOR` = 2, Lee's FUJI; :func:`make_adaptive` takes a start
        model's own, e.g. a ``commission`` file's, and then does not learn it).
    learn_k_sigma : bool
        Fit Lee's surge model to the speed log of each manoeuvre (:func:`surge_fit`) and
        design at ``2 k_sigma`` of the latest fit that determines it (default true; only
        while ``rho`` is None).
    rho_start : 1/rad^2 or None
        The rudder weight of the start law (default None: ``rho``; :func:`make_adaptive`
        gives a cold start :data:`RHO_START`: the conservative guess of K' = 4, T' = 2 at
        rho = 4 took longer than the 400 s before the judged window to correct the first
        deviation, docs/helm.md).
    warmup_s, bump_s : s
        Time a new law runs in the shadow before it takes over (default 60 s); decay of the
        order difference at a take-over for a law without integrator (default 20 s).
    schedule : bool
        Follow the measured speed between redesigns (default true; see the module docstring).
    engage_at_rest : bool
        At engaging (``reset``) the law's turn reference starts at rest rather than at the
        measured rate (default false; :func:`make_adaptive` sets it for ``start = "model"``,
        a commissioned design held from the start: docs/helm.md has the measurements, and
        why the cold start keeps false).

    Examples
    --------
    >>> AdaptiveConfig(law="pid").ci_rel
    0.5
    """

    dt: float = 0.1
    id_dt: float | None = None
    forget_s: float = 600.0
    pe_window: float = 120.0
    pe_rudder_deg: float = 0.1
    pe_rate_deg_s: float = 0.01
    ci_rel: float = 0.5
    redesign_rel: float = 0.1
    redesign_min_s: float = 300.0
    zeta: float = 1.0
    Tf: float = 0.0
    start_ci_rel: float = 1.0
    source: str = "L/U"
    law: str = "lqg"
    rho: float | None = None
    k_sigma: float = K_SIGMA_PRIOR
    learn_k_sigma: bool = True
    rho_start: float | None = None
    warmup_s: float = 60.0
    bump_s: float = 20.0
    identify: str = "manoeuvres"
    id_window_s: float = 300.0
    schedule: bool = True
    engage_at_rest: bool = False

    def check(self) -> None:
        """A :class:`ConfigError` naming the option and its range."""
        if self.identify not in IDENTIFY:
            raise ConfigError(f"adaptive option identify = {self.identify!r}: accepted "
                              f"{', '.join(IDENTIFY)}")
        if not (self.id_window_s > 0 and math.isfinite(self.id_window_s)):
            raise ConfigError(f"adaptive option id_window_s = {self.id_window_s}: must be > 0 s")
        for k in ("forget_s", "pe_window", "pe_rudder_deg", "pe_rate_deg_s", "ci_rel",
                  "start_ci_rel", "zeta"):
            v = getattr(self, k)
            if not (v > 0 and math.isfinite(v)):
                raise ConfigError(f"adaptive option {k} = {v}: must be > 0")
        if self.id_dt is not None and not (self.id_dt > 0 and math.isfinite(self.id_dt)):
            raise ConfigError(f"adaptive option id_dt = {self.id_dt}: must be > 0")
        if not (self.redesign_min_s >= 0 and self.redesign_rel >= 0 and self.Tf >= 0):
            raise ConfigError("adaptive options redesign_min_s, redesign_rel, Tf: must be >= 0")
        if self.law not in ("lqg", "pid"):
            raise ConfigError(f"adaptive option law = {self.law!r}: accepted lqg, pid")
        if not (self.warmup_s >= 0 and self.bump_s > 0):
            raise ConfigError("adaptive options bump_s: must be > 0; warmup_s >= 0")
        for k in ("rho", "k_sigma"):
            v = getattr(self, k)
            if v is not None and not (v > 0 and math.isfinite(v)):
                raise ConfigError(f"adaptive option {k} = {v}: must be > 0 (1/rad^2)")
        rs = self.rho_start
        if rs is not None and not (rs > 0 and math.isfinite(rs)):
            raise ConfigError(f"adaptive option rho_start = {rs}: must be > 0")


class Adaptive(Autopilot):
    """Adaptive LQG or PID on a recursively identified Nomoto-1 model (see the module
    docstring).

    Parameters
    ----------
    start : Nomoto1
        The starting model (:func:`prior_ship`); its L, U scale the bounds and regressors.
    config : AdaptiveConfig
        The options (their meaning and defaults are listed there).

    Examples
    --------
    >>> ap = Adaptive(prior_ship(160.9, 7.7), AdaptiveConfig(law="pid"))
    >>> ap.law, round(ap.T_hat, 1)
    ('pid', 41.8)
    """

    name = "adaptive"
    repr_fields = Autopilot.repr_fields + (
        ("law", "", 1.0), ("K_hat", "1/s", 1.0), ("T_hat", "s", 1.0), ("U_id", "kn", 1 / KNOT),
        ("rho", "", 1.0), ("zeta", "", 1.0))
    vectorized = False
    internal_names = ("K_hat", "T_hat", "updates", "designs", "excited", "e", "U_law",
                      "reschedules")
    internal_units = ("1/s", "s", "-", "-", "-", "rad", "m/s", "-")

    def __init__(self, start: Nomoto1, config: AdaptiveConfig | None = None) -> None:
        c = AdaptiveConfig() if config is None else config
        super().__init__(c.dt)
        # the start's K, T as plain floats (a Nomoto1 may hold arrays over runs)
        K0, T0 = float(start.K), float(start.T)
        c.check()
        self.config = c
        id_dt = ID_DT_FRACTION * T0 if c.id_dt is None else c.id_dt
        self.identify, self.id_window_s = c.identify, float(c.id_window_s)
        self.n_block = max(1, round(id_dt / self.dt))
        self.h = self.n_block * self.dt
        if self.h > T0:
            raise ConfigError(f"adaptive id_dt = {id_dt} s: must be below the start T "
                              f"{T0:.1f} s")
        self.start = start
        self.K0, self.T0 = K0, T0
        self.L, self.U = float(start.L_m), float(start.U0)
        # speeds (m/s): measured (filtered), of the identified model, of the design model and
        # of the law in use (the design model scaled to it)
        self.schedule = bool(c.schedule)
        self.U_f = self.U_id = self.U_design = self.U_law = self.U
        self._a_u = 1.0 - math.exp(-self.dt / SPEED_TAU)
        self.reschedules = 0
        self._fresh = 0
        self.lam = math.exp(-self.h / c.forget_s)
        self.lam_pe = math.exp(-self.h / c.pe_window)
        self.scale = np.array([c.pe_rate_deg_s * DEG, c.pe_rudder_deg * DEG, 1.0])
        self.ci_rel, self.redesign_rel = c.ci_rel, c.redesign_rel
        self.redesign_min_s = c.redesign_min_s
        self.zeta, self.Tf, self.start_ci_rel = c.zeta, c.Tf, c.start_ci_rel
        self.source = c.source
        self.updates = self.designs = self.rejected = 0
        self.excited = False
        self._init_model()
        self.law, self.warmup_s, self.bump_s = c.law, c.warmup_s, c.bump_s
        # the designs' rudder weight: as given, or Lee's 2 k_sigma (the prior's, then the
        # speed log's: _fit_surge); the law in use has the start's, then (a redesign) rho
        self.rho = float(c.rho) if c.rho is not None else 2.0 * c.k_sigma
        self.learn_k_sigma = c.rho is None and bool(c.learn_k_sigma)
        self.k_sigma = c.k_sigma if c.rho is None else None
        # "rho" (given), "k_sigma" (the option's: the prior, or a start model's), "speed log"
        self.k_sigma_from = "rho" if c.rho is not None else "k_sigma"
        self.surge: SurgeSeen | None = None
        self._surge_log: list[tuple[float, float]] = []
        self.rho_law = self.rho if c.rho_start is None else float(c.rho_start)
        self.law_ap = self._design(K0, T0, self.U, self.rho_law)
        self.shadow: Any = None  # the next law (LQG or PID), running in the shadow
        self.K_design, self.T_design = K0, T0
        self.t_design = -math.inf

    # ------------------------------------------------------------------ identification
    def _init_model(self) -> None:
        K, T = self.K0, self.T0
        a = math.exp(-self.h / T)
        rs, ds, _ = self.scale
        # scaled parameters: y/rs = a (r/rs) + (b ds/rs)(delta/ds) + (c/rs) 1
        self.theta = np.array([a, K * (1 - a) * ds / rs, 0.0])
        # prior covariance (in units of sigma^2): start_ci_rel on a's distance from 1, on b
        # and a neutral rudder of a few degrees (scaled); sigma^2 starts at one scale unit
        s = self.start_ci_rel
        self.P = np.diag([(s * (1 - a)) ** 2, (s * self.theta[1]) ** 2,
                          (s * self.theta[1] * 3 * DEG / ds) ** 2])
        self.sigma2 = 1.0
        self._se = self._sn = 0.0
        self.R = np.zeros((2, 2))
        self.m = np.zeros(2)
        self.n_w = 0.0
        self.pe = 0.0
        self.K_hat, self.T_hat = K, T
        self.ci = self._interval()

    def _kt(self, th: np.ndarray) -> tuple[float, float] | None:
        rs, ds, _ = self.scale
        a, b = th[0], th[1] * rs / ds
        if not (0 < a < 1) or b <= 0:
            return None
        return b / (1 - a), -self.h / math.log(a)

    def _interval(self) -> dict[str, tuple[float, float]]:
        """95 % intervals of K and T (delta method on ``sigma^2 P``)."""
        rs, ds, _ = self.scale
        a, bn = self.theta[0], self.theta[1]
        b = bn * rs / ds
        la = math.log(a)
        gK = np.array([b / (1 - a) ** 2, rs / ds / (1 - a), 0.0])
        gT = np.array([self.h / (a * la * la), 0.0, 0.0])
        C = self.sigma2 * self.P
        sK = math.sqrt(max(0.0, float(gK @ C @ gK)))
        sT = math.sqrt(max(0.0, float(gT @ C @ gT)))
        return {"K_1_s": (self.K_hat - Z95 * sK, self.K_hat + Z95 * sK),
                "T_s": (self.T_hat - Z95 * sT, self.T_hat + Z95 * sT)}

    def _in_bounds(self, K: float, T: float) -> bool:
        Kp, Tp = K * self.L / self.U_id, T * self.U_id / self.L
        return NONDIM_MIN <= Kp <= NONDIM_MAX and NONDIM_MIN <= Tp <= NONDIM_MAX

    def _identify(self, phi: np.ndarray, y: float) -> None:
        """One block: excitation check, then (if excited) one RLS step with forgetting."""
        # windowed weighted covariance of (r, delta) about their means
        x = phi[:2]
        self.R = self.lam_pe * self.R + np.outer(x, x)
        self.m = self.lam_pe * self.m + x
        self.n_w = self.lam_pe * self.n_w + 1.0
        mean = self.m / self.n_w
        self.pe = float(np.linalg.eigvalsh(self.R / self.n_w - np.outer(mean, mean))[0])
        self.excited = self.pe >= 1.0
        if not self.excited:
            return
        P, th, lam = self.P, self.theta, self.lam
        e = y - float(phi @ th)
        Pphi = P @ phi
        den = lam + float(phi @ Pphi)
        g = Pphi / den
        th_new = th + g * e
        kt = self._kt(th_new)
        if kt is None or not self._in_bounds(*kt):
            self.rejected += 1
            return
        self.theta = th_new
        self.P = (P - np.outer(g, Pphi)) / lam
        self.P = 0.5 * (self.P + self.P.T)
        # residual variance: the forgetting-weighted mean of the normalised prior residuals
        self._se = lam * self._se + e * e / den
        self._sn = lam * self._sn + 1.0
        self.sigma2 = self._se / self._sn
        self.K_hat, self.T_hat = kt
        self.updates += 1
        self._fresh += 1
        self.ci = self._interval()

    def _rescale_model(self, U: float) -> None:
        """The identified model re-referred to the speed ``U`` (m/s) by Nomoto's scaling
        (``K ~ U``, ``T ~ 1/U``, the neutral rudder kept), with a covariance of
        :data:`SPEED_CI_REL`: it must be determined again from new data."""
        f = U / self.U_id
        d0 = self.neutral_rudder()
        K, T = speed_scaled(f, self.K_hat, self.T_hat)
        a = math.exp(-self.h / T)
        rs, ds, _ = self.scale
        b = K * (1 - a) * ds / rs
        self.theta = np.array([a, b, -b * d0 / ds])
        q = SPEED_CI_REL
        self.P = np.diag([(q * (1 - a)) ** 2, (q * b) ** 2, (q * b * 3 * DEG / ds) ** 2]) \
            / self.sigma2
        self.K_hat, self.T_hat, self.U_id = K, T, U
        self._fresh = 0
        self.ci = self._interval()

    # ------------------------------------------------------------------ design
    def _design(self, K: float, T: float, U: float, rho: float) -> Any:
        """The law designed on ``K, T`` at the speed ``U``: LQG (``law = lqg``, rudder weight
        ``rho``, Lee eq 14) or PID (Fossen's rule)."""
        from .lqr import make_lqg
        ship = prior_ship(self.L, U, K, T, self.start.steering.delta_max)
        r_max = self._r_max(U)
        if self.law == "pid":
            return PID.for_ship(ship, zeta=self.zeta, dt=self.dt, Tf=self.Tf, r_max=r_max)
        return make_lqg(ship, {"dt": self.dt, "rho": rho, "integral": True, "r_max": r_max})

    def _r_max(self, U: float) -> float:
        # the reference's rate of turn: the linear model says nothing of the turn at large
        # rudder, so it comes from the particulars: R_MAX_FRACTION of the turn on a circle
        # of TURN_RADIUS_L ship lengths, at most 1 deg/s
        return min(R_MAX_FRACTION * U / (TURN_RADIUS_L * self.L), 1.0 * DEG)

    def determined(self) -> bool:
        """At least :data:`MIN_UPDATES` updates (early intervals are optimistic) and both 95 %
        half-intervals within ``ci_rel`` of the estimate."""
        (k0, k1), (t0, t1) = self.ci["K_1_s"], self.ci["T_s"]
        return bool(self.updates >= MIN_UPDATES and self._fresh >= MIN_UPDATES and
                    (k1 - k0) / 2 <= self.ci_rel * self.K_hat and
                    (t1 - t0) / 2 <= self.ci_rel * self.T_hat)

    def _maybe_redesign(self, t: float, meas: Measurement, psi_set: Value) -> None:
        if self.shadow is not None or self.updates == 0 or not self.determined() \
                or t - self.t_design < self.redesign_min_s or not self._on_course(meas, psi_set):
            return
        # compared at one speed: the design model scaled to the identified model's speed
        f = self.U_id / self.U_design
        # after the first design, a weight newly determined from the speed log redesigns too
        if abs(self.K_hat / (self.K_design * f) - 1) <= self.redesign_rel and \
                abs(self.T_hat * f / self.T_design - 1) <= self.redesign_rel and \
                (self.designs == 0 or abs(self.rho_law / self.rho - 1) <= self.redesign_rel):
            return
        # the new law runs in the shadow on the same measurements for warmup_s (its filter
        # and integrator settle) before it takes over
        self.shadow = self._design(self.K_hat, self.T_hat, self.U_id, self.rho)
        # on a steady course: its reference starts on the set course at rest (not at the
        # measured, wave-disturbed rate, which its reference model would turn into a turn);
        # its filter finds the small heading error during the warm-up
        self.shadow.reset(self.ops, None, meas._replace(psi=float(psi_set), r=0.0), psi_set)
        self.shadow_model = (self.K_hat, self.T_hat, self.U_id)
        self.t_shadow = t

    @staticmethod
    def _on_course(meas: Measurement, psi_set: Value) -> bool:
        """Not in a course change: a law changes hands only on a steady course."""
        return abs(float(wrap_pi(meas.psi - psi_set))) < ON_COURSE and abs(meas.r) < ON_COURSE_RATE

    @staticmethod
    def _follow(shadow: Any, u: float, u_own: float) -> None:
        """The shadow LQG's Kalman filter predicts with the order that is applied (``u``), not
        with its own (``u_own``), so that its state estimate is right when it takes over."""
        kf = getattr(shadow, "kf", None)
        if kf is not None:
            dm = shadow.delta_max
            shadow.x = shadow.x + kf.Gamma[:, 0] * (min(max(u, -dm), dm)
                                                   - min(max(u_own, -dm), dm))

    def _take_over(self, t: float, u_old: float, u_new: float) -> float:
        """The shadow law takes over (:meth:`_bumpless`).  Returns this tick's order."""
        new = self.shadow
        assert new is not None
        u = self._bumpless(new, t, u_old, u_new)
        self.law_ap, self.shadow = new, None
        self.K_design, self.T_design, self.U_design = self.shadow_model
        self.U_law = self.U_design
        self.rho_law = self.rho
        self.t_design = t
        self.designs += 1
        return u

    def _rescheduled(self) -> Any:
        """The law in use with the gains of the design model scaled to the measured speed
        ``U_f`` (``K ~ U``, ``T ~ 1/U``, the turn reference's rate ``~ U``); its states (Kalman
        filter, integrator, reference) carry over."""
        f = self.U_f / self.U_design
        fresh = self._design(*speed_scaled(f, self.K_design, self.T_design), self.U_f,
                             self.rho_law)
        new = copy.deepcopy(self.law_ap)
        for k in GAIN_ATTRS:
            if k in vars(fresh):
                setattr(new, k, getattr(fresh, k))
        ref, fref = getattr(new, "ref", None), getattr(fresh, "ref", None)
        if ref is not None and fref is not None:
            ref.r_max, ref.a_max = fref.r_max, fref.a_max
            new.r_max = fresh.r_max
        return new

    def _bumpless(self, new: Any, t: float, u_old: float, u_new: float) -> float:
        """Bumpless change of law: the new law's integrator takes the difference of the orders
        (so the neutral rudder carries over); without an integrator it decays with
        ``bump_s``.  Returns this tick's order (the old law's)."""
        W_I = getattr(new, "W_I", None)
        if W_I is not None:            # LQG: u = ... - W_I xi
            new.xi = new.xi + (u_new - u_old) / W_I
        elif getattr(new, "Ki", 0.0) > 0:  # PID: u = ... - Ki z
            new.z = new.z + (u_new - u_old) / new.Ki
        else:
            self.bump = self._bump_now(t) + u_old - u_new
            self.t_bump = t
            u_old = u_new
        return u_old

    def _bump_now(self, t: float) -> float:
        return self.bump * math.exp(-(t - self.t_bump) / self.bump_s) if self.bump else 0.0

    # ------------------------------------------------------------------ the law
    def reset(self, ops: Ops = SCALAR, n_runs: int | None = None,
              meas0: Measurement | None = None, psi_set0: Value = 0.0) -> None:
        """A new run (or the helm re-engaging): the law restarts, the model is kept."""
        if n_runs is not None or ops is not SCALAR:
            raise ConfigError("autopilot 'adaptive' identifies one ship: it does not run "
                              "vectorised over runs; simulate its runs one by one")
        super().reset(ops, n_runs, meas0, psi_set0)
        if meas0 is not None and self.config.engage_at_rest:
            # the law's turn reference starts at rest, not at the measured rate: that is
            # mostly wave yaw on a course (0.07 deg/s at engaging on the Mariner in sea state
            # 4), which its slow reference model (omega 0.02 rad/s) integrated into a 3 deg
            # excursion of the desired heading; as a shadow law starts (_maybe_redesign).  The
            # Kalman filter, which starts at rest too, finds the rate
            meas0 = meas0._replace(r=0.0)
        self.law_ap.reset(ops, None, meas0, psi_set0)
        u0 = None if meas0 is None else float(meas0.u)
        if u0 is not None and u0 > 0 and math.isfinite(u0):
            self.U_f = u0
        self.shadow = None
        self.bump, self.t_bump = 0.0, 0.0
        self._acc = [0.0, 0.0, 0]
        r0 = 0.0 if meas0 is None else float(meas0.r)
        d0 = 0.0 if meas0 is None else float(meas0.delta)
        self._f = [r0, r0, d0, d0]
        self._a_f = 1.0 - math.exp(-self.dt / self.h)
        self._prev: tuple[float, float] | None = None
        self._surge_log = []
        self.blocks = 0
        self._t_change: float | None = None
        self._psi_set_last = psi_set0

    def _follow_speed(self, u: float) -> None:
        """The measured speed through a first-order filter (:data:`SPEED_TAU`; an invalid one
        is held, one outside the start speed's ``SPEED_RANGE_FRACTIONS`` clamped to it, as
        :class:`~coursekeeper.autopilots.scheduling.SpeedSchedule` does); the identified model
        is re-referred to it when it moved by more than :data:`SPEED_STEP`."""
        u = float(u)
        if u > 0 and math.isfinite(u):
            lo, hi = SPEED_RANGE_FRACTIONS    # as the scheduled laws: within a speed range
            u = min(max(u, lo * self.U), hi * self.U)
            self.U_f += self._a_u * (u - self.U_f)
        if abs(self.U_f / self.U_id - 1) > SPEED_STEP:
            self._rescale_model(self.U_f)

    def _log_surge(self, t: float, u: float, q: float) -> None:
        """A block's speed (at its end) and mean ``delta^2`` into the manoeuvre's speed log;
        when the manoeuvre's window closes (or, ``identify = always``, every ``id_window_s``)
        or the speed is not a speed, the log is fitted (:meth:`_fit_surge`) and cleared."""
        if not self.learn_k_sigma:
            return
        ok = u > 0 and math.isfinite(u)
        if ok and self._taking_data(t):
            self._surge_log.append((u, q))
            if len(self._surge_log) * self.h < self.id_window_s:
                return
        if self._surge_log:
            self._fit_surge()

    def _fit_surge(self) -> None:
        """Lee's surge model fitted to the manoeuvre's speed log (:func:`surge_fit`); a fit
        that determines ``k_sigma`` sets the designs' weight ``rho = 2 k_sigma`` (eq 14)."""
        log, self._surge_log = self._surge_log, []
        fit = surge_fit(np.array([x[0] for x in log]), np.array([x[1] for x in log[1:]]),
                        self.h)
        if fit is None:
            return
        self.surge = fit
        if fit.determined:
            self.k_sigma, self.k_sigma_from = fit.k_sigma, "speed log"
            self.rho = 2.0 * fit.k_sigma

    def _taking_data(self, t: float) -> bool:
        """Whether this block goes to the identifier: always, or (``identify = manoeuvres``)
        within ``id_window_s`` of the start or of the last set-course change."""
        t0 = t if self._t_change is None else self._t_change
        return self.identify == "always" or t - t0 <= self.id_window_s

    def step(self, t: float, meas: Measurement, psi_set: Value) -> Value:
        if self._t_change is None or psi_set != self._psi_set_last:
            self._t_change = t
            self._psi_set_last = psi_set
        # the same low-pass (two first-order stages, time constant id_dt) on r and delta:
        # r_f = G delta_f still holds, and wave yaw rate and sensor noise are filtered out
        f, a = self._f, self._a_f
        f[0] += a * (float(meas.r) - f[0])
        f[1] += a * (f[0] - f[1])
        f[2] += a * (float(meas.delta) - f[2])
        f[3] += a * (f[2] - f[3])
        acc = self._acc
        acc[0] += float(meas.delta) ** 2
        acc[1] += f[3]
        acc[2] += 1
        if acc[2] == self.n_block:
            r_m, d_m = f[1], acc[1] / acc[2]
            self._log_surge(t, float(meas.u), acc[0] / acc[2])
            self._acc = [0.0, 0.0, 0]
            if self._prev is not None and self._taking_data(t):
                rs, ds, _ = self.scale
                r0, d0 = self._prev
                self._identify(np.array([r0 / rs, d0 / ds, 1.0]), r_m / rs)
                self.blocks += 1
            elif self._prev is not None:
                self.excited = False
            self._prev = (r_m, d_m)
            self._maybe_redesign(t, meas, psi_set)
        if self.schedule:
            self._follow_speed(meas.u)
        if self.schedule and self.shadow is None and abs(self.U_f / self.U_law - 1) > SPEED_STEP:
            new = self._rescheduled()
            u = float(self.law_ap.step(t, meas, psi_set))
            u_new = float(new.step(t, meas, psi_set))
            self._follow(new, u, u_new)
            u = self._bumpless(new, t, u, u_new)
            self.law_ap, self.U_law = new, self.U_f
            self.reschedules += 1
        else:
            u = float(self.law_ap.step(t, meas, psi_set))
        if self.shadow is not None:
            u_new = float(self.shadow.step(t, meas, psi_set))
            self._follow(self.shadow, u, u_new)
            if t - self.t_shadow >= self.warmup_s and self._on_course(meas, psi_set):
                u = self._take_over(t, u, u_new)
        return u + self._bump_now(t)

    def internal_values(self) -> tuple:
        return (self.K_hat, self.T_hat, float(self.updates), float(self.designs),
                float(self.excited), self.law_ap.e, self.U_law, float(self.reschedules))

    # ------------------------------------------------------------------ for people
    def adaptation(self) -> dict[str, Any]:
        """Updates, the current model with its 95 % intervals and the speed it belongs to, the
        design model, the speed the law in use is scheduled to, and the model order (1: Nomoto 2
        is not identified on line).  SI, speeds in kn."""
        return {"start": self.source, "updates": self.updates, "designs": self.designs,
                "rejected": self.rejected, "excited": bool(self.excited),
                "determined": self.determined(),
                "model": {"K_1_s": float(self.K_hat), "T_s": float(self.T_hat)},
                "ci95": {k: [float(v[0]), float(v[1])] for k, v in self.ci.items()},
                "design": {"law": self.law, "K_1_s": float(self.K_design),
                           "T_s": float(self.T_design), "U_kn": self.U_design / KNOT,
                           "rho": self.rho_law},
                "speed_loss": self._speed_loss_text(),
                "order": 1,
                "speed_kn": self.U_f / KNOT, "model_U_kn": self.U_id / KNOT,
                "schedule": self.schedule, "law_U_kn": self.U_law / KNOT,
                "reschedules": self.reschedules,
                "neutral_rudder_deg": self.neutral_rudder() / DEG}

    def _speed_loss_text(self) -> dict[str, Any]:
        """The designs' weight and where its ``k_sigma`` came from; the last surge fit."""
        fit = self.surge
        return {"rho": self.rho, "k_sigma": self.k_sigma, "from": self.k_sigma_from,
                "fit": None if fit is None else {
                    "k_sigma": fit.k_sigma, "ci95": list(fit.ci95), "T0_s": fit.T0,
                    "u0_kn": fit.u0 / KNOT, "blocks": fit.n, "determined": fit.determined}}

    def neutral_rudder(self) -> float:
        """The rudder angle (rad) of a straight course, ``-c/b``."""
        return -float(self.theta[2] / self.theta[1]) * self.scale[1]

    def adaptation_text(self) -> str:
        """A short text for the helm's status line: updates, K (1/s), T (s), ``ok`` when
        determined."""
        return (f"ADAPT n {self.updates} K {self.K_hat:.3g} T {self.T_hat:.3g}"
                f"{' ok' if self.determined() else ''}")


def make_adaptive(ship: Any, opts: dict) -> Adaptive:
    """``adaptive``: options ``dt``; the start: ``L_m`` (m) and ``U_kn`` (kn) of the ship (default
    the given ship's particulars; its model is *not* used), or ``start = "model"`` to start
    from the given ship's Nomoto-1 model (e.g. a ``commission`` file), or ``K_1_s``, ``T_s``;
    and ``id_dt, identify, id_window_s, schedule, forget_s, pe_window, pe_rudder_deg,
    pe_rate_deg_s, ci_rel, redesign_rel, redesign_min_s, zeta, Tf, start_ci_rel, law, rho,
    k_sigma, learn_k_sigma, rho_start, warmup_s, bump_s, engage_at_rest`` (see
    :class:`AdaptiveConfig`).  The designs' ``rho``: as given, else Lee's ``2 k_sigma`` (eq 14)
    of ``start = "model"``'s speed loss (for the start law too; not learnt again), else of the
    prior :data:`K_SIGMA_PRIOR` until the speed log determines it; a cold start's start law at
    :data:`RHO_START` whatever ``rho``."""
    o = dict(opts)
    dt = float(o.pop("dt", 0.1))
    L = float(o.pop("L_m", ship.L_m))
    U = float(o.pop("U_kn", ship.U0 / KNOT)) * KNOT
    start = str(o.pop("start", "particulars"))
    K = o.pop("K_1_s", None)
    T = o.pop("T_s", None)
    if start == "model":
        if K is not None or T is not None:
            raise ConfigError("adaptive: give start = model or K_1_s / T_s, not both")
        K, T = ship.nomoto1()
        source = f"model {ship.name}"
    elif start == "particulars":
        source = "given K, T" if K is not None or T is not None else "L/U"
    else:
        raise ConfigError(f"adaptive option start = {start!r}: accepted particulars, model")
    kw: dict[str, Any] = {"law": str(o.pop("law", "lqg")), "engage_at_rest": start == "model"}
    for k in ("id_dt", "forget_s", "pe_window", "pe_rudder_deg", "pe_rate_deg_s", "ci_rel",
              "redesign_rel", "redesign_min_s", "zeta", "Tf", "start_ci_rel", "rho",
              "k_sigma", "rho_start", "warmup_s", "bump_s", "id_window_s"):
        if k in o:
            kw[k] = float(o.pop(k))
    from .lqr import _bool
    for k in ("schedule", "engage_at_rest", "learn_k_sigma"):
        if k in o:
            kw[k] = _bool(k, o.pop(k))
    if "identify" in o:
        kw["identify"] = str(o.pop("identify"))
    if o:
        raise ConfigError(f"autopilot 'adaptive' does not take option(s) {', '.join(sorted(o))}")
    if start != "model":
        # a cold start: the start law, on the conservative guess, at RHO_START whatever rho
        # the designs on the identified model take (docs/helm.md has the measurements)
        kw.setdefault("rho_start", RHO_START)
    elif "rho" not in kw and "k_sigma" not in kw:
        # Lee's rudder weight from the model's speed loss (eq 14, rho = 2 k_sigma), as the
        # lqg designed on the same file takes it: measured, so not learnt again (unless
        # asked); without one the prior, learnt from the speed log
        from ..models.base import speed_loss_rho
        rho = speed_loss_rho(ship)
        if rho is not None:
            kw["k_sigma"] = rho / 2.0
            kw.setdefault("learn_k_sigma", False)
    sh = prior_ship(L, U, None if K is None else float(K), None if T is None else float(T),
                    ship.steering.delta_max)
    return Adaptive(sh, AdaptiveConfig(dt=dt, source=source, **kw))
