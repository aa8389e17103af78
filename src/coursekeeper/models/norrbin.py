"""Norrbin nonlinear yaw model ``T r' + n3 r^3 + n1 r = K (delta + delta_w)``.

Norrbin, N.H. (1963), "On the design and analysis of the zig-zag test on base of quasi-linear
frequency response", SSPA report 104; speed-dependent frigate data of van Amerongen (1982),
"Adaptive steering of ships", PhD thesis, TU Delft, as tabulated in Fossen's MSS
``VESSELS/models/frigate.m``: ``[U K T n3] = [6 .08 20 .4; 9 .18 27 .6; 12 .23 21 .3]``,
``n1 = 1``, L = 100 m, rudder 30 deg, 10 deg/s, T_delta = 1 s.  Surge and kinematics as in the
Nomoto models.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..errors import ConfigError
from ..ops import Ops
from .base import (
    Env,
    OneDofTail,
    ShipModel,
    SpeedLoss,
    SteeringLimits,
    Value,
    all_true,
    param,
    with_disturbance,
)

#: van Amerongen (1982) frigate: columns U [m/s], K [1/s], T [s], n3 [s^2]
FRIGATE_TABLE = np.array([[6.0, 0.08, 20.0, 0.4], [9.0, 0.18, 27.0, 0.6], [12.0, 0.23, 21.0, 0.3]])


def norrbin_H(r: Any, n1: Any, n3: Any) -> Any:
    """Norrbin's yaw nonlinearity ``H(r) = n3 r^3 + n1 r`` (the steady turn: ``H(r) = K delta``).

    The one home of the Norrbin form: the simulated ship (:class:`Norrbin`) and the knowledge
    base's internal model (:class:`coursekeeper.kb.model.NorrbinYaw`) both use it.  Floats or
    arrays.
    """
    return (n3 * r * r + n1) * r


def frigate_parameters(U: float) -> tuple[float, float, float]:
    """``(K, T, n3)`` of the van Amerongen frigate at speed ``U`` (m/s), 5 <= U <= 12.

    Linear interpolation (and extrapolation between 5 and 6 m/s) in the published table, as
    MSS ``frigate.m`` does.
    """
    if not (5.0 <= U <= 12.0):
        raise ConfigError(f"frigate speed U = {U} m/s: accepted 5 <= U <= 12 m/s (the range of "
                          "van Amerongen's data)")
    Us, Ks, Ts, n3s = FRIGATE_TABLE.T
    i = 0 if U < 9.0 else 1
    w = (U - Us[i]) / (Us[i + 1] - Us[i])
    lerp = lambda v: float(v[i] + w * (v[i + 1] - v[i]))
    return lerp(Ks), lerp(Ts), lerp(n3s)


class Norrbin(OneDofTail, ShipModel):
    """Norrbin model: state ``(psi, r, u, x, y, c, s)``.

    Parameters
    ----------
    K : 1/s
    T : s, > 0
    n1 : dimensionless, ``+1`` course-stable, ``-1`` course-unstable (Dieudonné hysteresis)
    n3 : s^2/rad^2, >= 0
    """

    model = "norrbin"
    state_names = ("psi", "r") + OneDofTail.tail_names
    i_psi, i_r, i_u, i_x, i_y = 0, 1, 2, 3, 4

    def __init__(self, name: str, K: Any, T: Any, n1: Any, n3: Any, L_m: float, U0: float,
                 steering: SteeringLimits, speed_loss: SpeedLoss = SpeedLoss(),
                 source: str = "", description: str = "") -> None:
        super().__init__(name, L_m, U0, steering, source, description)
        if not all_true(np.asarray(K) > 0):
            raise ConfigError(f"ship {name!r}: K = {K}: must be > 0 1/s")
        if not all_true(np.asarray(T) > 0):
            raise ConfigError(f"ship {name!r}: T = {T}: must be > 0 s (use n1 = -1 for a "
                              "course-unstable ship)")
        if not all_true(np.asarray(n3) >= 0):
            raise ConfigError(f"ship {name!r}: n3 = {n3}: must be >= 0")
        self.K, self.T, self.n1, self.n3 = param(K), param(T), param(n1), param(n3)
        self._tail_init(self.U0, speed_loss)

    def H(self, r: Any) -> Any:
        """Norrbin's yaw nonlinearity :func:`norrbin_H` of this ship."""
        return norrbin_H(r, self.n1, self.n3)

    def rhs(self, x: Sequence[Value], delta: Value, env: Env, ops: Ops) -> list:
        r = x[1]
        d = with_disturbance(delta, env)
        return [r, (self.K * d - norrbin_H(r, self.n1, self.n3)) / self.T,
                *self._tail(r, d, x[2], x[5], x[6], env)]

    def nomoto2(self) -> tuple[Any, Any, Any, Any]:
        """Linearisation about ``r = 0``: ``K/n1``, ``T/n1`` (negative T if course-unstable)."""
        return self.K / self.n1, self.T / self.n1, 0.0, 0.0

    def nomoto1(self) -> tuple[Any, Any]:
        K, T, _, _ = self.nomoto2()
        return K, T

    def info(self) -> dict:
        d = super().info()
        d.update(K=self.K, T=self.T, n1=self.n1, n3=self.n3)
        return d
