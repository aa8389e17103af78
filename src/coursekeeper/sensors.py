"""Heading and yaw-rate sensors: Gaussian noise, bias, quantisation, sample period.

Each sensor draws from its own seeded stream (:mod:`coursekeeper.rng`); the same seed gives the
same numbers.  The gyro compass output is wrapped into ``[0, 2 pi)``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

from .errors import ConfigError, DivergedError
from .rng import normal_source
from .units import DEG, wrap_2pi


@dataclass(frozen=True)
class Sensor:
    """A sampled sensor ``y = Q(x + bias + sigma * n)``.

    Parameters
    ----------
    sigma : SI unit of the signal (rad or rad/s)
        Standard deviation of white Gaussian noise per sample.
    bias : same unit
        Constant offset.
    quantum : same unit
        Quantisation step (0: none).
    period : s
        Sample period (0: every autopilot sample); must be a multiple of the autopilot period.
    """

    sigma: float = 0.0
    bias: float = 0.0
    quantum: float = 0.0
    period: float = 0.0

    def __post_init__(self) -> None:
        for f in ("sigma", "quantum", "period"):
            v = getattr(self, f)
            if not (v >= 0):
                raise ConfigError(f"sensor {f} = {v!r}: must be >= 0")

    @property
    def noisy(self) -> bool:
        return self.sigma > 0.0

    def apply(self, x: Any, n: Any, ops: Any) -> Any:
        """Measured value for true value ``x`` and standard normal draw ``n``."""
        y = x + self.sigma * n if self.sigma else x
        if self.bias:
            y = y + self.bias
        if self.quantum > 0.0:
            y = ops.round(y / self.quantum) * self.quantum
        return y


#: how close (in the clock's unit: s, or ticks) a time may come to a sample's due time and
#: count as due: ship times ``k dt`` land within rounding of a whole number of periods
SAMPLE_EPS = 1e-9


class SampleClock:
    """When a sampled sensor takes a new reading; the reading is held in between (sample and
    hold).  The one timing rule of the engine's sensors (in autopilot ticks), the helm's
    simulated ship (its gyro, rate sensor and GNSS fixes, in ship seconds) and the track
    course source's position fixes (in ship seconds).

    :meth:`due` at time ``t`` is True at the first call at or after the due time (``first``),
    then again at the first call at least ``period`` after the last sample (``period = 0``:
    at every call), within :data:`SAMPLE_EPS`.

    Parameters
    ----------
    period : s (or ticks)
        Sample period; ``math.inf``: never again after the first sample.
    first : s (or ticks)
        When the first sample is due.

    Examples
    --------
    >>> c = SampleClock(1.0)
    >>> [t for t in (0.0, 0.5, 1.0, 1.5, 2.0, 2.5) if c.due(t)]
    [0.0, 1.0, 2.0]
    """

    __slots__ = ("period", "t_next")

    def __init__(self, period: float, first: float = 0.0) -> None:
        if not (period >= 0):
            raise ConfigError(f"sample period = {period!r}: must be >= 0")
        self.period = period
        self.t_next = first

    def due(self, t: float) -> bool:
        """Whether a new sample is due at ``t``; if so, the next one is ``period`` later."""
        if t >= self.t_next - SAMPLE_EPS:
            self.t_next = t + self.period
            return True
        return False

    def __repr__(self) -> str:
        return f"SampleClock(period={self.period:g}, next at {self.t_next:g})"


class Readout:
    """The gyro compass and the rate sensor of one run (or a batch), each with its own noise
    stream ``"heading"`` / ``"rate"`` of the run's seed (:mod:`coursekeeper.rng`).

    :meth:`heading` and :meth:`rate` take a new sample of the true value plus the first-order
    wave motion (``env.psi_w``, ``env.r_w``: the sensors see the waves, the model does not);
    when to sample (each sensor's period) is the caller's: the engine samples at autopilot
    ticks, the helm's simulated ship when it sends.  The same calls give the same numbers in
    both, for the same seed.

    Parameters
    ----------
    heading, rate : Sensor
    seeds : int, or a sequence of ints (batch: values are arrays over runs)
    ops : :data:`coursekeeper.ops.SCALAR` or :data:`coursekeeper.ops.ARRAY`
    waves : bool
        Add the wave motion of ``env`` (False: ``env`` is calm, skip the additions).
    """

    def __init__(self, heading: Sensor, rate: Sensor, seeds: int | Sequence[int], ops: Any,
                 waves: bool = False) -> None:
        self.hs, self.rs, self.ops, self.waves = heading, rate, ops, waves
        nh = normal_source(seeds, "heading") if heading.noisy else None
        nr = normal_source(seeds, "rate") if rate.noisy else None
        h_apply, r_apply = heading.apply, rate.apply

        # bound once per run: called at every autopilot tick
        def read_heading(psi: Any, env: Any) -> Any:
            p = psi + env.psi_w if waves else psi
            try:
                return wrap_2pi(h_apply(p, 0.0 if nh is None else nh(), ops))
            except (OverflowError, ValueError):  # inf or nan: only a float run gets here
                raise DivergedError(f"the ship's heading is no longer finite ({psi}): the run "
                                "diverged (an unstable loop, or a course-unstable linear "
                                "model steered open loop)") from None

        def read_rate(r: Any, env: Any) -> Any:
            v = r + env.r_w if waves else r
            return r_apply(v, 0.0 if nr is None else nr(), ops)

        self.heading: Callable[[Any, Any], Any] = read_heading
        """A gyro sample (rad, in ``[0, 2 pi)``) of the true heading ``psi`` in ``env``."""
        self.rate: Callable[[Any, Any], Any] = read_rate
        """A rate-of-turn sample (rad/s) of the true yaw rate ``r`` in ``env``."""


def heading_sensor(sigma_deg: float = 0.0, bias_deg: float = 0.0, quantum_deg: float = 0.0,
                   period: float = 0.0) -> Sensor:
    """A gyro compass, parameters at the edge in degrees.

    Returns
    -------
    Sensor
        The same sensor in SI (rad).

    Examples
    --------
    >>> s = heading_sensor(sigma_deg=0.1, period=1.0)
    >>> round(s.sigma / DEG, 12), s.period, s.noisy
    (0.1, 1.0, True)
    """
    return Sensor(sigma_deg * DEG, bias_deg * DEG, quantum_deg * DEG, period)


def rate_sensor(sigma_deg_s: float = 0.0, bias_deg_s: float = 0.0, quantum_deg_s: float = 0.0,
                period: float = 0.0) -> Sensor:
    """A rate-of-turn indicator, parameters at the edge in deg/s.

    Returns
    -------
    Sensor
        The same sensor in SI (rad/s).

    Examples
    --------
    >>> s = rate_sensor(sigma_deg_s=0.01, quantum_deg_s=0.1)
    >>> round(s.sigma / DEG, 12), round(s.quantum / DEG, 12)
    (0.01, 0.1)
    """
    return Sensor(sigma_deg_s * DEG, bias_deg_s * DEG, quantum_deg_s * DEG, period)
