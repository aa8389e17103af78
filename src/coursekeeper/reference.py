"""Reference models for course changes.

Third-order reference model of Fossen (MSS ``refModel.m``; Fossen 2021, §12.1.1)::

    a_d' = w^3 ssa(psi_ref - psi_d) - (2 zeta + 1) w^2 r_d - (2 zeta + 1) w a_d

with the desired yaw rate saturated to ``r_max`` (a preset rate of turn) and the desired yaw
acceleration to ``a_max``.  Integrated with forward Euler at the autopilot's sample period.
Works on floats and on arrays over runs.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Sequence

from .errors import ConfigError
from .ops import SCALAR
from .units import DEG, wrap_pi

if TYPE_CHECKING:
    from .ops import Ops

#: a schedule entry is in force from ``t_i - SCHEDULE_EPS`` on (sample times are k * dt)
SCHEDULE_EPS = 1e-9


def index_at(times: Sequence[float], t: float, i: int = -1) -> int:
    """Index of the entry of an increasing time table in force at ``t`` (s): the last ``j``
    with ``t >= times[j]`` (to within :data:`SCHEDULE_EPS`), -1 before the first.  Searches
    forward from ``i``, so a caller stepping through time passes its last index (O(1) per
    step); set-course schedules, rudder programs and the seaway's course all use it.

    Examples
    --------
    >>> index_at((0.0, 10.0, 20.0), 15.0), index_at((5.0,), 1.0)
    (1, -1)
    """
    n = len(times)
    while i + 1 < n and t >= times[i + 1] - SCHEDULE_EPS:
        i += 1
    return i


def course_at(schedule: Sequence[tuple[float, float]], t: float) -> float:
    """The set course (rad) of a schedule ``((t0, psi0), (t1, psi1), ...)`` at time ``t`` (s):
    ``psi_i`` from ``t_i`` on (the first entry before ``t0``)."""
    i = index_at([ti for ti, _ in schedule], t)
    return schedule[max(i, 0)][1]


def one_course_change(psi0: float, change: float, t_change: float = 0.0) -> tuple:
    """The schedule of a single course change by ``change`` (rad) at ``t_change`` (s) from the
    initial course ``psi0`` (rad): ``((0, psi0), (t_change, psi0 + change))``, or just the new
    course from t = 0."""
    new = psi0 + change
    return ((0.0, new),) if t_change == 0 else ((0.0, psi0), (float(t_change), new))


@dataclass
class ReferenceModel3:
    """Fossen's 3rd-order heading reference model.

    Parameters
    ----------
    omega : rad/s
        Natural frequency.
    zeta : -
        Relative damping.
    r_max : rad/s
        Rate-of-turn limit of the desired trajectory (preset rate of turn).
    a_max : rad/s^2
        Yaw-acceleration limit.
    """

    omega: float = 0.05
    zeta: float = 1.0
    r_max: float = 0.5 * DEG
    a_max: float = 0.05 * DEG

    def __post_init__(self):
        if not (self.omega > 0 and self.zeta > 0 and self.r_max > 0 and self.a_max > 0):
            raise ConfigError(f"reference model omega={self.omega}, zeta={self.zeta}, "
                              f"r_max={self.r_max}, a_max={self.a_max}: all must be > 0")
        self.ops = SCALAR
        self.psi_d = self.r_d = self.a_d = 0.0

    def reset(self, psi: Any, r: Any = 0.0, a: Any = 0.0, ops: Ops = SCALAR) -> None:
        """Re-initialise at the ship's state (bumpless start of a manoeuvre)."""
        self.ops = ops
        self.psi_d, self.r_d, self.a_d = psi, r, a

    def step(self, psi_ref: Any, dt: float) -> tuple[Any, Any, Any]:
        """Advance by ``dt`` towards ``psi_ref``; returns ``(psi_d, r_d, a_d)``."""
        ops, w, z2 = self.ops, self.omega, 2.0 * self.zeta + 1.0
        jerk = w * w * w * wrap_pi(psi_ref - self.psi_d) - z2 * w * w * self.r_d - z2 * w * self.a_d
        self.psi_d = self.psi_d + dt * self.r_d
        self.r_d = ops.sat(self.r_d + dt * self.a_d, self.r_max)
        self.a_d = ops.sat(self.a_d + dt * jerk, self.a_max)
        return self.psi_d, self.r_d, self.a_d
