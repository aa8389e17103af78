"""Feedback-linearising adaptive course keeping with a base-function approximator (Borkowski §2.4).

Design model (docs/borkowski.md §4; Norrbin form): ``psi' = r``, ``r' = f(r) + b delta``, with ``f``
unknown and approximated by Gaussian base functions ``f_hat(r) = theta^T xi(r)`` and the gain
``b`` by ``b_hat`` (Zwierzewicz's "base-function approximators", refs [13, 14] of the paper).

Law, every ``h`` seconds::

    e = ssa(psi - psi_d),  e_dot = r - r_d
    v = a_d - k1 e_dot - k0 e,            k0 = wn^2, k1 = 2 zeta wn
    delta_c = sat((v - f_hat(r)) / b_hat, delta_max)

with ``(psi_d, r_d, a_d)`` from Fossen's 3rd-order reference model
(:class:`~coursekeeper.reference.ReferenceModel3`).  Adaptation from the Lyapunov function
``V = eps^T P eps + theta~^T Gamma^-1 theta~ + b~^2/gamma_b`` (``A^T P + P A = -Q``,
``Q = diag(q1, q2)``)::

    s = p12 e + p22 e_dot,   p12 = q1/(2 k0),  p22 = (p12 + q2/2)/k1
    theta_hat' = Gamma xi(r) s - sigma_mod Gamma theta_hat
    b_hat'     = gamma_b delta s,  projected so that b_hat >= b_min

which gives ``V' = -eps^T Q eps`` for the exact model.  ``delta`` in the gain update is the
measured rudder angle.  Euler integration at ``h``.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..reference import ReferenceModel3
from ..units import DEG, wrap_pi
from .model import RBFYaw, rbf_features


@dataclass(frozen=True)
class FLGains:
    """Gains of the FL adaptive law (docs/borkowski.md §4).

    Parameters
    ----------
    wn : rad/s
        Outer-loop natural frequency.
    zeta : -
        Outer-loop damping.
    q2 : -
        Weight of ``e_dot`` in Q (``q1 = k0``).
    gamma : rad/s^2 per unit s (scalar Gamma)
        Adaptation gain of theta.
    gamma_b : -
        Adaptation gain of b.
    b0 : 1/s^2
        Initial gain estimate.
    b_min : 1/s^2
        Projection bound of the gain estimate.
    sigma_mod : 1/s
        sigma-modification (leakage) of theta (0: none).
    r_span : rad/s
        Centres of the base functions on ``[-r_span, r_span]``.
    m : int
        Number of base functions.
    """

    wn: float = 0.05
    zeta: float = 1.0
    q2: float = 1.0
    gamma: float = 1e-3
    gamma_b: float = 1e-4
    b0: float = 0.002
    b_min: float = 1e-4
    sigma_mod: float = 0.0
    r_span: float = 1.0 * DEG
    m: int = 11

    def __post_init__(self):
        for f in ("wn", "zeta", "q2", "b0", "b_min", "r_span"):
            if not (getattr(self, f) > 0):
                raise ConfigError(f"fl {f} = {getattr(self, f)!r}: must be > 0")
        for f in ("gamma", "gamma_b", "sigma_mod"):
            if not (getattr(self, f) >= 0):
                raise ConfigError(f"fl {f} = {getattr(self, f)!r}: must be >= 0")
        if self.b0 < self.b_min:
            raise ConfigError(f"fl b0 = {self.b0} < b_min = {self.b_min}")
        if self.m < 2:
            raise ConfigError(f"fl m = {self.m}: need >= 2 base functions")


#: the share of the ship's authority (steady rate and initial yaw acceleration at full rudder)
#: that a reference taken down to the ship demands; the rest is left to the feedback
AUTHORITY_SHARE = 0.5
#: the generic initial gain estimate is kept while within this factor of the ship's own
B0_TRUST = 2.0


@dataclass(frozen=True)
class Authority:
    """What a ship can do with full rudder ``delta_max`` (rad), from its models.

    Attributes
    ----------
    b : 1/s^2
        Initial yaw acceleration per rudder angle, the high-frequency gain of the design model
        (``K T3/(T1 T2)``, ``K/T1`` for a first-order one).
    r_ss : rad/s
        Steady yaw rate at ``delta_max`` (the nonlinear model, :meth:`steady_turn_rate`).
    delta_max : rad
    """

    b: float
    r_ss: float
    delta_max: float

    @classmethod
    def of(cls, ship: Any, delta_max: float) -> "Authority":
        """The authority of ``ship`` with the rudder limit ``delta_max`` (rad)."""
        K, T1, T2, T3 = (float(np.mean(v)) for v in ship.nomoto2())
        b = K * T3 / (T1 * T2) if T2 != 0.0 else K / T1
        return cls(abs(b), abs(ship.steady_turn_rate(delta_max)), float(delta_max))


def fit_to_ship(gains: FLGains, ref: ReferenceModel3 | None,
                auth: Authority) -> tuple[FLGains, ReferenceModel3 | None]:
    """The default tuning (Borkowski's, for the Mariner) taken down to a ship that cannot follow it.

    A reference asking for more than the ship's authority (``r_max > r_ss`` or ``a_max > b
    delta_max``) leaves the law saturated while the error grows; on the course-unstable Esso
    Osaka (10 deg of rudder: 0.0064 deg/s^2 and 0.36 deg/s against the default 0.05 deg/s^2 and
    0.5 deg/s) it ends in a +-40 deg limit cycle.  Such a reference is capped at
    :data:`AUTHORITY_SHARE` of both; and a generic ``b0`` more than :data:`B0_TRUST` times off
    the ship's ``b`` is replaced by it (the adaptation of ``b`` is slow).  A ship that can
    follow the default (the Mariner) keeps it unchanged, and so does one whose models give no
    authority figure (``b = 0``: a design model without ``T3``; or no steady rate).
    """
    if not (auth.b > 0 and auth.r_ss > 0):   # no authority figure (e.g. T3 = 0): as given
        return gains, ref
    if ref is not None and (ref.r_max > auth.r_ss or ref.a_max > auth.b * auth.delta_max):
        ref = ReferenceModel3(ref.omega, ref.zeta,
                              min(ref.r_max, AUTHORITY_SHARE * auth.r_ss),
                              min(ref.a_max, AUTHORITY_SHARE * auth.b * auth.delta_max))
    if not (auth.b / B0_TRUST <= gains.b0 <= auth.b * B0_TRUST):
        gains = replace(gains, b0=max(auth.b, gains.b_min))
    return gains, ref


class FLAdaptive:
    """The FL adaptive law as a plain object (no Autopilot plumbing).

    Parameters
    ----------
    delta_max : rad
    h : s
        Sample period.
    gains : FLGains
    ref : ReferenceModel3 or None
        None: ``step`` mode, the set course is used directly (``psi_d = psi_set``).
    theta0 : array (m,) or None
        Initial approximator weights (None: zeros).
    """

    def __init__(self, delta_max: float, h: float, gains: FLGains = FLGains(),
                 ref: ReferenceModel3 | None = None, theta0: np.ndarray | None = None):
        if not (h > 0 and delta_max > 0):
            raise ConfigError(f"fl h = {h}, delta_max = {delta_max}: must be > 0")
        self.g = gains
        self.h = float(h)
        self.delta_max = float(delta_max)
        self.ref = ref
        self.k0 = gains.wn ** 2
        self.k1 = 2.0 * gains.zeta * gains.wn
        self.p12 = self.k0 / (2.0 * self.k0)      # q1 = k0
        self.p22 = (self.p12 + 0.5 * gains.q2) / self.k1
        base = RBFYaw.zeros(gains.b0, gains.r_span, gains.m)
        self.centres, self.sigma = base.centres, base.sigma
        self.theta0 = np.zeros(gains.m) if theta0 is None else np.asarray(theta0, float).copy()
        if self.theta0.shape != (gains.m,):
            raise ConfigError(f"fl theta0 shape {self.theta0.shape} != ({gains.m},)")
        self.reset(0.0, 0.0)

    def reset(self, psi: float, r: float, theta: Any = None, b: float | None = None) -> None:
        """Start of a run: estimates to their initial values, reference at ``(psi, r)``."""
        self.theta = (self.theta0 if theta is None else np.asarray(theta, float)).copy()
        self.b_hat = float(self.g.b0 if b is None else b)
        self.psi_d, self.r_d, self.a_d = psi, r, 0.0
        if self.ref is not None:
            self.ref.reset(psi, r, 0.0)
        self.e = self.edot = self.s = 0.0
        self.f_hat = 0.0

    def f(self, r: float) -> float:
        """Approximator ``f_hat(r)`` (rad/s^2)."""
        return float(rbf_features(r, self.centres, self.sigma) @ self.theta)

    def reinit(self, psi: float, r: float, delta: float) -> None:
        """Bumpless (re)start of the reference at the ship's state.

        The desired acceleration starts at the model's current one, ``f_hat(r) + b_hat delta``,
        so that the first command equals the measured rudder angle ``delta`` (rad).
        """
        a = self.f(r) + self.b_hat * delta
        if self.ref is not None:
            a = max(-self.ref.a_max, min(self.ref.a_max, a))
            self.ref.reset(psi, max(-self.ref.r_max, min(self.ref.r_max, r)), a)
        self.psi_d, self.r_d, self.a_d = psi, r, a
        self._fresh = True

    def command(self, psi: float, r: float, delta: float, psi_set: float,
                adapt: bool = True) -> float:
        """One sample: reference step, law, adaptation.  Returns ``delta_c`` (rad).

        Parameters
        ----------
        psi : rad, measured heading
        r : rad/s, measured yaw rate
        delta : rad, measured rudder angle (used by the gain update)
        psi_set : rad, set course
        adapt : bool, update the estimates (False: frozen)
        """
        g = self.g
        if self.ref is not None:
            if getattr(self, "_fresh", False):
                psi_d, r_d, a_d = self.ref.psi_d, self.ref.r_d, self.ref.a_d
                self._fresh = False
            else:
                psi_d, r_d, a_d = self.ref.step(psi_set, self.h)
        else:
            psi_d, r_d, a_d = psi_set, 0.0, 0.0
        e = wrap_pi(psi - psi_d)
        edot = r - r_d
        xi = rbf_features(r, self.centres, self.sigma)
        f_hat = float(xi @ self.theta)
        v = a_d - self.k1 * edot - self.k0 * e
        dc = (v - f_hat) / self.b_hat
        dmax = self.delta_max
        dc = -dmax if dc < -dmax else (dmax if dc > dmax else dc)
        s = self.p12 * e + self.p22 * edot
        if adapt:
            self.theta = self.theta + self.h * g.gamma * (xi * s - g.sigma_mod * self.theta)
            bdot = g.gamma_b * delta * s
            if self.b_hat <= g.b_min and bdot < 0.0:      # projection
                bdot = 0.0
            self.b_hat = max(g.b_min, self.b_hat + self.h * bdot)
        self.psi_d, self.r_d, self.a_d = psi_d, r_d, a_d
        self.e, self.edot, self.s, self.f_hat = e, edot, s, f_hat
        return dc

    def model(self) -> RBFYaw:
        """The current estimate as a yaw model (for KB tables)."""
        return RBFYaw(self.centres.copy(), self.sigma, self.theta.copy(), self.b_hat)
