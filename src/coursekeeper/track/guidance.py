"""Track guidance: the heading order that follows a route (docs/track.md).

Straight legs (Fossen 2021, *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd
ed., ch. 12, lookahead-based steering; the laws of Fossen's MSS toolbox ``LOSchi.m``,
``ILOSpsi.m``, ``ALOSpsi.m``), with the path angle ``pi_p`` of the leg, the cross-track error
``y_e`` (+ to starboard of the track) and the look-ahead distance ``Delta``:

* ``los``  -- ``psi_d = pi_p - atan(y_e / Delta)`` (the proportional LOS law with
  ``K_p = 1/Delta``); a steady offset under a beam current (docs/track.md, "Why plain LOS
  keeps an offset in a current");
* ``ilos`` -- integral LOS of Børhaug, Pavlov & Pettersen (2008), "Integral LOS control for
  path following of underactuated marine surface vessels in the presence of constant ocean
  currents", Proc. 47th IEEE CDC, pp. 4984-4991::

      psi_d = pi_p - atan((y_e + kappa y_int) / Delta)
      y_int' = Delta y_e / (Delta^2 + (y_e + kappa y_int)^2)

* ``alos`` -- adaptive LOS of Fossen (2023), "An adaptive line-of-sight (ALOS) guidance law
  for path following of aircraft and marine craft", IEEE Trans. Control Systems Technology
  31(6), 2887-2894, with the crab-angle estimate ``beta_hat``::

      psi_d = pi_p - beta_hat - atan(y_e / Delta)
      beta_hat' = gamma Delta y_e / sqrt(Delta^2 + y_e^2)

  both integrated with forward Euler at the guidance step (as MSS does).

Turns (docs/track.md, "Turns and the wheel-over point"): at an inner waypoint the *planned*
track is the arc of the waypoint's radius (or of the preset rate of turn) tangent to both
legs; cross-track errors are measured from it.  The *followed* path joins the legs with
clothoid transitions of length ``2 lead``, where ``lead`` is the ship's own advance measured on
its model with its steering gear (:func:`turn_model`): the distance from the point where the
rudder is put over to the centre of the steady circle it settles on.  The wheel-over point is
the start of the followed path; on it the order is the path's course plus the ship's steady
drift angle, and the rate of turn ``u kappa`` is fed forward.  The integral states are not
integrated there but turned with the path: the leg's estimate of the current across it and
the current along it (``v_along``, from the ship's progress over the ground) give the current
across the turned path, ``V_across cos(theta) - V_along sin(theta)``, whose crab is ordered
and carried into the next leg (docs/track.md, "Guidance on the legs").  The leg changes on the
wheel-over line (through the wheel-over point, perpendicular to the leg), never on an
arrival circle, one waypoint at a time.

Positions are local north-east metres (:mod:`.geo`); angles in radians; speeds m/s.
"""
from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..errors import ConfigError, DataError
from ..units import DEG, wrap_2pi, wrap_pi
from .route import Route
from .turns import (  # noqa: F401  (re-exported: importable here as before)
    _LEAD_CACHE,
    SHIFT_MAX_L,
    TRANSITION_FACTOR,
    TURN_LIMITS_M,
    TURN_RUDDER_FRACTION,
    Turn,
    TurnModel,
    _right,
    _unit,
    min_radius,
    steady_radius,
    transition_path,
    turn_lead,
    turn_limit,
    turn_model,
)

LAWS = ("los", "ilos", "alos")
#: time constant (s) of the along-track current estimate that turns the integral state
#: through a turn (:meth:`TrackGuidance.step`; docs/track.md, "Guidance on the legs"): long
#: against the cross-track loop's (about 2 Delta / U), short against a leg
ALONG_TAU = 60.0
#: the default look-ahead distance in ship lengths (docs/track.md, "Tuning": with the track
#: PID of track.steer.TRACK_WN_FACTOR the cross-track loop settles within ~1 km on the Mariner)
LOOKAHEAD_L = 1.5
#: the relative damping of the linearised cross-track loop that sets the default integral
#: gains (ILOS ``kappa``, ALOS ``gamma``); docs/track.md, "Integral and adaptive LOS"
ZETA_TRACK = 1.0
#: the default cross-track limit (m) of a leg without its own: 0.1 NM
XTD_DEFAULT_M = 185.2
#: the approach check's defaults: the largest cross-track error (in look-ahead distances)
#: and the largest difference of heading and track course at which track control starts
APPROACH_XTE_DELTAS = 1.0
APPROACH_COURSE = 45.0 * DEG
#: a route with a waypoint farther than this (m) from its first is followed on the ellipsoid
#: (each leg and its turn in the azimuthal equidistant frame of its waypoint,
#: :class:`~coursekeeper.track.geo.GeodesicFrame`): the one tangent plane shortens distances
#: by ``cos(d/R)``, 1.2e-4 at this distance (docs/track.md, "Positions")
PLANE_LIMIT_M = 100e3
#: the largest arc (rad) between a route's first waypoint and any other on the ellipsoid:
#: positions are exchanged in the first waypoint's tangent plane, which folds beyond 90 deg
MAX_ROUTE_ARC = 80.0 * DEG


class TrackCommand(NamedTuple):
    """What the guidance orders at one step (rad, rad/s, m, s)."""

    course: float            # rad, the heading order for the course-keeping autopilot
    rate: float              # rad/s, feed-forward rate of turn on an arc (0 on a straight leg)
    xte_m: float             # signed cross-track error, + when the ship is to starboard of track
    leg: int                 # index of the leg being followed (leg i: waypoint i -> i+1)
    track_course: float      # rad, course of the track at the ship (tangent on an arc)
    dist_to_wop_m: float     # along-track distance to the next wheel-over point (inf if none)
    time_to_wop_s: float     # at the present speed (inf if none)
    in_turn: bool
    finished: bool           # past the last waypoint (end of track)
    events: tuple[str, ...]  # happened this step: "wheel_over", "leg_change", "end_of_track"
    dist_to_end_m: float = math.inf  # along-track distance to the last waypoint on the last
                                     # leg (inf before it; 0 once finished)


class ApproachRefused(DataError):
    """Track control may not start: the ship is too far from the track, heads too far from
    its course, or is past the first wheel-over point (MSC.74(69) Annex 2, 4.2)."""


# ---- the plan -------------------------------------------------------------------------------
class TrackGuidance:
    """Follow a route: legs, turns, wheel-over points and the guidance law.

    Parameters
    ----------
    route : Route
    ship : ShipModel
        The ship's own model: its minimum radius at ``rudder_limit`` and the wheel-over leads.
    law : "los", "ilos" or "alos"
    lookahead_m : m or None
        ``Delta`` (default :data:`LOOKAHEAD_L` ship lengths).
    rudder_limit : rad or None
        The rudder the turns may use at most (default the ship's limit); a waypoint radius
        below the ship's steady radius there is refused.
    gear : SteeringGear or None
        The gear of the wheel-over leads (default the ship's).
    options
        ``rate_of_turn`` (rad/s, the preset rate of turn of waypoints without a radius;
        default the steady rate at :data:`TURN_RUDDER_FRACTION` of the rudder limit),
        ``U`` (m/s, the planning speed, default U0), ``kappa`` (m/s, ILOS), ``gamma``
        (1/(m s), ALOS), ``xtd_m`` (default cross-track limit), ``approach_xte_m``,
        ``approach_course`` (rad).

    Raises
    ------
    ConfigError
        A law or option out of range.
    DataError
        A leg shorter than its turns, or a radius the ship cannot make, naming the file and
        the waypoint's line or element.
    """

    def __init__(self, route: Route, ship: Any, law: str = "ilos",
                 lookahead_m: float | None = None, rudder_limit: float | None = None,
                 gear: Any = None, **options: Any):
        from ..steering import SteeringGear
        if law not in LAWS:
            raise ConfigError(f"guidance law {law!r}: accepted {', '.join(LAWS)}")
        known = {"rate_of_turn", "U", "kappa", "gamma", "xtd_m", "approach_xte_m",
                 "approach_course", "along_current"}
        bad = sorted(set(options) - known)
        if bad:
            raise ConfigError(f"track guidance does not take option(s) {', '.join(bad)}; "
                              f"accepted {', '.join(sorted(known))}")
        self.route, self.ship, self.law = route, ship, law
        self.gear = gear if gear is not None else SteeringGear.of(ship)
        L = ship.L_m
        self.U = float(options.get("U", ship.U0))
        self.delta_la = float(lookahead_m) if lookahead_m is not None else LOOKAHEAD_L * L
        if not (self.delta_la > 0 and math.isfinite(self.delta_la)):
            raise ConfigError(f"look-ahead distance {lookahead_m!r} m: must be > 0")
        self.rudder_limit = float(rudder_limit if rudder_limit is not None
                                  else self.gear.delta_max)
        if not (0 < self.rudder_limit <= self.gear.delta_max):
            raise ConfigError(f"rudder limit {self.rudder_limit / DEG:g} deg: accepted 0 < "
                              f"limit <= the gear's {self.gear.delta_max / DEG:g} deg")
        # linearised cross-track loop y'' + (U/Delta) y' + (U kappa/Delta^2) y = 0
        D, z = self.delta_la, ZETA_TRACK
        self.kappa = float(options.get("kappa", self.U / (4.0 * z * z)))
        self.gamma = float(options.get("gamma", self.kappa / (D * D)))
        for k in ("kappa", "gamma"):
            v = getattr(self, k)
            if not (v >= 0 and math.isfinite(v)):
                raise ConfigError(f"guidance {k} = {v!r}: must be >= 0")
        self.xtd_default = float(options.get("xtd_m", XTD_DEFAULT_M))
        self.approach_xte = float(options.get("approach_xte_m", APPROACH_XTE_DELTAS * D))
        self.approach_course = float(options.get("approach_course", APPROACH_COURSE))
        #: estimate the current along the leg from the ship's progress (False: the leg's
        #: along-track position is not the ship's, e.g. a chart plotter's cross-track error)
        self.along_current = bool(options.get("along_current", True))
        rot = options.get("rate_of_turn")
        if rot is None:
            self.radius_default = steady_radius(ship, TURN_RUDDER_FRACTION * self.rudder_limit,
                                                self.U)
        else:
            if not (rot > 0 and math.isfinite(rot)):
                raise ConfigError(f"rate of turn {rot!r} rad/s: must be > 0")
            self.radius_default = self.U / float(rot)
        self._k = 0
        #: what the plan does that the ship cannot follow within 0.1 L (a turn's radius
        #: below its measured limit, :func:`turn_limit`)
        self.warnings: list[str] = []
        self._plan()
        self.started = False
        self.y_int = self.beta_hat = self.v_along = 0.0  # the states of start()
        self._along: float | None = None
        self._end_course: float | None = None

    # -- geometry --
    def _plan(self) -> None:
        route, ship = self.route, self.ship
        P = route.ne()
        self.points = P   # in the route's plane (plots, metrics); per leg below on the ellipsoid
        n = len(P)
        src = route.source or route.name
        self._geo_legs(route, src)
        if not self.geo:
            seg = np.diff(P, axis=0)
            self.leg_len = np.hypot(seg[:, 0], seg[:, 1])
            self.chi = np.arctan2(seg[:, 1], seg[:, 0])
            self.chi_in = np.concatenate([[self.chi[0]], self.chi])
        r_min = None
        turns: list[Turn | None] = [None] * n
        for j in range(1, n - 1):
            w = route.waypoints[j]
            ch = float(wrap_pi(self.chi[j] - self.chi_in[j]))
            if abs(ch) < 0.1 * DEG:
                continue
            where = w.where or f"{src}: waypoint {w.name!r}"
            if abs(ch) > 150 * DEG:
                raise DataError(f"{where}: course change {ch / DEG:.1f} deg at waypoint "
                                f"{w.name!r}: accepted at most 150 deg")
            R = self._radius(w, ch, where)
            if r_min is None:
                r_min = min_radius(ship, self.rudder_limit, self.U)
            if R < r_min * (1.0 - 1e-6):
                raise DataError(
                    f"{where}: turn radius {R:.4g} m at waypoint {w.name!r}: the ship "
                    f"{ship.name!r} cannot make it at its rudder limit "
                    f"{self.rudder_limit / DEG:g} deg (its steady turn there: {r_min:.4g} m "
                    f"at {self.U:.3g} m/s); accepted radius >= {r_min:.4g} m")
            turns[j] = self._turn(j, R, ch)
        # each leg holds the followed path of the turn at its start and of the one at its end
        for i in range(n - 1):
            ta = turns[i]
            need_a = ta.after if ta is not None else 0.0
            tb = turns[i + 1]
            need_b = tb.before if tb is not None else 0.0
            if need_a + need_b > self.leg_len[i]:
                a, b = route.waypoints[i], route.waypoints[i + 1]
                where = b.where or f"{src}: waypoint {b.name!r}"
                raise DataError(
                    f"{where}: leg {a.name!r} -> {b.name!r} of {self.leg_len[i]:.4g} m is "
                    f"shorter than its turns need ({need_a + need_b:.4g} m: {need_a:.4g} m "
                    f"after {a.name!r}, {need_b:.4g} m before {b.name!r} from its wheel-over "
                    "point); lengthen the leg or give smaller radii")
        self.turns = turns

    def _radius(self, w: Any, ch: float, where: str) -> float:
        """The radius (m) of the turn at waypoint ``w`` by ``ch`` (rad): its own, else the
        preset rate of turn's, at least the ship's measured limit for the change
        (:func:`turn_limit`; at the speed and rudder limit it was measured at); a radius of its
        own below that limit is kept with a warning naming it."""
        measured = abs(self.U - self.ship.U0) < 1e-9 and \
            self.rudder_limit >= self.ship.steering.delta_max * (1.0 - 1e-9)
        lim = turn_limit(self.ship, ch) if measured else None
        R = self.radius_default if w.radius_m is None else float(w.radius_m)
        if lim is None or R >= lim * (1.0 - 1e-6):
            return R
        if w.radius_m is None and math.isfinite(lim):
            return lim      # the preset is below the limit: the limit
        what = (f"below the smallest radius at which the ship {self.ship.name!r} turns within "
                f"0.1 L ({lim:.4g} m") if math.isfinite(lim) else (
                f"the ship {self.ship.name!r} turns it within 0.1 L from no radius on (three "
                f"consecutive radii of the scan, up to 20 times its rudder-limit turn")
        self.warnings.append(
            f"{where}: turn radius {R:.4g} m at waypoint {w.name!r} for a {abs(ch) / DEG:.0f} "
            f"deg change: {what}, measured with the track autopilot in calm water); expect a "
            "larger overshoot after the turn")
        return R

    def _geo_legs(self, route: Route, src: str) -> None:
        """On a route longer than :data:`PLANE_LIMIT_M`: each leg's length and azimuths on
        the ellipsoid and each waypoint's :class:`GeodesicFrame` (``self.geo``)."""
        from .geo import GeodesicFrame, geodesic
        w = route.waypoints
        far = [geodesic(w[0].lat_deg, w[0].lon_deg, v.lat_deg, v.lon_deg)[0] for v in w]
        self.geo = max(far) > PLANE_LIMIT_M
        self.frames: list[GeodesicFrame] = []
        if not self.geo:
            return
        k = int(np.argmax(far))
        if far[k] / 6371e3 > MAX_ROUTE_ARC:
            raise DataError(
                f"{w[k].where or src}: waypoint {w[k].name!r} is {far[k] / 1e3:.0f} km "
                f"({math.degrees(far[k] / 6371e3):.0f} deg of arc) from the first waypoint; "
                f"a route may reach at most {math.degrees(MAX_ROUTE_ARC):.0f} deg from its "
                "first waypoint (positions are exchanged in its tangent plane): split it")
        legs = [geodesic(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg)
                for a, b in zip(w[:-1], w[1:])]
        self.leg_len = np.array([g[0] for g in legs])
        self.chi = np.array([g[1] for g in legs])        # leaving each waypoint, true
        self.chi_in = np.array([legs[0][1]] + [g[2] for g in legs])  # arriving at each, true
        self.frames = [GeodesicFrame(v.lat_deg, v.lon_deg) for v in w]
        self._plane = route.frame()

    def _turn(self, j: int, R: float, ch: float) -> Turn:
        """The turn at waypoint ``j`` of radius ``R`` by the course change ``ch`` (rad); on
        the ellipsoid in the frame of waypoint ``j`` (origin there)."""
        W = np.zeros(2) if self.geo else self.points[j]
        tm = turn_model(self.ship, self.gear, R, self.U)
        ci, co = float(self.chi_in[j]), float(self.chi[j])
        sign = 1 if ch > 0 else -1
        change = abs(ch)
        tan = R * math.tan(change / 2.0)
        start, end = W - tan * _unit(ci), W + tan * _unit(co)
        center = start + sign * R * _right(ci)
        # the transition: the ship's own advance (a clothoid's circle lies half its length
        # ahead of its start), at most a quarter of the course change on each curve
        Ls = min(TRANSITION_FACTOR * tm.lead, R * change / 2.0,
                 math.sqrt(24.0 * R * SHIFT_MAX_L * self.ship.L_m))
        path_c, T = transition_path(R, change, Ls)
        ti, ni = _unit(ci), _right(ci) * sign
        ts = W - T * ti
        path = np.empty_like(path_c)
        path[:, 0:2] = ts + np.outer(path_c[:, 0], ti) + np.outer(path_c[:, 1], ni)
        path[:, 2] = ci + sign * path_c[:, 2]
        path[:, 3] = sign * path_c[:, 3]
        ex = path[-1, :2].copy()
        after = float((ex - W) @ _unit(co))
        return Turn(j, sign, float(R), change, ci, co, start, end, center, ts,
                    float(T - tan), float(tan), float(T), after, float(Ls), tm.beta, path, ex)

    def rate_of_turn(self) -> float:
        """The largest arc rate of the plan at the planning speed (rad/s; for the gain of the
        autopilot's rate feed-forward): ``U`` over the smallest turn radius (the preset rate
        of turn's radius without turns)."""
        radii = [t.radius for t in self.turns if t is not None] or [self.radius_default]
        return self.U / min(radii)

    def wheel_over_points(self) -> np.ndarray:
        """``(m, 2)`` north, east (m) of the wheel-over points, in route order."""
        pts = [self._to_plane(t.wp, t.wop[None, :])[0] for t in self.turns if t is not None]
        return np.array(pts).reshape(-1, 2)

    def _to_plane(self, j: int, pts: Any) -> np.ndarray:
        """Points (``(k, 2)`` north, east) of the frame of waypoint ``j`` in the route's
        plane (the same points off the ellipsoid)."""
        pts = np.asarray(pts, dtype=float)
        if not self.geo:
            return pts
        out = np.empty_like(pts)
        for k, (n, e) in enumerate(pts):
            out[k] = self._plane.to_ne(*self.frames[j].to_geodetic(float(n), float(e)))
        return out

    def planned_track(self, ds: float = 5.0) -> np.ndarray:
        """The planned track (the route's legs and arcs) as an ``(k, 2)`` polyline of north,
        east (m), for plots."""
        out = [self.points[0]]
        for j in range(1, len(self.points) - 1):
            t = self.turns[j]
            if t is None:
                out.append(self.points[j])
                continue
            m = max(int(t.radius * t.change / ds), 2)
            ang = np.linspace(0.0, t.change, m + 1)
            phi0 = t.chi_in - t.sign * math.pi / 2.0
            phi = phi0 + t.sign * ang
            arc = t.center + t.radius * np.column_stack([np.cos(phi), np.sin(phi)])
            out.extend(self._to_plane(j, np.vstack([t.start, arc, t.end])))
        out.append(self.points[-1])
        return np.array(out)

    def xtd(self, leg: int) -> float:
        """The cross-track limit (m) of leg ``leg`` (its end waypoint's, else the default)."""
        w = self.route.waypoints[min(leg + 1, len(self.route.waypoints) - 1)]
        return float(w.xtd_m) if w.xtd_m is not None else self.xtd_default

    # -- geometry of one position --
    def _pos(self, north: float, east: float, latlon: Any = None) -> "_Pos":
        return _Pos(self, np.array([north, east], dtype=float), latlon)

    def _line(self, i: int, pos: "_Pos") -> tuple[float, float, float]:
        """``(along, xte, chi)`` of the position on the straight of leg ``i`` (from waypoint
        i): on the ellipsoid in the leg's frame, ``chi`` the leg's true course at the ship."""
        chi = float(self.chi[i])
        p, gamma, k = pos.at3(i)
        d = p - (0.0 if self.geo else self.points[i])
        return (float(d @ _unit(chi)), k * float(d @ _right(chi)), chi - gamma)

    def _arc_at(self, t: Turn, pos: "_Pos") -> tuple[float, float]:
        p, gamma = pos.at(t.wp)
        xte, chi = self._arc(t, p)
        return xte, chi - gamma

    def _on_path_at(self, t: Turn, pos: "_Pos") -> tuple[float, float, float, bool]:
        p, gamma = pos.at(t.wp)
        xte, chi, kap, past = self._on_path(t, p)
        return xte, chi - gamma, kap, past

    def _arc(self, t: Turn, p: np.ndarray) -> tuple[float, float]:
        """``(xte, chi)`` of ``p`` from the planned track of turn ``t``: its arc, or before
        (after) the arc the leg before (after)."""
        d = p - t.center
        rho = float(np.hypot(d[0], d[1]))
        chi = math.atan2(d[1], d[0]) + t.sign * math.pi / 2.0
        u = float(wrap_pi(chi - t.chi_in)) * t.sign
        if u < -math.pi / 2 or (u < 0.0 and (p - t.start) @ _unit(t.chi_in) < 0.0):
            return float((p - t.start) @ _right(t.chi_in)), t.chi_in
        if u > t.change:
            return float((p - t.end) @ _right(t.chi_out)), t.chi_out
        return t.sign * (t.radius - rho), float(wrap_pi(chi))

    def _on_path(self, t: Turn, p: np.ndarray) -> tuple[float, float, float, bool]:
        """``(xte, chi, curvature, past_end)`` of ``p`` on the followed path of turn ``t``,
        searching near the last point found (the path is followed forwards only)."""
        path = t.path
        assert path is not None
        k0 = self._k
        lo, hi = max(k0 - 5, 0), min(k0 + 80, len(path) - 1)
        d2 = (path[lo:hi + 1, 0] - p[0]) ** 2 + (path[lo:hi + 1, 1] - p[1]) ** 2
        k = lo + int(np.argmin(d2))
        k = min(max(k, self._k), len(path) - 2)   # forwards only
        a, b = path[k, :2], path[k + 1, :2]
        seg = b - a
        L2 = float(seg @ seg)
        f = float((p - a) @ seg) / L2
        if f > 1.0 and k + 2 < len(path):
            k += 1
            a, b = path[k, :2], path[k + 1, :2]
            seg = b - a
            L2 = float(seg @ seg)
            f = float((p - a) @ seg) / L2
        self._k = k
        fc = min(max(f, 0.0), 1.0)
        chi = path[k, 2] + fc * (path[k + 1, 2] - path[k, 2])
        kap = path[k, 3] + fc * (path[k + 1, 3] - path[k, 3])
        xte = float((p - a) @ _right(math.atan2(seg[1], seg[0])))
        past = k == len(path) - 2 and f >= 1.0
        return xte, float(chi), float(kap), past

    def planned_xte(self, north: float, east: float) -> float:
        """The cross-track error (m, positive to starboard) of a position from the planned
        track where the guidance now is (the present leg's straight, or its turn's arc): the
        ``xte_m`` its last :meth:`step` would have given for that position, without changing
        any state (for the true position when the guidance steers on measured ones)."""
        pos = self._pos(north, east)
        if self.in_turn:
            tt = self.turns[self.leg]
            assert tt is not None
            return self._arc_at(tt, pos)[0]
        return self._line(self.leg, pos)[1]

    # -- running --
    def start(self, north: float, east: float, psi: float, u: float,
              latlon: Any = None) -> None:
        """Engage on leg 0 after the approach check (MSC.74(69) Annex 2, 4.2); raises
        :class:`ApproachRefused` naming the reason.  ``latlon``: the same position geodetic
        (deg), if known (spares the conversion on a route followed on the ellipsoid)."""
        along, xte, chi = self._line(0, self._pos(north, east, latlon))
        tb = self.turns[1] if len(self.turns) > 1 else None
        s_wop = float(self.leg_len[0]) - (tb.before if tb is not None else 0.0)
        src = self.route.source or self.route.name
        w0, w1 = self.route.waypoints[0], self.route.waypoints[1]
        if abs(xte) > self.approach_xte:
            raise ApproachRefused(
                f"{src}: track control refused: the ship is {abs(xte):.0f} m "
                f"{'starboard' if xte > 0 else 'port'} of the first leg {w0.name!r} -> "
                f"{w1.name!r}; accepted at most {self.approach_xte:.0f} m")
        dc = float(wrap_pi(psi - chi))
        if abs(dc) > self.approach_course:
            raise ApproachRefused(
                f"{src}: track control refused: heading {math.degrees(psi) % 360:.1f} deg "
                f"differs from the first leg's course {math.degrees(chi) % 360:.1f} deg by "
                f"{abs(dc) / DEG:.1f} deg; accepted at most {self.approach_course / DEG:.0f} deg")
        if along > s_wop:
            raise ApproachRefused(
                f"{src}: track control refused: the ship is {along - s_wop:.0f} m past the "
                f"{'wheel-over point' if tb is not None else 'end'} of the first leg "
                f"{w0.name!r} -> {w1.name!r}; start before it (or give a new plan)")
        self.leg = 0
        self.in_turn = False
        self.finished = False
        self.y_int = 0.0
        self.beta_hat = 0.0
        self.v_along = 0.0    # estimate of the current along the leg (m/s)
        self._along = None    # the last along-track position on this leg (m)
        self._end_course = None  # the order after the last waypoint (rad)
        self._k = 0
        self.started = True

    def step(self, t: float, north: float, east: float, psi: float, u: float,
             dt: float, latlon: Any = None) -> TrackCommand:
        """The command at time ``t`` (s) for the ship at ``(north, east)`` (m, the route's
        plane; ``latlon`` the same geodetic, if known) with heading ``psi`` (rad) and speed
        ``u`` (m/s); ``dt`` (s) advances the integral states."""
        if not self.started:
            self.start(north, east, psi, u, latlon)
        p = self._pos(north, east, latlon)
        events: list[str] = []
        n_legs = len(self.leg_len)
        lines: dict[int, tuple[float, float, float]] = {}

        def line(i: int) -> tuple[float, float, float]:   # leg i's line, once a step
            if i not in lines:
                lines[i] = self._line(i, p)
            return lines[i]

        on_path = None
        # switching: the wheel-over line (on a straight), the end of the followed path (turn)
        if self.in_turn:
            tt = self.turns[self.leg]
            assert tt is not None
            on_path = self._on_path_at(tt, p)
            if on_path[3]:
                self.in_turn = False
                on_path = None
                self._carry(tt.sign * tt.change, u)
        if not self.in_turn and not self.finished:
            along = line(self.leg)[0]
            tb = self.turns[self.leg + 1] if self.leg + 1 < n_legs else None
            if tb is not None and along >= self.leg_len[self.leg] - tb.before:
                self.leg += 1
                self.in_turn = True
                self._k = 0
                events += ["wheel_over", "leg_change"]
            elif tb is None and self.leg + 1 < n_legs \
                    and along >= self.leg_len[self.leg]:
                self.leg += 1          # a waypoint without a course change
                events.append("leg_change")
            elif self.leg == n_legs - 1 and along >= self.leg_len[self.leg]:
                self.finished = True
                events.append("end_of_track")
        rate = 0.0
        if self.in_turn:
            tt = self.turns[self.leg]
            assert tt is not None
            xte, chi_p = self._arc_at(tt, p)
            if on_path is None:                 # the turn began at this step's wheel-over
                on_path = self._on_path_at(tt, p)
            ye, chi_f, kap, _ = on_path
            rate = max(u, 0.0) * kap
            drift = tt.beta * kap * tt.radius       # the steady drift, grown with curvature
            y_int, beta = self.turned(float(wrap_pi(chi_f + p.at(tt.wp)[1] - tt.chi_in)), u)
            course = self._law(chi_f + drift, ye, dt, integrate=False, y_int=y_int, beta=beta)
        elif self.finished:
            # after the last waypoint: the last leg's course made good (its course less the
            # crab of the leg's integral state), frozen at the end: no more steering to a line
            _, xte, chi_p = line(self.leg)
            if self._end_course is None:
                self._end_course = chi_p - self._crab()
            course = self._end_course
        else:
            along, xte, chi_p = line(self.leg)
            course = self._law(chi_p, xte, dt, integrate=True)
            self._observe_along(along, psi - chi_p, u, dt)
        dist, tnext = self._to_wop(line, u)
        to_end = math.inf
        if self.finished:
            to_end = 0.0
        elif self.leg == n_legs - 1 and not self.in_turn:
            to_end = max(0.0, float(self.leg_len[-1]) - line(self.leg)[0])
        return TrackCommand(float(wrap_2pi(course)), rate, xte, self.leg,
                            float(wrap_2pi(chi_p)), dist, tnext, self.in_turn,
                            self.finished, tuple(events), to_end)

    def _law(self, chi_p: float, xte: float, dt: float, integrate: bool,
             y_int: float | None = None, beta: float | None = None) -> float:
        """The guidance law's order for the path angle ``chi_p`` and the cross-track error
        ``xte``; ``y_int``, ``beta``: the integral states to use (default the leg's)."""
        D = self.delta_la
        if self.law == "los":
            return chi_p - math.atan(xte / D)
        if self.law == "ilos":
            yi = self.y_int if y_int is None else y_int
            e = xte + self.kappa * yi
            course = chi_p - math.atan(e / D)
            if integrate:
                self.y_int += dt * D * xte / (D * D + e * e)
            return course
        course = chi_p - (self.beta_hat if beta is None else beta) - math.atan(xte / D)
        if integrate:
            self.beta_hat += dt * self.gamma * D * xte / math.sqrt(D * D + xte * xte)
        return course

    def _observe_along(self, along: float, dpsi: float, u: float, dt: float) -> None:
        """The current along the leg: the ship's progress along it over the ground less its
        speed through the water along it, low-pass filtered over :data:`ALONG_TAU`."""
        prev, self._along = self._along, along
        if not self.along_current or prev is None or dt <= 0.0:
            return
        v = (along - prev) / dt - u * math.cos(dpsi)
        self.v_along += min(dt / ALONG_TAU, 1.0) * (v - self.v_along)

    def turned(self, theta: float, u: float) -> tuple[float, float]:
        """The integral states for a path turned by ``theta`` (rad, + to starboard) from the
        leg: the leg's estimate stands for the current across it, ``v_along`` for the current
        along it; their part across the turned path, ``V_across cos(theta) - V_along
        sin(theta)``, in each law's units (ILOS ``kappa y_int / Delta = tan(crab)``, ALOS
        ``beta = crab``)."""
        c, s = math.cos(theta), math.sin(theta)
        w = min(max(self.v_along / max(u, 0.1), -0.9), 0.9)   # sin of the along current's crab
        yi = self.y_int * c
        if self.kappa > 0:
            yi -= s * self.delta_la * math.tan(math.asin(w)) / self.kappa
        return yi, self.beta_hat * c - s * math.asin(w)

    def _carry(self, theta: float, u: float) -> None:
        """Carry the integral states over a turn of ``theta`` (rad, + to starboard): what
        :meth:`turned` gives at the turn's end; the estimate of the current along the new
        leg starts from ``V_along cos(theta) + V_across sin(theta)``."""
        across = max(u, 0.1) * math.sin(self._crab())
        self.y_int, self.beta_hat = self.turned(theta, u)
        self.v_along = self.v_along * math.cos(theta) + across * math.sin(theta)
        self._along = None

    def _crab(self) -> float:
        """The crab angle (rad) the leg's integral state orders against the current across
        it (ILOS ``atan(kappa y_int / Delta)``, ALOS ``beta_hat``; LOS none)."""
        if self.law == "ilos":
            return math.atan(self.kappa * self.y_int / self.delta_la)
        return self.beta_hat if self.law == "alos" else 0.0

    def _to_wop(self, line: Any, u: float) -> tuple[float, float]:
        """Distance (m) and time (s) to the next wheel-over line; ``line(i)``: the ship's
        ``(along, xte, chi)`` on leg ``i`` this step."""
        n_legs = len(self.leg_len)
        if self.finished or self.in_turn or self.leg + 1 >= n_legs:
            return math.inf, math.inf
        tb = self.turns[self.leg + 1]
        if tb is None:
            return math.inf, math.inf
        along = line(self.leg)[0]
        d = max(0.0, float(self.leg_len[self.leg]) - tb.before - along)
        return d, d / max(u, 0.1)


class _Pos:
    """One step's position: in the route's plane and, on a route followed on the ellipsoid,
    in the frame of each waypoint asked for (computed once a step)."""

    def __init__(self, g: TrackGuidance, p: np.ndarray, latlon: Any = None) -> None:
        self.g, self.p, self._ll = g, p, latlon
        self._at: dict[int, tuple[np.ndarray, float, float]] = {}

    def at3(self, j: int) -> tuple[np.ndarray, float, float]:
        """``(north-east, gamma, k)`` in the frame of waypoint ``j``
        (:meth:`GeodesicFrame.place`; the plane: ``(p, 0, 1)``)."""
        if not self.g.geo:
            return self.p, 0.0, 1.0
        if j not in self._at:
            if self._ll is None:
                self._ll = self.g._plane.to_geodetic(float(self.p[0]), float(self.p[1]))
            n, e, gamma, k = self.g.frames[j].place(*self._ll)
            self._at[j] = (np.array([n, e]), gamma, k)
        return self._at[j]

    def at(self, j: int) -> tuple[np.ndarray, float]:
        """``(north-east, gamma)`` in the frame of waypoint ``j``."""
        p, gamma, _ = self.at3(j)
        return p, gamma
