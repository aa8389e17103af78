"""The turns of a route (docs/track.md, "Turns and the wheel-over point"): the planned arc at an
inner waypoint and the followed path that joins the legs with clothoid transitions, the
ship's own advance through a turn measured on its model with its steering gear (its steady
radius, the wheel-over lead), and the smallest radius a ship turns on within 0.1 L
(:data:`TURN_LIMITS_M`).  :mod:`coursekeeper.track.guidance` re-exports these names.

Positions are local north-east metres (:mod:`.geo`); angles in radians; speeds m/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..units import DEG, wrap_pi

TRANSITION_FACTOR = 2.0
#: the largest inward shift of the followed path's arc from the planned one, ``Ls^2 / (24
#: R)``, in ship lengths: it caps the transition ``Ls`` at large radii, where the ship's own
#: advance (``TRANSITION_FACTOR * lead``) would move the path inside the planned arc by more
#: than the turn's tolerance (Mariner 90 deg at 1500 m: 19 m; capped, 4.8 m; docs/track.md)
SHIFT_MAX_L = 0.03


#: the default preset rate of turn: the ship's steady turn rate at this fraction of the
#: rudder limit (the rest is the margin the feedback needs in the turn)
TURN_RUDDER_FRACTION = 0.5


#: the smallest radius (m) at which each built-in ship turns within 0.1 L, by course change
#: (deg): measured in calm water at its design speed with the track autopilot's defaults
#: (PID, ILOS) by :func:`coursekeeper.track.steer.smallest_radius` (bench/track.py
#: --turn-limits re-measures them; docs/track.md, "Turn limits"); between two changes the
#: larger limit holds, outside the changes measured there is none.  A turn without a radius
#: of its own is planned on at least this radius, a smaller radius of the route is planned
#: as given with a warning naming the limit.
TURN_LIMITS_M: dict[str, dict[float, float]] = {
    "mariner": {15.0: 816.6, 30.0: 648.3, 45.0: 648.3, 60.0: 600.2, 90.0: 600.2,
                120.0: 648.3, 149.9: math.inf},
    "frigate": {15.0: 414.3, 30.0: 328.9, 45.0: 261.1, 60.0: 241.8, 90.0: 223.9,
                120.0: 207.3, 149.9: math.inf},
    "fuji": {15.0: 162.7, 30.0: 221.4, 45.0: 189.8, 60.0: 162.7, 90.0: 129.2, 120.0: 119.6,
             149.9: 351.3},
}


@dataclass(frozen=True)
class Turn:
    """The turn at inner waypoint ``wp`` (local metres, radians).

    The *planned* track is the route's: the arc of ``radius`` tangent to both legs, from
    ``start`` to ``end`` (cross-track errors are measured from it).  The *followed* path adds
    transition curves (clothoids, curvature growing linearly over ``transition`` metres) at
    both ends, so that the rate of turn the autopilot is asked for grows as the ship can
    build it up: ``path`` samples it from the wheel-over point ``wop`` to ``exit``.
    """

    wp: int              # waypoint index
    sign: int            # +1 starboard (clockwise), -1 port
    radius: float        # m
    change: float        # rad, |course change|
    chi_in: float        # rad, course of the leg before
    chi_out: float       # rad, course of the leg after
    start: np.ndarray    # planned arc's start (tangent point on the leg before)
    end: np.ndarray      # planned arc's end (tangent point on the leg after)
    center: np.ndarray   # planned arc's centre
    wop: np.ndarray      # wheel-over point on the leg before (start of the followed path)
    lead: float          # m, wheel-over point to the planned arc's start
    tangent: float       # m, the planned arc's start (and end) to the waypoint
    before: float = 0.0  # m, waypoint to the wheel-over point (along the leg before)
    after: float = 0.0   # m, waypoint to the end of the followed path (along the leg after)
    transition: float = 0.0  # m, length of each transition curve
    beta: float = 0.0    # rad, the ship's steady drift angle at this radius (bow inside)
    path: np.ndarray | None = None   # (k, 4): north, east, course, curvature (1/m, signed)
    exit: np.ndarray | None = None   # end of the followed path, on the leg after


def transition_path(radius: float, change: float, transition: float,
                    ds: float = 1.0) -> tuple[np.ndarray, float]:
    """The followed path of a starboard turn by ``change`` (rad) from a course north at the
    origin: a clothoid of ``transition`` metres (curvature 0 to 1/R), the arc of ``radius``,
    the mirror clothoid.  Returns ``(path, T)``: ``path`` an ``(k, 4)`` array of north, east
    (m), course (rad) and curvature (1/m) every ~``ds`` metres, and ``T`` the distance from
    the start to the waypoint (the intersection of the two legs) along the first leg.
    The course is the exact integral of the piecewise-linear curvature; positions are its
    trapezoidal integral (error ~ ds^2/(12 R) per metre)."""
    R, Ls = float(radius), float(transition)
    th = Ls / (2.0 * R)
    arc = change - 2.0 * th
    S = 2.0 * Ls + R * arc
    s = np.linspace(0.0, S, max(int(math.ceil(S / ds)), 8) + 1)
    if Ls > 0:
        k = np.where(s < Ls, s / (Ls * R), np.where(s <= Ls + R * arc, 1.0 / R, (S - s) / (Ls * R)))
        chi = np.where(s < Ls, s * s / (2.0 * Ls * R),
                       np.where(s <= Ls + R * arc, th + (s - Ls) / R,
                                change - (S - s) ** 2 / (2.0 * Ls * R)))
    else:
        k, chi = np.full_like(s, 1.0 / R), s / R
    c, sn = np.cos(chi), np.sin(chi)
    dsv = np.diff(s)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (c[1:] + c[:-1]) * dsv)])
    y = np.concatenate([[0.0], np.cumsum(0.5 * (sn[1:] + sn[:-1]) * dsv)])
    T = x[-1] - y[-1] * math.cos(change) / math.sin(change)
    return np.column_stack([x, y, chi, np.clip(k, 0.0, None)]), float(T)


def _unit(chi: float) -> np.ndarray:
    return np.array([math.cos(chi), math.sin(chi)])


def _right(chi: float) -> np.ndarray:
    """The starboard normal of the course ``chi``."""
    return np.array([-math.sin(chi), math.cos(chi)])


# ---- the ship's own turn --------------------------------------------------------------------
_LEAD_CACHE: dict = {}


def _freeze(v: Any) -> Any:
    """A hashable value standing for ``v`` (arrays, dataclasses, containers, objects by
    their attributes), for the cache key of a ship and its gear."""
    import dataclasses
    if isinstance(v, (str, bytes, int, float, bool, type(None))):
        return v
    if isinstance(v, np.ndarray):
        return ("array", v.shape, tuple(np.asarray(v, dtype=float).ravel().tolist()))
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return (type(v).__name__, tuple((f.name, _freeze(getattr(v, f.name)))
                                        for f in dataclasses.fields(v)))
    if isinstance(v, dict):
        return tuple(sorted((str(k), _freeze(x)) for k, x in v.items()))
    if isinstance(v, (list, tuple)):
        return tuple(_freeze(x) for x in v)
    if hasattr(v, "__dict__"):
        return (type(v).__name__, _freeze(vars(v)))
    return repr(v)


def _ship_key(ship: Any, gear: Any) -> tuple:
    """Every parameter of the ship model and of the gear (all their attributes): two ships
    that differ in any coefficient (e.g. only Norrbin's n3) never share a cached turn."""
    return (type(ship).__name__, _freeze(vars(ship)), _freeze(gear))


def steady_radius(ship: Any, delta: float, U: float | None = None) -> float:
    """Radius (m) of the ship's steady turn at the rudder ``delta`` (rad) in calm water, from
    its own model (:meth:`~coursekeeper.models.base.ShipModel.coast`): ``U_ss / r_ss``."""
    key = ("radius", _ship_key(ship, None), round(float(delta), 9), U)
    if key not in _LEAD_CACHE:
        x = ship.coast(delta, ship.settle_time(),
                       x0=ship.initial_state(u=U) if U is not None else None)
        from ..ops import SCALAR
        r = abs(float(x[ship.i_r]))
        _LEAD_CACHE[key] = float(ship.speed(x, SCALAR)) / r if r > 1e-9 else math.inf
    return _LEAD_CACHE[key]


@dataclass(frozen=True)
class TurnModel:
    """The ship's own steady turn at a radius, from its model with its steering gear."""

    radius: float       # m, the steady radius reached
    delta: float        # rad, the rudder of the steady turn
    lead: float         # m, the advance: wheel-over point to the steady circle's centre,
                        #   along the leg (the gear's delay and the ship's yaw lag included)
    offset: float       # m, the steady circle's centre beyond R from the leg (- : inside)
    beta: float         # rad, steady drift angle |psi - chi| in the turn (bow inside)
    rate: float         # rad/s, steady rate of turn
    speed: float        # m/s, steady speed over ground in the turn


def turn_model(ship: Any, gear: Any, radius: float, U: float | None = None,
               h: float = 0.5) -> TurnModel:
    """The :class:`TurnModel` of a steady turn of ``radius`` (m) at ``U`` (m/s, default U0).

    The ship runs straight at ``U`` (north, from the origin); at t = 0 the rudder is ordered
    to ``delta`` (the gear lays it at its rate limit and time constant), and the ship settles
    into a steady turn on a circle whose centre lies ``lead`` metres ahead of the wheel-over
    point (the advance of the centre: the gear's delay and the ship's yaw lag).  ``delta``
    is found by the secant method on the steady curvature (three to five runs of the model,
    RK4 at ``h``).  Cached per ship, gear, radius and speed.
    """
    from ..engine import Plant
    from ..ops import SCALAR
    U = float(ship.U0 if U is None else U)
    key = ("turn", _ship_key(ship, gear), round(float(radius), 6), round(U, 6), h)
    if key in _LEAD_CACHE:
        return _LEAD_CACHE[key]
    dmax = gear.delta_max
    n_st = ship.n_states

    def run(delta: float) -> tuple:
        plant = Plant(ship, gear, ship.initial_state(u=U) + [0.0], h)
        settle = min(10.0 * abs(_T(ship)), ship.settle_time())
        n = int(round((3.0 * math.pi / 2.0 / (U / radius) + settle) / h))
        order = gear.order(delta, SCALAR)
        for _ in range(n):
            plant.step(order)
        x = plant.s
        d = ship.rhs(x[:n_st], x[n_st], _calm(), SCALAR)
        vx, vy = float(d[ship.i_x]), float(d[ship.i_y])
        chi, V, r = math.atan2(vy, vx), math.hypot(vx, vy), float(x[ship.i_r])
        R = V / abs(r)
        c = np.array([float(x[ship.i_x]), float(x[ship.i_y])]) + R * _right(chi)
        beta = abs(float(wrap_pi(float(x[ship.i_psi]) - chi)))
        return R, float(c[0]), float(c[1]) - R, beta, abs(r), V

    d0 = min(0.9 * dmax, U / radius / max(abs(_steady_gain(ship)), 1e-9))
    out0 = run(d0)
    d1 = min(dmax, d0 * out0[0] / radius)
    out1 = run(d1)
    for _ in range(6):
        R0, R1 = out0[0], out1[0]
        if abs(R1 - radius) < 1e-3 * radius or R1 == R0:
            break
        # secant on the curvature 1/R (nearly linear in the rudder)
        d2 = d1 + (1.0 / radius - 1.0 / R1) * (d1 - d0) / (1.0 / R1 - 1.0 / R0)
        d0, out0 = d1, out1
        d1 = min(max(d2, 1e-4), dmax)
        out1 = run(d1)
    R, lead, offset, beta, rate, V = out1
    tm = TurnModel(R, float(d1), lead, offset, beta, rate, V)
    _LEAD_CACHE[key] = tm
    return tm


def turn_lead(ship: Any, gear: Any, radius: float, U: float | None = None,
              h: float = 0.5) -> tuple[float, float]:
    """``(lead_m, delta)`` of :func:`turn_model`: the wheel-over distance before the arc's
    start and the rudder angle (rad) of the steady turn of ``radius`` (m)."""
    tm = turn_model(ship, gear, radius, U, h)
    return tm.lead, tm.delta


def _T(ship: Any) -> float:
    _, T = ship.nomoto1()
    return float(np.mean(T))


def _steady_gain(ship: Any) -> float:
    from ..autopilots.turning import steady_turn_gain
    K, _ = ship.nomoto1()
    return steady_turn_gain(ship, 0.3 * float(np.mean(K)) * ship.steering.delta_max)


def _calm() -> Any:
    from ..models.base import CALM
    return CALM


def turn_limit(ship: Any, change: float) -> float | None:
    """The smallest radius (m) at which the ship turns by ``change`` (rad) within 0.1 L, from
    :data:`TURN_LIMITS_M` (the larger of the two measured changes about it; inf: no radius
    measured does it); None for a change outside those measured or a ship that is not a
    built-in one with all its parameters unchanged (not measured)."""
    tab = TURN_LIMITS_M.get(ship.name)
    if tab is None:
        return None
    key = ("builtin", ship.name)
    if key not in _LEAD_CACHE:
        from ..models import get_ship
        _LEAD_CACHE[key] = _ship_key(get_ship(ship.name), None)
    if _ship_key(ship, None) != _LEAD_CACHE[key]:
        return None
    c = abs(change) / DEG
    grid = sorted(tab)
    if not grid[0] - 1e-9 <= c <= grid[-1] + 0.1 + 1e-9:
        return None   # outside the changes measured (the largest one stands for 150 deg)
    lo = max(g for g in grid if g <= c + 1e-9)
    hi = min([g for g in grid if g >= c - 1e-9], default=grid[-1])
    return max(tab[lo], tab[hi])


def min_radius(ship: Any, rudder_limit: float, U: float | None = None) -> float:
    """The smallest turn radius (m) of the ship at the rudder limit (rad): its steady turn
    there (:func:`steady_radius`)."""
    return steady_radius(ship, rudder_limit, U)
