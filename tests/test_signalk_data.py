"""Signal K data for the pilot without a server (coursekeeper.helm.signalk): deltas -> lines ->
the Helm's readings, the $source selection, hostile deltas, what is published, the address and
token rules, the CLI's refusals.  The real server: tests/test_signalk_pilot.py."""
import json
import math
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from _signalk import wait_until
from coursekeeper.cli.pilot import build_helm
from coursekeeper.errors import ConfigError
from coursekeeper.helm import nmea, signalk
from coursekeeper.helm.loop import HelmConfig
from coursekeeper.helm.settings import SourceSpec, parse_source
from coursekeeper.helm.simship import SimConfig, SimShip
from coursekeeper.helm.transports import open_transport, parse_address
from coursekeeper.models import get_ship
from coursekeeper.units import DEG

TWO_PI = 2 * math.pi


def delta(source, *values, context="vessels.self"):
    return {"context": context, "updates": [
        {"$source": source, "values": [{"path": p, "value": v} for p, v in values]}]}


def readings(*msgs):
    r = signalk.DeltaReader()
    return [signalk.reading(ln) for m in msgs for ln in r.lines(m)]


def test_units_are_taken_as_signal_k_gives_them():
    # Signal K: rad, rad/s, m/s (specification, schemas/groups/navigation.json); position deg
    out = readings(delta("sim.HE", ("navigation.headingTrue", 0.5)),
                   delta("sim.TI", ("navigation.rateOfTurn", -0.01)),
                   delta("sim.II", ("steering.rudderAngle", 0.1)),
                   delta("sim.VW", ("navigation.speedThroughWater", 7.5)),
                   delta("gps", ("navigation.speedOverGround", 7.0),
                         ("navigation.position", {"latitude": 60.0, "longitude": -24.5})))
    assert out[0] == nmea.Heading("sim.HE", "HDT", 0.5, "T")
    assert out[1] == nmea.RateOfTurn("sim.TI", -0.01, True)
    assert out[2] == nmea.RudderAngle("sim.II", 0.1, True)
    assert out[3] == nmea.Speed("sim.VW", "STW", 7.5, True)
    assert out[4] == nmea.Speed("gps", "SOG", 7.0, False)
    assert out[5] == signalk.NavValue("gps", "navigation.position", (60 * DEG, -24.5 * DEG))


def test_a_magnetic_heading_takes_the_variation_of_its_source():
    var = 0.04
    same = readings(delta("sim.HC", ("navigation.headingMagnetic", 6.27),
                          ("navigation.magneticVariation", var)))
    assert same[0].msg_id == "HDG" and same[0].reference == "T"
    assert same[0].psi == pytest.approx((6.27 + var) % TWO_PI)   # wrapped past north
    later = readings(delta("sim.HC", ("navigation.magneticVariation", var)),
                     delta("sim.HC", ("navigation.headingMagnetic", 1.0)),
                     delta("other", ("navigation.headingMagnetic", 1.0)))
    assert later[0].psi == pytest.approx(1.0 + var)
    # another source's variation is not borrowed: magnetic, the pilot's --variation applies
    assert later[1] == nmea.Heading("other", "HDG", 1.0, "M")


def test_headings_past_2_pi_are_wrapped_and_null_is_an_invalid_sample():
    # signalk-server derives headingTrue from HDG without wrapping (seen: 6.29 rad)
    h = readings(delta("sim.HC", ("navigation.headingTrue", TWO_PI + 0.01)),
                 delta("sim.HE", ("navigation.headingTrue", None)))
    assert h[0].psi == pytest.approx(0.01)
    assert h[1] == nmea.Heading("sim.HE", "HDT", None, "T")


@pytest.mark.parametrize("value", [13.0, -7.0, "1.0", True, [1], {"a": 1}, float("nan"),
                                   float("inf")])
def test_a_heading_that_is_not_a_number_in_range_is_rejected_not_raised(value):
    r = signalk.DeltaReader()
    for ln in r.lines(delta("x.HE", ("navigation.headingTrue", value))):
        with pytest.raises(nmea.NMEAError) as e:
            signalk.reading(ln)
        assert e.value.reason == "field"


def test_other_vessels_and_unknown_paths_give_no_lines():
    r = signalk.DeltaReader()
    r.lines({"name": "signalk-server", "self": "vessels.urn:mrn:signalk:uuid:1"})
    assert r.lines(delta("ais", ("navigation.headingTrue", 1.0),
                         context="vessels.urn:mrn:imo:mmsi:230099999")) == []
    assert r.lines(delta("x", ("environment.depth.belowKeel", 3.0))) == []
    assert len(r.lines(delta("x", ("navigation.headingTrue", 1.0),
                             context="vessels.urn:mrn:signalk:uuid:1"))) == 1
    assert r.counts["other_context"] == 1


@settings(max_examples=300, deadline=None)
@given(st.recursive(st.none() | st.booleans() | st.floats() | st.text(max_size=8)
                    | st.integers(), lambda c: st.lists(c, max_size=4)
                    | st.dictionaries(st.text(max_size=8), c, max_size=4), max_leaves=12))
def test_hostile_deltas_never_raise(obj):
    """Anything the server could send: lines or nothing, and every line decodes or is
    rejected with a reason, never another exception."""
    r = signalk.DeltaReader()
    msgs = [obj, {"updates": obj}, {"updates": [{"$source": "s", "values": obj}]},
            delta("s", ("navigation.headingTrue", obj), ("navigation.position", obj),
                  ("navigation.course.calcValues.crossTrackError", obj))]
    for m in msgs:
        for ln in r.lines(m):
            try:
                signalk.reading(ln)
            except nmea.NMEAError as e:
                assert e.reason in nmea.REASONS


@given(st.binary(max_size=64))
def test_garbage_lines_are_rejected_with_a_reason(data):
    try:
        signalk.reading(b"@" + data)
    except nmea.NMEAError as e:
        assert e.reason in nmea.REASONS


def helm(cfg=HelmConfig(), signalk_input=True):
    from dataclasses import replace

    return build_helm("pid", "fuji", replace(cfg, signalk_input=signalk_input))


def test_on_an_nmea_link_signal_k_lines_are_not_readings():
    (ln,) = signalk.DeltaReader().lines(delta("sim.HE", ("navigation.headingTrue", 0.5)))
    h = helm(signalk_input=False)
    assert h.feed(ln, 0.0) == "framing"
    assert helm().feed(ln, 0.0) == "ok"


def test_one_source_is_steered_on_the_others_are_counted_and_ignored():
    h = helm(HelmConfig(heading_source="sim.HE", monitor_source="sim.HC"))
    r = signalk.DeltaReader()
    for k in range(5):
        t = 0.1 * k
        for src, psi in (("sim.VW", 1.0), ("sim.HE", 0.5), ("sim.HC", 0.51)):
            for ln in r.lines(delta(src, ("navigation.headingTrue", psi))):
                h.feed(ln, t)
        h.tick(t + 0.01)
    assert h.estimator.meas.psi == pytest.approx(0.5)
    s = h.summary()["heading_source"]
    assert s["selected"] == "sim.HEHDT" and s["monitor"] == "sim.HCHDT"
    assert s["ignored"] == {"sim.VW:HDT": 5}


def test_without_a_named_source_the_first_heard_is_latched():
    h = helm()  # default --heading-source HDT: the first $source of headingTrue
    r = signalk.DeltaReader()
    for k in range(4):
        for src, psi in (("b.HE", 0.3), ("a.HE", 1.0)):
            for ln in r.lines(delta(src, ("navigation.headingTrue", psi))):
                h.feed(ln, 0.1 * k)
        h.tick(0.1 * k + 0.01)
    assert h.inputs.primary.name == "b.HEHDT"
    assert h.summary()["heading_source"]["ignored"] == {"a.HE:HDT": 4}
    assert h.estimator.meas.psi == pytest.approx(0.3)


def test_track_readings_are_kept_with_their_first_source():
    h = helm()
    r = signalk.DeltaReader()
    p = "navigation.course.calcValues.crossTrackError"
    for t, (src, v) in enumerate([("course", 12.5), ("other", 99.0), ("course", 13.0)]):
        for ln in r.lines(delta(src, (p, v))):
            h.feed(ln, float(t))
    assert h.inputs.nav_value(p, 2.0) == 13.0
    assert h.inputs.nav_value(p, 2.0 + 1e3) is None          # stale after the timeout
    assert h.summary()["heading_source"]["ignored"] == {"other:" + p: 1}


def nmea_to_delta(line):
    """What signalk-server's NMEA 0183 input makes of a sentence, written here independently
    (paths of the Signal K specification; $source = provider id . talker)."""
    s = nmea.parse(line)
    src = "sim." + s.talker
    if isinstance(s, nmea.Heading):
        if s.msg_id == "HDT":
            return delta(src, ("navigation.headingTrue", s.psi))
        return None  # the monitor's compass: not needed for the orders
    if isinstance(s, nmea.RateOfTurn):
        return delta(src, ("navigation.rateOfTurn", s.r))
    if isinstance(s, nmea.RudderAngle):
        return delta(src, ("steering.rudderAngle", s.delta))
    if isinstance(s, nmea.Speed):
        return delta(src, ("navigation.speedThroughWater", s.u))
    return None


def test_the_same_readings_via_signal_k_give_the_same_rudder_orders_as_via_nmea():
    """Lockstep in ship time: a simulated ship steered by two pilots, one fed its NMEA
    sentences, one fed the same values as Signal K deltas; the orders are identical."""
    ship = get_ship("fuji")
    sim = SimShip(ship, SimConfig(psi0=350 * DEG))
    a = helm(HelmConfig(monitor_source=None), signalk_input=False)
    b = helm(HelmConfig(monitor_source=None))
    r = signalk.DeltaReader()
    a.command(0.0, "set 30")
    b.command(0.0, "set 30")
    orders = []
    for k in range(600):
        t = 0.1 * k
        sim.advance_to(t)
        for ln in sim.sentences():
            a.feed(ln, t + 0.001)
            d = nmea_to_delta(ln)
            for sl in (r.lines(d) if d else []):
                b.feed(sl, t + 0.001)
        oa, ob = a.tick(t + 0.003), b.tick(t + 0.003)
        ra = [s for s in oa if b"ROR" in s]
        assert ra == [s for s in ob if b"ROR" in s], t
        for s in ra:
            sim.handle(s)
            orders.append(nmea.parse(s).delta_c)
    assert len(orders) > 590 and max(abs(o) for o in orders) > 5 * DEG  # it did turn
    assert abs((sim.psi / DEG - 30 + 180) % 360 - 180) < 3.0


def test_what_the_pilot_sends_is_published_in_specification_paths():
    pub = signalk.Publisher()
    data = nmea.ror(-5 * DEG) + nmea.htd(30 * DEG, "H", 29 * DEG) + nmea.alr("001", True,
                                                                              False, "X")
    (msg,) = pub.deltas(data)
    up = msg["updates"][0]
    assert msg["context"] == "vessels.self" and up["$source"] == signalk.PUBLISH_SOURCE
    vals = {v["path"]: v["value"] for v in up["values"]}
    assert vals["steering.rudderAngleTarget"] == pytest.approx(-5 * DEG)
    assert vals["steering.autopilot.state"] == "auto"
    assert vals["steering.autopilot.target.headingTrue"] == pytest.approx(30 * DEG)
    (msg,) = pub.deltas(nmea.htd(None, "M", 29 * DEG))
    vals = {v["path"]: v["value"] for v in msg["updates"][0]["values"]}
    assert vals == {"steering.autopilot.state": "standby",
                    "steering.autopilot.target.headingTrue": None}
    assert pub.deltas(b"garbage\r\n") == []


def _state(pub, data):
    (msg,) = pub.deltas(data)
    return {v["path"]: v["value"] for v in msg["updates"][0]["values"]}["steering.autopilot.state"]


@pytest.mark.parametrize("alerts", ["ALR", "ALF"])
def test_heading_control_without_a_heading_is_published_as_alarm(alerts):
    """The pilot's own sentences, from a Helm whose gyro stops (its AUTO-FAIL)."""
    h = helm(HelmConfig(alerts=alerts, monitor_source=None))
    pub, r = signalk.Publisher(), signalk.DeltaReader()
    h.command(0.0, "set 10")
    states = []
    for k in range(100):
        t = 0.1 * k
        if t < 5.0:
            for ln in r.lines(delta("g.HE", ("navigation.headingTrue", 0.0))):
                h.feed(ln, t)
        for d in pub.deltas(b"".join(h.tick(t + 0.01))):
            vals = {v["path"]: v["value"] for v in d["updates"][0]["values"]}
            if "steering.autopilot.state" in vals:
                states.append((t, h.mode_text, vals["steering.autopilot.state"]))
    want = {"STANDBY": "standby", "AUTO": "auto", "AUTO-FAIL": "alarm"}
    assert all(want[m] == s for _, m, s in states), states
    assert {"auto", "alarm"} <= {s for _, _, s in states} and states[-1][2] == "alarm"


def test_addresses_and_tokens(tmp_path):
    a = parse_address("signalk://127.0.0.1:3000?token-file=/x")
    assert (a.scheme, a.host, a.port, a.params) == ("signalk", "127.0.0.1", 3000,
                                                   {"token-file": "/x"})
    for bad in ("signalk://127.0.0.1", "signalk://:3000", "signalk://h:3000?source=x"):
        with pytest.raises(ConfigError):
            parse_address(bad)
    f = tmp_path / "tok"
    f.write_text("abc\n")
    env = {"SIGNALK_TOKEN": "fromenv"}
    assert signalk.resolve_token({"token-file": str(f), "token": "t"}, env) == "abc"
    assert signalk.resolve_token({"token": "t"}, env) == "t"
    assert signalk.resolve_token({}, env) == "fromenv"
    assert signalk.resolve_token({}, {}) is None
    with pytest.raises(ConfigError, match="cannot read"):
        signalk.resolve_token({"token-file": str(tmp_path / "none")}, env)
    with pytest.raises(ConfigError, match="gear"):
        open_transport("signalk://127.0.0.1:3000")
    assert parse_source("sim.HE") == SourceSpec("sim.HE", "HDT")
    with pytest.raises(ConfigError):
        parse_source(" sim.HE")


@pytest.mark.parametrize("extra, word", [
    (["--connect", "signalk://127.0.0.1:9"], "--gear"),
    (["--connect", "udp://127.0.0.1:9", "--gear", "udp://127.0.0.1:8"], "--gear"),
    (["--connect", "signalk://127.0.0.1:9", "--gear", "signalk://127.0.0.1:8"], "--gear"),
    (["--connect", "signalk://127.0.0.1:9?token=x&bogus=1", "--gear", "udp://127.0.0.1:8"],
     "bogus"),
])
def test_the_cli_refuses_a_signal_k_connection_it_cannot_steer_on(cli, extra, word):
    # in this process (the command's own main); the first case also as a real child process
    p = cli(["pilot", *extra, "--duration", "1"], real=extra[-1].endswith(":9"))
    assert p.returncode == 2, p.stderr
    assert p.stderr.startswith("error: ") and word in p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_a_record_line_round_trips_exactly():
    r = signalk.DeltaReader()
    x = 0.1 + 0.2  # not representable in a short decimal
    (ln,) = r.lines(delta("sim.HE", ("navigation.headingTrue", x)))
    assert signalk.reading(ln.decode("latin-1").encode("latin-1")).psi == x
    assert json.loads(ln.split(b",", 1)[1]) == ["sim.HE", x]
    # the intake coalesces by the first field: path and source are in it
    (other,) = r.lines(delta("sim.HC", ("navigation.headingTrue", x)))
    assert ln.split(b",")[0] != other.split(b",")[0]


def test_no_server_the_link_says_so_and_the_token_is_never_printed(tmp_path):
    """Nothing listens on the port: the pilot runs (orders to the gear), says why it has no
    data, and never shows the token it was given."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed again: connection refused
    p = subprocess.run([sys.executable, "-m", "coursekeeper", "pilot", "--connect",
                        f"signalk://127.0.0.1:{port}?token=SECRET123", "--gear",
                        f"udp://127.0.0.1:{port}", "--duration", "3", "--time-factor", "2",
                        "--status-every", "0", "--json"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert "SECRET123" not in p.stderr + p.stdout
    assert f"cannot connect to signalk://127.0.0.1:{port}: connection refused" in p.stderr
    s = json.loads(p.stdout)
    assert s["mode"] == "STANDBY"  # 'auto' without a valid heading is refused
    assert s["counts"]["rx"] == 0 and s["loop"]["transport"]["connects"] == 0
    assert s["loop"]["gear"]["tx_bytes"] > 0  # the gear link still gets HTD and the alarms


def test_a_delta_nested_too_deep_is_dropped_not_raised():
    deep = 0.5
    for _ in range(5000):
        deep = [deep]
    r = signalk.DeltaReader()
    assert r.lines(delta("x", ("navigation.position", deep))) == []
    assert r.counts["garbled"] == 1


def test_without_node_the_server_tests_are_skipped_saying_why(monkeypatch):
    import shutil

    import _signalk

    monkeypatch.setattr(shutil, "which", lambda name: None if name == "node" else "/bin/x")
    with pytest.raises(pytest.skip.Exception, match="node/npm not found: node not on PATH"):
        _signalk.node_or_skip()


class HostileServer:
    """A WebSocket server on loopback playing a Signal K server that misbehaves: ``script``
    runs per connection (it gets the connection and the connection's number)."""

    def __init__(self, script):
        import threading

        from websockets.sync.server import serve

        self.n = 0
        self.subscriptions = []
        self.auth = []

        def handler(ws):
            self.n += 1
            self.auth.append(ws.request.headers.get("Authorization"))
            self.subscriptions.append(json.loads(ws.recv(timeout=10)))
            script(ws, self.n)

        self.server = serve(handler, "127.0.0.1", 0, compression=None)
        self.port = self.server.socket.getsockname()[1]
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def close(self):
        self.server.shutdown()


def test_a_flood_a_garbage_and_a_closing_server_keep_the_transport_bounded_and_reconnecting():
    """The server sends garbage, then far more deltas than are read, then hangs up: the lines
    held stay bounded (the oldest dropped and counted), garbage is counted, the transport
    subscribes with the token in a header and connects again after each hang-up."""
    n_flood = (3 * signalk.MAX_PENDING // 100) * 100

    def script(ws, n):
        ws.send("{not json")
        ws.send(json.dumps([1, 2, 3]))
        if n == 1:
            for k in range(n_flood // 100):
                ws.send(json.dumps({"context": "vessels.self", "updates": [
                    {"$source": "f.HE", "values": [
                        {"path": "navigation.headingTrue", "value": k / 1000}] * 100}]}))
        ws.close()

    srv = HostileServer(script)
    tr = signalk.SignalKTransport(parse_address(f"signalk://127.0.0.1:{srv.port}"),
                                  gear=None, env={"SIGNALK_TOKEN": "tok"}, retry_s=0.2)
    try:  # nobody reads while the server floods
        wait_until(lambda: srv.n >= 3 and tr.reader.counts["values"] == n_flood
                   and tr.stats["connects"] >= 3, 30.0, "three connections and the flood")
        lines = tr.poll()
    finally:
        tr.close()
        srv.close()
    assert srv.auth[0] == "Bearer tok"
    sub = srv.subscriptions[0]
    assert sub["context"] == "vessels.self"
    assert {s["path"] for s in sub["subscribe"]} == set(signalk.SUBSCRIBE)
    assert tr.reader.counts["garbled"] >= 2 * 3
    assert len(lines) == signalk.MAX_PENDING                 # bounded: the newest kept
    assert tr.stats["dropped"] == n_flood - signalk.MAX_PENDING
    assert signalk.reading(lines[-1]).psi == pytest.approx((n_flood // 100 - 1) / 1000)


def test_an_acknowledged_heading_failure_is_still_published_as_alarm():
    """Acknowledging HEADING SENSOR FAIL silences it; the pilot still has no heading, so its
    state stays ``alarm`` (ALR active + acknowledged; ALF state A) until the failure is
    rectified (ALR inactive; ALF U, rectified but not yet acknowledged): then ``auto``."""
    hf = "002"  # HEADING SENSOR FAIL
    htd = nmea.htd(30 * DEG, "H", 29 * DEG)
    for failed in (nmea.alr(hf, True, False, "X"), nmea.alr(hf, True, True, "X"),
                   nmea.alf(hf, "V", "A", "X"), nmea.alf(hf, "A", "A", "X")):
        assert _state(signalk.Publisher(), failed + htd) == "alarm", failed
    for fine in (nmea.alr(hf, False, True, "X"), nmea.alf(hf, "U", "A", "X"),
                 nmea.alr("001", True, False, "X")):
        assert _state(signalk.Publisher(), fine + htd) == "auto", fine
    pub = signalk.Publisher()  # the state is kept between blocks until the alarm changes
    assert _state(pub, nmea.alr(hf, True, True, "X") + htd) == "alarm"
    assert _state(pub, htd) == "alarm"
    assert _state(pub, nmea.alr(hf, False, True, "X") + htd) == "auto"


@pytest.mark.parametrize("mode", ["M", "S", "R", "T"])
def test_the_heading_target_is_published_only_in_heading_control(mode):
    (msg,) = signalk.Publisher().deltas(nmea.htd(30 * DEG, mode, 29 * DEG))
    vals = {v["path"]: v["value"] for v in msg["updates"][0]["values"]}
    assert vals["steering.autopilot.target.headingTrue"] is None
    assert vals["steering.autopilot.state"] == signalk.STATE[mode]
