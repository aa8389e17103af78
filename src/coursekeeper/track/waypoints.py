"""Routes in memory: the :class:`Waypoint` (geodetic, with where in its file it came from) and
the :class:`Route` (:meth:`Route.ne`: its waypoints in the local north-east plane of
:mod:`.geo`), the checks every route passes whatever its file (:func:`check_route`), its legs'
lengths and the number format of the route files' fields.  :mod:`coursekeeper.track.route`
reads and writes them (and re-exports these names).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ConfigError, DataError
from .geo import LocalFrame, check_latlon, geodesic

#: metres per nautical mile (the unit of RTZ radii and cross-track distances)
NM = 1852.0


#: two consecutive waypoints closer than this (m) are duplicates
DUPLICATE_M = 1.0


@dataclass(frozen=True)
class Waypoint:
    """One waypoint.

    Attributes
    ----------
    name : str
    lat_deg, lon_deg : deg (WGS-84)
    radius_m : m or None
        Turn radius at this waypoint (None: from the preset rate of turn of the guidance).
    xtd_m : m or None
        Cross-track limit of the leg that ENDS at this waypoint (None: the guidance's default).
    speed : m/s or None
        Planned speed of the leg that ends here (informative).
    where : str
        Where it was read (``file:line`` or ``file: element``), for messages; not compared.
    """

    name: str
    lat_deg: float
    lon_deg: float
    radius_m: float | None = None
    xtd_m: float | None = None
    speed: float | None = None
    where: str = field(default="", compare=False)


@dataclass(frozen=True)
class Route:
    """A route: at least two waypoints, geodetic.  ``source`` names its file in messages."""

    name: str
    waypoints: tuple[Waypoint, ...]
    source: str = ""
    #: what the file does that its format advises against but that does not change the route
    #: (an RTZ ``routeName`` that is not the file's name), for the user to read; not compared
    warnings: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        check_route(self)

    def frame(self) -> LocalFrame:
        """The local north-east frame, origin at the first waypoint."""
        w = self.waypoints[0]
        return LocalFrame(w.lat_deg, w.lon_deg)

    def ne(self) -> np.ndarray:
        """Waypoints as an ``(n, 2)`` array of north, east (m) in :meth:`frame`."""
        lat = np.array([w.lat_deg for w in self.waypoints])
        lon = np.array([w.lon_deg for w in self.waypoints])
        n, e = self.frame().to_ne(lat, lon)
        return np.column_stack([np.atleast_1d(n), np.atleast_1d(e)])

    @classmethod
    def from_ne(cls, name: str, ne: Any, lat0_deg: float = 60.0, lon0_deg: float = 5.0,
                radius_m: Any = None, xtd_m: Any = None, source: str = "") -> "Route":
        """A route from local north-east points (m) about ``(lat0, lon0)`` (for tests and
        generated routes); ``radius_m``, ``xtd_m``: one value for all, or one per waypoint."""
        ne = np.asarray(ne, dtype=float)
        frame = LocalFrame(lat0_deg, lon0_deg)
        lat, lon = frame.to_geodetic(ne[:, 0], ne[:, 1])

        def per(v: Any, i: int) -> float | None:
            x = v[i] if isinstance(v, (list, tuple, np.ndarray)) else v
            return None if x is None else float(x)

        wps = tuple(Waypoint(f"WP{i + 1}", float(lat[i]), float(lon[i]), per(radius_m, i),
                             per(xtd_m, i), where=f"{source or name}: waypoint {i + 1}")
                    for i in range(len(ne)))
        return cls(name, wps, source or name)


def check_route(route: Route) -> None:
    """The checks that need no ship: two waypoints or more, positions in range, radii and
    limits > 0, no two consecutive waypoints at the same place (:data:`DUPLICATE_M`)."""
    src = route.source or route.name
    if len(route.waypoints) < 2:
        raise DataError(f"{src}: route {route.name!r} has {len(route.waypoints)} waypoint(s); "
                        "a route needs at least 2")
    for w in route.waypoints:
        where = w.where or f"{src}: waypoint {w.name!r}"
        try:
            check_latlon(w.lat_deg, w.lon_deg, where)
        except ConfigError as e:
            raise DataError(str(e)) from None
        for label, v in (("radius", w.radius_m), ("cross-track limit", w.xtd_m),
                         ("speed", w.speed)):
            if v is not None and not (math.isfinite(v) and v > 0):
                raise DataError(f"{where}: waypoint {w.name!r}: {label} {v!r}: must be a "
                                "number > 0")
    d = leg_lengths(route)
    for i in np.flatnonzero(d < DUPLICATE_M):
        a, b = route.waypoints[i], route.waypoints[i + 1]
        raise DataError(f"{b.where or src}: waypoint {b.name!r} duplicates the previous one "
                        f"{a.name!r} ({a.where or src}): {d[i]:.3g} m apart (legs must be "
                        f">= {DUPLICATE_M:g} m)")


def leg_lengths(route: Route) -> np.ndarray:
    """The length (m) of each leg on the WGS-84 ellipsoid (the geodesic between its
    waypoints, :func:`~coursekeeper.track.geo.geodesic`)."""
    w = route.waypoints
    return np.array([geodesic(a.lat_deg, a.lon_deg, b.lat_deg, b.lon_deg)[0]
                     for a, b in zip(w[:-1], w[1:])])


def _number(text: Any, where: str, what: str, scale: float = 1.0) -> float | None:
    """A float from a file (None if absent or empty), or a DataError naming it."""
    if text is None or str(text).strip() == "":
        return None
    try:
        v = float(text)
    except ValueError:
        raise DataError(f"{where}: {what} {text!r}: not a number") from None
    if not math.isfinite(v):
        raise DataError(f"{where}: {what} {text!r}: not a finite number")
    return v * scale
