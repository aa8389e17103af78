"""Self-commissioning at the helm: an automatic zig-zag around the present heading, run through
the Helm's RUDDER mode, with its abort rules, and the Nomoto identification of what it
recorded (docs/helm.md, "Commissioning").

Pure logic, no clock and no socket: :class:`ZigZagProgram` is fed ship times and the Helm's
measurement; :class:`Commissioning` wraps a :class:`~coursekeeper.helm.loop.Helm` so that the
real-time loop (:class:`~coursekeeper.helm.realtime.RealTimeLoop`) runs the program on the
same transports, with the same alarms and rudder limit as ``pilot``.

The program, in ship time:

1. **hold** - AUTO on the present heading (``auto``) until a valid heading is steady (rate
   under ``steady_rate`` for ``steady_s``); that heading is ``psi0``.
2. **zig-zag** - RUDDER mode, ``rudder +a``; the order is reversed each time the heading
   deviation from ``psi0`` passes ``+-b`` (the reversal rule of
   :class:`~coursekeeper.autopilots.base.ZigZagPilot`, IMO MSC.137(76) a/b zig-zag), until
   ``reversals`` reversals and the swing after the last.
3. **return** - ``auto psi0``: the Helm's autopilot brings the ship back (bumpless), until the
   heading is within ``return_band`` of ``psi0`` for ``steady_s``, or ``return_timeout``.

Abort (during hold and zig-zag): any active alarm of the Helm, no valid heading, the deviation
beyond ``off_limit``, the zig-zag not finished within ``max_trial_s``, or the operator taking
the mode (standby, another mode, a new course): the program then returns to ``psi0`` (except
when the operator took control: his command stands) and reports the reason.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..autopilots.base import Measurement, ZigZagPilot
from ..errors import ConfigError
from ..units import DEG, wrap_pi
from .alarms import RUDDER_STUCK, TEXTS


@dataclass(frozen=True)
class ZigZagPlan:
    """The commissioning zig-zag (SI: rad, s).

    ``rudder`` / ``heading``: the a/b of the zig-zag; ``reversals``: rudder reversals before
    the program ends (IMO stops a 10/10 after two; identification wants more periods);
    ``off_limit``: deviation from the initial heading that aborts; ``first``: +1 starboard;
    ``follow_grace``: RUDDER NOT FOLLOWING (007) aborts only once active that long - the
    Helm's monitor compares with the rudder of 3 s before, so it flags a step of the order
    for the moment the gear takes to start moving."""

    rudder: float = 10 * DEG
    heading: float = 10 * DEG
    reversals: int = 6
    off_limit: float = 30 * DEG
    first: int = 1
    steady_rate: float = 0.1 * DEG
    steady_s: float = 5.0
    return_band: float = 2 * DEG
    return_timeout: float = 600.0
    max_trial_s: float = 1800.0
    follow_grace: float = 3.0

    def check(self) -> None:
        if not (0 < self.rudder <= 35 * DEG):
            raise ConfigError(f"--rudder {self.rudder / DEG:g}: accepted 0 < DEG <= 35")
        if not (0 < self.heading < self.off_limit):
            raise ConfigError(f"--heading {self.heading / DEG:g}: accepted 0 < DEG < the "
                              f"off-heading limit {self.off_limit / DEG:g}")
        if not (self.off_limit <= 90 * DEG):
            raise ConfigError(f"--off-limit {self.off_limit / DEG:g}: accepted up to 90 deg")
        if not (1 <= self.reversals <= 50):
            raise ConfigError(f"--reversals {self.reversals}: accepted 1 to 50")


@dataclass
class Sample:
    """One tick of the trial: heading (rad, as measured), rudder (RSA, rad; None: not fresh),
    the order (rad), rate (ROT, rad/s; None: not fresh) and speed (m/s; None: not heard)."""

    t: float
    psi: float
    delta: float | None
    order: float
    r: float | None
    u: float | None


@dataclass
class ZigZagProgram:
    """The program's state machine (see the module docstring).  :meth:`step` is called each
    tick before the Helm decides and returns the local command to issue, or None."""

    plan: ZigZagPlan
    dt: float
    phase: str = "hold"  # hold, zigzag, return, done
    psi0: float | None = None
    t_start: float | None = None  # zig-zag start (ship time)
    t_end: float | None = None  # zig-zag end
    reason: str | None = None  # why it aborted (None: it did not)
    operator: bool = False  # the operator took control (no return commanded)
    n_reversals: int = 0
    max_dev: float = 0.0
    samples: list[Sample] = field(default_factory=list)
    events: list[tuple[float, str]] = field(default_factory=list)
    returned: bool | None = None
    _steady_since: float | None = None
    _t_return: float | None = None
    _zz: Any = None
    _cmd: float | None = None
    _engaged: bool = False
    _alarm_since: dict = field(default_factory=dict)

    @property
    def aborted(self) -> bool:
        return self.reason is not None

    def _say(self, t: float, text: str) -> None:
        self.events.append((round(t, 3), text))

    def abort(self, t: float, reason: str, operator: bool = False) -> str | None:
        self.reason, self.operator = reason, operator
        self._say(t, f"aborted: {reason}")
        if operator or self.psi0 is None:
            self.phase = "done"
            return None
        return self._return(t)

    def _return(self, t: float) -> str:
        assert self.psi0 is not None  # returning needs an initial heading (abort checks)
        self.phase, self._t_return, self._steady_since = "return", t, None
        self._say(t, f"returning to the initial heading {self.psi0 / DEG % 360:.1f} deg")
        return f"auto {self.psi0 / DEG % 360:.3f}"

    def step(self, t: float, m: Measurement | None, mode: str, psi_set: float | None,
             alarms: list[str], rudder: float | None = None, rate: float | None = None,
             speed: float | None = None, order: float | None = None) -> str | None:
        """Advance at ship time ``t`` with the Helm's measurement ``m``, mode, preset heading,
        active alarm numbers and the fresh RSA / ROT / speed values (None: not fresh)."""
        if self.phase == "done":
            return None
        if self.phase == "return":
            self._returning(t, m)
            return None
        # hold and zig-zag: the abort rules
        stop = self._operator_rules(t, mode, psi_set, order) or self._alarm_rules(t, alarms)
        if stop is not None:
            return stop[0]
        if m is None:
            if self.phase == "zigzag" or self._engaged:
                return self.abort(t, "no valid heading (002 HEADING SENSOR FAIL)")
            return None
        if self.phase == "hold":
            if not self._engaged:
                self._engaged = True
                self._say(t, f"holding the present heading {m.psi / DEG % 360:.1f} deg")
                return "auto"
            if not self._held(t, m):
                return None
        return self._zigzag(t, m, Sample(t, m.psi, rudder, m.delta if order is None else order,
                                         rate, speed))

    def _returning(self, t: float, m: Measurement | None) -> None:
        """The return phase: done when back within ``return_band`` and steady for
        ``steady_s``, or at ``return_timeout``."""
        p = self.plan
        assert self.psi0 is not None and self._t_return is not None  # set by _return
        if m is not None and abs(wrap_pi(m.psi - self.psi0)) <= p.return_band \
                and abs(m.r) <= 5 * p.steady_rate:
            self._steady_since = t if self._steady_since is None else self._steady_since
            if t - self._steady_since >= p.steady_s:
                self.phase, self.returned = "done", True
                self._say(t, "back on the initial heading")
        else:
            self._steady_since = None
        if self.phase == "return" and t - self._t_return >= p.return_timeout:
            self.phase, self.returned = "done", False
            self._say(t, f"not back within {p.return_band / DEG:g} deg of the initial "
                      f"heading after {p.return_timeout:g} s")

    def _operator_rules(self, t: float, mode: str, psi_set: float | None,
                        order: float | None) -> tuple[str | None] | None:
        """The operator took control (mode, rudder order, course): ``(command,)`` of the
        abort, or None to go on."""
        if self._engaged and mode != ("AUTO" if self.phase == "hold" else "RUDDER"):
            return (self.abort(t, f"the operator took control (mode {mode})", operator=True),)
        if self.phase == "zigzag" and mode == "RUDDER" and self._cmd is not None \
                and order is not None and abs(order - self._cmd) > 1e-9:
            return (self.abort(t, "the operator gave another rudder order", operator=True),)
        if self.phase == "hold" and self._engaged:
            if self.psi0 is None:
                self.psi0 = psi_set  # the heading AUTO took at engaging
            elif psi_set is None or abs(wrap_pi(psi_set - self.psi0)) > 1e-9:
                return (self.abort(t, "the operator set another course", operator=True),)
        return None

    def _alarm_rules(self, t: float, alarms: list[str]) -> tuple[str | None] | None:
        """Any active alarm (RUDDER NOT FOLLOWING only after ``follow_grace``):
        ``(command,)`` of the abort, or None."""
        since = self._alarm_since
        for n in [n for n in since if n not in alarms]:
            del since[n]
        for n in alarms:
            since.setdefault(n, t)
        real = [n for n in alarms if n != RUDDER_STUCK
                or t - since[n] >= self.plan.follow_grace - 1e-9]
        if real:
            return (self.abort(t, "alarm " + ", ".join(f"{n} {TEXTS.get(n, '')}".strip()
                                                       for n in real)),)
        return None

    def _held(self, t: float, m: Measurement) -> bool:
        """The hold phase: True when the heading has been steady for ``steady_s`` and the
        zig-zag starts now."""
        p = self.plan
        if abs(m.r) <= p.steady_rate:
            self._steady_since = t if self._steady_since is None else self._steady_since
        else:
            self._steady_since = None
        if self._steady_since is None or t - self._steady_since < p.steady_s:
            return False
        assert self.psi0 is not None  # taken from AUTO's preset heading above
        self.phase, self.t_start = "zigzag", t
        self._zz = ZigZagPilot(p.rudder, p.heading, p.first, self.dt)
        self._zz.reset(meas0=m._replace(psi=self.psi0))
        self._say(t, f"zig-zag {p.rudder / DEG:g}/{p.heading / DEG:g} started around "
                  f"{self.psi0 / DEG % 360:.1f} deg")
        return True

    def _zigzag(self, t: float, m: Measurement, sample: Sample) -> str | None:
        """One tick of the zig-zag: its abort limits, the sample, the reversal rule."""
        p = self.plan
        assert self.psi0 is not None and self.t_start is not None
        dev = wrap_pi(m.psi - self.psi0)
        self.max_dev = max(self.max_dev, abs(dev))
        if abs(dev) > p.off_limit:
            return self.abort(t, f"heading {dev / DEG:+.1f} deg off the initial heading "
                              f"(limit {p.off_limit / DEG:g} deg)")
        if t - self.t_start > p.max_trial_s:
            return self.abort(t, f"the zig-zag did not finish within {p.max_trial_s:g} s")
        self.samples.append(sample)
        cmd = float(self._zz.step(t, m, 0.0))
        if self._cmd is not None and cmd != self._cmd:
            if self.n_reversals >= p.reversals:  # the swing after the last reversal is done
                self.t_end = t
                self._say(t, f"zig-zag done: {self.n_reversals} reversals in "
                          f"{t - self.t_start:.1f} s")
                return self._return(t)
            self.n_reversals += 1
            self._say(t, f"reversal {self.n_reversals} at {dev / DEG:+.1f} deg")
        if cmd != self._cmd:
            self._cmd = cmd
            return f"rudder {cmd / DEG:.3f}"
        return None


class Commissioning:
    """A :class:`~coursekeeper.helm.loop.Helm` with the zig-zag program in front of its
    decide stage.  Everything else is the Helm's own (delegated): the real-time loop runs it
    as it runs a Helm.  ``stop`` is called once when the program is done (the loop's end)."""

    _OWN = ("helm", "program", "stop", "_stopped", "interrupted")

    def __init__(self, helm: Any, plan: ZigZagPlan, stop: Any = None):
        plan.check()
        if plan.rudder > helm.limit.value + 1e-9:
            raise ConfigError(f"--rudder {plan.rudder / DEG:g}: above the rudder limit "
                              f"{helm.limit.value / DEG:g} deg")
        object.__setattr__(self, "helm", helm)
        object.__setattr__(self, "program", ZigZagProgram(plan, helm.cfg.dt))
        object.__setattr__(self, "stop", stop)
        object.__setattr__(self, "_stopped", False)
        #: a stop signal's name to act on at the next tick (:meth:`interrupt`)
        object.__setattr__(self, "interrupted", None)

    def interrupt(self, why: str) -> bool:
        """A stop signal (``why``: its name) with ``commission --on-interrupt return``: the
        trial is aborted at the next tick and the ship brought back to the initial heading in
        AUTO, as on any abort.  False (not taken: stop at once, rudder amidships) when there
        is no initial heading yet, or the program is already returning or done."""
        pr = self.program
        if pr.psi0 is None or pr.phase in ("return", "done") or self.interrupted is not None:
            return False
        object.__setattr__(self, "interrupted", why)
        return True

    def __getattr__(self, name: str) -> Any:
        return getattr(self.helm, name)

    def __setattr__(self, name: str, value: Any) -> None:
        if name in self._OWN:
            object.__setattr__(self, name, value)
        else:  # the loop's new_heading, link: the Helm's
            setattr(self.helm, name, value)

    def decide(self, t: float) -> float | None:
        h, pr = self.helm, self.program
        if self.interrupted is not None and pr.phase in ("hold", "zigzag"):
            back = pr.abort(t, f"interrupted by {self.interrupted}")
            if back is not None:
                h.command(t, back)
        inp = h.inputs
        active = [n for n, act, _, _ in h.alarms.am.current() if act]
        cmd = pr.step(t, h.estimator.meas, h.modes.mode, h.modes.psi_set, active,
                      inp.rudder_value(t), inp.rot_value(t), inp.speed_value(t), h.steering.order)
        if cmd is not None:
            h.command(t, cmd)
        order = h.decide(t)
        if pr.phase == "done" and not self._stopped:
            object.__setattr__(self, "_stopped", True)
            if self.stop is not None:
                self.stop()
        return order

    def tick(self, t: float) -> list[bytes]:
        self.estimate(t)
        self.decide(t)
        return self.outputs(t)


# ---- the record as a trial log ------------------------------------------------------------
def trial_log(program: ZigZagProgram, source: str = "commissioning zig-zag") -> Any:
    """The zig-zag's samples as a :class:`~coursekeeper.identification.TrialLog` on a uniform
    grid of the loop's period (linear interpolation of the unwrapped heading, rudder, rate).
    The rudder is RSA where fresh, else the order; the rate ROT where fresh in every sample,
    else none (the fit then differentiates the heading).  Returns ``(log, notes)``."""
    from ..errors import DataError
    from ..identification import TrialLog

    s = program.samples
    if len(s) < 10:
        raise DataError(f"{source}: {len(s)} samples recorded; need at least 10")
    t = np.array([x.t for x in s])
    keep = np.concatenate([[True], np.diff(t) > 1e-9])
    s = [x for x, k in zip(s, keep) if k]
    t = t[keep]
    notes = []
    psi = np.unwrap(np.array([x.psi for x in s]))
    has_rsa = all(x.delta is not None for x in s)
    if not has_rsa:
        notes.append("no rudder angle (RSA) throughout: the fit uses the rudder orders, so the "
                     "steering gear's rate and lag are lumped into the ship's model")
    delta = np.array([x.delta if has_rsa else x.order for x in s])
    has_r = all(x.r is not None for x in s)
    if not has_r:
        notes.append("no rate of turn (ROT) throughout: the heading alone is fitted")
    r = np.array([x.r for x in s]) if has_r else None
    tu = np.array([x.t for x in s if x.u is not None])
    us = np.array([x.u for x in s if x.u is not None])
    dt = program.dt
    n = int(math.floor((t[-1] - t[0]) / dt + 1e-9)) + 1
    tg = t[0] + dt * np.arange(n)
    lerp = lambda y: np.interp(tg, t, y)  # noqa: E731
    u = np.interp(tg, tu, us) if us.size else None
    cols = {"psi": "HDT (heading source)", "delta": "RSA" if has_rsa else "ROR (orders)",
            "r": "ROT" if has_r else None}
    return (TrialLog(tg - tg[0], lerp(psi), lerp(delta), None if r is None else lerp(r), u,
                     source, cols), notes)


#: SOLAS II-1/29 main gear: 35 deg one side to 30 deg the other in 28 s, the least rate a
#: compliant gear has (rad/s); written when the trial could not observe the rate
SOLAS_RATE = 65.0 * DEG / 28.0
#: a swing counts for the gear's rate when its order step is at least this (rad)
SWING_MIN = 2.0 * DEG


@dataclass(frozen=True)
class GearSeen:
    """What the zig-zag showed of the steering gear (SI).

    ``rate``: the value for the ship file (rad/s): the lower end of the 95 % interval of the
    swings' rates (never above what the gear did), or :data:`SOLAS_RATE` when not observed;
    ``mean``, ``ci95``: the swings' mean rate and its interval (None: fewer than 2 swings);
    ``swings``: the rate of each swing (20 % to 80 % of its way, rad/s); ``rudder_max``: the
    largest rudder angle seen (the gear's limit is at least this); ``limited``: every swing
    moved at a constant rate (its first and second half within 15 %: the rate limit, not the
    gear's lag, set the time); ``warnings``."""

    rate: float
    mean: float | None
    ci95: tuple[float, float] | None
    swings: tuple[float, ...]
    rudder_max: float
    limited: bool
    warnings: tuple[str, ...]


def _crossing(t: np.ndarray, d: np.ndarray, level: float, sign: float) -> float | None:
    """First time the rudder ``d`` (moving in direction ``sign``) reaches ``level``, linearly
    interpolated between samples (None: it does not)."""
    x = sign * (d - level)
    k = np.nonzero(x >= 0)[0]
    if k.size == 0 or k[0] == 0:
        return None
    i = int(k[0])
    return float(t[i - 1] + (t[i] - t[i - 1]) * (-x[i - 1]) / (x[i] - x[i - 1]))


def _swing_rates(samples: list) -> tuple[list[float], bool]:
    """Per order step of at least :data:`SWING_MIN`: the rudder's mean rate from 20 % to 80 % of
    the way (fresh RSA only), and whether all swings moved at a constant rate."""
    t = np.array([x.t for x in samples])
    o = np.array([x.order for x in samples])
    d = np.array([np.nan if x.delta is None else x.delta for x in samples])
    steps = [0] + [i for i in range(1, t.size) if abs(o[i] - o[i - 1]) > 1e-9] + [t.size]
    rates, limited = [], True
    for a, b in zip(steps[:-1], steps[1:]):
        seg = slice(max(a - 1, 0), b)
        ts, ds = t[seg], d[seg]
        ok = np.isfinite(ds)
        ts, ds = ts[ok], ds[ok]
        if ts.size < 4 or a == 0:
            continue
        way = o[a] - ds[0]
        if abs(way) < SWING_MIN:
            continue
        sg = 1.0 if way > 0 else -1.0
        c20, c50, c80 = (_crossing(ts, ds, ds[0] + f * way, sg) for f in (0.2, 0.5, 0.8))
        if c20 is None or c50 is None or c80 is None or not c20 < c50 < c80:
            continue
        rates.append(0.6 * abs(way) / (c80 - c20))
        r1, r2 = 0.3 * abs(way) / (c50 - c20), 0.3 * abs(way) / (c80 - c50)
        limited = limited and bool(abs(r1 - r2) <= 0.15 * 0.5 * (r1 + r2))
    return rates, limited


def gear_seen(program: "ZigZagProgram", limit: float) -> GearSeen:
    """The gear's rate and limit as the zig-zag showed them (:class:`GearSeen`); ``limit``
    (rad) is the pilot's rudder limit, written as the gear's limit (a zig-zag of +-a cannot
    show a larger one)."""
    from scipy import stats

    s = [x for x in program.samples]
    seen = [abs(x.delta) for x in s if x.delta is not None]
    rudder_max = max(seen) if seen else 0.0
    warn = []
    if rudder_max < limit - 0.5 * DEG:
        warn.append(f"the gear's limit was not observed (the rudder reached "
                    f"{rudder_max / DEG:.1f} deg): delta_max_deg = {limit / DEG:g} is the "
                    "pilot's rudder limit (--rudder-limit), not a measurement")
    if not seen:
        warn.append(f"no rudder angle (RSA): the gear's rate was not observed; the ship file has "
                    f"the SOLAS minimum {SOLAS_RATE / DEG:.2f} deg/s")
        return GearSeen(SOLAS_RATE, None, None, (), 0.0, False, tuple(warn))
    rates, limited = _swing_rates(s)
    if not rates:
        warn.append(f"no rudder swing of at least {SWING_MIN / DEG:g} deg: the gear's rate was "
                    f"not observed; the ship file has the SOLAS minimum "
                    f"{SOLAS_RATE / DEG:.2f} deg/s")
        return GearSeen(SOLAS_RATE, None, None, (), rudder_max, False, tuple(warn))
    mean = float(np.mean(rates))
    if len(rates) < 2:
        ci, rate = None, min(rates)
        warn.append("one rudder swing only: the gear's rate has no interval")
    else:
        half = float(stats.t.ppf(0.975, len(rates) - 1)) * float(np.std(rates, ddof=1)) \
            / math.sqrt(len(rates))
        ci = (mean - half, mean + half)
        rate = max(ci[0], min(rates))
    if not limited:
        warn.append(f"the rudder did not swing at a constant rate (the gear's lag, not its rate "
                    f"limit, set the time): its rate limit is at least {mean / DEG:.2f} deg/s")
    return GearSeen(rate, mean, ci, tuple(rates), rudder_max, limited, tuple(warn))


@dataclass(frozen=True)
class SpeedLossSeen:
    """Lee's speed loss (eq 7, ``T0 u' + u = u0 (1 - k_sigma delta^2)``) fitted to the
    zig-zag's speed log: ``k_sigma`` (1/rad^2) with its 95 % interval (Student t on the
    residuals, widened for their lag-1 autocorrelation), ``T0`` (s, the best of a grid),
    ``u0`` (m/s, the approach speed), ``rho = 2 k_sigma`` (eq 14), the residual rms (m/s) and
    the speed lost at the end of the record, ``determined`` (the interval excludes 0 and its
    half width is at most half the value)."""

    k_sigma: float
    ci95: tuple[float, float]
    T0: float
    u0: float
    rms: float
    widen: float
    determined: bool

    @property
    def rho(self) -> float:
        return 2.0 * self.k_sigma


#: surge time constants tried by :func:`speed_loss_seen`, s
T0_GRID = tuple(float(x) for x in np.geomspace(10.0, 1000.0, 41))


def _lag(x: np.ndarray, dt: float, T0: float) -> np.ndarray:
    """``T0 y' + y = x``, ``y(0) = 0``, exact for ``x`` held over each step:
    ``y[i] = a y[i-1] + (1 - a) x[i-1]``, ``a = exp(-dt / T0)`` (scipy's ``lfilter``)."""
    from scipy.signal import lfilter

    a = math.exp(-dt / T0)
    return np.asarray(lfilter([0.0, 1.0 - a], [1.0, -a], np.asarray(x, float)))


def speed_loss_seen(log: Any) -> SpeedLossSeen | None:
    """Fit Lee's eq 7 to the trial's speed and rudder (None: no speed log).  For each ``T0`` of
    :data:`T0_GRID` the regressor ``x = lag_T0(delta^2)`` makes ``u = u0 - u0 k_sigma x`` linear
    in the approach speed ``u0`` and ``u0 k_sigma`` (least squares, as eq 10 but with ``u0``
    fitted rather than read from one noisy sample); the ``T0`` with the smallest residual is
    kept.  ``k_sigma``'s interval: Student t on the residuals (``n - 2`` degrees of freedom),
    widened for their lag-1 autocorrelation, divided by ``u0``."""
    from scipy import stats

    if log.u is None or log.t.size < 10:
        return None
    u = np.asarray(log.u, float)
    best = None
    for T0 in T0_GRID:
        A = np.column_stack([np.ones_like(u), _lag(log.delta ** 2, log.dt, T0)])
        if float(A[:, 1] @ A[:, 1]) <= 0:
            continue
        coef, *_ = np.linalg.lstsq(A, u, rcond=None)
        res = u - A @ coef
        sse = float(res @ res)
        if best is None or sse < best[0]:
            best = (sse, T0, coef, A, res)
    if best is None:
        return None
    sse, T0, (u0, c), A, res = best
    u0 = float(u0)
    k = -float(c) / u0
    n = res.size
    r1 = float(np.corrcoef(res[:-1], res[1:])[0, 1]) if np.std(res) > 0 else 0.0
    r1 = min(max(r1, 0.0), 0.99)
    widen = math.sqrt((1.0 + r1) / (1.0 - r1))
    cov = np.linalg.inv(A.T @ A) * (sse / (n - 2))
    half = float(stats.t.ppf(0.975, n - 2)) * math.sqrt(float(cov[1, 1])) * widen / u0
    det = k - half > 0 and half <= 0.5 * k
    return SpeedLossSeen(k, (k - half, k + half), T0, u0, math.sqrt(sse / n), widen, bool(det))


def widening(fit: Any) -> float:
    """Factor on the fit's 95 % half widths for residuals correlated in time: with the largest
    lag-1 autocorrelation ``a`` of its channels (AR(1) residuals), the variance of a mean
    grows by ``(1 + a) / (1 - a)``, so the half widths by its root (1 for white residuals)."""
    a = min(max(max(fit.lag1.values()), 0.0), 0.99)
    return math.sqrt((1.0 + a) / (1.0 - a))


def determined(fit: Any, rel: float = 0.25, widen: float = 1.0) -> dict[str, bool]:
    """Per model parameter: its 95 % interval, its half width times ``widen``, excludes 0 and
    the half width is at most ``rel`` of the value (the fit's own rule for "poorly
    resolved")."""
    out = {}
    for k, v in fit.model_parameters().items():
        lo, hi = fit.ci95[k]
        half = 0.5 * (hi - lo) * widen
        out[k] = bool(math.isfinite(lo) and math.isfinite(hi) and abs(v) > half
                      and half <= rel * abs(v))
    return out


def intervals_valid(fit: Any) -> bool:
    """The 95 % intervals assume white residuals: False when a channel's lag-1
    autocorrelation exceeds 0.5 (the fit's own warning: model error or coloured noise)."""
    return max(abs(v) for v in fit.lag1.values()) <= 0.5


#: ship-file keys of the model parameters (README, "Ship files")
FILE_KEYS = {"K": "K_1_s", "T": "T_s", "T1": "T1_s", "T2": "T2_s", "T3": "T3_s"}


def choose(fit1: Any, fit2: Any | None) -> tuple[Any, str]:
    """The model written to the ship file and why: the second-order fit when each of K, T1, T2,
    T3 is :func:`determined` on intervals widened for correlated residuals (:func:`widening`)
    and the interval of T2 - T3, widened alike, excludes 0; else the first-order one."""
    if fit2 is None:
        return fit1, "order 1: the second-order fit failed"
    if fit2.explains_nothing:
        return fit1, "order 1: the second-order fit explains less than half of the data"
    w = widening(fit2)
    det = determined(fit2, widen=w)
    d23 = fit2["T2"] - fit2["T3"]
    half23 = 0.5 * w * ((fit2.ci95["T2"][1] - fit2.ci95["T2"][0])
                        + (fit2.ci95["T3"][1] - fit2.ci95["T3"][0]))
    how = (f"95 % intervals widened x{w:.2f} for the residuals' lag-1 autocorrelation "
           f"{max(fit2.lag1.values()):.2f}" if w > 1.0 + 1e-9 else "95 % intervals")
    und = [k for k, ok in det.items() if not ok]
    if und:
        return fit1, (f"order 1: the zig-zag does not determine the second-order "
                      f"{', '.join(und)} ({how}: half width over 25 % of the value)")
    if abs(d23) <= half23 or abs(d23) <= 0.01 * abs(fit2["T1"]):
        return fit1, (f"order 1: the second-order T2 and T3 cancel (T2 - T3 = {d23:.3g} s "
                      f"+- {half23:.3g} s, {how})")
    return fit2, (f"order 2: K, T1, T2, T3 each determined ({how}: half widths at most 25 % of "
                  f"the value) and T2 - T3 = {d23:.3g} s +- {half23:.3g} s does not cancel")


def nominal_ship(L_m: float, U: float, delta_max: float = 35 * DEG) -> Any:
    """The design model of the autopilot that holds the heading and brings the ship back, from
    the length and speed alone: ``K' = 3``, ``T' = 2`` (merchant ships lie around K' 1.5-4,
    T' 0.5-6 - FUJI 2.6 / 0.5, the Mariner 3.9 / 5.1 - and a high K' gives low gains)."""
    from ..autopilots.adaptive import prior_ship

    return prior_ship(L_m, U, delta_max=delta_max, name="nominal", K_prime=3.0, T_prime=2.0)


# ---- identification and design ------------------------------------------------------------
@dataclass
class Commissioned:
    """What the trial gave: both fits, the one chosen, the ship, the designs (SI)."""

    fit1: Any
    fit2: Any | None
    fit: Any
    ship: Any
    U: float
    gear: GearSeen
    warnings: list[str]
    pid: Any
    lqr: Any
    rho: float
    why: str = ""
    speed_loss: SpeedLossSeen | None = None
    speed_loss_written: bool = False
    #: ``(Kp, Kd, Ki)`` of the PID with Lee's LQR gains on the Nomoto-1 model at ``rho``
    #: (:func:`~coursekeeper.autopilots.pid.lqr_gains`; ``pid --option gains=lqr``)
    pid_lqr: tuple[float, float, float] | None = None


def identify(program: ZigZagProgram, L_m: float, U: float | None = None,
             name: str = "commissioned", delta_max: float = 35 * DEG) -> Commissioned:
    """Nomoto 1 and 2 (:func:`~coursekeeper.identification.fit_nomoto`) on the zig-zag, the
    model chosen by :func:`choose`, the gear as seen (:func:`gear_seen`), the speed loss from
    the zig-zag's speed log (:func:`speed_loss_seen`, Lee eqs 7-10), the ship, and the PID
    (Fossen's rule; and Lee's LQR gains on the Nomoto-1 model at the same ``rho``) and
    travel-time LQR (Lee eqs 14-19, ``rho = 2 k_sigma``, or
    :data:`~coursekeeper.metrics.RHO_NO_SPEED_LOSS` when the log does not determine it)
    designed on it.  ``U`` (m/s): the speed; default the mean of
    the speed heard at the start of the zig-zag (the approach speed, as a trial reports it).
    Raises DataError when no model explains the data."""
    from ..autopilots.pid import PID, lqr_gains
    from ..design.lqr import lqr_for_ship
    from ..errors import DataError, DesignError
    from ..identification import fit_nomoto
    from ..metrics import RHO_NO_SPEED_LOSS
    from ..models import SpeedLoss, SteeringLimits

    log, notes = trial_log(program)
    if U is None:
        if log.u is None:
            raise ConfigError("no speed heard during the trial (VHW or RMC): give --speed-kn")
        U = float(log.u[0])  # the approach speed (the speed drops in the zig-zag)
    if not U > 0:
        raise ConfigError(f"speed {U:g} m/s: the ship must make way for a zig-zag")
    fit1 = fit_nomoto(log, 1)
    if fit1.explains_nothing:
        why = next(w for w in fit1.warnings if w.startswith("the model explains only"))
        raise DataError(f"{log.source}: {why}; nothing written")
    try:
        fit2 = fit_nomoto(log, 2)
    except DataError as e:
        fit2 = None
        notes.append(f"second-order fit failed: {e}")
    fit, why = choose(fit1, fit2)
    warnings = list(notes)
    if fit2 is not None:
        warnings += [f"order 2: {w}" for w in fit2.warnings]
        if fit is fit1:
            warnings.append(f"the ship file has the first-order model - {why}")
    warnings += [f"order 1: {w}" for w in fit1.warnings]
    gear = gear_seen(program, delta_max) if log.columns.get("delta") == "RSA" else \
        GearSeen(SOLAS_RATE, None, None, (), 0.0, False,
                 ("no rudder angle (RSA): the gear's rate was not observed; the ship file has "
                  f"the SOLAS minimum {SOLAS_RATE / DEG:.2f} deg/s",))
    warnings += list(gear.warnings)
    loss = speed_loss_seen(log)
    if loss is None:
        warnings.append("no speed log in the trial: no speed loss, the LQR family needs rho")
    elif not loss.determined:
        warnings.append(f"the zig-zag's speed log does not determine the speed loss (k_sigma "
                        f"{loss.k_sigma:.3g} [{loss.ci95[0]:.3g}, {loss.ci95[1]:.3g}] 1/rad^2): "
                        "no [speed_loss] written, the LQR family needs rho")
    elif loss.widen > 3.0:
        warnings.append(f"the speed log follows Lee's eq 7 only roughly (residuals' lag-1 "
                        f"autocorrelation widens the interval x{loss.widen:.1f}): k_sigma "
                        f"{loss.k_sigma:.3g} 1/rad^2 is this zig-zag's; another zig-zag may "
                        "give a value outside its interval")
    sl = SpeedLoss(loss.T0, 0.0, loss.k_sigma) if loss is not None and loss.determined else None
    steering = SteeringLimits(delta_max, gear.rate, 1.0)
    ship = fit.ship(name, L_m, U, steering=steering, speed_loss=sl)
    pid = PID.for_ship(ship, dt=program.dt)
    rho = loss.rho if loss is not None and sl is not None else RHO_NO_SPEED_LOSS
    lqr = lqr_for_ship(ship, rho=rho)
    K1, T1 = ship.nomoto1()
    try:
        gains: tuple[float, float, float] | None = lqr_gains(float(K1), float(T1), rho)
    except DesignError:   # no stabilising LQR on this first-order model: none listed
        gains = None
    return Commissioned(fit1, fit2, fit, ship, U, gear, warnings, pid, lqr, rho, why, loss,
                        sl is not None, gains)
