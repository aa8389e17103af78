"""The small interface every autopilot implements, and open-loop rudder programs.

An autopilot is sampled every ``dt`` seconds (zero-order hold in between) with a
:class:`Measurement` and the set course, and returns a rudder order (rad)::

    ap.reset(ops, n_runs, meas0, psi_set0)      # before a run (batch: arrays over runs)
    delta_c = ap.step(t, meas, psi_set)         # every dt
    ap.internal_values()                        # values of ap.internal_names, for logs/plots

Laws are pure in the sense of style.md: they read only their arguments and their own state,
never a clock or an actuator.  ``vectorized = True`` says that ``step`` works on numpy arrays
over runs (batch mode) when ``reset`` was given :data:`coursekeeper.ops.ARRAY`.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import ConfigError
from ..guidance import index_at
from ..ops import SCALAR


class Measurement(NamedTuple):
    """What an autopilot sees at a sample.

    Attributes
    ----------
    psi : rad
        Gyro heading in ``[0, 2 pi)`` (noisy, biased, quantised as the sensor says).
    r : rad/s
        Rate of turn from the rate sensor.
    delta : rad
        Rudder angle feedback (the actual angle).
    u : m/s
        Speed through the water.
    state : list or None
        The *true* plant state (ship states, then the rudder angle).  Given by the simulator
        for full-state (ideal) laws and for studies only; a real ship has none (None).
    """

    psi: float
    r: float
    delta: float
    u: float
    state: list | None = None


class Autopilot:
    """Base class.  Subclasses override :meth:`step` and usually :meth:`reset`.

    Attributes
    ----------
    dt : s
        Sample period (must be a whole multiple of the plant integration step).
    internal_names : tuple of str
        Names of internal signals, exposed for plots and tests (filterpy style).
    internal_units : tuple of str
        Their SI units (``rad``, ``rad/s``, ``-``, ...); used to convert for people.
    """

    name = "autopilot"
    vectorized = True
    internal_names: tuple[str, ...] = ()
    internal_units: tuple[str, ...] = ()

    def __init__(self, dt: float = 0.1):
        if not (dt > 0):
            raise ConfigError(f"autopilot dt = {dt}: must be > 0 s")
        self.dt = float(dt)
        self.ops = SCALAR
        self.n_runs = None

    def reset(self, ops=SCALAR, n_runs=None, meas0: Measurement | None = None, psi_set0=0.0):
        """Prepare for a run.  ``n_runs`` is None for one run, else the batch size."""
        self.ops = ops
        self.n_runs = n_runs

    def step(self, t: float, meas: Measurement, psi_set):
        """Rudder order (rad) at time ``t`` (s)."""
        raise NotImplementedError

    def internal_values(self) -> tuple:
        """Current values of :attr:`internal_names` (same order)."""
        return ()

    def _zeros(self):
        """0.0 for one run, a zero array over runs in batch mode."""
        return 0.0 if self.n_runs is None else np.zeros(self.n_runs)


class OpenLoop(Autopilot):
    """Open-loop rudder program for trials: constant, a step, or a time table (zero-order hold).

    Parameters
    ----------
    times : sequence of s, increasing, first usually 0
    orders : sequence of rad, same length: order ``orders[i]`` from ``times[i]`` on.
        Before ``times[0]`` the order is 0.
    """

    name = "none"

    def __init__(self, times=(0.0,), orders=(0.0,), dt: float = 0.1):
        super().__init__(dt)
        times = [float(t) for t in times]
        orders = [float(o) for o in orders]
        if len(times) != len(orders) or not times:
            raise ConfigError("rudder table: times and orders must have the same non-zero length")
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ConfigError(f"rudder table times {times}: must be strictly increasing")
        self.times, self.orders = times, orders

    @classmethod
    def constant(cls, delta_c: float, dt: float = 0.1) -> "OpenLoop":
        return cls((0.0,), (delta_c,), dt)

    @classmethod
    def step_at(cls, t0: float, delta_c: float, dt: float = 0.1) -> "OpenLoop":
        return cls((0.0, t0), (0.0, delta_c), dt) if t0 > 0 else cls((0.0,), (delta_c,), dt)

    def reset(self, ops=SCALAR, n_runs=None, meas0=None, psi_set0=0.0):
        super().reset(ops, n_runs, meas0, psi_set0)
        self._i = -1

    def step(self, t, meas, psi_set):
        self._i = i = index_at(self.times, t, self._i)
        return 0.0 if i < 0 else self.orders[i]
