"""Track control at the helm: the pilot's TRACK mode (IMO MSC.74(69) Annex 2).

In TRACK mode the set course fed to the course-keeping autopilot comes, every tick, from a
track source; everything else - the autopilot in ship time, the rudder limit, the heading
alarms and the safe action on a heading failure - is the heading control's.

* :class:`RouteSource` - the pilot steers a route itself (``pilot --route FILE``): the same
  :class:`~coursekeeper.track.guidance.TrackGuidance` as ``simulate --route``, fed with the
  position fixes of the selected source (dead-reckoned to the tick with the motion over
  ground).
* :class:`PlotterSource` - a chart plotter's APB/XTE/RMB (``pilot --track-source apb``): the
  plotter's leg is the track (course: APB's bearing origin to destination, else RMB's or
  APB's bearing to the destination; cross-track error: APB, else XTE, else RMB) and the
  same guidance law turns it into a course: ``course = track - atan((xte + kappa y_int) /
  Delta)`` for ILOS (docs/track.md).  The plotter switches waypoints; a new destination
  is a wheel-over that needs the operator's confirmation.
* :class:`Tracking` - engages with the approach check, runs the source every tick, raises
  the track alarms (:mod:`coursekeeper.track.alarms`) and goes to **safe heading mode** on a
  position (or plotter) failure: heading control on the last commanded course, which keeps
  the present course over ground while the current stays the same; back to track control
  only by the operator's ``track``.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..alerts import AlertManager
from ..errors import ConfigError, DataError
from ..eventlog import EventLog
from ..track.alarms import TrackAlarms, TrackAlarmSettings, over_ground
from ..track.geo import LocalFrame, dead_reckon
from ..track.guidance import TrackCommand, TrackGuidance, min_radius
from ..track.route import Route
from ..units import DEG, wrap_pi
from .inputs import Inputs

#: a chart plotter's bearing switch beyond this is turned on the ship's own radius
#: (:meth:`PlotterSource._turn_plan`); smaller changes are followed at once
SWITCH_TURN = 10.0 * DEG
#: the turn plan hands back to the plotter's leg within this many ship lengths of it
PLAN_END_L = 0.1


class Refused(ValueError):
    """An operator command that cannot be carried out now; the text says why.  ``waiting``:
    only data are missing (no heading, no fix, no plotter data yet), so the pilot may retry."""

    def __init__(self, text: str, waiting: bool = False):
        super().__init__(text)
        self.waiting = waiting


class RouteSource:
    """Steer a route with :class:`TrackGuidance` (see the module docstring)."""

    needs_position = True
    kind = "route"

    def __init__(self, guidance: TrackGuidance):
        self.g = guidance
        self.route: Route = guidance.route
        self.frame: LocalFrame | None = guidance.route.frame()
        self.points = guidance.route.ne()
        self.leg_limits = [guidance.xtd(i) for i in range(len(self.points) - 1)]
        self.sensor_frame: LocalFrame | None = None  # set when a later plan replaces one

    def start(self, t: float, ne: tuple[float, float] | None, psi: float, u: float,
              inputs: Inputs) -> None:
        assert ne is not None
        self.g.start(*self.here(ne), psi, u)

    def step(self, t: float, ne: tuple[float, float] | None, psi: float, u: float, dt: float,
             inputs: Inputs) -> TrackCommand | None:
        assert ne is not None
        return self.g.step(t, *self.here(ne), psi, u, dt)

    def here(self, ne: tuple[float, float]) -> tuple[float, float]:
        """A position of the pilot's frame (:attr:`sensor_frame`: the first plan's) in this
        route's own frame (the guidance's: origin at its first waypoint)."""
        f = self.sensor_frame
        if f is None or f is self.frame:
            return ne
        assert self.frame is not None
        n, e = self.frame.to_ne(*f.to_geodetic(*ne))
        return float(n), float(e)

    def lost(self, t: float, inputs: Inputs) -> str:
        return ""

    def rate_of_turn(self) -> float:
        return self.g.rate_of_turn()

    @property
    def name(self) -> str:
        return self.route.source or self.route.name


class PlotterSource:
    """Follow a chart plotter's APB/XTE/RMB (see the module docstring).

    Parameters
    ----------
    ship : ShipModel
        The design model (the guidance's look-ahead default is two ship lengths).
    law, lookahead_m, options :
        As :class:`TrackGuidance`.
    timeout : s
        Track data older than this is lost.
    """

    needs_position = False
    kind = "apb"
    #: the synthetic leg on which the plotter's cross-track error is placed (m)
    LEG = 1.0e6
    ALONG = 1000.0

    def __init__(self, ship: Any, law: str = "ilos", lookahead_m: float | None = None,
                 timeout: float = 5.0, **options: Any):
        self.ship, self.law, self.lookahead, self.opts = ship, law, lookahead_m, options
        self.timeout = timeout
        self.frame: LocalFrame | None = None
        self.leg_limits: list[float | None] = []
        self.leg = 0
        self.dest: str | None = None
        self.chi: float | None = None
        self.started = False
        self.g = self._guidance(0.0)  # checks the law and options now
        self.rmb: tuple[float, float, float] | None = None  # (range m, bearing rad, t)
        self.plan: Any = None        # a turn onto the plotter's new leg (_turn_plan)
        self.late = False            # the last switch came too late for a turn
        self._last_where: np.ndarray | None = None
        self._last_t = 0.0
        self._chi_old = 0.0
        self._psi = 0.0

    def _guidance(self, chi: float) -> TrackGuidance:
        """The guidance of a straight leg of course ``chi`` through the local origin."""
        ne = [[0.0, 0.0], [self.LEG * math.cos(chi), self.LEG * math.sin(chi)]]
        route = Route.from_ne("chart plotter leg", ne, 0.0, 0.0)
        # the ship is placed at a fixed distance along the leg: no current along it to see
        return TrackGuidance(route, self.ship, self.law, self.lookahead, along_current=False,
                             **self.opts)

    def data(self, t: float, inputs: Inputs) -> tuple[float, float, str, float | None] | None:
        """``(xte_m, track_course, dest, range_m)`` of the newest valid plotter data, or None
        (the RMB's bearing to the destination and the data's age in :attr:`rmb`)."""
        tr = inputs.track
        fresh = {k: d.s for k, d in tr.items() if t - d.t <= self.timeout}
        xte = next((fresh[k].xte_m for k in ("APB", "XTE", "RMB")
                    if k in fresh and fresh[k].valid and fresh[k].xte_m is not None), None)
        apb, rmb = fresh.get("APB"), fresh.get("RMB")
        course = None
        for v in ((apb and apb.track_course), (rmb and rmb.bearing_to_dest),
                  (apb and apb.bearing_to_dest), (apb and apb.heading_to_steer)):
            if v is not None:
                course = v
                break
        if xte is None or course is None:
            return None
        dest = (apb.dest if apb is not None else "") or (rmb.dest if rmb is not None else "")
        rng = rmb.range_m if rmb is not None and rmb.valid else None
        self.rmb = None
        if rng is not None and rmb is not None and rmb.bearing_to_dest is not None:
            self.rmb = (rng, float(rmb.bearing_to_dest), tr["RMB"].t)
        return xte, course, dest, rng

    def lost(self, t: float, inputs: Inputs) -> str:
        return "" if self.data(t, inputs) is not None else "no valid APB/XTE/RMB"

    def _place(self, xte: float) -> tuple[float, float]:
        """The ship's position on the synthetic leg: ``ALONG`` metres on, ``xte`` across."""
        assert self.chi is not None
        c, s = math.cos(self.chi), math.sin(self.chi)
        return self.ALONG * c - xte * s, self.ALONG * s + xte * c

    def start(self, t: float, ne: tuple[float, float] | None, psi: float, u: float,
              inputs: Inputs) -> None:
        d = self.data(t, inputs)
        if d is None:
            raise DataError("track control refused: no valid APB, XTE or RMB from the chart "
                            f"plotter within {self.timeout:g} s")
        xte, chi, dest, _ = d
        self.chi, self.dest, self.leg = chi, dest, 0
        g = self._guidance(chi)
        g.start(*self._place(xte), psi, u)
        self.g, self.started = g, True

    def _where(self, t: float, xte: float, inputs: Inputs) -> np.ndarray | None:
        """The ship's position in the plane of the plotter's present leg (origin at its
        destination, the leg along ``self.chi``) from RMB's range to the destination and the
        cross-track error, dead-reckoned from the RMB's time with the motion over ground;
        None without a valid RMB (or past the destination)."""
        if self.rmb is None or self.chi is None:
            return None
        rng, _, t_rmb = self.rmb
        if rng < abs(xte):
            return None
        u, n = np.array([math.cos(self.chi), math.sin(self.chi)]), \
            np.array([-math.sin(self.chi), math.cos(self.chi)])
        p = -math.sqrt(rng * rng - xte * xte) * u + xte * n
        g = inputs.ground_value(t)
        if g is not None and t > t_rmb:
            p = p + (t - t_rmb) * g[0] * np.array([math.cos(g[1]), math.sin(g[1])])
        return p

    def _turn_plan(self, t: float, turn: float, xte: float, u_s: float,
                   inputs: Inputs) -> None:
        """A bearing switch beyond :data:`SWITCH_TURN` (the plotter's waypoint, no arc): a
        route of the old leg, the waypoint and the new leg with a turn on the ship's own
        radius (the preset rate of turn's; smaller, down to its steady turn at the rudder
        limit, when the switch came too late for it), followed by the track guidance with its
        wheel-over and rate of turn instead of a step of the track course.  Without RMB (no
        range to the waypoint) the old behaviour: the new leg at once."""
        old_p = self._last_where   # the ship on the old leg, W (the old destination) at 0
        self.plan = None
        if old_p is None or self.rmb is None or self.chi is None:
            return
        rng, brg, _ = self.rmb
        p = old_p + (t - self._last_t) * u_s * np.array([math.cos(self._chi_old),
                                                         math.sin(self._chi_old)])
        d_new = p + rng * np.array([math.cos(brg), math.sin(brg)])   # the new destination
        L_new = float(np.hypot(*d_new))
        if L_new < 1.0:
            return
        chi_new = math.atan2(d_new[1], d_new[0])
        a = float(-(p @ np.array([math.cos(self._chi_old), math.sin(self._chi_old)])))
        g_try = self._guidance(0.0)
        r_own, r_min = g_try.radius_default, min_radius(self.ship, g_try.rudder_limit, g_try.U)
        far = max(5000.0, 10.0 * r_own)
        back = np.array([math.cos(self._chi_old), math.sin(self._chi_old)]) * -far
        ahead = np.array([math.cos(chi_new), math.sin(chi_new)]) * max(L_new, far)
        for R in np.linspace(r_own, r_min * 1.0001, 8):
            try:
                route = Route.from_ne("chart plotter turn", [back, [0.0, 0.0], ahead], 0.0,
                                      0.0, radius_m=[None, float(R), None])
                g = TrackGuidance(route, self.ship, self.law, self.lookahead,
                                  along_current=False, **self.opts)
            except DataError:
                continue
            tb = g.turns[1]
            if tb is not None and tb.before <= a:
                q = p - back
                try:
                    g.start(float(q[0]), float(q[1]), self._psi, u_s)
                except DataError:
                    break
                g.y_int, g.beta_hat = self.g.y_int, self.g.beta_hat   # the same leg's states
                self.plan = (g, back, chi_new, d_new)
                return
        # too late for the turn even at the ship's smallest radius (the plotter switched at
        # or near the waypoint): the turn on the ship's own radius begins now, from a
        # waypoint placed on the ship's line its wheel-over distance ahead, onto a leg that
        # meets the plotter's new leg far on; the operator is told (:attr:`late`)
        self.late = True
        for meet in (4.0 * r_own, far):   # where the plan's leg meets the plotter's
            if self._late_plan(p, u_s, chi_new, d_new, r_own, far, meet):
                return

    def _late_plan(self, p: np.ndarray, u_s: float, chi_new: float, d_new: np.ndarray,
                   r_own: float, far: float, meet: float) -> bool:
        """The turn plan of a late switch (:meth:`_turn_plan`): its leg after the turn meets
        the plotter's new leg ``meet`` metres past the waypoint."""
        u_old = np.array([math.cos(self._chi_old), math.sin(self._chi_old)])
        f = np.array([math.cos(chi_new), math.sin(chi_new)]) * meet
        ahead_m = 2.0
        for _ in range(8):   # the wheel-over distance depends on the change, which on it
            w = p + (ahead_m + 2.0) * u_old
            try:
                route = Route.from_ne("chart plotter turn", [w - far * u_old, w, f], 0.0, 0.0,
                                      radius_m=[None, r_own, None])
                g = TrackGuidance(route, self.ship, self.law, self.lookahead,
                                  along_current=False, **self.opts)
            except DataError:
                return False
            tb = g.turns[1]
            if tb is None:
                return False
            done = abs(tb.before - ahead_m) < 0.5
            ahead_m = tb.before
            if done:
                break
        q = p - (w - far * u_old)
        try:
            g.start(float(q[0]), float(q[1]), self._psi, u_s)
        except DataError:
            return False
        g.y_int, g.beta_hat = self.g.y_int, self.g.beta_hat
        self.plan = (g, w - far * u_old, chi_new, d_new)
        return True

    def step(self, t: float, ne: tuple[float, float] | None, psi: float, u: float, dt: float,
             inputs: Inputs) -> TrackCommand | None:
        d = self.data(t, inputs)
        if d is None or not self.started:
            return None
        xte, chi, dest, rng = d
        self._psi = psi
        events: tuple[str, ...] = ()
        assert self.chi is not None
        if dest != self.dest or abs(wrap_pi(chi - self.chi)) > 1 * DEG:
            switched = dest != self.dest
            if switched:  # the plotter switched to the next waypoint
                self.leg += 1
                events = ("wheel_over", "leg_change")
            old, turn = self.g, float(wrap_pi(chi - self.chi))
            self._chi_old = self.chi
            self.chi, self.dest = chi, dest
            self.late = False
            if switched and abs(turn) > SWITCH_TURN:
                g = inputs.ground_value(t)
                self._turn_plan(t, turn, xte, g[0] if g is not None else u, inputs)
                if self.late:
                    events += ("late_switch",)
            else:
                self.plan = None
            self.g = self._guidance(chi)  # the ship follows the new leg either way: no check
            self.g.leg, self.g.in_turn, self.g.finished = 0, False, False
            # the integral states turned with the track (the across share: no along current)
            self.g.y_int, self.g.beta_hat = old.turned(turn, u)
            self.g.started = True
        here = self._where(t, xte, inputs)
        if here is not None:
            self._last_where, self._last_t = here, t
        if self.plan is not None:
            cmd = self._plan_step(t, xte, here, psi, u, dt)
            if cmd is not None:
                return cmd._replace(leg=self.leg, events=events + cmd.events,
                                    dist_to_end_m=math.inf)
        cmd = self.g.step(t, *self._place(xte), psi, u, dt)
        t_wop = math.inf if rng is None else rng / max(u, 0.1)
        return cmd._replace(leg=self.leg, events=events + cmd.events, time_to_wop_s=t_wop,
                            dist_to_wop_m=math.inf if rng is None else rng,
                            dist_to_end_m=math.inf)  # the plotter knows the end; we do not

    def _plan_step(self, t: float, xte: float, here: np.ndarray | None, psi: float,
                   u: float, dt: float) -> TrackCommand | None:
        """The turn plan's command, the ship placed in the plan's plane from the plotter's
        new leg (destination ``d_new``); the plan ends (back to the plotter's leg) once its
        turn is done, or without a position."""
        g, back, chi_new, d_new = self.plan
        if here is None:
            self.plan = None
            return None
        p = d_new + here            # the new leg's destination plane -> the waypoint's
        q = p - back
        cmd = g.step(t, float(q[0]), float(q[1]), psi, u, dt)
        # back to the plotter's leg once the turn is done and the ship is on that leg (after
        # a late switch the plan's leg meets it further on)
        if cmd.leg >= 1 and not cmd.in_turn and abs(xte) <= PLAN_END_L * self.ship.L_m:
            self.g.y_int, self.g.beta_hat = g.y_int, g.beta_hat   # carried into the leg
            self.plan = None
        return cmd._replace(time_to_wop_s=math.inf, dist_to_wop_m=math.inf)

    def rate_of_turn(self) -> float:
        return self.g.U / self.g.radius_default

    @property
    def name(self) -> str:
        return "chart plotter (APB/XTE/RMB)"


class Tracking:
    """Track control of the pilot: engage, tick, stop (see the module docstring).

    Parameters
    ----------
    source : RouteSource or PlotterSource
    settings : TrackAlarmSettings
    am : AlertManager
        The pilot's alert manager.
    inputs : Inputs
        The pilot's input stage (position fixes, motion over ground, plotter data).
    log : EventLog
        The pilot's operator-visible events.
    """

    def __init__(self, source: Any, settings: TrackAlarmSettings, am: AlertManager,
                 inputs: Inputs, log: EventLog[tuple[float, str]]):
        self.source, self.inputs, self.log = source, inputs, log
        self.alarms = TrackAlarms(settings, am, source.leg_limits)
        self.frame: LocalFrame | None = source.frame
        self.engaged = False
        self.cmd: TrackCommand | None = None
        self.course: float | None = None  # the last commanded course (rad)
        self.failed = False
        self._t_last: float | None = None
        self.xte_max = 0.0  # largest |xte| while engaged (m)
        self.data_lost = False  # the plotter's data lost in track control (until it is back)
        self.staged: Any = None  # a new plan waiting for 'next' (a RouteSource)
        self.engagements = 0

    # ------------------------------------------------------------------ positions
    def _ne(self, lat: float | None, lon: float | None) -> tuple[float, float] | None:
        """North, east (m) of a fix; None for no fix or one the local plane cannot hold (a
        first fix near a pole in APB mode): an invalid fix, never an exception in the loop."""
        if lat is None or lon is None:
            return None
        try:
            if self.frame is None:  # APB mode: a frame about the first fix, for the monitor
                self.frame = LocalFrame(lat, lon)
            n, e = self.frame.to_ne(lat, lon)
        except (ConfigError, ValueError, ArithmeticError):
            return None
        n, e = float(n), float(e)
        return (n, e) if math.isfinite(n) and math.isfinite(e) else None

    def positions(self, t: float) -> bool:
        """New fixes into the position sensor and monitor; returns the failure state."""
        inp = self.inputs
        f = inp.take_fix()
        primary = None if f is None else (self._ne(f.lat_deg, f.lon_deg), f.t)
        f2 = inp.fix2
        monitor = (None, None) if f2 is None else (self._ne(f2.lat_deg, f2.lon_deg), f2.t)
        if not self.source.needs_position and (self.engaged or self.data_lost):
            self.data_lost = bool(self.source.lost(t, inp))
        self.failed = self.alarms.positions(t, primary, monitor, self.data_lost,
                                            inp.ground_value(t))
        return self.failed

    def position(self, t: float) -> tuple[float, float] | None:
        """The ship's position now (m): the last good fix dead-reckoned with the motion over
        ground (while fresh); None without a good fix."""
        p = self.alarms.pos
        if p.ne is None or p.t_good is None or self.failed:
            return None
        g = self.inputs.ground_value(t)
        if g is None:
            return p.ne
        return dead_reckon(p.ne, g[0], g[1], t - p.t_good)

    # ------------------------------------------------------------------ operator
    def engage(self, t: float, psi: float | None, u: float) -> None:
        """Start track control after the approach check; :class:`Refused` says why not."""
        src = self.source
        if psi is None:
            raise Refused("track control refused: no valid heading", waiting=True)
        ne = self.position(t)
        if src.needs_position and ne is None:
            raise Refused("track control refused: no valid position (" + (
                "position sensor failed" if self.failed else "no fix yet") + ")", waiting=True)
        if src.lost(t, self.inputs):
            raise Refused(f"track control refused: {src.lost(t, self.inputs)}", waiting=True)
        try:
            src.start(t, ne, psi, u, self.inputs)
        except DataError as e:
            raise Refused(str(e)) from None
        self.engaged, self.cmd, self.course = True, None, None
        self._t_last = t
        self.engagements += 1
        self.log.append((t, f"track control engaged: {src.name}"))

    def new_plan(self, t: float, source: Any, staged: bool) -> None:
        """A new route (``plan FILE``): staged for ``next`` in track control, else the plan
        at once.  Positions stay in the first plan's frame (the position alarms' history)."""
        source.sensor_frame = self.frame
        if staged:
            self.staged = source
            self.log.append((t, f"new plan staged: {source.name} ('next' follows it)"))
            return
        self._use(source)
        self.log.append((t, f"new plan: {source.name}"))

    def _use(self, source: Any) -> None:
        self.source, self.staged = source, None
        self.alarms.leg_limits = list(source.leg_limits)
        self.cmd = None

    def follow_staged(self, t: float, psi: float | None, u: float) -> None:
        """``next``: the staged plan after its approach check (:class:`Refused` keeps it
        staged and the old plan followed)."""
        new = self.staged
        ne = self.position(t)
        if psi is None or ne is None:
            raise Refused("new plan refused: no valid " + ("heading" if psi is None
                                                           else "position"))
        try:
            new.start(t, ne, psi, u, self.inputs)
        except DataError as e:
            raise Refused(str(e)) from None
        self.alarms.stop(t)  # the old plan's conditions and a waiting wheel-over end here
        self._use(new)
        self._t_last = t
        self.log.append((t, f"following the new plan: {new.name}"))

    def stop(self, t: float, why: str = "") -> None:
        if self.engaged:
            self.log.append((t, "track control ended" + (f": {why}" if why else "")))
        self.engaged = False
        self.alarms.stop(t)

    # ------------------------------------------------------------------ the tick
    def tick(self, t: float, psi: float | None, u: float) -> tuple[float | None, str]:
        """``(course, lost)`` of this tick in track control: the course (rad) for the
        autopilot, or with ``lost`` the reason to go to safe heading mode."""
        src = self.source
        if self.failed and src.needs_position:
            return self.course, "position sensor failure"
        why = src.lost(t, self.inputs)
        if why:
            return self.course, why
        if psi is None:  # heading failure: the steering's safe action; hold the course
            return self.course, ""
        dt = 0.0 if self._t_last is None else max(0.0, t - self._t_last)
        self._t_last = t
        ne = self.position(t)
        g = self.inputs.ground_value(t)
        speed = g[0] if g is not None else u
        cmd = src.step(t, ne, psi, u, dt, self.inputs)
        if cmd is None:
            return self.course, "no track command"
        cmd = over_ground(cmd, speed)  # when the ship gets there (what the alarms use too)
        self.cmd, self.course = cmd, cmd.course
        self.xte_max = max(self.xte_max, abs(cmd.xte_m))
        for ev in cmd.events:
            self.log.append((t, f"track: {ev.replace('_', ' ')} (leg {cmd.leg})"))
        self.alarms.update(t, cmd, psi, speed)  # END OF TRACK from cmd.dist_to_end_m
        return cmd.course, ""

    @property
    def last(self) -> TrackCommand | None:
        """The latest command (what :class:`coursekeeper.track.steer.TrackReference` reads:
        the TRACK autopilot's heading reference is the course and rate of turn of it)."""
        return self.cmd

    def rate_of_turn(self) -> float:
        """The largest rate of turn of the plan (rad/s), for the autopilot's feed-forward."""
        return self.source.rate_of_turn()

    def limit(self) -> float | None:
        """The cross-track limit (m) of the leg followed."""
        return None if self.cmd is None else self.alarms.limit(self.cmd.leg)

    def summary(self) -> dict[str, Any]:
        c = self.cmd
        return {"source": self.source.kind, "plan": self.source.name, "engaged": self.engaged,
                "engagements": self.engagements,
                "leg": None if c is None else c.leg,
                "xte_m": None if c is None else c.xte_m,
                "xte_max_m": self.xte_max,
                "course_deg": None if self.course is None else self.course / DEG,
                "track_course_deg": None if c is None else c.track_course / DEG,
                "time_to_wop_s": None if c is None or not math.isfinite(c.time_to_wop_s)
                else c.time_to_wop_s,
                "finished": None if c is None else c.finished,
                "wheel_over_pending": self.alarms.wheel_over_pending,
                "position_failed": self.failed,
                "position_samples": dict(self.alarms.pos.counts),
                "position_monitor_m": self.alarms.monitor.diff,
                "alarms_raised": [[round(t, 3), n] for t, n in self.alarms.raised]}
