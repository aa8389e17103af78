"""The pilot on a real Signal K server (tests/_signalk.py): ``sim-server`` -> signalk-server
(its NMEA 0183 TCP input) -> ``pilot --connect signalk://`` (WebSocket deltas) -> rudder
orders on the gear link (NMEA 0183 TCP) -> ``sim-server``.  The server is stopped and started
again while the pilot steers: the heading-sensor failure alarm is raised, the rudder is
ordered amidships, and the pilot picks the server up again and steers on (with the token of
the first start: the configuration keeps its secret key).  Before: the server's own view of
the data, its loopback-only listening, and what it refuses without a token.

The truth is the sim-server's own status line (the simulated ship's heading, flushed as
printed); the pilot's record must replay to the same orders.  Waits are bounded hang guards
(the machine is shared and slow at times): nothing here asserts how fast anything happens.
"""
import json
import os
import subprocess
import sys
import time

import pytest
from websockets.sync.client import connect

from _signalk import SignalKServer, free_port, install_server, node_or_skip, wait_until
from coursekeeper.cli.pilot import build_helm, config_from_meta
from coursekeeper.helm import nmea, signalk
from coursekeeper.helm.record import load, orders, replay
from coursekeeper.helm.transports import parse_address
from coursekeeper.units import DEG

pytestmark = pytest.mark.signalk
X = 5.0  # time factor of the ship and the pilot
HOLD = 30.0  # deg, the set course; the ship starts at 350 deg (the turn crosses north)


def cmd(*args):
    return [sys.executable, "-m", "coursekeeper", *args]


def sim_heading(path):
    """The simulated ship's true heading (deg) in the sim-server's last status line."""
    lines = [ln for ln in path.read_text().splitlines() if ln.startswith("sim t=")]
    return float(lines[-1].split("HDG")[1].split()[0]) if lines else None


def pilot_status(path):
    lines = [ln for ln in path.read_text().splitlines() if ln.startswith("t=")]
    return lines[-1] if lines else ""


def wait(pred, timeout, what, *logs):
    """:func:`_signalk.wait_until` with the tails of ``logs`` in its message."""
    return wait_until(pred, timeout, what, lambda: "\n".join(str(x)[-2500:] for x in logs))


def off(a, b):
    return abs((a - b + 180.0) % 360.0 - 180.0)


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    node_or_skip()
    install_server()
    tmp = tmp_path_factory.mktemp("skpilot")
    port = free_port()
    procs = []
    sim_err = tmp / "sim.err"
    procs.append(subprocess.Popen(
        cmd("sim-server", "--ship", "fuji", "--listen", f"tcp-listen://127.0.0.1:{port}",
            "--heading", "350", "--time-factor", str(X), "--duration", "5000",
            "--status-every", "2"), stdout=subprocess.DEVNULL, stderr=open(sim_err, "w")))
    srv = SignalKServer(tmp, nmea_tcp=("127.0.0.1", port))
    try:
        srv.start()
        yield {"srv": srv, "tmp": tmp, "port": port, "sim_err": sim_err, "procs": procs}
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait(10)
        srv.stop()


def _heading(srv):
    st, body = srv.get("/signalk/v1/api/vessels/self/navigation/headingTrue")
    return body if st == 200 and isinstance(body, dict) and "values" in body else None


def test_sim_server_data_reach_the_server_one_source_per_talker(rig):
    srv = rig["srv"]
    body = wait(lambda: _heading(srv), 30, "navigation.headingTrue from sim-server", srv.log())
    # HDT (gyro, talker HE), HDG (compass + variation, HC) and VHW (VW) all set headingTrue;
    # the server keeps them apart by $source = provider id . talker
    assert {"sim.HE", "sim.HC", "sim.VW"} <= set(body["values"])
    # radians on Signal K (navigation.headingTrue: rad); before the pilot starts the ship
    # holds its initial 350 deg (rudder amidships), the gyro noise is 0.05 deg
    gyro = body["values"]["sim.HE"]["value"] / DEG
    assert off(gyro, sim_heading(rig["sim_err"])) < 1.0 and off(gyro, 350.0) < 1.0


def test_the_server_listens_on_loopback_only(rig):
    srv = rig["srv"]
    # the server's extra ports are off (Signal K TCP 8375, NMEA 0183 TCP 10110), and every
    # socket the process listens on is bound to 127.0.0.1
    out = subprocess.run(["ss", "-ltnp"], capture_output=True, text=True).stdout
    mine = [ln for ln in out.splitlines() if f"pid={srv.proc.pid}," in ln]
    assert mine, out
    assert all(ln.split()[3] == f"127.0.0.1:{srv.port}" for ln in mine), mine


def test_without_a_valid_token_no_data_come_and_nothing_is_written(rig):
    srv = rig["srv"]
    tr = signalk.SignalKTransport(parse_address(f"signalk://127.0.0.1:{srv.port}?token=bad"),
                                  gear=None, env={})
    try:
        wait(lambda: "401" in (tr.poll() or tr.link), 30, "the handshake refused", tr.link)
        assert tr.poll() == []
    finally:
        tr.close()
    # a WebSocket without a token is let in (hello) but its deltas are refused
    with connect(srv.ws_url + "?subscribe=none", proxy=None, open_timeout=10) as ws:
        assert "self" in json.loads(ws.recv(timeout=10))
        ws.send(json.dumps(signalk.Publisher().deltas(nmea.ror(12 * DEG))[0]))
        time.sleep(0.5)
    st, _ = srv.get("/signalk/v1/api/vessels/self/steering/rudderAngleTarget")
    assert st == 404
    st, _ = srv.put("/signalk/v1/api/vessels/self/steering/rudderAngleTarget", {"value": 0.1},
                    auth=False)
    assert st in (401, 403)
    st, body = srv.put("/signalk/v2/api/vessels/self/autopilots/_default/target",
                       {"value": 0.5}, auth=False)
    assert st in (401, 403), (st, body)
    st, _ = srv.get("/signalk/v1/api/vessels/self/navigation", auth=False)
    assert st == 401  # read-only access without a token is off in the test configuration


def test_track_readings_come_through_the_subscription(rig):
    """Position and course values a navigation program writes to the server reach the
    pilot's transport (the ``navigation.course.calcValues.*`` subscription), SI inside."""
    srv = rig["srv"]
    tr = signalk.SignalKTransport(parse_address(f"signalk://127.0.0.1:{srv.port}"),
                                  gear=None, env={"SIGNALK_TOKEN": srv.token})
    got = {}
    try:
        wait(lambda: tr.poll() or tr.connected, 30, "connected", tr.link)
        with connect(srv.ws_url + "?subscribe=none", proxy=None, open_timeout=10,
                     additional_headers={"Authorization": f"Bearer {srv.token}"}) as ws:
            ws.send(json.dumps({"context": "vessels.self", "updates": [
                {"$source": "nav.test", "values": [
                    {"path": "navigation.course.calcValues.crossTrackError", "value": -12.5},
                    {"path": "navigation.position",
                     "value": {"latitude": 60.15, "longitude": 24.95}}]}]}))

            def seen():
                for ln in tr.poll():
                    r = signalk.reading(ln)
                    if isinstance(r, signalk.NavValue) and r.source == "nav.test":
                        got[r.path] = r.value
                return len(got) == 2
            wait(seen, 30, "the course values", tr.link, srv.log())
    finally:
        tr.close()
    assert got["navigation.course.calcValues.crossTrackError"] == -12.5
    assert got["navigation.position"] == pytest.approx((60.15 * DEG, 24.95 * DEG))


def test_the_pilot_steers_on_signal_k_survives_a_server_restart_and_replays(rig):
    srv, tmp, port = rig["srv"], rig["tmp"], rig["port"]
    rec, err = tmp / "pilot.jsonl", tmp / "pilot.err"
    route = tmp / "route.csv"   # a plan at the ship (not engaged: its positions are read)
    route.write_text("name,lat_deg,lon_deg\nA,50.0,-1.0\nB,50.05,-1.0\n")
    env = dict(os.environ, SIGNALK_TOKEN=srv.token)  # the token is not on the command line
    pilot = subprocess.Popen(
        cmd("pilot", "--connect", f"signalk://127.0.0.1:{srv.port}", "--gear",
            f"tcp://127.0.0.1:{port}", "--heading-source", "sim.HE", "--monitor-source",
            "sim.HC", "--route", str(route), "--position-source", "sim.GP",
            "--position-monitor", "sim.GN",
            "--set", str(HOLD), "--time-factor", str(X), "--record", str(rec),
            "--status-every", "0.5", "--local-control", "--json"),
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=open(err, "w"), env=env,
        text=True)
    rig["procs"].append(pilot)
    sim_err = rig["sim_err"]
    logs = (err.read_text, sim_err.read_text, srv.log)

    def logs_now():
        return [f() for f in logs]

    # 1. the ship turns from 350 to 30 deg on the headings that came through Signal K
    wait(lambda: (h := sim_heading(sim_err)) is not None and off(h, HOLD) < 2.0
         and " AUTO " in pilot_status(err), 120, "the turn to 30 deg", *logs_now())
    # 2. what the pilot sends is published, with its own $source
    st, body = srv.get("/signalk/v1/api/vessels/self/steering/autopilot")
    assert st == 200, body
    assert body["state"]["value"] == "auto" and body["state"]["$source"] == "coursekeeper.pilot"
    assert body["target"]["headingTrue"]["value"] == pytest.approx(HOLD * DEG, abs=1e-3)
    st, body = srv.get("/signalk/v1/api/vessels/self/steering/rudderAngleTarget")
    assert st == 200 and abs(body["value"]) < 35 * DEG
    # 3. the server goes away and comes back
    srv.stop()
    wait(lambda: "AUTO-FAIL" in pilot_status(err), 60, "the heading failure", *logs_now())
    srv.start()
    wait(lambda: " AUTO " in pilot_status(err) and "signalk connected" in pilot_status(err),
         90, "steering again after the restart", *logs_now())
    time.sleep(2.0)
    out, _ = pilot.communicate("quit\n", timeout=60)
    assert pilot.returncode == 0, err.read_text()[-3000:]
    s = json.loads(out)

    # one $source steered on, the others counted and ignored
    hs = s["heading_source"]
    assert hs["selected"] == "sim.HEHDT" and hs["monitor"] == "sim.HCHDT"
    assert hs["ignored"].get("sim.VW:HDT", 0) > 0 and hs["ignored"].get("sim.HC:HDG", 0) > 0
    assert not any(k.startswith("sim.HE") for k in hs["ignored"])
    assert s["loop"]["transport"]["connects"] >= 2 and s["loop"]["transport"]["published"] > 0
    assert s["loop"]["gear"]["tx_bytes"] > 0
    # the pilot's heading (from Signal K) agrees with the ship's (the sim's), on course
    truth = sim_heading(sim_err)
    assert off(s["heading_deg"], truth) < 1.5, (s["heading_deg"], truth)
    assert off(truth, HOLD) < 3.0
    assert s["rejected"]["field"] == 0 and s["rejected"]["framing"] == 0
    # the server's navigation.position of each receiver is a fix of its $source, selected by
    # it: sim.GP steers, sim.GN is the position monitor's (nav.test's, above, neither)
    trk = s["track"]
    assert trk["position_source"] == {"selected": "sim.GPGGA", "monitor": "sim.GNGGA"}
    assert trk["position_samples"]["ok"] > 10 and trk["position_samples"]["jump"] == 0

    # the failure: raised after the server went away, cleared after it came back; meanwhile
    # the rudder was ordered amidships on the gear link
    hist = s["alarm_history"]
    raised = [t for t, n, e in hist if n == "002" and e == "raised"]
    cleared = [t for t, n, e in hist if n == "002" and e == "cleared" and t > raised[-1]]
    assert raised and cleared, hist
    _, events = load(rec)
    during = [o for e in events if e["k"] == "tx" and raised[-1] < e["t"] < cleared[0]
              for o in orders(e["s"])]
    assert during and all(o.startswith("$AGROR,0.0,") for o in during)
    alr = [e["s"] for e in events if e["k"] == "tx" and "ALR" in e["s"]]
    assert any("HEADING SENSOR FAIL" in a for a in alr)

    # the record (Signal K lines) replays to the same orders
    meta, events = load(rec)
    assert meta["signalk_input"] is True
    h = build_helm(meta["autopilot"], meta["ship_model"], config_from_meta(meta),
                   meta["autopilot_options"])
    res = replay(events, h)
    assert res["orders"] > 100 and res["mismatches"] == 0


@pytest.mark.slow
def test_a_hung_server_gives_no_traceback_and_is_picked_up_again(rig):
    """The server frozen (SIGSTOP) for 15 s while the pilot steers on it, then resumed: the
    WebSocket's keepalive fails (websockets reports it with a traceback of its own), the
    heading times out, the pilot reconnects and steers on - and its stderr holds no
    traceback, only its own one-line link states."""
    import signal

    srv, tmp, port = rig["srv"], rig["tmp"], rig["port"]
    err = tmp / "hung.err"
    env = dict(os.environ, SIGNALK_TOKEN=srv.token)
    pilot = subprocess.Popen(
        cmd("pilot", "--connect", f"signalk://127.0.0.1:{srv.port}", "--gear",
            f"tcp://127.0.0.1:{port}", "--heading-source", "sim.HE", "--monitor-source",
            "none", "--set", str(HOLD), "--time-factor", str(X), "--status-every", "0.5",
            "--local-control", "--json"),
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=open(err, "w"), env=env,
        text=True)
    rig["procs"].append(pilot)
    wait(lambda: " AUTO " in pilot_status(err) and "signalk connected" in pilot_status(err),
         90, "steering on Signal K", err.read_text, srv.log)
    os.killpg(srv.proc.pid, signal.SIGSTOP)
    try:
        wait(lambda: "AUTO-FAIL" in pilot_status(err), 60, "the heading failure",
             err.read_text)
        time.sleep(15.0 - 2.0 / X)  # hung 15 s in all, as in the report (keepalive: 10 s)
    finally:
        os.killpg(srv.proc.pid, signal.SIGCONT)
    wait(lambda: " AUTO " in pilot_status(err) and "signalk connected" in pilot_status(err),
         90, "steering again after the hang", err.read_text, srv.log)
    out, _ = pilot.communicate("quit\n", timeout=60)
    text = err.read_text()
    assert pilot.returncode == 0, text[-3000:]
    assert "Traceback" not in text and "keepalive ping failed" not in text, text[-3000:]
    said = [ln for ln in text.splitlines() if not ln.startswith(("t=", "pilot: "))]
    assert said == [], said[:10]  # every line is the pilot's own (status or pilot: ...)
    tr = json.loads(out)["loop"]["transport"]
    assert tr["connects"] >= 2  # the hung connection was given up and a new one made
