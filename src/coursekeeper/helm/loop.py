"""The pilot: an :class:`~coursekeeper.autopilots.base.Autopilot` steering over NMEA 0183.

Two layers:

* :class:`Helm` - everything that decides, as pure logic on ``(time, sentence)`` events: it
  never reads a clock and never touches a socket.  The same events give the same rudder
  orders, which is what makes :mod:`coursekeeper.helm.record` replays exact.
* :class:`~coursekeeper.helm.realtime.RealTimeLoop` - the thin instrumented edge: waits on
  the transport against a monotonic schedule of 10-20 Hz, timestamps what it reads, times
  every stage, prints a status line.

The Helm is the block diagram of a heading control system, one part per block::

    line --> Inputs -----> Estimator --> Steering --> Output --> ROR, HTD, ALR/ALF
    (parse, select,        (measurement) (autopilot,   (sentences)
     age samples)                         bumpless,       ^
         |                                limits)         |
         +--> Operator --> Modes  (STANDBY/AUTO/RUDDER,   HelmAlarms (monitors, alerts)
              (commands)           preset heading)

:mod:`~.inputs`, :mod:`~.estimate`, :mod:`~.decide`, :mod:`~.modes`, :mod:`~.commands`,
:mod:`~.alarms`, :mod:`~.output`; the settings in :mod:`~.settings`.  Track control
(:mod:`~.tracking`, TRACK mode) sits between the inputs and the steering: from the position
fixes (or a chart plotter's APB/XTE/RMB) it gives the set course of each tick.

Safe action on heading-sensor failure (in AUTO): the autopilot is no longer stepped, the
rudder is ordered amidships (the steering gear moves it there at its own rate), the alarm
"HEADING SENSOR FAIL" is raised and the mode shows ``AUTO-FAIL``; the set course is kept.  When
good heading data returns (three consecutive plausible samples; after a *jump* the operator's
acknowledgement), the autopilot is re-initialised at the present heading and steering resumes
bumplessly towards the unchanged set course.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..autopilots.base import Autopilot, Measurement
from ..autopilots.turning import default_a_max
from ..errors import ConfigError
from ..eventlog import EventLog
from ..track.alarms import TrackAlarmSettings
from ..units import DEG, wrap_pi
from . import alarms as al
from . import nmea, signalk
from .commands import Operator
from .decide import RudderLimit, SetPoint, Steering
from .estimate import Estimator
from .inputs import Inputs
from .modes import HTD_MODE, Modes
from .output import Output, Status
from .settings import HelmConfig, parse_source
from .tracking import Tracking

__all__ = ["Helm", "HelmConfig", "TrackControl", "parse_source"]


@dataclass(frozen=True)
class TrackControl:
    """Track control of a :class:`Helm` (:mod:`~.tracking`, TRACK mode).

    Parameters
    ----------
    source : RouteSource or PlotterSource
        The route the pilot steers, or a chart plotter's APB/XTE/RMB.
    settings : TrackAlarmSettings
        The track alarms' limits.
    autopilot : callable (Tracking) -> Autopilot, or None
        Builds TRACK mode's autopilot on the Helm's :class:`~.tracking.Tracking` (as
        ``simulate --route`` builds it); None: AUTO's autopilot steers the track too.
    plan_loader : callable (path) -> RouteSource, or None
        Reads the route of the operator's ``plan FILE`` (None: no new plans).
    """

    source: Any
    settings: TrackAlarmSettings = field(default_factory=TrackAlarmSettings)
    autopilot: Callable[[Tracking], Autopilot] | None = None
    plan_loader: Callable[[str], Any] | None = None


class Helm:
    """The deciding part of the pilot (no clock, no I/O).

    Parameters
    ----------
    autopilot : Autopilot
        Built with ``dt = config.dt``; must work from heading, rate, rudder and speed alone
        (``Measurement.state`` is None on a real ship).
    config : HelmConfig
    ship : ShipModel or None
        The design model: its speed and steering-gear limit are the defaults (and the
        rudder-order limit can never exceed the gear's).
    track : TrackControl or None
        Track control: the route or chart plotter, the track alarms' limits, TRACK mode's
        autopilot and the route reader of ``plan FILE``; None: heading control only.

    Each part is wired here, once, and keeps its own counters (:attr:`counts` gathers
    them): ``inputs`` (:class:`~.inputs.Inputs`), ``estimator``, ``steering``
    (:class:`~.decide.Steering`), ``modes``, ``operator`` (:class:`~.commands.Operator`),
    ``alarms``, ``output`` and ``tracking`` (None without track control).

    Attributes
    ----------
    link : str
        The transport's state as the real-time loop last reported it
        (:meth:`link_changed`: ``connecting``, ``connected``, ``cannot connect: ...``); shown
        in the status line and the summary.
    """

    def __init__(self, autopilot: Autopilot, config: HelmConfig = HelmConfig(),
                 ship: Any = None, track: TrackControl | None = None):
        if abs(autopilot.dt - config.dt) > 1e-9:
            raise ConfigError(f"autopilot dt = {autopilot.dt:g} s but the loop runs at "
                              f"{config.rate_hz:g} Hz (dt = {config.dt:g} s)")
        self.ap, self.cfg = autopilot, config
        self._reports: Any = autopilot  # an adaptive law also reports its adaptation
        gear = ship.steering.delta_max if ship is not None else 35 * DEG
        self.ticks = 0
        self.log: EventLog[tuple[float, str]] = EventLog()  # (t, operator-visible event)
        self.alarms = al.HelmAlarms(config.alarm, config.monitor_source is not None)
        self.inputs = Inputs(config, gear)
        self.rejected = self.inputs.rejected
        self.estimator = Estimator(self.alarms.hs, self.inputs,
                                   ship.U0 if ship is not None else 5.0)
        self.limit = RudderLimit(config.rudder_limit, gear)
        a_max = ((lambda r: default_a_max(ship, r)) if ship is not None
                 else (lambda r: r / 10.0))
        self.tracking: Tracking | None = None
        if track is not None:
            self.tracking = Tracking(track.source, track.settings, self.alarms.am,
                                     self.inputs, self.log)
        trk = self.tracking
        self.steering = Steering(
            autopilot, config, self.limit, SetPoint(a_max), self.log,
            ap_track=None if trk is None or track is None or track.autopilot is None
            else track.autopilot(trk))
        self.modes = Modes(self.alarms, self.steering, self.log,
                           on_leave_track=None if trk is None else trk.stop)
        self.operator = Operator(self.modes, self.limit, config.accept_commands, self.log,
                                 tracking=trk, track_speed=self._speed,
                                 plan_loader=None if track is None else track.plan_loader)
        self.output = Output(config)
        self.e: float | None = None  # heading error of the last tick (rad)
        self.link = ""
        self.t_last: float | None = None

    @property
    def counts(self) -> dict[str, int]:
        """Every part's counters in one dict (a copy): the input's ``rx``, ``accepted``,
        ``ignored``; ``ticks``, ``orders``; the steering's ``autopilot_errors``,
        ``autopilot_steps``, ``autopilot_reinit``; the operator's ``commands``,
        ``commands_rejected``, ``commands_refused``; the input's ``input_dropped``."""
        inp = self.inputs.counts
        return {"rx": inp["rx"], "accepted": inp["accepted"], "ignored": inp["ignored"],
                "ticks": self.ticks, "orders": self.output.orders, **self.steering.counts,
                **self.operator.counts, "input_dropped": inp["input_dropped"]}

    # ------------------------------------------------------------------ input
    def feed(self, line: bytes | str, t: float) -> str:
        """One received line at ship time ``t`` (its arrival: the age of every value taken
        from it counts from ``t``).  Returns ``'ok'``, ``'ignored'``, ``'refused'`` (a
        command from the wire, with commands off) or the rejection reason; never raises."""
        s = self.inputs.parse(line)
        if isinstance(s, str):
            return s
        try:
            outcome = self._route(s, t)
        except Exception:  # never stop steering because of one line
            return self.inputs.reject("internal")
        return self.inputs.outcome(outcome)

    def _route(self, s: Any, t: float) -> str:
        if isinstance(s, nmea.Heading):
            kind = self.inputs.heading_kind(s, t)
            if kind == "primary":
                self.estimator.heading(t, self.inputs.true_heading(s))
            return "ignored" if kind == "ignored" else "ok"
        if isinstance(s, (nmea.RateOfTurn, nmea.RudderAngle, nmea.Speed)):
            return self.inputs.sensor(s, t)
        if isinstance(s, signalk.NavValue):
            return self.inputs.nav_reading(s, t)
        if isinstance(s, (nmea.HeadingControl, nmea.AlarmAck)):
            return self.operator.wire(t, s)
        if isinstance(s, nmea.Position):
            return self.inputs.position(s, t)
        if isinstance(s, nmea.GroundTrack):
            return self.inputs.ground_track(s, t)
        if isinstance(s, nmea.CrossTrack):
            return self.inputs.cross_track(s, t) if self.tracking is not None else "ignored"
        if isinstance(s, (nmea.RouteList, nmea.WaypointLocation)):  # a plotter's route
            return self.tracking.route_data(s, t) if self.tracking is not None else "ignored"
        return "ignored"

    def _speed(self) -> float:
        """The speed of the last measurement (m/s; the design speed before one)."""
        m = self.estimator.meas
        return self.estimator.u_default if m is None else m.u

    def input_dropped(self, t: float, n: int) -> None:
        """The real-time loop dropped ``n`` input lines at ship time ``t`` (more input than
        a tick can take): counted, and the alarm NMEA INPUT OVERLOAD is active until no line
        was dropped for ``overload_hold`` seconds."""
        self.inputs.dropped(t, n)

    def link_changed(self, link: str) -> None:
        """The transport's state changed (the real-time loop says it): shown in the status
        line and the summary; it changes nothing in the steering."""
        self.link = link

    # ------------------------------------------------------------------ operator commands
    def command(self, t: float, text: str, source: str = "local") -> str:
        """An operator's control line: ``set DEG``, ``+DEG``/``-DEG``, ``auto [DEG]``,
        ``standby``, ``rudder DEG``, ``ack [NNN]``, ``dodge DEG``, ``dodge off``; ``source``
        ``local`` (at the pilot) or a remote operator's channel (``signalk``: stricter rules,
        :class:`~coursekeeper.helm.commands.Operator`).  Returns a reply; never raises.  (The
        mode machine itself: :attr:`modes`.)"""
        return self.operator.local(t, text, source)

    # ------------------------------------------------------------------ the tick
    def tick(self, t: float) -> list[bytes]:
        """Estimate, decide, command at ship time ``t``; returns the sentences to send."""
        self.estimate(t)
        self.decide(t)
        return self.outputs(t)

    def estimate(self, t: float) -> Measurement | None:
        """The measurement from the latest good sensor values (None: no valid heading)."""
        return self.estimator.estimate(t, self.steering.order)

    def decide(self, t: float) -> float | None:
        """The rudder order (rad) for this tick, or None in standby; updates the alarms."""
        self.ticks += 1
        m = self.estimator.meas
        self.modes.tick(t)
        md = self.modes
        if self.tracking is not None:
            self._track(t, m)
        psi_set = md.track_course if md.mode == "TRACK" else md.psi_set
        order = self.steering.decide(t, md.mode, m, self.alarms.hs.failed, psi_set,
                                     md.rudder_cmd)
        self.e = None
        if md.mode in ("AUTO", "TRACK") and m is not None and psi_set is not None \
                and not self.alarms.hs.failed:
            self.e = wrap_pi(m.psi - psi_set)
        if self.steering.stepped:
            self.alarms.am.set(t, al.AUTOPILOT_FAULT, self.steering.fault)
        inp = self.inputs
        self.alarms.update(t, md.mode == "AUTO", self.e if md.mode == "AUTO" else None,
                           inp.pair(inp.monitor),
                           inp.pair(inp.other), inp.rot_lost(t), inp.rudder_lost(t), order,
                           inp.rudder_value(t),
                           inp.overloaded(t, self.cfg.overload_hold))
        return order

    def _track(self, t: float, m: Measurement | None) -> None:
        """Track control's part of the tick: the fixes into the position alarms, a pending
        ``track`` retried, and in TRACK this tick's course - or the safe heading mode (AUTO
        on the last commanded course) when the position or the plotter's data are lost."""
        trk, md = self.tracking, self.modes
        assert trk is not None
        trk.positions(t)
        self.operator.tick(t)
        if md.mode != "TRACK":
            return
        heading = None if self.alarms.hs.failed or m is None else m.psi
        course, lost = trk.tick(t, heading, self._speed())
        if not lost:
            md.track_course = course
            return
        hold = course if course is not None else (md.track_course or heading)
        if hold is not None:
            md.safe_heading(t, hold, lost)
        else:  # nothing to hold yet: the steering's safe action (rudder amidships)
            md.track_course = None

    def outputs(self, t: float) -> list[bytes]:
        """Sentences of this tick: ROR (when steering), HTD (every ``htd_period``), ALR/ALF
        (on a change and every ``alr_repeat`` while an alarm is present)."""
        m, md = self.estimator.meas, self.modes
        trk, tracking = self.tracking, md.mode == "TRACK"
        cmd = trk.cmd if trk is not None and tracking else None
        st = Status(HTD_MODE[md.mode], md.track_course if tracking else md.psi_set,
                    None if m is None else m.psi,
                    self.steering.at_limit, self.alarms.off.active, self.limit.value,
                    self.alarms.off.s.off_heading_limit, self.steering.setpoint.turn_rate,
                    off_track_limit_m=None if trk is None or not tracking else trk.limit(),
                    track=None if cmd is None else cmd.track_course,
                    off_track=None if trk is None or not tracking else trk.alarms.xte_active,
                    xte_m=None if cmd is None else cmd.xte_m)
        out = self.output.sentences(t, self.steering.order, st, self.alarms.am)
        self.t_last = t
        return out

    def shutdown(self, t: float, why: str) -> list[bytes]:
        """The last sentences of a pilot stopped while it steers (a signal, Ctrl-C, ``quit``):
        the rudder ordered amidships (ROR 0, the safe order whatever the mode was) and HTD in
        standby, after which nothing more is sent; the Helm is left in STANDBY, the event
        logged.  Nothing (``[]``) when it was not steering."""
        if self.modes.mode == "STANDBY":
            return []
        self.log.append((t, f"{self.modes.mode} -> STANDBY: the pilot stopped ({why}); "
                                  "rudder ordered amidships"))
        self.command(t, "standby")
        m = self.estimator.meas
        tk = self.cfg.talker_out
        return [nmea.ror(0.0, tk),
                nmea.htd(None, "M", None if m is None else m.psi, talker=tk,
                         rudder_limit=self.limit.value,
                         off_heading_limit=self.alarms.off.s.off_heading_limit)]

    # ------------------------------------------------------------------ state, for people
    # the parts own their state and are read directly: ``helm.modes.mode``, ``.psi_set``;
    # ``helm.steering.order``, ``.at_limit``, ``.setpoint.psi_ref``; ``helm.limit.value``;
    # ``helm.estimator.meas``; ``helm.alarms.hs``, ``.am``, ``.mon``, ``.off.s`` (the alarm
    # settings); ``helm.inputs.primary.name`` (the selected heading source)
    @property
    def mode_text(self) -> str:
        """The mode as the operator sees it, ``AUTO-FAIL`` / ``TRACK-FAIL`` without a valid
        heading (kept on the Helm: no part knows it, it joins the modes, the heading sensor's
        failure and the estimate)."""
        mode = self.modes.mode
        if mode in ("AUTO", "TRACK") and (self.alarms.hs.failed or self.estimator.meas is None):
            return mode + "-FAIL"
        return mode

    def status_line(self, t: float) -> str:
        m = self.estimator.meas

        def f(x: float | None, w: int = 6, p: int = 1) -> str:
            return "---".rjust(w) if x is None else f"{x / DEG:{w}.{p}f}"

        rej = sum(self.rejected.values())
        counts, ap, md, st = self.inputs.counts, self._reports, self.modes, self.steering
        return (f"t={t:8.1f}s {self.mode_text:<9} HDG {f(None if m is None else m.psi)} "
                f"{self.inputs.primary.name} SET "
                f"{f(md.track_course if md.mode == 'TRACK' else md.psi_set)} "
                f"ERR {f(self.e, 5)} ROT "
                f"{f(None if m is None else m.r * 60, 6)}/min RUD "
                f"{f(None if m is None else m.delta, 5)} ORD {f(st.order, 5)}"
                f"{' LIMIT' if st.at_limit else ''} deg | alarms {self.alarms.am.summary()} | "
                f"rx {counts['rx']} rej {rej}"
                + (f" drop {counts['input_dropped']}" if counts["input_dropped"] else "")
                + (f" | {ap.adaptation_text()}" if _adapts(ap) else "")
                + (f" | {self.track_text()}" if self.tracking is not None else "")
                + (f" | {self.link}" if self.link else ""))

    def track_text(self) -> str:
        """The track state for the status line, e.g. ``TRK leg 1 XTE +12.3 m WOP 45 s``."""
        trk = self.tracking
        assert trk is not None
        pos = "POS FAIL" if trk.failed else ("POS ok" if trk.alarms.pos.ne is not None
                                            else "POS -")
        if self.modes.mode != "TRACK" or trk.cmd is None:
            return f"TRK off {pos}"
        c = trk.cmd
        wop = f" WOP {c.time_to_wop_s:.0f} s" if math.isfinite(c.time_to_wop_s) else ""
        return (f"TRK leg {c.leg} XTE {c.xte_m:+.1f} m TRACK {c.track_course / DEG:5.1f}{wop}"
                + (" CONFIRM?" if trk.alarms.wheel_over_pending else "")
                + (" END" if c.finished else "") + f" {pos}")

    def summary(self) -> dict[str, Any]:
        """Counts, state and the kept events and alarm history (with their totals)."""
        inp, ap, psi_set, m = self.inputs, self._reports, self.modes.psi_set, self.estimator.meas
        return {"mode": self.mode_text, "psi_set_deg": None if psi_set is None else psi_set / DEG,
                "heading_deg": None if m is None else m.psi / DEG,
                "heading_source": {"configured": self.cfg.heading_source,
                                   "selected": self.inputs.primary.name,
                                   "monitor": inp.monitor_source.name,
                                   "ignored": dict(inp.ignored_sources)},
                "accept_commands": self.cfg.accept_commands,
                "rudder_limit_deg": self.limit.value / DEG,
                "link": self.link or None,
                "counts": dict(self.counts), "rejected": dict(self.rejected),
                "heading_samples": dict(self.alarms.hs.counts),
                "alarm_history": [(t, n, e) for t, n, e in self.alarms.am.history],
                "alarm_history_total": self.alarms.am.history.total,
                "alarms": self.alarms.am.current(), "events": list(self.log),
                "adaptation": ap.adaptation() if _adapts(ap) else None,
                "track": None if self.tracking is None else {
                    **self.tracking.summary(),
                    "position_source": dict(zip(("selected", "monitor"),
                                                inp.positions.names))},
                "events_total": self.log.total}


def _adapts(ap: Any) -> bool:
    """The autopilot identifies its ship on line (``adaptive``): it reports its adaptation."""
    return callable(getattr(ap, "adaptation", None))
