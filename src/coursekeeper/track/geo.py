"""The one place of the geodetic <-> local conversion (docs/track.md, "Positions").

Routes and position fixes are geodetic (WGS-84 latitude and longitude, degrees) at the edges;
inside, everything is in a local tangent plane: north and east in metres about an origin (the
first waypoint of a route), the frame of the ship models' ``x`` (north) and ``y`` (east).
The conversion is ``pymap3d``'s ``geodetic2ned`` / ``ned2geodetic`` on the WGS-84 ellipsoid at
height 0 (no flat-earth series): a point is projected orthogonally onto the tangent plane at
the origin.  Distances in the plane are shorter than on the ellipsoid by the factor
``cos(d/R)`` at a distance ``d`` from the origin (R ~ 6371 km): 1e-5 relative at 30 km, so the
plane is meant for routes of up to some tens of kilometres about their first waypoint.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
import pymap3d

from ..errors import ConfigError


class PositionNoise:
    """White Gaussian position noise of ``sigma`` metres on north and east, from the seeded
    stream ``stream`` of ``seed`` (:mod:`coursekeeper.rng`): the one noise model of a GNSS fix,
    used by the helm's simulated receivers and by the simulator's position sensor."""

    def __init__(self, sigma: float, seed: int, stream: str):
        from ..rng import normal_source

        if not (sigma >= 0 and math.isfinite(sigma)):
            raise ConfigError(f"GNSS noise {sigma!r} m: must be >= 0")
        self.sigma = float(sigma)
        self._noise = normal_source(seed, stream)

    def fix(self, north: float, east: float, bias_east: float = 0.0) -> tuple[float, float]:
        """``(north, east)`` (m) of one noisy fix of the true position."""
        return (north + self.sigma * self._noise(),
                east + self.sigma * self._noise() + bias_east)


def dead_reckon(ne: tuple[float, float], sog: float, cog: float, dt: float
                ) -> tuple[float, float]:
    """A fix ``ne`` (north, east, m) carried ``dt`` seconds on with the motion over ground
    (``sog`` m/s, ``cog`` rad): the position between fixes."""
    return ne[0] + sog * math.cos(cog) * dt, ne[1] + sog * math.sin(cog) * dt


def check_latlon(lat_deg: float, lon_deg: float, where: str) -> None:
    """:class:`ConfigError` naming ``where`` unless ``-90 <= lat <= 90``, ``-180 <= lon <= 180``
    (finite numbers, degrees)."""
    if not (math.isfinite(lat_deg) and -90.0 <= lat_deg <= 90.0):
        raise ConfigError(f"{where}: latitude {lat_deg!r}: accepted -90 <= lat_deg <= 90")
    if not (math.isfinite(lon_deg) and -180.0 <= lon_deg <= 180.0):
        raise ConfigError(f"{where}: longitude {lon_deg!r}: accepted -180 <= lon_deg <= 180")


class LocalFrame:
    """Local tangent plane (north, east in metres) about an origin; ``pymap3d.geodetic2ned``.

    Examples
    --------
    >>> f = LocalFrame(60.0, 5.0)
    >>> n, e = f.to_ne(60.01, 5.0)
    >>> round(n), round(e)            # 0.01 deg of latitude at 60 N: 1114 m (WGS-84)
    (1114, 0)
    >>> [round(v, 9) for v in f.to_geodetic(n, e)]
    [60.01, 5.0]
    """

    def __init__(self, lat0_deg: float, lon0_deg: float):
        check_latlon(lat0_deg, lon0_deg, "local frame origin")
        if abs(lat0_deg) > 89.0:
            raise ConfigError(f"local frame origin latitude {lat0_deg:g}: accepted |lat| <= 89 "
                              "deg (north and east are undefined at the poles)")
        self.lat0_deg, self.lon0_deg = float(lat0_deg), float(lon0_deg)

    def to_ne(self, lat_deg: Any, lon_deg: Any) -> tuple[Any, Any]:
        """North and east (m) of geodetic positions (deg); floats or arrays."""
        n, e, _ = pymap3d.geodetic2ned(lat_deg, lon_deg, 0.0, self.lat0_deg, self.lon0_deg, 0.0)
        return _out(n), _out(e)

    def to_geodetic(self, north_m: Any, east_m: Any) -> tuple[Any, Any]:
        """``(lat_deg, lon_deg)`` of local positions (m), on the ellipsoid (height 0)."""
        d = 0.0 * np.asarray(north_m, dtype=float)
        # the inverse of to_ne: the point of the ellipsoid (height 0) below the plane's point,
        # found by moving down by the height (twice: ~1e-9 m at 30 km)
        for _ in range(3):
            lat, lon, h = pymap3d.ned2geodetic(north_m, east_m, d, self.lat0_deg,
                                               self.lon0_deg, 0.0)
            d = d + h
        return _out(lat), _out(lon)

    def __repr__(self) -> str:
        return f"LocalFrame({self.lat0_deg!r}, {self.lon0_deg!r})"


def _out(v: Any) -> Any:
    a = np.asarray(v, dtype=float)
    return float(a) if a.ndim == 0 else a
