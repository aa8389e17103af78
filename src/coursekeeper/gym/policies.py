"""Policies for the environments: any built-in autopilot as a policy (the baseline a learned
policy is compared with), and a linear policy on the observation."""
from __future__ import annotations

from typing import Any

import numpy as np

from ..autopilots.base import Autopilot, Measurement
from ..ops import ARRAY, SCALAR
from ..units import wrap_2pi


class AutopilotPolicy:
    """An :class:`~coursekeeper.autopilots.base.Autopilot` (e.g. the PID of
    :func:`~coursekeeper.autopilots.registry.make_autopilot`) steering a :class:`CourseEnv`
    (``n=None``) or the ``n`` members of a :class:`CourseVectorEnv` (a vectorised law).

    Call :meth:`reset` with the first observation and the set course, then the policy with
    each observation: it rebuilds the gyro heading ``wrap_2pi(e + psi_set)`` and hands the law
    a :class:`Measurement` without the true state (as at the helm).  The law's period must be
    the environment's step ``dt``.
    """

    def __init__(self, autopilot: Autopilot, delta_max: float, n: int | None = None) -> None:
        self.ap, self.delta_max, self.n = autopilot, float(delta_max), n

    def _meas(self, obs: np.ndarray, psi_set: Any) -> Measurement:
        if self.n is None:
            e, r, d, U = (float(v) for v in obs)
            return Measurement(float(wrap_2pi(e + psi_set)), r, d, U, None)
        o: Any = np.asarray(obs, dtype=float)   # columns over members (arrays: Value)
        return Measurement(wrap_2pi(o[:, 0] + psi_set), o[:, 1], o[:, 2], o[:, 3], None)

    def reset(self, obs: np.ndarray, psi_set: Any = 0.0) -> None:
        ops = SCALAR if self.n is None else ARRAY
        self.ap.reset(ops, self.n, self._meas(obs, psi_set), psi_set)
        self.t = 0.0

    def __call__(self, obs: np.ndarray, psi_set: Any = 0.0) -> np.ndarray:
        dc = self.ap.step(self.t, self._meas(obs, psi_set), psi_set)
        self.t += self.ap.dt
        a = np.clip(np.asarray(dc, dtype=float) / self.delta_max, -1.0, 1.0)
        return a.reshape(-1, 1) if self.n is not None else np.array([float(a)])


def linear_action(W: np.ndarray, obs: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """``clip(-sum_j W_j obs_j / scale_j, -1, 1)``: a linear law on the scaled observation
    (``W`` one row of gains, or one row per member of a vector environment)."""
    z = np.asarray(obs, dtype=float) / scale
    a = -np.sum(np.atleast_2d(W) * np.atleast_2d(z), axis=-1)
    return np.clip(a, -1.0, 1.0).reshape(-1, 1)
