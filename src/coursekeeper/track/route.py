"""Routes: waypoints read from RTZ (IEC 61174), GPX and CSV files, written as RTZ.

A :class:`Route` is geodetic (degrees) as the files are; :meth:`Route.ne` gives its waypoints
in the local north-east plane of :mod:`.geo` (origin: the first waypoint), where the guidance
works.  Each waypoint keeps where it came from (``where``: file, line or element) so that any
later error (a leg shorter than its turns, a radius the ship cannot make) names it.

File formats
------------
* **RTZ** (IEC 61174:2015 Annex S, the ECDIS route exchange format; schema versions 1.0, 1.1
  and 1.2 read, 1.0 written): ``<waypoint id name radius>`` with ``<position lat lon>`` and
  ``<leg starboardXTD portsideXTD speedMax>``; the radius and the cross-track distances are
  in nautical miles, speeds in knots (the schema's units).  A ``<leg>`` describes the leg that
  *ends* at its waypoint (the first waypoint's leg has no effect); ``<defaultWaypoint>`` gives
  the defaults.  The cross-track limit kept is the smaller of the starboard and port ones.
* **GPX** 1.0/1.1 (read with ``gpxpy``): the first ``<rte>``'s points, else the ``<wpt>``
  points in file order; no radius or limit (the guidance's defaults apply).
* **CSV**: a header line ``name,lat_deg,lon_deg[,radius_m][,xtd_m]`` (those column names, in
  any order; ``#`` starts a comment line), then one waypoint per line; empty optional cells
  take the defaults.

Every error is a :class:`~coursekeeper.errors.DataError` naming the file, the line (CSV, XML
syntax) or element (RTZ, GPX) and the value.
"""
from __future__ import annotations

import csv
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..errors import ConfigError, DataError
from ..units import KNOT
from .rtz import (  # noqa: F401  (re-exported: importable here as before)
    RTZ_ATTRIBUTES,
    RTZ_DRAFT,
    RTZ_DRAFT_ATTRIBUTES,
    RTZ_GEOMETRY,
    RTZ_NAMESPACES,
    _read_rtz,
)
from .waypoints import (  # noqa: F401  (re-exported: importable here as before)
    NM,
    Route,
    Waypoint,
    _number,
    check_route,
    leg_lengths,
)
from .xml_input import _declared, _xml_input

#: the namespace of the RTZ files written (schema 1.0)
RTZ_WRITE_NS = "http://www.cirm.org/RTZ/1/0"
#: the largest route file read (bytes): a route is a few kB (RTZ files are limited to 400 kB
#: by IEC 61174 Annex S)
MAX_FILE_BYTES = 4_000_000
#: CSV columns
CSV_COLUMNS = ("name", "lat_deg", "lon_deg", "radius_m", "xtd_m")


# ---- reading ------------------------------------------------------------------------------
def read_route(path: Any, name: str | None = None) -> Route:
    """The route of a ``.rtz``, ``.rtzp``, ``.gpx`` or ``.csv`` file (by its extension).

    An RTZ file may be a ZIP bundle of several routes (as route sets are published; an
    ``.rtzp`` is one route with its attachments): ``name`` (or ``FILE#NAME``) chooses the route
    by its ``routeName`` or its file name in the bundle, exactly or as the only one that begins
    with it; a bundle of one route needs none.

    Raises :class:`ConfigError` for an unknown extension or a missing file, and
    :class:`DataError` naming the file, line/element and value for bad content.
    """
    p, name = _split_name(path, name)
    ext = p.suffix.lower()
    readers: dict[str, Any] = {".rtz": _read_rtz, ".rtzp": _read_rtz, ".gpx": _read_gpx,
                               ".csv": _read_csv}
    if ext not in readers:
        raise ConfigError(f"route file {str(p)!r}: unknown extension {ext or '(none)'!r}; "
                          "accepted .rtz, .rtzp, .gpx, .csv")
    data = _read_bytes(p)
    if ext in (".rtz", ".rtzp") and data[:4] == b"PK\x03\x04":
        return _from_bundle(data, str(p), name)
    if name is not None:
        raise DataError(f"{p}: route {name!r} asked for, but the file is one route, not a "
                        "bundle")
    if ext == ".csv":
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as e:
            raise DataError(f"{p}: not UTF-8 text (byte {e.start})") from None
        return _read_csv(text, str(p))
    return readers[ext](data, str(p))


def route_names(path: Any) -> list[str]:
    """The ``routeName`` of every route in an RTZ file or bundle (one for a plain file)."""
    p, _ = _split_name(path, None)
    data = _read_bytes(p)
    if data[:4] == b"PK\x03\x04":
        return [_rtz_name(m, d) for m, d in _bundle_members(data, str(p))]
    return [_read_rtz(data, str(p)).name]


def _split_name(path: Any, name: str | None) -> tuple[Path, str | None]:
    """``FILE#NAME`` (when no file of the whole name exists) into the file and the name."""
    s = str(path)
    if name is None and "#" in s and not Path(s).exists():
        s, _, name = s.rpartition("#")
    return Path(s), name


def _read_bytes(p: Path) -> bytes:
    try:
        size = p.stat().st_size
    except OSError as e:
        raise ConfigError(f"route file {str(p)!r}: cannot be read ({e.strerror})") from None
    if size > MAX_FILE_BYTES:
        raise DataError(f"{p}: {size} bytes; a route file may have at most {MAX_FILE_BYTES}")
    return p.read_bytes()


def _bundle_members(data: bytes, src: str) -> list[tuple[str, bytes]]:
    """``(member name, bytes)`` of each ``.rtz`` inside a ZIP bundle."""
    import io
    import zipfile
    try:
        z = zipfile.ZipFile(io.BytesIO(data))
        infos = [i for i in z.infolist() if i.filename.lower().endswith(".rtz")]
        if sum(i.file_size for i in infos) > MAX_FILE_BYTES:
            raise DataError(f"{src}: the routes in the bundle unpack to more than "
                            f"{MAX_FILE_BYTES} bytes")
        out = [(i.filename, z.read(i)) for i in infos]
    except (zipfile.BadZipFile, OSError, EOFError, RuntimeError) as e:
        raise DataError(f"{src}: not a readable ZIP bundle ({e})") from None
    if not out:
        raise DataError(f"{src}: a ZIP bundle without any .rtz file")
    return out


def _rtz_name(member: str, data: bytes) -> str:
    """A bundle member's ``routeName`` (its file name without one)."""
    m = re.search(rb'routeName\s*=\s*"([^"]*)"', data[:4000])
    stem = Path(member).stem
    return m.group(1).decode("utf-8", "replace") if m and m.group(1) else stem


def _from_bundle(data: bytes, src: str, name: str | None) -> Route:
    members = _bundle_members(data, src)
    keys = [(m, d, _rtz_name(m, d)) for m, d in members]
    if name is None:
        pick = keys
    else:
        pick = [k for k in keys if name in (k[2], Path(k[0]).stem, k[0])]
        if not pick:
            pick = [k for k in keys if k[2].startswith(name) or Path(k[0]).stem.startswith(name)]
    if len(pick) != 1:
        names = ", ".join(k[2] for k in keys)
        why = (f"holds {len(keys)} routes; choose one with FILE#NAME" if name is None else
               f"has {'no' if not pick else str(len(pick))} route(s) named {name!r}")
        raise DataError(f"{src}: the bundle {why} (its routes: {names})")
    member, d, _ = pick[0]
    return _read_rtz(d, f"{src}#{member}", bundled=True)


def _read_gpx(data: bytes, src: str) -> Route:
    import gpxpy
    import gpxpy.gpx
    raw = _xml_input(data, src)
    if isinstance(raw, bytes):  # an encoding expat knows, or none declared: decode it here
        enc = _declared(raw) or "utf-8"
        enc = "utf-8-sig" if enc.lower().replace("-", "").replace("_", "") == "utf8" else enc
        try:
            raw = raw.decode(enc)
        except UnicodeDecodeError as e:
            raise DataError(f"{src}: not {enc} text as declared (byte {e.start})") from None
    try:
        g = gpxpy.parse(raw)
    except (gpxpy.gpx.GPXException, ValueError) as e:
        raise DataError(f"{src}: not a readable GPX file ({e})") from None
    pts: list[Any]
    if g.routes and g.routes[0].points:
        pts, kind, name = list(g.routes[0].points), "<rtept>", g.routes[0].name
    elif g.waypoints:
        pts, kind, name = list(g.waypoints), "<wpt>", g.name
    else:
        raise DataError(f"{src}: no <rte> with points and no <wpt>: nothing to follow")
    wps = []
    for i, p in enumerate(pts):
        where = f"{src}: {kind} #{i + 1}"
        for what, v in (("lat", p.latitude), ("lon", p.longitude)):
            if v is None or not math.isfinite(float(v)):
                raise DataError(f"{where}: {what} {v!r}: not a finite number")
        wps.append(Waypoint(p.name or f"WP{i + 1}", float(p.latitude), float(p.longitude),
                            where=where))
    return Route(name or Path(src).stem, tuple(wps), src)


def _read_csv(text: str, src: str) -> Route:
    rows = [(i + 1, line) for i, line in enumerate(text.splitlines())
            if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise DataError(f"{src}: empty; expected a header {','.join(CSV_COLUMNS)} and waypoints")
    hline, header = rows[0]
    cols = [c.strip() for c in next(csv.reader([header]))]
    unknown = [c for c in cols if c not in CSV_COLUMNS]
    missing = [c for c in CSV_COLUMNS[:3] if c not in cols]
    if unknown or missing or len(set(cols)) != len(cols):
        raise DataError(f"{src}:{hline}: header {header.strip()!r}: accepted columns "
                        f"{', '.join(CSV_COLUMNS)} (name, lat_deg, lon_deg required, each once)")
    wps: list[Waypoint] = []
    for ln, line in rows[1:]:
        cells = [c.strip() for c in next(csv.reader([line]))]
        where = f"{src}:{ln}"
        if len(cells) != len(cols):
            raise DataError(f"{where}: {len(cells)} fields, the header has {len(cols)}")
        row = dict(zip(cols, cells))
        lat = _number(row["lat_deg"], where, "lat_deg")
        lon = _number(row["lon_deg"], where, "lon_deg")
        if lat is None or lon is None:
            raise DataError(f"{where}: lat_deg and lon_deg are required")
        wps.append(Waypoint(row["name"] or f"WP{len(wps) + 1}", lat, lon,
                            _number(row.get("radius_m"), where, "radius_m"),
                            _number(row.get("xtd_m"), where, "xtd_m"), where=where))
    return Route(Path(src).stem, tuple(wps), src)


# ---- writing ------------------------------------------------------------------------------
def write_rtz(route: Route, path: Any) -> None:
    """Write ``route`` as RTZ schema 1.0 (radius and cross-track limits in NM, speed in kn;
    the same limit to starboard and port)."""
    ET.register_namespace("", RTZ_WRITE_NS)
    q = lambda name: f"{{{RTZ_WRITE_NS}}}{name}"
    root = ET.Element(q("route"), {"version": "1.0"})
    ET.SubElement(root, q("routeInfo"), {"routeName": route.name})
    wps = ET.SubElement(root, q("waypoints"))
    for i, w in enumerate(route.waypoints):
        attrs = {"id": str(i + 1), "name": w.name}
        if w.radius_m is not None:
            attrs["radius"] = _g(w.radius_m / NM)
        el = ET.SubElement(wps, q("waypoint"), attrs)
        ET.SubElement(el, q("position"), {"lat": f"{w.lat_deg:.10f}",
                                          "lon": f"{w.lon_deg:.10f}"})
        leg = {}
        if w.xtd_m is not None:
            leg["starboardXTD"] = leg["portsideXTD"] = _g(w.xtd_m / NM)
        if w.speed is not None:
            leg["speedMax"] = _g(w.speed / KNOT)
        if leg:
            ET.SubElement(el, q("leg"), leg)
    ET.indent(root)
    Path(path).write_text('<?xml version="1.0" encoding="UTF-8"?>\n'
                          + ET.tostring(root, encoding="unicode") + "\n", encoding="utf-8")


def _g(v: float) -> str:
    """A decimal for the file (no exponent: xsd:decimal), 15 decimals."""
    s = f"{v:.15f}".rstrip("0")
    return s + "0" if s.endswith(".") else s


def with_defaults(route: Route, radius_m: float | None = None,
                  xtd_m: float | None = None) -> Route:
    """The route with missing radii and cross-track limits set to these values."""
    wps = tuple(replace(w, radius_m=w.radius_m if w.radius_m is not None else radius_m,
                        xtd_m=w.xtd_m if w.xtd_m is not None else xtd_m)
                for w in route.waypoints)
    return replace(route, waypoints=wps)
