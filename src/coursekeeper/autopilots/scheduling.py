"""Speed scheduling (gain scheduling on the measured speed) of the model-based autopilots.

A ship's steering dynamics change with its speed: by Nomoto's scaling ``K ~ U/L`` and
``T ~ L/U`` (the non-dimensional ``K' = K L/U``, ``T' = T U/L`` stay), or as the ship's own
speed table says (van Amerongen's frigate).  :meth:`ShipModel.at_speed
<coursekeeper.models.ShipModel.at_speed>` gives the design model at a speed; a
:class:`SpeedSchedule` designs the law on it at every speed of a grid when the autopilot is
built (PID by Fossen's pole placement, the LQR by its Riccati equation, the observer's and the
Kalman filter's gains and their zero-order-hold discretisation), and at every sample
interpolates the tabulated gains, element by element, at the measured speed
(``Measurement.u``: the log in simulation, VHW or RMC at the helm).

Why tabulate rather than re-solve on line: a re-solve costs a Riccati solution (milliseconds)
inside the loop, and a batch of runs with one speed per run would need one per run; linear
interpolation of tables costs a few multiplications per gain, is the same arithmetic for a
float and for an array over runs (a batch member equals its single run bit for bit), and its
error against the exact re-solve is small on the default grid (``tests/test_scheduling.py``
measures it).

Bumpless: the speed the gains follow is the measured speed through a first-order low-pass
filter (time constant ``tau``), so the gains move continuously however the measurement jumps,
and the integral states are re-scaled when their gain changes (``W_I xi`` and ``Ki z`` are
continuous), so a change of gains never steps the rudder order.  An invalid speed (NaN, <= 0)
holds the last one; the speed is clamped to the grid (the ship's
:meth:`~coursekeeper.models.ShipModel.speed_range`).

Every law takes the option ``schedule`` (default false: the fixed gains of the design speed
``U0``, every existing number unchanged) and ``schedule_tau`` (s); a scheduled law logs the
speed its gains follow as the internal ``scheduled`` (m/s).
"""
from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from ..errors import ConfigError
from ..models.base import lerp_knots, speed_index
from ..ops import SCALAR, Ops

#: points of the speed grid across the ship's speed range (the ship's table knots are added)
GRID_POINTS = 15
#: time constant (s) of the low-pass filter on the measured speed that the gains follow
DEFAULT_TAU = 10.0


class SpeedSchedule:
    """Gains designed over a speed grid, interpolated at the (filtered) measured speed.

    Parameters
    ----------
    ship : ShipModel
        The ship (its :meth:`at_speed` and :meth:`speed_range`).
    design : callable
        ``design(ship_at_U) -> dict`` of name -> gain (float or array), the law's design at
        one speed.  Every speed must give the same names and shapes.
    dt : s
        The law's sample period (the speed filter's step).
    tau : s
        Time constant of the speed filter (> 0; None: :data:`DEFAULT_TAU`).
    points : int
        Grid points across the speed range (>= 2).
    """

    def __init__(self, ship: Any, design: Callable[[Any], dict], dt: float,
                 tau: float | None = None, points: int = GRID_POINTS) -> None:
        tau = DEFAULT_TAU if tau is None else tau
        if not (tau > 0 and math.isfinite(tau)):
            raise ConfigError(f"autopilot option schedule_tau = {tau}: accepted > 0 s")
        if int(points) < 2:
            raise ConfigError(f"speed schedule points = {points}: accepted >= 2")
        lo, hi = ship.speed_range()
        knots = list(np.linspace(lo, hi, int(points)))
        table = getattr(ship, "speed_table", None)
        if table is not None:
            knots += [float(u) for u in np.asarray(table)[:, 0] if lo <= u <= hi]
        self.knots = np.unique(np.round(np.asarray(knots, float), 12))
        self.U_design = float(ship.U0)
        self.lo, self.hi = float(self.knots[0]), float(self.knots[-1])
        designs = [design(ship.at_speed(float(U))) for U in self.knots]
        self.tables = {k: np.stack([np.asarray(d[k], dtype=float) for d in designs], axis=-1)
                       for k in designs[0]}
        # every gain in one flat table: one interpolation per sample for all of them
        self._flat = np.concatenate([v.reshape(-1, len(self.knots))
                                     for v in self.tables.values()])
        self._slices: dict[str, tuple[slice, tuple[int, ...]]] = {}
        j = 0
        for k, v in self.tables.items():
            m = int(np.prod(v.shape[:-1], dtype=int))
            self._slices[k] = (slice(j, j + m), v.shape[:-1])
            j += m
        self._dflat = np.diff(self._flat, axis=-1)
        self._klist = self.knots.tolist()
        self._now: Any = None
        self._scalar = True
        self.tau = float(tau)
        self.a = 1.0 - math.exp(-float(dt) / self.tau)
        self.ops: Ops = SCALAR
        self.U: Any = self.U_design
        self.i: Any = 0
        self.w: Any = 0.0

    def reset(self, u0: Any, ops: Ops = SCALAR, n_runs: int | None = None) -> None:
        """Start at the measured speed ``u0`` (m/s; None or invalid: the design speed)."""
        self.ops = ops
        self._scalar = n_runs is None
        U: Any = self.U_design if n_runs is None else np.full(n_runs, self.U_design)
        self.U = U
        if u0 is not None:
            self.U = self._valid(u0)
        self._interpolate()

    def _interpolate(self) -> None:
        self.i, self.w = speed_index(self._klist, self.U)
        self._now = lerp_knots(self._flat, self.i, self.w, self._dflat)

    def _valid(self, u: Any) -> Any:
        """``u`` clamped to the grid, the last speed where it is not a speed."""
        if self._scalar:
            u = float(u)
            return min(max(u, self.lo), self.hi) if (u > 0 and math.isfinite(u)) else self.U
        u = np.asarray(u, dtype=float)
        return np.where(np.isfinite(u) & (u > 0), np.clip(u, self.lo, self.hi), self.U)

    def update(self, u: Any) -> None:
        """Advance the speed filter by one sample with the measured speed ``u`` (m/s)."""
        self.U = self.U + self.a * (self._valid(u) - self.U)
        self._interpolate()

    def value(self, name: str) -> Any:
        """Gain ``name`` at the present speed (its design shape, runs last in a batch; a
        float for a scalar gain of one run)."""
        sl, shape = self._slices[name]
        v = self._now[sl]
        if not shape:
            return float(v[0]) if v.ndim == 1 else v[0]
        return v.reshape(shape + v.shape[1:])

    def at(self, name: str, U: Any) -> Any:
        """Gain ``name`` interpolated at the speed ``U`` (m/s), for studies and tests."""
        i, w = speed_index(self._klist, U)
        return lerp_knots(self.tables[name], i, w)


def pop_schedule(opts: dict) -> tuple[bool, float | None]:
    """Pop the options ``schedule`` (bool) and ``schedule_tau`` (s) of a law's factory."""
    v = opts.pop("schedule", False)
    tau = opts.pop("schedule_tau", None)
    if isinstance(v, str) and v.lower() in ("true", "yes", "1", "false", "no", "0"):
        v = v.lower() in ("true", "yes", "1")
    if not isinstance(v, bool):
        raise ConfigError(f"autopilot option schedule = {v!r}: must be true or false")
    if tau is not None and not v:
        raise ConfigError("autopilot option schedule_tau needs schedule = true")
    try:
        return v, None if tau is None else float(tau)
    except (TypeError, ValueError):
        raise ConfigError(f"autopilot option schedule_tau = {tau!r}: accepted > 0 s") from None


def refuse_turn(who: str, *turn_options: Any) -> None:
    """:class:`ConfigError` if a scheduled law is asked for a preset turn (its feed-forward
    is from the design speed's model and is not scheduled in this version)."""
    if any(o is not None for o in turn_options):
        raise ConfigError(f"autopilot {who!r}: schedule = true does not take a preset rate of "
                          "turn (r_max / turn rate / turning radius) in this version")


def matvec_runs(M: Any, z: Any) -> Any:
    """``M @ z`` in the fixed order of :func:`coursekeeper.ops.matvec`, for a matrix that may
    vary over runs (``M`` of shape ``(m, n)`` or ``(m, n, n_runs)``)."""
    M = np.asarray(M)
    if M.ndim == 2:
        from ..ops import matvec
        return matvec(M, z)
    out = M[:, 0] * z[0]
    for j in range(1, M.shape[1]):
        out = out + M[:, j] * z[j]
    return out


def outer_runs(g: Any, y: Any) -> Any:
    """``g y`` as a column per run: ``np.multiply.outer(g, y)`` for a fixed ``g`` (n,), the
    element-wise product for a ``g`` that varies over runs (n, n_runs)."""
    return np.multiply.outer(g, y) if np.ndim(g) == 1 else g * y
