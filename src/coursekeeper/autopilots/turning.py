"""Course changes at a preset rate of turn or a preset turning radius (MSC.64(67) Annex 3,
3.2 and 3.6: "turn at a preset turning radius or rate of turn", "change heading without
significant overshoot").

:class:`RateTurn` is the desired-heading generator: a trapezoidal rate profile that
accelerates at ``a_max`` to the preset rate ``r_max``, holds it, and brakes on the curve
``|r| = sqrt(2 a_max |psi_set - psi_d|)`` so that it arrives on the new course with zero rate
(no overshoot of the reference by construction).  A turning radius ``R`` is the rate
``r = U / R``; the rate is fixed from the nominal speed ``U0`` when the autopilot is built (a
ship slowing in the turn then turns on a slightly tighter circle).

:func:`turn_mode` makes a :class:`TurnMode` for a ship, which is a constructor argument
(``turn=``) of the autopilots that feed the turn forward;
:func:`~coursekeeper.autopilots.registry.make_autopilot` with ``turn_rate=`` builds any
autopilot in the turn mode:

* :class:`~coursekeeper.autopilots.pid.PID` - the turn replaces its reference model (the PID
  uses the reference's ``psi_d, r_d, a_d`` with the Nomoto feed-forward ``(T a_d + r_d)/K``);
* the LQR family (``lqr``, ``lqr-observer``, ``lqg``) - error coordinates about ``psi_d`` with
  ``X_d = (0, r_d, x3_d)`` and a steady-turn feed-forward;
* any other autopilot - :class:`TurnShaped` feeds it ``psi_d`` as its set course (set-point
  shaping, no feed-forward: the autopilot lags the reference by its own ramp error).

Works on floats and on arrays over runs (``ops``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError
from ..ops import SCALAR, Ops
from ..units import DEG, wrap_pi
from .base import Autopilot, Measurement, Value, show_fields


class RateTurn:
    """Trapezoidal-rate heading reference.

    Parameters
    ----------
    r_max : rad/s
        Preset rate of turn.
    a_max : rad/s^2
        Yaw acceleration of the reference (how fast the rate is built up and taken off).
    """

    def __init__(self, r_max: float, a_max: float) -> None:
        if not (r_max > 0 and a_max > 0 and math.isfinite(r_max) and math.isfinite(a_max)):
            raise ConfigError(f"turn r_max = {r_max} rad/s, a_max = {a_max} rad/s^2: must be > 0")
        self.r_max, self.a_max = float(r_max), float(a_max)
        self.ops: Ops = SCALAR
        self.psi_d: Value = 0.0
        self.r_d: Value = 0.0
        self.a_d: Value = 0.0

    def reset(self, psi: Value, r: Value = 0.0, a: Value = 0.0, ops: Ops = SCALAR) -> None:
        """Start at the ship's heading and rate (bumpless)."""
        self.ops = ops
        self.psi_d, self.r_d = psi, ops.sat(r + 0.0 * psi, self.r_max)
        self.a_d = 0.0 * psi

    def step(self, psi_set: Value, dt: float) -> tuple[Value, Value, Value]:
        """Advance by ``dt`` (s) towards ``psi_set`` (rad); returns ``(psi_d, r_d, a_d)``."""
        ops = self.ops
        d = wrap_pi(psi_set - self.psi_d)
        ad = ops.abs(d)
        # braking curve, with the distance still covered during this step
        brake = ops.sqrt(2.0 * self.a_max * ops.maximum(ad - ops.abs(self.r_d) * dt, 0.0))
        r_cmd = ops.sign(d) * ops.minimum(self.r_max, brake)
        dv = self.a_max * dt
        r_new = self.r_d + ops.clip(r_cmd - self.r_d, -dv, dv)
        # arrival: when one step covers the rest at a rate the brake allows, snap onto the course
        done = (ad <= ops.abs(r_new) * dt + 1e-12) & (ops.abs(r_new) <= dv + 1e-15) \
            if ops is not SCALAR else (ad <= abs(r_new) * dt + 1e-12 and abs(r_new) <= dv + 1e-15)
        psi_next = ops.where(done, self.psi_d + d, self.psi_d + dt * r_new)
        r_next = ops.where(done, 0.0 * r_new, r_new)
        self.a_d = (r_next - self.r_d) / dt
        self.psi_d, self.r_d = psi_next, r_next
        return self.psi_d, self.r_d, self.a_d


def turn_rate_of(turn_rate: float | None = None, turn_radius: float | None = None,
                 U0: float | None = None) -> float | None:
    """The preset rate (rad/s) from a rate (rad/s) or a turning radius (m) at speed ``U0``."""
    if turn_rate is not None and turn_radius is not None:
        raise ConfigError("give a preset rate of turn or a turning radius, not both")
    if turn_radius is not None:
        if not (turn_radius > 0):
            raise ConfigError(f"turning radius {turn_radius} m: must be > 0")
        if U0 is None:
            raise ConfigError("a turning radius needs the ship's speed U0")
        return float(U0) / float(turn_radius)
    if turn_rate is not None and not (turn_rate > 0):
        raise ConfigError(f"rate of turn {turn_rate} rad/s: must be > 0")
    return None if turn_rate is None else float(turn_rate)


def default_a_max(ship: Any, r_max: float) -> float:
    """Reference acceleration: the preset rate built up in ``max(10 s, |T|/2)`` (Nomoto ``T``):
    a turn that the ship can follow."""
    _, T = ship.nomoto1()
    T = float(abs(T if not hasattr(T, "__len__") else sum(T) / len(T)))
    return r_max / max(10.0, 0.5 * T)


#: what ``repr()`` shows of a :class:`RateTurn` (see :attr:`Autopilot.repr_fields`)
RATE_TURN_FIELDS = (("r_max", "deg/s", 1 / DEG), ("a_max", "deg/s^2", 1 / DEG))


class TurnShaped(Autopilot):
    """Any autopilot steered to the :class:`RateTurn` heading ``psi_d`` instead of the set
    course."""

    def __init__(self, inner: Autopilot, ref: RateTurn) -> None:
        super().__init__(inner.dt)
        self.inner, self.ref = inner, ref
        self.name = inner.name
        self.vectorized = inner.vectorized
        self.needs_true_state = inner.needs_true_state
        self.internal_names = tuple(inner.internal_names) + ("psi_d", "r_d")
        self.internal_units = (tuple(inner.internal_units or ("-",) * len(inner.internal_names))
                               + ("rad", "rad/s"))

    def __repr__(self) -> str:
        ref = (f"RateTurn({show_fields(self.ref, RATE_TURN_FIELDS)})"
               if isinstance(self.ref, RateTurn) else type(self.ref).__name__)
        return f"TurnShaped({self.inner!r}, ref={ref})"

    def reset(self, ops: Ops = SCALAR, n_runs: int | None = None,
              meas0: Measurement | None = None, psi_set0: Value = 0.0) -> None:
        super().reset(ops, n_runs, meas0, psi_set0)
        psi0 = psi_set0 if meas0 is None else meas0.psi
        r0 = 0.0 if meas0 is None else meas0.r
        self.ref.reset(psi0 + self._zeros(), r0 + self._zeros(), 0.0, ops)
        self.inner.reset(ops, n_runs, meas0, self.ref.psi_d)

    def step(self, t: float, meas: Measurement, psi_set: Value) -> Value:
        psi_d, _, _ = self.ref.step(psi_set, self.dt)
        return self.inner.step(t, meas, psi_d)

    def internal_values(self) -> tuple:
        return tuple(self.inner.internal_values()) + (self.ref.psi_d, self.ref.r_d)


def steady_turn_gain(ship: Any, r: float) -> float:
    """Effective rudder gain ``r_ss / delta`` (1/s) of the ship's own (possibly nonlinear)
    model for a steady turn near the rate ``r`` (rad/s): the rudder ``r/K`` of the linear
    model, then the turn rate it really gives (:meth:`ShipModel.steady_turn_rate`)."""
    K, _ = ship.nomoto1()
    K = float(abs(K if not hasattr(K, "__len__") else sum(K) / len(K)))
    d0 = min(r / K, 0.5 * ship.steering.delta_max)
    r_ss = ship.steady_turn_rate(d0)
    return r_ss / d0 if r_ss * d0 > 0 else K


@dataclass(frozen=True)
class TurnMode:
    """Course changes at a preset rate of turn, as an autopilot's constructor argument.

    Attributes
    ----------
    r_max : rad/s
        The preset rate of turn.
    ref : RateTurn
        The heading reference that turns at ``r_max``.
    K : 1/s
        Rudder gain of the feed-forward: the steady-turn gain of the ship's own model at
        ``r_max`` (:func:`steady_turn_gain`; the Nomoto ``K`` for linear models), so that a
        nonlinear ship such as the Mariner gets the rudder its turn needs.
    T : s
        Nomoto-1 time constant of the acceleration feed-forward.
    """

    r_max: float
    ref: RateTurn
    K: float
    T: float


def turn_mode(ship: Any, r_max: float, a_max: float | None = None,
              ref: Any = None) -> TurnMode:
    """The :class:`TurnMode` of ``ship`` at the preset rate ``r_max`` (rad/s); ``a_max``
    (rad/s^2) defaults to :func:`default_a_max`.  ``ref``: a heading reference with the
    interface of :class:`RateTurn` in its place (the track guidance's)."""
    if ref is None:
        if a_max is None:
            a_max = default_a_max(ship, r_max)
        ref = RateTurn(r_max, a_max)
    _, T = ship.nomoto1()
    return TurnMode(float(r_max), ref, float(steady_turn_gain(ship, r_max)), float(T))
