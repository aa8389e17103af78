"""The commissioning program at the helm: an automatic zig-zag around the present heading, run
through the Helm's RUDDER mode, with its abort rules, and its record as a trial log
(docs/helm.md, "Commissioning"; :mod:`coursekeeper.helm.commission` identifies the ship from
it and re-exports these names).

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
