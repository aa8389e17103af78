"""Real route files (tests/data/routes, their sources and licences in its README.md): every
one loads with its waypoint count and first and last positions as a plain ElementTree /
zipfile read of the same file gives them; the RTZ project's error samples are refused with
the rule named; bundles, radius 0 and declared encodings; leg lengths and courses on the
ellipsoid against an independent geodesic (Vincenty's, pymap3d)."""
import math
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from pymap3d.vincenty import vdist, vreckon

from coursekeeper.errors import DataError
from coursekeeper.models import get_ship
from coursekeeper.track.guidance import TrackGuidance
from coursekeeper.track.route import NM, Route, Waypoint, read_route, route_names

DATA = Path(__file__).resolve().parent / "data" / "routes"
#: the folders of real RTZ routes that load, one producer each; the first four under a
#: licence their source states (README.md), the last two copied from repositories that state
#: none (not counted towards the corpus's target)
LICENSED_RTZ_DIRS = ("rtz-project", "stm-vis", "transas-stm", "furuno-feret")
UNCONFIRMED_RTZ_DIRS = ("nca", "furuno-stm")
RTZ_DIRS = LICENSED_RTZ_DIRS + UNCONFIRMED_RTZ_DIRS
GPX_DIRS = ("gpxpy", "opencpn")


def _local(tag):
    return tag.rpartition("}")[2]


def _rtz_plain(data):
    """(routeName, [(lat, lon)]) by a plain ElementTree read."""
    root = ET.fromstring(data)
    info = [e for e in root if _local(e.tag) == "routeInfo"]
    wps = [e for e in root.iter() if _local(e.tag) == "waypoint"]
    pos = [next(float(c.get("lat")) for c in w if _local(c.tag) == "position") for w in wps]
    lon = [next(float(c.get("lon")) for c in w if _local(c.tag) == "position") for w in wps]
    return info[0].get("routeName"), list(zip(pos, lon))


def _gpx_plain(path):
    root = ET.parse(path).getroot()
    rte = [e for e in root if _local(e.tag) == "rte"]
    pts = [e for e in rte[0] if _local(e.tag) == "rtept"] if rte else []
    if not pts:
        pts = [e for e in root if _local(e.tag) == "wpt"]
    return [(float(e.get("lat")), float(e.get("lon"))) for e in pts]


def _rtz_cases():
    out = []
    for d in RTZ_DIRS:
        for f in sorted((DATA / d).glob("*.rtz*")):
            data = f.read_bytes()
            if data[:2] == b"PK":
                z = zipfile.ZipFile(f)
                for m in z.namelist():
                    if m.endswith(".rtz"):
                        out.append((d, f, m, *_rtz_plain(z.read(m))))
            else:
                out.append((d, f, None, *_rtz_plain(data)))
    return out


RTZ_CASES = _rtz_cases()


def test_the_corpus_is_large_enough_and_every_file_has_its_source():
    # the target (issue 21) counted on the routes under a stated licence only
    licensed = [c for c in RTZ_CASES if c[0] in LICENSED_RTZ_DIRS]
    assert len(licensed) == 23 and {c[0] for c in licensed} == set(LICENSED_RTZ_DIRS)
    assert len(RTZ_CASES) == 23 + 34 + 2                  # with the unconfirmed folders
    gpx = [f for d in GPX_DIRS for f in (DATA / d).glob("*.gpx")]
    assert len(gpx) >= 5 and len({f.parent for f in gpx}) >= 2
    readme = (DATA / "README.md").read_text()
    for f in DATA.glob("*/*"):
        if f.suffix.lower() in (".rtz", ".rtzp", ".gpx"):
            assert f.name in readme, f"{f} has no source in tests/data/routes/README.md"
    # each folder's row names a licence, and the licence text is shipped where one is stated
    for d in (*RTZ_DIRS, "rtz-project-errors", "stm-vis-errors", "furuno-feret-errors",
              *GPX_DIRS):
        row = next(line for line in readme.splitlines() if line.startswith(f"| `{d}/`"))
        assert re.search(r"licen[cs]e|License", row, re.I), d
    assert "GNU GENERAL PUBLIC LICENSE\n                       Version 3" in \
        (DATA / "stm-vis" / "LICENSE").read_text()
    assert "MIT License" in (DATA / "rtz-project" / "LICENSE").read_text()
    assert "Apache License\n                           Version 2.0" in \
        (DATA / "furuno-feret" / "LICENSE").read_text()


#: the routes added for issue 21's last point, as a plain ElementTree read of each file gives
#: them (count, first and last position as written), pinned so that a changed file shows
NEW_ROUTES = {
    "stm-vis/RTZ_v1.0_STM_normative-1.rtz": (3, (53.0492, 8.87731), (53.5123, 8.11998)),
    "stm-vis/RTZ_v1.0_mini-1.rtz": (2, (53.5123, 8.11998), (53.0492, 8.87731)),
    "stm-vis/RTZ_v2.0_STM_mini-1.rtz": (2, (53.5123, 8.11998), (53.0492, 8.87731)),
    "stm-vis/v1.0_Test-0001_status4.rtz": (3, (53.0492, 8.87731), (53.5123, 8.11998)),
    "transas-stm/RTZ_Gbg_Great_Baelt_Bornholm_10_13_m_draft_RC_MOD.rtz":
        (39, (57.58508878, 11.64864817), (55.39227907, 14.64519445)),
    "furuno-feret/Route_2.rtz": (11, (-16.485, -151.763333), (-17.532667, -149.5775)),
    "furuno-feret/route.rtz": (7, (-9.812667, -139.035883), (-9.756167, -138.878833)),
}


@pytest.mark.parametrize("rel", NEW_ROUTES)
def test_the_stm_and_transas_routes_load_as_pinned(rel):
    n, first, last = NEW_ROUTES[rel]
    _, pts = _rtz_plain((DATA / rel).read_bytes())
    assert (len(pts), pts[0], pts[-1]) == (n, first, last)
    r = read_route(DATA / rel)
    assert len(r.waypoints) == n
    assert (r.waypoints[0].lat_deg, r.waypoints[0].lon_deg) == first
    assert (r.waypoints[-1].lat_deg, r.waypoints[-1].lon_deg) == last


@pytest.mark.parametrize("case", RTZ_CASES, ids=lambda c: f"{c[1].name}#{c[2] or ''}")
def test_every_real_rtz_route_loads_as_the_file_says(case):
    _, f, member, name, pts = case
    names = route_names(f)
    r = read_route(f, name if len(names) > 1 else None)
    assert r.name == name
    assert len(r.waypoints) == len(pts)
    for w, (lat, lon) in ((r.waypoints[0], pts[0]), (r.waypoints[-1], pts[-1])):
        assert (w.lat_deg, w.lon_deg) == (lat, lon)
    assert name in names


@pytest.mark.parametrize("f", [f for d in GPX_DIRS for f in sorted((DATA / d).glob("*.gpx"))],
                         ids=lambda f: f.name)
def test_every_real_gpx_route_loads_as_the_file_says(f):
    pts = _gpx_plain(f)
    r = read_route(f)
    assert len(r.waypoints) == len(pts)
    assert (r.waypoints[0].lat_deg, r.waypoints[0].lon_deg) == pts[0]
    assert (r.waypoints[-1].lat_deg, r.waypoints[-1].lon_deg) == pts[-1]


@pytest.mark.parametrize("name, rule", [
    ("DuplicateWaypointIdError", "waypoint ids must be unique"),
    ("MissingWaypointIdError", "attribute id missing (RTZ schema: required"),
    ("NegativeRevisionError", "revision '-1': must be an integer >= 0 (RTZ schema: "
                              "nonNegativeInteger)"),
    ("GeometryTypeError", "'GreatCircle'>: accepted Loxodrome or Orthodrome (RTZ schema: "
                          "GeometryType)"),
    ("NonsenseGeometryTypeError", "'Nonsense'>: accepted Loxodrome or Orthodrome"),
    ("ScheduleError", "is before 2020-02-28T00:00:00+00:00 at waypoint '11' earlier on the "
                      "route (RTZ schedule: times in route order)"),
    ("EsotericRouteInfoError", "may hold only <extensions>, not <extension>"),
    ("EsotericScheduleError", "windDirection '370': accepted 0 <= deg < 360 (RTZ schema: "
                              "CourseType)"),
])
def test_the_rtz_projects_error_samples_are_refused_with_the_rule_named(name, rule):
    f = DATA / "rtz-project-errors" / f"{name}.rtz"
    with pytest.raises(DataError) as e:
        read_route(f)
    assert rule in str(e.value) and str(f) in str(e.value)
    assert re.search(rf"{re.escape(str(f))}:\d+:", str(e.value))   # and the line


@pytest.mark.parametrize("name, line, rule", [
    # the Transas export in the 2.0 draft: read past its namespace, its <routeChangesHistory>
    # and its defaultWaypoint id, refused for its calculated schedule (waypoint 4's eta on
    # 21 October 01:21, before waypoint 3's 19:17 that day)
    ("around_grand_bahama_ex", 182, "at 2016-10-21T01:21:00+00:00 is before "
                                    "2016-10-21T19:17:00+00:00 at waypoint '3' earlier on the "
                                    "route (RTZ schedule: times in route order)"),
    ("rtz_route_stm", 79, "at 2002-11-17T08:25:00+00:00 is before 2016-09-25T16:07:00+00:00 at "
                          "waypoint '45' earlier on the route (RTZ schedule: times in route "
                          "order)"),
    ("v1.0_Test-0001_Optimised_route", 2, "<route version='1.1'>: the namespace "
                                          "'http://www.cirm.org/RTZ/1/0' declares version 1.0 "
                                          "(RTZ schema: attribute version, required, its value "
                                          "fixed by the schema)"),
    ("v1.0_Test-0001_status2_to_be_optimised", 11, "<leg portXTD='0.1'>: the RTZ schema "
                                                   "defines no attribute 'portXTD' of <leg>"),
    ("v1.0_Test-0001_status3_to_be_cross-checked", 10, "the RTZ schema defines no attribute "
                                                       "'portXTD' of <leg>"),
    ("v1.0_Test-0001_status7", 10, "no attribute 'portXTD' of <leg> (accepted: starboardXTD, "
                                   "portsideXTD, "),
])
def test_the_stm_test_files_that_break_a_rule_are_refused_with_it_named(name, line, rule):
    f = DATA / "stm-vis-errors" / f"{name}.rtz"
    with pytest.raises(DataError) as e:
        read_route(f)
    assert f"{f}:{line}: " in str(e.value) and rule in str(e.value)


def test_a_furuno_route_of_two_waypoints_at_one_place_is_refused():
    f = DATA / "furuno-feret-errors" / "Route_1.rtz"
    with pytest.raises(DataError, match=re.escape(
            f"{f}:19: <waypoint id='2'>: waypoint 'wp2' duplicates the previous one 'wp1' "
            f"({f}:15: <waypoint id='1'>): 0 m apart (legs must be >= 1 m)")):
        read_route(f)


def _with(tmp_path, rel, name, *subs):
    """A copy of a corpus file with text replaced (each replacement must change it)."""
    text = (DATA / rel).read_text(encoding="utf-8")
    for a, b in subs:
        assert a in text, a
        text = text.replace(a, b)
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_the_rtz_2_0_draft_is_read_by_the_1x_rules_with_a_warning(tmp_path):
    r = read_route(DATA / "stm-vis" / "RTZ_v2.0_STM_mini-1.rtz")
    assert r.name == "Test-Mini STM-1"
    assert "RTZ 2.0 (http://www.cirm.org/RTZ/2/0) is the STM validation project's draft" \
        in r.warnings[0] and "is not the file's name" in r.warnings[1] and len(r.warnings) == 2
    assert not any("draft" in w for w in read_route(DATA / "stm-vis" /
                                                    "RTZ_v1.0_mini-1.rtz").warnings)
    # the Transas draft export, its schedule mended (21 -> 22 October): it loads, with its
    # <routeChangesHistory> and its defaultWaypoint id
    src = "stm-vis-errors/around_grand_bahama_ex.rtz"
    ok = _with(tmp_path, src, "Around Grand Bahama.rtz",
               ('eta="2016-10-21T01:21:00Z"\n                    etd="2016-10-21T03:56:00Z"',
                'eta="2016-10-22T01:21:00Z"\n                    etd="2016-10-22T03:56:00Z"'))
    b = read_route(ok)
    assert len(b.waypoints) == 8 and b.warnings[0].endswith("read by the rules of RTZ 1.x")
    assert b.waypoints[1].radius_m == pytest.approx(1.17 * NM)
    assert len(b.warnings) == 1                           # named as its route
    # what only the draft allows is refused in the 1.1 namespace, each rule named
    as11 = ('xmlns="http://www.cirm.org/RTZ/2/0" version="2.0"',
            'xmlns="http://www.cirm.org/RTZ/1/1" version="1.1"')
    p = _with(tmp_path, src, "a.rtz", as11)
    with pytest.raises(DataError, match=r"a.rtz:24: <routeInfo> may hold only <extensions>, not "
                                        r"<routeChangesHistory> \(RTZ schema: RouteInfo\)"):
        read_route(p)
    no_history = (as11, ("<routeChangesHistory>", "<!--"), ("</routeChangesHistory>", "-->"))
    with pytest.raises(DataError, match=r"<defaultWaypoint id='8'>: the RTZ schema defines no "
                                        r"attribute 'id' of <defaultWaypoint> \(accepted: "
                                        r"radius\)"):
        read_route(_with(tmp_path, src, "b.rtz", *no_history))
    with pytest.raises(DataError, match="declares version 2.0"):
        read_route(_with(tmp_path, "stm-vis/RTZ_v2.0_STM_mini-1.rtz", "c.rtz",
                         ('version="2.0"', 'version="1.0"')))
    with pytest.raises(DataError, match="declares version 1.0"):
        read_route(_with(tmp_path, "stm-vis/RTZ_v1.0_mini-1.rtz", "d.rtz",
                         ('version="1.0" xmlns', 'version="2.0" xmlns')))


def test_attributes_the_schema_does_not_define_are_refused(tmp_path):
    base = "rtz-project/12SimpleLegExtension.rtz"
    assert read_route(DATA / base).name == "12SimpleLegExtension"
    for sub, rule in [
            (('<waypoint id="43" revision="0">', '<waypoint id="43" revision="0" radious="1">'),
             "<waypoint radious='1'>: the RTZ schema defines no attribute 'radious' of "
             "<waypoint> (accepted: id, revision, name, radius)"),
            (('lon="150.38398333"/>', 'lon="150.38398333" alt="3"/>'),
             "defines no attribute 'alt' of <position> (accepted: lat, lon)"),
            (("<leg>", '<leg portXTD="0.2">'), "no attribute 'portXTD' of <leg>"),
            (("<waypoints>", '<waypoints><defaultWaypoint radius="0.5" xtd="1"/>'),
             "no attribute 'xtd' of <defaultWaypoint> (accepted: radius)")]:
        with pytest.raises(DataError, match=re.escape(rule)):
            read_route(_with(tmp_path, base, "12SimpleLegExtension.rtz", sub))
    # an attribute in another namespace, and an extension's own elements, are not the schema's
    ok = _with(tmp_path, base, "12SimpleLegExtension.rtz",
               ("<leg>", '<leg xsi:type="x" geometryType="Orthodrome">'),
               ('<proprietary att=', '<leg xmlns="urn:other" portXTD="1"/><proprietary att='))
    assert read_route(ok).waypoints == read_route(DATA / base).waypoints


def test_a_validity_period_of_no_length_is_a_warning(tmp_path):
    f = DATA / "stm-vis" / "v1.0_Test-0001_status4.rtz"
    w = read_route(f).warnings
    assert "validityPeriodStart and validityPeriodStop are both 2016-12-22T13:06:00Z: a " \
        "validity period of no length" in w[1] and f"{f}:3: " in w[1] and len(w) == 2
    later = _with(tmp_path, "stm-vis/v1.0_Test-0001_status4.rtz", "Test-0001.rtz",
                  ('validityPeriodStop="2016-12-22T13:06:00Z"',
                   'validityPeriodStop="2016-12-22T13:06:01Z"'))
    assert read_route(later).warnings == ()


def test_a_route_name_that_is_not_the_file_name_is_a_warning_not_a_refusal():
    r = read_route(DATA / "rtz-project-errors" / "RouteNameDoesNotMatchFilenameError.rtz")
    assert len(r.warnings) == 1 and "'RouteNameDoesMatchFilename' is not the file's name " \
        "'RouteNameDoesNotMatchFilenameError'" in r.warnings[0]
    assert read_route(DATA / "furuno-stm" / "HAN-VIS.rtz").warnings == ()
    assert len(read_route(DATA / "furuno-stm" / "monitored.rtz").warnings) == 1


def test_schedule_details_and_more_rules(tmp_path):
    base = (DATA / "rtz-project" / "ScheduleWarnings.rtz").read_text()
    assert read_route(DATA / "rtz-project" / "ScheduleWarnings.rtz").name == "ScheduleWarnings"
    cases = [(base.replace('windDirection="277"', 'windDirection="-1"'), "CourseType"),
             (base.replace('windSpeed="5.9"', 'windSpeed="-0.1"'), "SpeedType"),
             (base.replace('waypointId="43" eta="2020-02-25T17:36:25Z"  />',
                           'waypointId="44" eta="2020-02-25T17:36:25Z"  />'),
              "no waypoint of the route has that id"),
             (base.replace('etd="2020-02-18T00:00:00Z" windDirection',
                           'etd="2020-02-30T00:00:00Z" windDirection'), "xsd:dateTime"),
             (base.replace('version="1.2"', 'version="1.0"', 1), "declares version 1.2"),
             (base.replace('radius="0.3"', 'radius="-0.3"', 1), "radius >= 0")]
    for k, (text, rule) in enumerate(cases):
        assert text != base, k
        p = tmp_path / "ScheduleWarnings.rtz"
        p.write_text(text)
        with pytest.raises(DataError, match=re.escape(rule)):
            read_route(p)


def test_a_validity_period_that_stops_before_it_starts_is_refused(tmp_path):
    f = DATA / "rtz-project" / "12AndOldSTMSchema.rtz"
    text = f.read_text()
    assert read_route(f).name == "12AndOldSTMSchema"
    swapped = text.replace('validityPeriodStart="2014-01-03T03:15:00Z"', "@@").replace(
        'validityPeriodStop="2014-01-06T10:15:00Z"',
        'validityPeriodStop="2014-01-03T03:15:00Z"').replace(
        "@@", 'validityPeriodStart="2014-01-06T10:15:00Z"')
    assert swapped != text
    p = tmp_path / f.name
    p.write_text(swapped)
    with pytest.raises(DataError, match="validityPeriodStart 2014-01-06T10:15:00Z is after "
                                        "validityPeriodStop 2014-01-03T03:15:00Z"):
        read_route(p)


def test_bundles_are_chosen_by_name():
    f = DATA / "nca" / "oslo_routes.rtz"
    assert route_names(f) == ["NCA_OsloEast_In_20250801", "NCA_OsloWest_In_20250801"]
    with pytest.raises(DataError, match="holds 2 routes; choose one with FILE#NAME"):
        read_route(f)
    east = read_route(f, "NCA_OsloEast_In_20250801")
    assert read_route(f"{f}#NCA_OsloEast_In_20250731.rtz") == east     # the member's name
    assert read_route(f"{f}#NCA_OsloEast") == east                      # a unique prefix
    assert read_route(f, "NCA_OsloWest").name == "NCA_OsloWest_In_20250801"
    with pytest.raises(DataError, match="has 2 route"):
        read_route(f, "NCA_Oslo")
    with pytest.raises(DataError, match="no route"):
        read_route(f, "Bergen")
    one = read_route(DATA / "rtz-project" / "defaultwaypoint.rtzp")    # one route inside
    plain = read_route(DATA / "rtz-project" / "DefaultWaypoint.rtz")
    assert one.name == plain.name and one.waypoints == plain.waypoints
    assert one.source.endswith("defaultwaypoint.rtzp#DefaultWaypoint.rtz")


def test_radius_zero_is_the_planned_turn_and_xtd_zero_the_preset_limit(tmp_path):
    text = (DATA / "furuno-stm" / "HAN-VIS.rtz").read_text()
    p = tmp_path / "HAN-VIS.rtz"
    p.write_text(text.replace('radius="0.800000"', 'radius="0.000000"'))
    r = read_route(p)
    assert all(w.radius_m is None for w in r.waypoints)
    assert read_route(DATA / "furuno-stm" / "HAN-VIS.rtz").waypoints[3].radius_m == \
        pytest.approx(0.8 * NM)
    ship = get_ship("mariner")
    g = TrackGuidance(r, ship)
    # the preset rate of turn's radius, or the ship's turn limit for the change where larger
    from coursekeeper.track.guidance import turn_limit
    assert all(t.radius == max(g.radius_default, turn_limit(ship, t.change) or 0.0)
               for t in g.turns if t is not None)
    assert any(t.radius == g.radius_default for t in g.turns if t is not None)
    # the NCA's starboardXTD="0" portsideXTD="0" at one waypoint: no limit of its own, the
    # file's defaultWaypoint leg (0.1 NM) applies there
    b = read_route(DATA / "nca" / "bergen_routes.rtz", "NCA_7_5m_Bergen_Stad_Krakhelle")
    zero = [w for w in b.waypoints if w.name == "Nordre Kalvata lt"]
    z = zipfile.ZipFile(DATA / "nca" / "bergen_routes.rtz")
    raw = z.read("NCA_7_5m_Bergen_Stad_Krakhelle_In_20250731.rtz").decode()
    assert 'starboardXTD="0" portsideXTD="0"' in raw.replace(".0\"", "\"")
    assert '<leg starboardXTD="0.1" portsideXTD="0.1"' in raw.split("</defaultWaypoint>")[0]
    assert len(zero) == 1 and zero[0].xtd_m == pytest.approx(0.1 * NM)


@pytest.mark.parametrize("enc", ["ISO-8859-1", "windows-1252", "UTF-16"])
def test_declared_encodings(tmp_path, enc):
    z = zipfile.ZipFile(DATA / "nca" / "alesund_routes.rtz")
    m = "NCA_7_5m_AlesundN_Stad_Flavaer_In_20250731.rtz"
    text = z.read(m).decode("utf-8")
    assert any(ord(c) > 127 for c in text)
    p = tmp_path / "NCA_7_5m_AlesundN_Stad_Flavaer_In_20250801.rtz"
    p.write_bytes(text.replace('encoding="utf-8"', f'encoding="{enc}"').encode(enc))
    want = read_route(DATA / "nca" / "alesund_routes.rtz", "NCA_7_5m_AlesundN_Stad_Flavaer")
    got = read_route(p)
    assert [w.name for w in got.waypoints] == [w.name for w in want.waypoints]
    assert got.waypoints == want.waypoints
    bad = tmp_path / "bad.rtz"
    bad.write_bytes(text.replace('encoding="utf-8"', 'encoding="no-such-code"').encode())
    with pytest.raises(DataError, match="declared encoding 'no-such-code' is unknown"):
        read_route(bad)


def test_gpx_declared_latin1(tmp_path):
    text = (DATA / "opencpn" / "foo.gpx").read_text(encoding="utf-8")
    text = text.replace("<name>003</name>", "<name>Færder sør</name>")
    p = tmp_path / "foo.gpx"
    p.write_bytes(text.replace('<?xml version="1.0"?>',
                               '<?xml version="1.0" encoding="ISO-8859-1"?>').encode("latin-1"))
    assert "Færder".encode("latin-1") in p.read_bytes()
    assert read_route(p).waypoints[2].name == "Færder sør"


# ---- long routes on the ellipsoid --------------------------------------------------------
def _ocean_route():
    """Nagoya -> off Hawaii (the first two waypoints of the RTZ project's JPNGO_STLAW sample)
    -> the open Pacific at 30 N 140 W: legs of 6 332 and 2 053 km (Vincenty)."""
    pts = [(34.25855, 137.17881667), (22.2433308, -158.686186), (30.0, -140.0)]
    return Route("ocean", tuple(Waypoint(f"W{i}", la, lo, 50 * NM, where=f"ocean: #{i}")
                                for i, (la, lo) in enumerate(pts)), "ocean")


def test_ocean_route_lengths_and_courses_on_the_ellipsoid_against_vincenty():
    r = _ocean_route()
    g = TrackGuidance(r, get_ship("mariner"))
    assert g.geo
    w = r.waypoints
    frame = r.frame()
    for i in range(2):
        s, az = vdist(w[i].lat_deg, w[i].lon_deg, w[i + 1].lat_deg, w[i + 1].lon_deg)
        s, az = float(s), float(az)
        assert s > 2e6
        assert g.leg_len[i] == pytest.approx(s, rel=1e-6)            # far inside 0.1 %
        assert math.degrees(g.chi[i]) % 360 == pytest.approx(az, abs=1e-6)
        # the tangent plane alone would be short by several per cent
        ne = r.ne()
        assert np.hypot(*(ne[i + 1] - ne[i])) / s < 0.99
    # the ship on the true geodesic of leg 0 at 20 / 50 / 80 %, 40 m to starboard of it
    s0, az0 = (float(v) for v in vdist(w[0].lat_deg, w[0].lon_deg, w[1].lat_deg, w[1].lon_deg))
    tb = g.turns[1]
    for frac in (0.2, 0.5, 0.8):
        la, lo = (float(v) for v in vreckon(w[0].lat_deg, w[0].lon_deg, frac * s0, az0))
        s_rest, az_here = (float(v) for v in vdist(la, lo, w[1].lat_deg, w[1].lon_deg))
        la2, lo2 = (float(v) for v in vreckon(la, lo, 40.0, az_here + 90.0))
        g.started = False
        c = g.step(0.0, *frame.to_ne(la2, lo2), math.radians(az_here), 7.0, 0.1)
        assert c.xte_m == pytest.approx(40.0, abs=0.5)
        assert math.degrees(c.track_course) % 360 == pytest.approx(az_here % 360, abs=0.01)
        assert c.dist_to_wop_m == pytest.approx(s_rest - tb.before, rel=1e-3)
    # the turn at W1 joins the legs' true courses there: arriving (the back azimuth from W1
    # to W0, reversed) and leaving (W1 to W2)
    back = float(vdist(w[1].lat_deg, w[1].lon_deg, w[0].lat_deg, w[0].lon_deg)[1])
    out = float(vdist(w[1].lat_deg, w[1].lon_deg, w[2].lat_deg, w[2].lon_deg)[1])
    assert math.degrees(tb.chi_in) % 360 == pytest.approx((back + 180.0) % 360, abs=1e-6)
    assert math.degrees(tb.chi_out) % 360 == pytest.approx(out % 360, abs=1e-6)
    assert abs(math.degrees(tb.chi_in) % 360 - math.degrees(g.chi[0]) % 360) > 5.0
    # the turn's planned arc at W1 is in W1's own frame: its tangent points where they belong
    p_in = tb.start
    assert np.hypot(*p_in) == pytest.approx(tb.tangent, rel=1e-9)


def test_a_route_beyond_80_degrees_of_arc_is_refused_at_planning():
    with pytest.raises(DataError, match=r"deg of arc\) from the first waypoint; a route may "
                                        r"reach at most 80 deg"):
        TrackGuidance(read_route(DATA / "rtz-project" / "JPNGO_STLAW_BASE_RTZ.rtz"),
                      get_ship("mariner"))
