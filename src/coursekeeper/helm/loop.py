"""The pilot: an :class:`~coursekeeper.autopilots.base.Autopilot` steering over NMEA 0183.

Two layers, as style.md §12 asks:

* :class:`Helm` - everything that decides, as pure logic on ``(time, sentence)`` events: it
  never reads a clock and never touches a socket.  ``feed(line, t)`` takes a received line,
  ``tick(t)`` runs the stages *estimate* (measurement from the latest good sensor values),
  *decide* (autopilot, safe action, bumpless transfer, limits, alarms) and *command* (the
  sentences to send).  The same events give the same rudder orders, which is what makes
  :mod:`coursekeeper.helm.record` replays exact.
* :class:`~coursekeeper.helm.realtime.RealTimeLoop` - the thin instrumented edge: waits on the transport with ``select``
  against a :func:`time.monotonic` schedule of 10-20 Hz, timestamps what it reads, times
  every stage (read, estimate, decide, command), warns on overruns, prints a status line.

Modes: ``STANDBY`` (no rudder orders: the helmsman steers), ``AUTO`` (heading control),
``RUDDER`` (the rudder follows an ordered angle, e.g. from HTC mode R).  Every change into a
steering mode is bumpless: the order starts at the present rudder angle and the difference to
the autopilot's order decays with ``bump_time``.

Safe action on heading-sensor failure (in AUTO): the autopilot is no longer stepped, the
rudder is ordered amidships (the steering gear moves it there at its own rate), the alarm
"HEADING SENSOR FAIL" is raised and the mode shows ``AUTO-FAIL``; the set course is kept.  When
good heading data returns (three consecutive plausible samples; after a *jump* the operator's
acknowledgement), the autopilot is re-initialised at the present heading and steering resumes
bumplessly towards the unchanged set course.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from ..autopilots.base import Measurement
from ..errors import ConfigError
from ..units import DEG, wrap_2pi, wrap_pi
from . import alarms as al
from . import nmea

MODES = ("STANDBY", "AUTO", "RUDDER")


def _source(spec: str | None):
    """``'HDT'`` (any talker) or ``'HEHDT'`` -> (talker or None, msg_id); None -> None."""
    if not spec:
        return None
    spec = spec.upper()
    if len(spec) == 3:
        ok = spec in ("HDT", "HDG", "HDM", "THS")
        tk, mid = None, spec
    elif len(spec) == 5:
        ok = spec[2:] in ("HDT", "HDG", "HDM", "THS")
        tk, mid = spec[:2], spec[2:]
    else:
        ok = False
    if not ok:
        raise ConfigError(f"heading source {spec!r}: accepted HDT, HDG, HDM, THS, optionally "
                          "with a talker (e.g. HEHDT)")
    return tk, mid


@dataclass(frozen=True)
class HelmConfig:
    """Settings of the pilot (SI inside).

    Parameters
    ----------
    rate_hz : Hz
        Loop rate in ship time (10-20 Hz is the design range; 1..50 accepted).
    heading_source, monitor_source : str or None
        Primary heading (``HDT``, ``HDG``, ``HDM``, ``THS``, optionally with a talker, e.g.
        ``HEHDT``) and the second source of the heading monitor (None: no monitor).
    variation : rad
        Magnetic variation (east positive) added to magnetic headings without one.
    talkers_in : frozenset or None
        Talker IDs accepted on input (None: any).
    talker_out : str
        Talker ID of our sentences (``AG``: autopilot, general).
    rudder_limit : rad or None
        Rudder-order limit in automatic mode (None: the ship model's limit).
    bump_time : s
        Time constant of the bumpless transfer.
    sensor_timeout : s
        Age after which rate-of-turn, rudder-angle and speed data are stale.
    alr_repeat : s
        Alarms are re-sent this often while present (and on every change).
    htd_period : s
        HTD status period.
    alerts : str
        Alarm sentences sent: ``ALR`` (0183 v3), ``ALF`` (IEC 61162-1 ed. 5) or ``both``.
    alarm : AlarmSettings
    """

    rate_hz: float = 10.0
    heading_source: str = "HDT"
    monitor_source: str | None = "HDG"
    variation: float = 0.0
    talkers_in: frozenset | None = None
    talker_out: str = "AG"
    rudder_limit: float | None = None
    bump_time: float = 5.0
    sensor_timeout: float = 2.0
    alr_repeat: float = 10.0
    htd_period: float = 1.0
    alerts: str = "ALR"
    alarm: al.AlarmSettings = field(default_factory=al.AlarmSettings)

    def __post_init__(self):
        if not (1.0 <= self.rate_hz <= 50.0):
            raise ConfigError(f"pilot rate {self.rate_hz:g} Hz: accepted 1..50 (10-20 designed)")
        _source(self.heading_source)
        _source(self.monitor_source)
        if self.rudder_limit is not None and not (0 < self.rudder_limit <= math.pi / 2):
            raise ConfigError(f"rudder limit {self.rudder_limit / DEG:g} deg: accepted 0 < x <= 90")
        if not (self.bump_time > 0 and self.sensor_timeout > 0 and self.alr_repeat > 0
                and self.htd_period > 0):
            raise ConfigError("bump_time, sensor_timeout, alr_repeat, htd_period must be > 0 s")
        if self.alerts not in ("ALR", "ALF", "both"):
            raise ConfigError(f"alerts {self.alerts!r}: accepted ALR, ALF, both")
        if len(self.talker_out) != 2 or not self.talker_out.isalnum():
            raise ConfigError(f"talker {self.talker_out!r}: two letters or digits")

    @property
    def dt(self) -> float:
        return 1.0 / self.rate_hz


class Helm:
    """The deciding part of the pilot (no clock, no I/O).

    Parameters
    ----------
    autopilot : Autopilot
        Built with ``dt = config.dt``; must work from heading, rate, rudder and speed alone
        (``Measurement.state`` is None on a real ship).
    config : HelmConfig
    ship : ShipModel or None
        The design model: its speed and rudder limit are the defaults.
    """

    def __init__(self, autopilot, config: HelmConfig = HelmConfig(), ship=None):
        if abs(autopilot.dt - config.dt) > 1e-9:
            raise ConfigError(f"autopilot dt = {autopilot.dt:g} s but the loop runs at "
                              f"{config.rate_hz:g} Hz (dt = {config.dt:g} s)")
        self.ap, self.cfg = autopilot, config
        self.u_default = ship.U0 if ship is not None else 5.0
        lim = config.rudder_limit
        if lim is None:
            lim = ship.steering.delta_max if ship is not None else 35 * DEG
        self.rudder_limit = lim
        self.settings = config.alarm
        self.src1, self.src2 = _source(config.heading_source), _source(config.monitor_source)
        self.hs = al.HeadingSensor(self.settings)
        self.off = al.OffHeading(self.settings)
        self.mon = al.HeadingMonitor(self.settings)
        self.am = al.AlertManager(self.settings)
        self.follow = al.RudderFollow()
        self.mode = "STANDBY"
        self.psi_set = None  # preset heading (rad): changed only by operator commands
        self.psi_ref = None  # set point fed to the autopilot (moves at turn_rate if given)
        self.turn_rate = None
        self.rudder_cmd = 0.0  # RUDDER mode order
        self.delta_c = None  # last order sent (None: none yet / standby)
        self.bump = 0.0
        self._bump_from = None
        self._pending_engage = None
        self._need_reset = True
        self._was_failed = False
        self.at_limit = False
        self._delta_now = 0.0
        # latest sensor values: (value, t)
        self.rot = self.rudder = self.speed = (None, None)
        self.psi2 = (None, None)
        self._seen = {"rot": False, "rudder": False}
        self._r_derived = 0.0
        self._last_h = None
        self.new_heading = False
        self.meas = None
        self.e = None
        self.t_last = None
        self._next_htd = 0.0
        self._next_alr = 0.0
        self.counts = {"rx": 0, "accepted": 0, "ignored": 0, "ticks": 0, "orders": 0,
                       "autopilot_errors": 0, "commands": 0, "commands_rejected": 0}
        self.rejected = {r: 0 for r in nmea.REASONS if r != "unsupported"}
        self.rejected["implausible"] = 0  # well-formed, but a value no ship can have
        self.rejected["internal"] = 0
        self.log: list[tuple] = []  # (t, event text) of operator-visible events

    # ------------------------------------------------------------------ input
    def feed(self, line: bytes, t: float) -> str:
        """One received line at ship time ``t``.  Returns ``'ok'``, ``'ignored'`` or the
        rejection reason; never raises."""
        self.counts["rx"] += 1
        try:
            s = nmea.parse(line, self.cfg.talkers_in)
        except nmea.NMEAError as e:
            if e.reason == "unsupported":
                self.counts["ignored"] += 1
                return "ignored"
            self.rejected[e.reason] += 1
            return e.reason
        except Exception:  # never stop steering because of one line
            self.rejected["internal"] += 1
            return "internal"
        try:
            used = self._use(s, t)
        except Exception:
            self.rejected["internal"] += 1
            return "internal"
        if used is None:
            return "implausible"
        self.counts["accepted" if used else "ignored"] += 1
        return "ok" if used else "ignored"

    def _match(self, src, s):
        return src is not None and s.msg_id == src[1] and (src[0] is None or s.talker == src[0])

    def _true(self, s):
        if s.psi is None or s.reference == "T":
            return s.psi
        return wrap_2pi(s.psi + self.cfg.variation)

    def _use(self, s, t) -> bool:
        if isinstance(s, nmea.Heading):
            if self._match(self.src1, s):
                r = self.rot[0] if self._fresh(self.rot, t) else None
                psi = self._true(s)
                kind = self.hs.sample(t, psi, r)
                if kind == "ok" and not self.hs.failed:
                    if self._last_h is not None and t > self._last_h[1]:
                        rd = wrap_pi(psi - self._last_h[0]) / (t - self._last_h[1])
                        self._r_derived += 0.3 * (rd - self._r_derived)
                    self._last_h = (psi, t)
                self.new_heading = True
                return True
            if self._match(self.src2, s):
                self.psi2 = (self._true(s), t)
                return True
            return False
        if isinstance(s, nmea.RateOfTurn):
            if s.valid and abs(s.r) > self.settings.max_yaw_rate:
                self.rejected["implausible"] += 1
                return None
            if s.valid:
                self.rot = (s.r, t)
                self._seen["rot"] = True
            return True
        if isinstance(s, nmea.RudderAngle):
            if s.valid and abs(s.delta) > self.rudder_limit + 10 * DEG:
                self.rejected["implausible"] += 1
                return None
            if s.valid:
                self.rudder = (s.delta, t)
                self._seen["rudder"] = True
            return True
        if isinstance(s, nmea.Speed):
            if s.u is not None and (s.through_water or not self._fresh_water(t)):
                self.speed = (s.u, t, s.through_water)
            return True
        if isinstance(s, nmea.HeadingControl):
            return self._htc(s, t)
        if isinstance(s, nmea.AlarmAck):
            self.ack(t, s.number)
            return True
        return False

    def _fresh(self, v, t, age=None):
        return v[1] is not None and t - v[1] <= (age or self.cfg.sensor_timeout)

    def _fresh_water(self, t):
        return len(self.speed) == 3 and self.speed[2] and self._fresh(self.speed, t, 10.0)

    def _htc(self, c, t) -> bool:
        if c.msg_id != "HTC" or c.status != "C":
            return False  # HTD and status reflections change nothing
        self.counts["commands"] += 1
        if c.off_heading_limit is not None:
            try:
                self.settings = replace(self.settings, off_heading_limit=c.off_heading_limit)
                self.off.s = self.mon.s = self.settings
            except ConfigError:
                self.counts["commands_rejected"] += 1
        if c.rudder_limit is not None and 0 < c.rudder_limit <= math.pi / 2:
            self.rudder_limit = c.rudder_limit
        self.turn_rate = c.turn_rate if c.turn_mode == "T" and c.turn_rate else None
        if c.steer_mode == "M":
            self.standby(t, "HTC")
        elif c.steer_mode == "R":
            if c.rudder_angle is None:
                self.counts["commands_rejected"] += 1
            else:
                self.rudder_mode(t, c.rudder_angle, "HTC")
        elif c.steer_mode in ("H", "S"):
            if self.mode != "AUTO":
                self.engage(t, c.heading, "HTC")
            elif c.heading is not None:
                self.set_course(t, c.heading, "HTC")
        else:
            self.counts["commands_rejected"] += 1
        return True

    # ------------------------------------------------------------------ operator commands
    def set_course(self, t: float, psi: float, source: str = "local") -> None:
        """Change the preset heading (an operator command)."""
        psi = wrap_2pi(float(psi))
        if self.psi_set is not None:
            change = wrap_pi(psi - self.psi_set)
            if abs(change) < 0.005 * DEG:
                return  # a repeated command changes nothing (and re-arms nothing)
            if self.mode == "AUTO":
                self.off.commanded_turn(t, change)
        self.psi_set = psi
        if self.psi_ref is None or self.turn_rate is None:
            self.psi_ref = psi
        self.log.append((t, f"set course {psi / DEG:.1f} deg ({source})"))

    def engage(self, t: float, psi: float | None = None, source: str = "local") -> bool:
        """Into AUTO; ``psi`` the set course (None: keep the present heading).  Waits for a
        valid heading if there is none yet (done at the next tick that has one)."""
        if self.hs.heading() is None or self.hs.failed:
            self._pending_engage = (psi, source)
            self.log.append((t, f"engage pending: no valid heading ({source})"))
            return False
        self._pending_engage = None
        if self.mode == "AUTO":  # already steering: at most a new set course
            if psi is not None:
                self.set_course(t, psi, source)
            return True
        if psi is None:
            psi = self.hs.heading()
        prev = self.mode
        self._start_bump()
        self.mode = "AUTO"
        self._need_reset = True
        self.psi_set = None
        self.set_course(t, psi, source)
        self.psi_ref = self.psi_set
        e = wrap_pi(self.hs.heading() - self.psi_set)
        if abs(e) > self.settings.off_heading_limit:
            self.off.commanded_turn(t, e)  # engaging onto another course is a commanded turn
        self.log.append((t, f"{prev} -> AUTO ({source})"))
        return True

    def standby(self, t: float, source: str = "local") -> None:
        """Out of automatic steering: no more rudder orders."""
        if self.mode != "STANDBY":
            self.log.append((t, f"{self.mode} -> STANDBY ({source})"))
        self.mode = "STANDBY"
        self._pending_engage = None
        self.delta_c = None
        self.am.set(t, al.OFF_HEADING, False)

    def rudder_mode(self, t: float, delta: float, source: str = "local") -> None:
        """RUDDER mode: order ``delta`` (rad), limited."""
        if self.mode != "RUDDER":
            self.log.append((t, f"{self.mode} -> RUDDER ({source})"))
        self.mode = "RUDDER"
        self.rudder_cmd = max(-self.rudder_limit, min(self.rudder_limit, float(delta)))
        self.am.set(t, al.OFF_HEADING, False)

    def ack(self, t: float, number: str | None = None) -> None:
        """Acknowledge an alarm (None: all); acknowledging a heading *jump* failure accepts
        the new heading."""
        done = self.am.ack(t, number)
        if (number in (None, al.HEADING_FAIL)) and self.hs.cause == "jump":
            if self.hs.relock(t):
                self.log.append((t, "heading jump accepted by the operator"))
        if done:
            self.log.append((t, f"acknowledged {','.join(done)}"))

    def command(self, t: float, text: str) -> str:
        """A local control line: ``set DEG``, ``+DEG``/``-DEG``, ``auto [DEG]``, ``standby``,
        ``rudder DEG``, ``ack [NNN]``.  Returns a reply; never raises."""
        w = text.strip().lower().split()

        def num(x):
            v = float(x)
            if not math.isfinite(v) or abs(v) > 720:
                raise ValueError(x)
            return v * DEG

        try:
            if not w:
                return ""
            c = w[0]
            if c in ("set", "s") and len(w) == 2:
                psi = num(w[1])
                if self.mode == "AUTO":
                    self.set_course(t, psi)
                else:
                    self.engage(t, psi)
            elif c[0] in "+-" and len(w) == 1:
                d = num(c)
                base = self.psi_set if self.mode == "AUTO" else self.hs.heading()
                if base is None:
                    raise ValueError("no heading")
                if self.mode == "AUTO":
                    self.set_course(t, base + d)
                else:
                    self.engage(t, base + d)
            elif c in ("auto", "engage") and len(w) <= 2:
                self.engage(t, num(w[1]) if len(w) == 2 else None)
            elif c == "standby" and len(w) == 1:
                self.standby(t)
            elif c == "rudder" and len(w) == 2:
                self.rudder_mode(t, num(w[1]))
            elif c == "ack" and len(w) <= 2:
                self.ack(t, w[1] if len(w) == 2 else None)
            else:
                raise ValueError(text)
        except (ValueError, IndexError):
            self.counts["commands_rejected"] += 1
            return f"? {text.strip()} (set DEG | +DEG | -DEG | auto [DEG] | standby | rudder DEG | ack)"
        self.counts["commands"] += 1
        return "ok"

    # ------------------------------------------------------------------ the tick
    def tick(self, t: float) -> list[bytes]:
        """Estimate, decide, command at ship time ``t``; returns the sentences to send."""
        self.estimate(t)
        self.decide(t)
        return self.outputs(t)

    def estimate(self, t: float) -> Measurement | None:
        """The measurement from the latest good sensor values (None: no valid heading)."""
        failed = self.hs.update(t)
        psi = None if failed else self.hs.heading()
        r = self.rot[0] if self._fresh(self.rot, t) else self._r_derived
        if self._fresh(self.rudder, t):
            d = self.rudder[0]
        else:
            d = self.delta_c if self.delta_c is not None else 0.0
        u = self.speed[0] if (self.speed[1] is not None and t - self.speed[1] <= 10.0) \
            else self.u_default
        self.meas = None if psi is None else Measurement(psi, r, d, u, None)
        self._delta_now = d
        self.new_heading = False
        return self.meas

    def _start_bump(self):
        """The next automatic order starts from the last order, or in standby from the
        rudder angle the helmsman left."""
        self._bump_from = self.delta_c if self.delta_c is not None else self._delta_now

    def decide(self, t: float) -> float | None:
        """The rudder order (rad) for this tick, or None in standby; updates the alarms."""
        self.counts["ticks"] += 1
        failed = self.hs.failed
        m = self.meas
        if self._pending_engage is not None and m is not None:
            self.engage(t, *self._pending_engage)
        dt = self.cfg.dt
        order = None
        self.e = None
        if self.mode == "AUTO":
            if failed or m is None:
                order = 0.0  # safe action: rudder amidships, the gear moves it at its rate
                self._was_failed = True
            else:
                if self._was_failed:
                    self._was_failed = False
                    self._need_reset = True
                    self._bump_from = self.delta_c if self.delta_c is not None else 0.0
                    self.log.append((t, "heading back: steering resumed"))
                self._advance_ref(dt)
                if self._need_reset:
                    self.ap.reset(meas0=m, psi_set0=self.psi_ref)
                    self._need_reset = False
                try:
                    raw = float(self.ap.step(t, m, self.psi_ref))
                    if not math.isfinite(raw):
                        raise ValueError("non-finite order")
                    self.am.set(t, al.AUTOPILOT_FAULT, False)
                except Exception:
                    self.counts["autopilot_errors"] += 1
                    self.am.set(t, al.AUTOPILOT_FAULT, True)
                    raw = self.delta_c if self.delta_c is not None else 0.0
                    self._need_reset = True
                order = self._bumpless(raw, dt)
                self.e = wrap_pi(m.psi - self.psi_set)
        elif self.mode == "RUDDER":
            if self._bump_from is not None:
                self._bump_from = None
            order = self.rudder_cmd
        self.at_limit = False
        if order is not None:
            lim = self.rudder_limit
            if abs(order) >= lim - 1e-9:
                self.at_limit = True
                order = lim if order > 0 else -lim
        self.delta_c = order
        self._alarms(t, m, failed)
        return order

    def _advance_ref(self, dt):
        if self.psi_ref is None:
            self.psi_ref = self.psi_set
        if self.turn_rate is None:
            self.psi_ref = self.psi_set
            return
        d = wrap_pi(self.psi_set - self.psi_ref)
        step = self.turn_rate * dt
        self.psi_ref = self.psi_set if abs(d) <= step else wrap_2pi(
            self.psi_ref + (step if d > 0 else -step))

    def _bumpless(self, raw, dt):
        if self._bump_from is not None:
            self.bump = self._bump_from - raw
            self._bump_from = None
        else:
            self.bump *= math.exp(-dt / self.cfg.bump_time)
        if abs(self.bump) < 1e-6:
            self.bump = 0.0
        return raw + self.bump

    def _alarms(self, t, m, failed):
        am, hs = self.am, self.hs
        txt = al.TEXTS[al.HEADING_FAIL] + (f": {hs.cause.upper()}" if hs.cause else "")
        am.set(t, al.HEADING_FAIL, failed, txt)
        if self.mode == "AUTO":
            self.off.update(t, self.e)
            am.set(t, al.OFF_HEADING, self.off.active)
        if self.src2 is not None:
            psi1 = None if failed else hs.heading()
            am.set(t, al.HEADING_MONITOR, self.mon.update(t, psi1, hs.t_good, *self.psi2),
                   al.TEXTS[al.HEADING_MONITOR] + (": SOURCE LOST" if self.mon.lost else ""))
        am.set(t, al.ROT_FAIL, self._seen["rot"] and not self._fresh(self.rot, t))
        am.set(t, al.RUDDER_FAIL, self._seen["rudder"] and not self._fresh(self.rudder, t))
        fresh = self._fresh(self.rudder, t)
        am.set(t, al.RUDDER_STUCK, self.follow.update(t, self.delta_c,
                                                       self.rudder[0] if fresh else None))
        am.update(t)

    def outputs(self, t: float) -> list[bytes]:
        """Sentences of this tick: ROR (when steering), HTD (every ``htd_period``), ALR (on a
        change and every ``alr_repeat`` while an alarm is present)."""
        tk = self.cfg.talker_out
        out = []
        if self.delta_c is not None:
            out.append(nmea.ror(self.delta_c, tk))
            self.counts["orders"] += 1
        if t >= self._next_htd - 1e-9:
            mode = {"AUTO": "H", "RUDDER": "R", "STANDBY": "M"}[self.mode]
            out.append(nmea.htd(self.psi_set, mode, None if self.meas is None else self.meas.psi,
                                rudder_at_limit=self.at_limit, off_heading=self.off.active,
                                talker=tk, rudder_limit=self.rudder_limit,
                                off_heading_limit=self.settings.off_heading_limit,
                                turn_mode="T" if self.turn_rate else "N",
                                turn_rate=self.turn_rate))
            self._next_htd = t + self.cfg.htd_period
        changed = self.am.changes()
        if t >= self._next_alr - 1e-9:
            seen = {c[0] for c in changed}
            changed += [a for a in self.am.current() if a[0] not in seen]
            self._next_alr = t + self.cfg.alr_repeat
        fmt = self.cfg.alerts
        if fmt != "ALF":
            for n, active, acked, text in changed:
                out.append(nmea.alr(n, active, acked, text, None, tk))
        if fmt != "ALR":
            for n, st, rev, esc, text in self.am.alf_states([c[0] for c in changed]):
                out.append(nmea.alf(n, st, al.PRIORITY.get(n, "W"), text, rev, esc, talker=tk))
        self.t_last = t
        return out

    # ------------------------------------------------------------------ for people
    @property
    def mode_text(self) -> str:
        if self.mode == "AUTO" and (self.hs.failed or self.meas is None):
            return "AUTO-FAIL"
        return self.mode

    def status_line(self, t: float) -> str:
        m = self.meas
        f = lambda x, w=6, p=1: ("-" * 3).rjust(w) if x is None else f"{x / DEG:{w}.{p}f}"
        rej = sum(self.rejected.values())
        return (f"t={t:8.1f}s {self.mode_text:<9} HDG {f(None if m is None else m.psi)} "
                f"SET {f(self.psi_set)} ERR {f(self.e, 5)} ROT "
                f"{f(None if m is None else m.r * 60, 6)}/min RUD {f(None if m is None else m.delta, 5)}"
                f" ORD {f(self.delta_c, 5)}{' LIMIT' if self.at_limit else ''} deg | alarms "
                f"{self.am.summary()} | rx {self.counts['rx']} rej {rej}")

    def summary(self) -> dict:
        return {"mode": self.mode_text, "psi_set_deg": None if self.psi_set is None
                else self.psi_set / DEG,
                "heading_deg": None if self.meas is None else self.meas.psi / DEG,
                "counts": dict(self.counts), "rejected": dict(self.rejected),
                "heading_samples": dict(self.hs.counts),
                "alarm_history": [(t, n, e) for t, n, e in self.am.history],
                "alarms": self.am.current(), "events": list(self.log)}
