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
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, DataError
from ..units import KNOT
from .geo import LocalFrame, check_latlon, geodesic

#: metres per nautical mile (the unit of RTZ radii and cross-track distances)
NM = 1852.0
#: the RTZ namespaces read and the schema versions each may declare (``version``, fixed by
#: each schema): the three of the schemas (1.0, 1.1, 1.2), the address of the schemas' page,
#: which route sets in use declare with any of the three (e.g. the Norwegian Coastal
#: Administration's, version 1.0), and the STM validation project's draft 2.0 (read by the
#: rules of 1.x with a warning, :data:`RTZ_DRAFT`); 1.0 is written
_ANY = ("1.0", "1.1", "1.2")
RTZ_NAMESPACES = {"http://www.cirm.org/RTZ/1/0": ("1.0",), "http://www.cirm.org/RTZ/1/1": ("1.1",),
                  "http://www.cirm.org/RTZ/1/2": ("1.2",), "https://cirm.org/rtz-xml-schemas": _ANY,
                  "http://cirm.org/rtz-xml-schemas": _ANY,
                  "https://www.cirm.org/rtz-xml-schemas": _ANY,
                  "http://www.cirm.org/rtz-xml-schemas": _ANY,
                  "http://www.cirm.org/RTZ/2/0": ("2.0",)}
#: the draft namespace of RTZ "2.0" (the STM validation project's 2016 proposal, exported by
#: ECDIS makers in its tests; superseded by RTZ 1.1/1.2): its waypoints, positions and legs
#: are those of 1.x, and its ``<routeInfo>`` may also hold ``<routeChangesHistory>``
RTZ_DRAFT = "http://www.cirm.org/RTZ/2/0"
#: the attributes each schema (1.0-1.2 and the 2.0 draft alike) defines for these elements;
#: another one (such as ``portXTD`` for ``portsideXTD``) is refused, as its value would be lost
RTZ_ATTRIBUTES = {
    "leg": ("starboardXTD", "portsideXTD", "safetyContour", "safetyDepth", "geometryType",
            "speedMin", "speedMax", "draughtForward", "draughtAft", "staticUKC", "dynamicUKC",
            "masthead", "legReport", "legInfo", "legNote1", "legNote2"),
    "waypoint": ("id", "revision", "name", "radius"),
    "defaultWaypoint": ("radius",),
    "position": ("lat", "lon"),
}
#: what the 2.0 draft adds to :data:`RTZ_ATTRIBUTES`
RTZ_DRAFT_ATTRIBUTES = {"defaultWaypoint": ("id",)}
#: the values of an RTZ leg's ``geometryType`` (the schemas' GeometryType)
RTZ_GEOMETRY = ("Loxodrome", "Orthodrome")
RTZ_WRITE_NS = "http://www.cirm.org/RTZ/1/0"
#: two consecutive waypoints closer than this (m) are duplicates
DUPLICATE_M = 1.0
#: the largest route file read (bytes): a route is a few kB (RTZ files are limited to 400 kB
#: by IEC 61174 Annex S)
MAX_FILE_BYTES = 4_000_000
#: CSV columns
CSV_COLUMNS = ("name", "lat_deg", "lon_deg", "radius_m", "xtd_m")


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


#: encodings expat reads itself; others declared in the XML declaration are decoded by Python
_EXPAT_ENCODINGS = ("utf-8", "utf8", "utf-16", "utf16", "iso-8859-1", "latin-1", "latin1",
                    "us-ascii", "ascii")


_DECLARATION = re.compile(rb'\s*<\?xml[^>]*?encoding\s*=\s*["\']([A-Za-z0-9._:-]+)["\']')


def _declared(data: bytes) -> str | None:
    """The encoding an XML declaration names (None without one)."""
    m = _DECLARATION.match(data)
    return m.group(1).decode() if m else None


def _xml_input(data: bytes, src: str) -> bytes | str:
    """What expat parses: the bytes (expat honours the declared encodings it knows and the
    byte-order marks), or for another declared encoding (windows-1252, ISO-8859-15, ...) the
    text decoded by Python (expat reads a str as what it is, whatever its declaration)."""
    import codecs
    if data[:3] == codecs.BOM_UTF8 or data[:2] in (codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE):
        return data
    m = _DECLARATION.match(data)
    if m is None or m.group(1).decode().lower() in _EXPAT_ENCODINGS:
        return data
    enc = m.group(1).decode()
    try:
        text = data.decode(enc)
    except LookupError:
        raise DataError(f"{src}:1: declared encoding {enc!r} is unknown") from None
    except UnicodeDecodeError as e:
        raise DataError(f"{src}: not {enc} text as declared (byte {e.start})") from None
    return text


def _parse_xml(data: bytes | str, src: str) -> tuple[ET.Element, dict[int, int]]:
    """The element tree of an XML file and the line of each element (for messages), built
    with expat in its declared encoding (no DTD or external entities are loaded)."""
    from xml.parsers import expat

    raw = _xml_input(data, src) if isinstance(data, bytes) else data
    p = expat.ParserCreate(namespace_separator="}")
    lines: dict[int, int] = {}
    stack: list[ET.Element] = []
    roots: list[ET.Element] = []

    def start(tag: str, attrs: dict) -> None:
        tag = "{" + tag if "}" in tag else tag
        # a namespaced attribute (xsi:type, ...) keeps its namespace: {ns}name, as in ET
        el = ET.Element(tag, {("{" + k if "}" in k else k): v for k, v in attrs.items()})
        lines[id(el)] = p.CurrentLineNumber
        (stack[-1].append(el) if stack else roots.append(el))
        stack.append(el)

    p.StartElementHandler = start
    p.EndElementHandler = lambda tag: stack.pop()
    try:
        p.Parse(raw, True)
    except expat.ExpatError as e:
        raise DataError(f"{src}:{e.lineno}: column {e.offset}: not well-formed XML "
                        f"({expat.ErrorString(e.code)})") from None
    return roots[0], lines


def _read_rtz(data: bytes | str, src: str, bundled: bool = False) -> Route:
    """One RTZ route.  The schema's rules that matter to a route are checked, each error
    naming its rule (:func:`_rtz_rules`); the ``routeName`` of a plain file should be its
    file name (a warning, :attr:`Route.warnings`, as a renamed file is still the route)."""
    root, lines = _parse_xml(data, src)
    ns, _, tag = root.tag[1:].partition("}") if root.tag.startswith("{") else ("", "", root.tag)
    if tag != "route" or ns not in RTZ_NAMESPACES:
        raise DataError(f"{src}:{lines.get(id(root), 1)}: root element <{tag}> in namespace "
                        f"{ns!r}: an RTZ file has <route> in one of {', '.join(RTZ_NAMESPACES)}")
    q = lambda name: f"{{{ns}}}{name}"
    at = lambda el: f"{src}:{lines.get(id(el), '?')}"
    version = root.get("version")
    if version not in RTZ_NAMESPACES[ns]:
        raise DataError(f"{at(root)}: <route version={version!r}>: the namespace {ns!r} "
                        f"declares version {' or '.join(RTZ_NAMESPACES[ns])} (RTZ schema: "
                        "attribute version, required, its value fixed by the schema)")
    info = root.find(q("routeInfo"))
    name = (info.get("routeName") if info is not None else None) or Path(src).stem
    warnings: list[str] = []
    if ns == RTZ_DRAFT:
        warnings.append(f"{at(root)}: RTZ {version} ({ns}) is the STM validation project's "
                        "draft, not a published schema; read by the rules of RTZ 1.x")
    stem = Path(src.rpartition("#")[2] if bundled else src).stem
    if info is not None and info.get("routeName") and info.get("routeName") != stem \
            and not bundled:
        warnings.append(f"{at(info)}: routeName {name!r} is not the file's name {stem!r} (RTZ: "
                        "the file name is the route name); the route is read as it is")
    wps_el = root.find(q("waypoints"))
    if wps_el is None:
        raise DataError(f"{at(root)}: <route> has no <waypoints> element")
    warnings += _rtz_rules(root, q, at)
    default = wps_el.find(q("defaultWaypoint"))
    d_radius = d_xtd = d_speed = None
    if default is not None:
        d_radius = _radius(default, at(default), "defaultWaypoint")
        d_xtd, d_speed = _rtz_leg(default.find(q("leg")), at, "defaultWaypoint")
    out: list[Waypoint] = []
    for el in wps_el.findall(q("waypoint")):
        wid = el.get("id")
        label = f"<waypoint id={wid!r}>"
        where = f"{at(el)}: {label}"
        pos = el.find(q("position"))
        if pos is None:
            raise DataError(f"{where}: no <position lat=... lon=...> element")
        lat = _number(pos.get("lat"), f"{at(pos)}: {label} <position>", "lat")
        lon = _number(pos.get("lon"), f"{at(pos)}: {label} <position>", "lon")
        if lat is None or lon is None:
            raise DataError(f"{at(pos)}: {label} <position>: needs both lat and lon")
        radius = _radius(el, where, label)
        xtd, speed = _rtz_leg(el.find(q("leg")), at, label)
        out.append(Waypoint(el.get("name") or str(wid), lat, lon,
                            d_radius if radius is None else radius,
                            d_xtd if xtd is None else xtd, d_speed if speed is None else speed,
                            where=where))
    return Route(name, tuple(out), src, tuple(warnings))


def _radius(el: ET.Element, where: str, label: str) -> float | None:
    """A waypoint's turn radius (m): None when absent or 0 (RTZ: radius >= 0; 0 is no radius
    of its own, the turn of the preset rate of turn)."""
    r = _number(el.get("radius"), where, f"{label} radius (NM)", NM)
    if r is not None and r < 0:
        raise DataError(f"{where}: radius {el.get('radius')!r} NM: accepted radius >= 0 (RTZ "
                        "schema: RadiusType)")
    return None if r == 0 else r


def _rtz_rules(root: ET.Element, q: Any, at: Any) -> list[str]:
    """The rules of the RTZ schemas (1.0-1.2) a route depends on, each error naming the rule:
    waypoint ``id`` required, a non-negative integer and unique; ``revision`` a non-negative
    integer; a leg's ``geometryType`` Loxodrome or Orthodrome; the waypoints', positions' and
    legs' attributes those of the schema (:data:`RTZ_ATTRIBUTES`); ``routeInfo`` holds only an
    ``extensions`` element (the 2.0 draft: also ``routeChangesHistory``) and its validity
    period does not stop before it starts; the schedules (:func:`_rtz_schedules`).  Returns
    the warnings: a validity period that stops when it starts (of no length)."""
    warnings = []
    info = root.find(q("routeInfo"))
    if info is not None:
        allowed = ("extensions", "routeChangesHistory") if root.tag == f"{{{RTZ_DRAFT}}}route" \
            else ("extensions",)
        for child in info:
            if child.tag not in [q(a) for a in allowed]:
                raise DataError(f"{at(child)}: <routeInfo> may hold only "
                                f"{' and '.join(f'<{a}>' for a in allowed)}, not "
                                f"<{child.tag.rpartition('}')[2]}> (RTZ schema: RouteInfo)")
        t0, t1 = (_datetime(info, k, at) for k in ("validityPeriodStart", "validityPeriodStop"))
        if t0 is not None and t1 is not None and t0 > t1:
            raise DataError(f"{at(info)}: validityPeriodStart {info.get('validityPeriodStart')}"
                            f" is after validityPeriodStop {info.get('validityPeriodStop')}")
        if t0 is not None and t0 == t1:
            warnings.append(f"{at(info)}: validityPeriodStart and validityPeriodStop are both "
                            f"{info.get('validityPeriodStart')}: a validity period of no length")
    _rtz_attributes(root, q, at)
    ids: dict[int, Any] = {}
    wps = root.find(q("waypoints"))
    assert wps is not None
    for i, el in enumerate(wps.findall(q("waypoint"))):
        where = f"{at(el)}: <waypoint> #{i + 1}"
        wid = _nonneg_int(el, "id", where, required=True)
        assert wid is not None
        if wid in ids:
            raise DataError(f"{where}: id {el.get('id')!r} already used by the waypoint at line "
                            f"{ids[wid]}; waypoint ids must be unique (RTZ: unique waypoint "
                            "identifier)")
        ids[wid] = at(el).rpartition(":")[2]
        _nonneg_int(el, "revision", where)
    for leg in root.iter(q("leg")):
        g = leg.get("geometryType")
        if g is not None and g not in RTZ_GEOMETRY:
            raise DataError(f"{at(leg)}: <leg geometryType={g!r}>: accepted "
                            f"{' or '.join(RTZ_GEOMETRY)} (RTZ schema: GeometryType)")
    _rtz_schedules(root, q, at, list(ids))
    return warnings


def _rtz_attributes(root: ET.Element, q: Any, at: Any) -> None:
    """Every attribute (in no namespace) of a waypoint, default waypoint, position or leg is
    one its schema defines (:data:`RTZ_ATTRIBUTES`)."""
    wps = root.find(q("waypoints"))
    if wps is None:
        return
    draft = root.tag == f"{{{RTZ_DRAFT}}}route"
    for el in wps.iter():
        tag = el.tag.rpartition("}")[2]
        known = RTZ_ATTRIBUTES.get(tag)
        if known is None or el.tag != q(tag):
            continue
        known = known + RTZ_DRAFT_ATTRIBUTES.get(tag, ()) if draft else known
        for key in el.attrib:
            if not key.startswith("{") and key not in known:
                raise DataError(f"{at(el)}: <{tag} {key}={el.get(key)!r}>: the RTZ schema "
                                f"defines no attribute {key!r} of <{tag}> (accepted: "
                                f"{', '.join(known)}); its value would be lost")


def _nonneg_int(el: ET.Element, key: str, where: str, required: bool = False) -> int | None:
    v = el.get(key)
    if v is None:
        if required:
            raise DataError(f"{where}: attribute {key} missing (RTZ schema: required "
                            "nonNegativeInteger)")
        return None
    s = v.strip()
    if not (s.lstrip("+").isdigit()):
        raise DataError(f"{where}: {key} {v!r}: must be an integer >= 0 (RTZ schema: "
                        "nonNegativeInteger)")
    return int(s)


def _datetime(el: ET.Element, key: str, at: Any) -> Any:
    """An ``xsd:dateTime`` attribute as an aware datetime (UTC without a zone), or None."""
    import datetime as dt
    v = el.get(key)
    if v is None:
        return None
    try:
        t = dt.datetime.fromisoformat(v.strip().replace("Z", "+00:00"))
    except ValueError:
        raise DataError(f"{at(el)}: {key} {v!r}: not a date and time (RTZ schema: xsd:dateTime, "
                        "e.g. 2020-02-18T00:00:00Z)") from None
    return t if t.tzinfo is not None else t.replace(tzinfo=dt.timezone.utc)


def _rtz_schedules(root: ET.Element, q: Any, at: Any, ids: list[int]) -> None:
    """Each schedule element names a waypoint of the route (``waypointId``), its times are
    ``xsd:dateTime``, its directions ``0 <= deg < 360`` and speeds ``>= 0`` (CourseType,
    SpeedType); in each manual or calculated schedule, taken in the route's order, no time
    comes before one at an earlier waypoint (a departure after the next arrival)."""
    order = {w: k for k, w in enumerate(ids)}
    for sched in root.iter(q("schedule")):
        for part in [c for c in sched if c.tag in (q("manual"), q("calculated"))]:
            rows = []
            for el in part.findall(q("scheduleElement")):
                wid = _nonneg_int(el, "waypointId", f"{at(el)}: <scheduleElement>",
                                  required=True)
                if wid not in order:
                    raise DataError(f"{at(el)}: <scheduleElement waypointId="
                                    f"{el.get('waypointId')!r}>: no waypoint of the route has "
                                    "that id (RTZ: waypointId refers to a waypoint)")
                for k in ("windDirection", "currentDirection"):
                    v = _number(el.get(k), at(el), k)
                    if v is not None and not 0.0 <= v < 360.0:
                        raise DataError(f"{at(el)}: {k} {el.get(k)!r}: accepted 0 <= deg < 360 "
                                        "(RTZ schema: CourseType)")
                for k in ("speed", "windSpeed", "currentSpeed"):
                    v = _number(el.get(k), at(el), k)
                    if v is not None and v < 0:
                        raise DataError(f"{at(el)}: {k} {el.get(k)!r}: accepted >= 0 (RTZ "
                                        "schema: SpeedType)")
                times = [_datetime(el, k, at) for k in ("eta", "etd")]
                rows.append((order[wid], el, [t for t in times if t is not None]))
            rows.sort(key=lambda r: r[0])
            last = None
            for _, el, times in rows:
                for t in times:
                    if last is not None and t < last[0]:
                        raise DataError(
                            f"{at(el)}: <scheduleElement waypointId={el.get('waypointId')!r}> "
                            f"at {t.isoformat()} is before {last[0].isoformat()} at waypoint "
                            f"{last[1].get('waypointId')!r} earlier on the route (RTZ schedule:"
                            " times in route order)")
                    last = (t, el) if last is None or t >= last[0] else last


def _rtz_leg(leg: ET.Element | None, at: Any, label: str) -> tuple[Any, Any]:
    """``(xtd_m, speed)`` of an RTZ ``<leg>`` (the smaller XTD; speedMax in knots)."""
    if leg is None:
        return None, None
    where = f"{at(leg)}: {label} <leg>"
    xs = [_number(leg.get(k), where, f"{k} (NM)", NM) for k in ("starboardXTD", "portsideXTD")]
    for k, x in zip(("starboardXTD", "portsideXTD"), xs):
        if x is not None and x < 0:
            raise DataError(f"{where}: {k} {leg.get(k)!r} NM: accepted >= 0 (RTZ schema: "
                            "LengthType)")
    # 0 (the schema allows it) is no limit of the leg's own: the preset one applies
    given = [x for x in xs if x is not None and x > 0]
    speed = _number(leg.get("speedMax"), where, "speedMax (kn)", KNOT)
    return (min(given) if given else None), speed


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
