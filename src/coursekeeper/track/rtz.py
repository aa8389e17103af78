"""RTZ routes (IEC 61174:2015 Annex S, the ECDIS route exchange format; schema versions 1.0, 1.1
and 1.2, and the STM draft 2.0 by the rules of 1.x): the namespaces and attributes read, and
the reader of one route file's element tree into a :class:`~.waypoints.Route` (waypoints,
legs, their defaults and schedules), each error a :class:`~coursekeeper.errors.DataError`
naming the file, element and line.  :mod:`coursekeeper.track.route` reads the files (and
writes RTZ 1.0).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from ..errors import DataError
from ..units import KNOT
from .waypoints import NM, Route, Waypoint, _number
from .xml_input import _parse_xml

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
