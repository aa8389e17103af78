"""Plain state feedback ``delta_c = -W X`` with given gains (Lee eq 17).

``X = (ssa(psi - psi_set), r, x3, ...)``: heading error and rate of turn from the sensors;
further states (``x3`` of Lee's Nomoto-2 realisation, eq 16) from the simulator's true state,
since no sensor measures them (an observer - Lee eqs 20-24 - replaces that on a real ship).
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..errors import ConfigError
from ..ops import SCALAR, Ops
from ..units import wrap_pi
from .base import Autopilot, Measurement, Value


class StateFeedback(Autopilot):
    """``delta_c = -W X``.

    Parameters
    ----------
    W : sequence of float
        Gains on ``(e [rad], r [rad/s], x3, ...)``.
    extra_states : sequence of int
        Indices in the true plant state of the states after ``r`` (default ``(2,)``, the x3
        of :class:`~coursekeeper.models.Nomoto2`).
    dt : s
    """

    name = "state-feedback"
    repr_fields = Autopilot.repr_fields + (("W", "rad per state unit", 1.0),)
    needs_true_state = True
    internal_names = ("e",)
    internal_units = ("rad",)

    def __init__(self, W: Any, extra_states: Sequence[int] | None = None,
                 dt: float = 0.1) -> None:
        super().__init__(dt)
        W = [float(w) for w in np.ravel(W)]
        if len(W) < 2:
            raise ConfigError(f"state feedback W = {W}: needs at least gains on (e, r)")
        if not all(np.isfinite(W)):
            raise ConfigError(f"state feedback W = {W}: gains must be finite")
        if extra_states is None:
            extra_states = tuple(range(2, len(W)))
        if len(extra_states) != len(W) - 2:
            raise ConfigError(f"state feedback: {len(W)} gains need {len(W) - 2} extra states, "
                              f"got {list(extra_states)}")
        self.W = W
        self.extra = tuple(int(i) for i in extra_states)

    def step(self, t: float, meas: Measurement, psi_set: Value) -> Value:
        e = wrap_pi(meas.psi - psi_set)
        W = self.W
        u = W[0] * e + W[1] * meas.r
        if self.extra:
            x = meas.state
            if x is None:
                raise ConfigError("state feedback on unmeasured states needs the simulator's "
                                  "true state (use an observer-based autopilot on a real ship)")
            for w, i in zip(W[2:], self.extra):
                u = u + w * x[i]
        self.e = e
        return -u

    def reset(self, ops: Ops = SCALAR, n_runs: int | None = None,
              meas0: Measurement | None = None, psi_set0: Value = 0.0) -> None:
        super().reset(ops, n_runs, meas0, psi_set0)
        self.e = self._zeros()

    def internal_values(self) -> tuple:
        return (self.e,)
