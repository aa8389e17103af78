"""The pilot's Signal K control channel (helm/skcontrol.py) without a Signal K server: the
provider methods as the plugin forwards them, over loopback HTTP with the token, applied by
the Helm as remote operator commands, recorded and replayed; the simulated ship in lock
step on one ship-time axis (no wall clock in any assertion)."""
import http.client
import json
import math
import os
import socket
import threading

import pytest

from coursekeeper.cli.pilot import build_helm
from coursekeeper.errors import ConfigError
from coursekeeper.helm import alarms as al
from coursekeeper.helm import nmea, skcontrol
from coursekeeper.helm.loop import HelmConfig
from coursekeeper.helm.record import Recorder, load, replay
from coursekeeper.helm.simship import SimConfig, SimShip
from coursekeeper.models import get_ship
from coursekeeper.units import DEG, wrap_pi

TOKEN = "test-token-0123456789abcdef"


def request(ctl, method, path, body=None, token=TOKEN):
    c = http.client.HTTPConnection("127.0.0.1", ctl.port, timeout=5)
    try:
        data = None if body is None else json.dumps(body)
        headers = {"Content-Type": "application/json"}
        if token is not None:
            headers["Authorization"] = f"Bearer {token}"
        c.request(method, path, data, headers)
        r = c.getresponse()
        return r.status, json.loads(r.read() or b"null")
    finally:
        c.close()


def raw(ctl, data):
    """Send bytes as they are (hostile requests) and return the reply's bytes."""
    with socket.create_connection(("127.0.0.1", ctl.port), timeout=5) as c:
        c.sendall(data)
        out = b""
        while True:
            b = c.recv(4096)
            if not b:
                return out
            out += b


class Rig:
    """FUJI in lock step with a Helm at 10 Hz; ``ctl`` (a real ControlServer) is served
    between the sentences and the tick, as the real-time loop does."""

    def __init__(self, rec=None, psi0=0.0):
        self.ship = get_ship("fuji")
        self.sim = SimShip(self.ship, SimConfig(psi0=psi0))
        self.helm = build_helm("pid", "fuji", HelmConfig())
        self.ctl = skcontrol.ControlServer(0, TOKEN)
        self.rec, self.k, self.orders = rec, 0, []
        self.feed = True

    def step(self):
        t = self.k * 0.1
        self.sim.advance_to(t)
        if self.feed:
            for ln in self.sim.sentences():
                if self.rec is not None:
                    self.rec.rx(t + 0.001, ln)
                self.helm.feed(ln, t + 0.001)
        self.ctl.serve(t + 0.002, self.helm, self.rec)
        if self.rec is not None:
            self.rec.tick(t + 0.003)
        out = self.helm.tick(t + 0.003)
        if self.rec is not None and out:
            self.rec.tx(t + 0.003, b"".join(out))
        self.ctl.publish(self.helm)
        for s in out:
            o = nmea.parse(s)
            if isinstance(o, nmea.RudderOrder):
                self.sim.handle(s)
                self.orders.append(o.delta_c)
        self.k += 1

    def run(self, seconds):
        for _ in range(round(seconds / 0.1)):
            self.step()

    def call(self, method, value=None):
        """A provider method from another thread (as the plugin's request arrives) while
        the rig keeps stepping; returns (HTTP status, reply)."""
        out = {}
        th = threading.Thread(target=lambda: out.update(r=request(
            self.ctl, "POST", "/command", {"method": method, "value": value})))
        th.start()
        for _ in range(200):  # at most 20 ship seconds: the reply comes at the next serve
            self.step()
            th.join(0.01)
            if not th.is_alive():
                break
        th.join(5)
        assert "r" in out, f"no reply to {method}"
        return out["r"]


def heading_deg(rig):
    """The ship's true heading (the simulation's, not the pilot's estimate)."""
    return rig.sim.psi / DEG


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.ctl.close()


def test_command_text_maps_every_method_and_rejects_the_rest():
    t = skcontrol.command_text
    assert t("engage") == "auto" and t("disengage") == "standby"
    assert t("setState", "enabled") == "auto" and t("setState", "disabled") == "standby"
    # radians in, degrees in the command line, read back to the same float
    assert t("setTarget", 30 * DEG) == "set 30" and t("setTarget", 1.0) == "set 57.29577951"
    assert t("adjustTarget", 10 * DEG).startswith("+") and t("adjustTarget", -0.1)[0] == "-"
    assert t("dodge", None) == "dodge off" and t("dodge", 0) == "dodge 0"
    assert t("tack", "port") == "tack port" and t("courseNextPoint") == "route next"
    for method, value in (("setTarget", math.nan), ("setTarget", "30"), ("setTarget", True),
                          ("adjustTarget", 1e9), ("setState", "auto"), ("tack", "up"),
                          ("setMode", "gps; rm"), ("fly", None)):
        with pytest.raises(skcontrol.BadRequest):
            t(method, value)
    assert set(skcontrol.METHODS) | {"getData", "getState", "getMode", "getTarget"} == {
        "getData", "getState", "setState", "getMode", "setMode", "getTarget", "setTarget",
        "adjustTarget", "engage", "disengage", "dodge", "tack", "gybe", "courseCurrentPoint",
        "courseNextPoint"}


def test_token_loopback_and_bad_requests(rig, tmp_path):
    rig.run(1.0)
    assert request(rig.ctl, "GET", "/state", token=None)[0] == 401
    assert request(rig.ctl, "GET", "/state", token=TOKEN + "x")[0] == 401
    code, reply = request(rig.ctl, "POST", "/command", {"method": "engage"}, token="wrong")
    assert code == 401 and rig.helm.modes.mode == "STANDBY"
    assert request(rig.ctl, "POST", "/command", {"method": "fly"})[0] == 400
    assert request(rig.ctl, "POST", "/command", ["engage"])[0] == 400
    assert request(rig.ctl, "GET", "/etc/passwd")[0] == 404
    assert raw(rig.ctl, b"POST /command HTTP/1.0\r\nAuthorization: Bearer " + TOKEN.encode()
               + b"\r\nContent-Length: 1000000000\r\n\r\n").startswith(b"HTTP/1.0 413")
    assert raw(rig.ctl, b"POST /command HTTP/1.0\r\nAuthorization: Bearer " + TOKEN.encode()
               + b"\r\nContent-Length: 4\r\n\r\n\xff\xfe{}").startswith(b"HTTP/1.0 400")
    assert rig.ctl.counts["unauthorised"] == 3 and rig.ctl.counts["bad_requests"] == 3
    assert rig.helm.counts["commands"] == 0  # nothing reached the Helm
    with pytest.raises(ConfigError, match="loopback"):
        skcontrol.ControlServer(0, TOKEN, host="0.0.0.0")
    with pytest.raises(ConfigError, match="shorter than 16"):
        skcontrol.ControlServer(0, "short")
    f = tmp_path / "token"
    f.write_text(TOKEN + "\n")
    os.chmod(f, 0o644)
    with pytest.raises(ConfigError, match="chmod 600"):
        skcontrol.read_token(str(f))
    os.chmod(f, 0o600)
    assert skcontrol.read_token(str(f)) == TOKEN
    assert skcontrol.read_token(None, {skcontrol.TOKEN_ENV: TOKEN}) == TOKEN
    with pytest.raises(ConfigError, match="needs a token"):
        skcontrol.read_token(None, {})


def test_a_stalled_client_does_not_hold_up_the_loop(rig):
    """A local process that connects and sends nothing; the loop's side never waits for the
    channel: every tick steers."""
    rig.run(1.0)
    rig.call("engage")
    n0 = len(rig.orders)
    with socket.create_connection(("127.0.0.1", rig.ctl.port), timeout=5):
        rig.run(5.0)  # 50 ticks while the connection hangs
    assert len(rig.orders) - n0 == 50 and rig.helm.modes.mode == "AUTO"


def test_engage_only_with_a_valid_heading(rig):
    rig.feed = False
    rig.run(1.0)
    st = request(rig.ctl, "GET", "/state")[1]
    assert st["state"] == "off-line" and "no valid heading" in st["reason"]
    code, reply = rig.call("engage")
    assert code == 409 and "no valid heading" in reply["message"]
    assert rig.helm.modes.mode == "STANDBY" and rig.helm.modes.pending is None  # not left pending
    rig.feed = True
    rig.run(1.0)
    code, reply = rig.call("engage")
    assert code == 200 and reply["status"]["state"] == "enabled" and rig.helm.modes.mode == "AUTO"
    # the target is the heading held at engage (radians)
    assert abs(wrap_pi(reply["status"]["target"] - rig.helm.estimator.meas.psi)) < 0.5 * DEG
    events = [e for _, e in rig.helm.log if "signalk command" in e]
    assert "refused: no valid heading" in events[0] and events[1].endswith("done")


def test_target_adjust_dodge_and_refusals_steer_the_ship(rig):
    rig.run(1.0)
    assert rig.call("setTarget", 30 * DEG)[0] == 409  # not engaged: engage first
    assert rig.call("engage")[0] == 200
    assert rig.call("setTarget", 30 * DEG)[0] == 200
    rig.run(90)
    assert abs(heading_deg(rig) - 30) < 1.5
    code, reply = rig.call("adjustTarget", 10 * DEG)
    assert code == 200 and abs(reply["status"]["target"] - 40 * DEG) < 1e-9
    rig.run(60)
    assert abs(heading_deg(rig) - 40) < 1.5
    # dodge: enter at the course, 10 deg to port, the ship follows; cancel: back to 40
    assert rig.call("dodge", 0)[1]["status"]["mode"] == "dodge"
    code, reply = rig.call("dodge", -10 * DEG)
    assert code == 200 and abs(reply["status"]["target"] - 30 * DEG) < 1e-9
    assert [a["id"] for a in reply["status"]["actions"] if a["available"]] == ["dodge"]
    rig.run(60)
    assert abs(heading_deg(rig) - 30) < 1.5
    code, reply = rig.call("dodge", None)
    assert code == 200 and reply["status"]["mode"] == "compass"
    assert abs(reply["status"]["target"] - 40 * DEG) < 1e-9
    rig.run(60)
    assert abs(heading_deg(rig) - 40) < 1.5
    # refused with the reason, state unchanged
    for method, value, code in (("tack", "port", 501), ("gybe", "starboard", 501),
                                ("courseCurrentPoint", None, 501), ("setMode", "wind", 409),
                                ("dodge", None, 409)):
        c, reply = rig.call(method, value)
        assert c == code and reply["state"] == "FAILED" and reply["message"], method
    assert "motor ships" in rig.call("tack", "port")[1]["message"]
    assert rig.call("setMode", "compass")[0] == 200
    assert abs(rig.helm.modes.psi_set - 40 * DEG) < 1e-9 and rig.helm.modes.mode == "AUTO"
    # no order ever beyond the rudder limit, whatever was commanded
    assert max(abs(d) for d in rig.orders) <= rig.helm.limit.value + 1e-12
    assert rig.call("disengage")[0] == 200 and rig.helm.modes.mode == "STANDBY"
    st = request(rig.ctl, "GET", "/state")[1]
    assert st["state"] == "disabled" and st["engaged"] is False and st["target"] is None


def test_big_dodge_refused_and_a_new_target_ends_the_dodge(rig):
    rig.run(1.0)
    rig.call("engage")
    psi0 = rig.helm.modes.psi_set
    for _ in range(4):
        assert rig.call("dodge", 20 * DEG)[0] == 200
    assert rig.call("dodge", 20 * DEG)[0] == 409  # 100 deg: beyond the dodge limit
    assert abs(wrap_pi(rig.helm.modes.psi_set - psi0 - 80 * DEG)) < 1e-9
    assert rig.call("setState", "enabled")[0] == 200  # engaged already: the dodge goes on
    assert rig.helm.modes.dodging and abs(wrap_pi(rig.helm.modes.psi_set - psi0 - 80 * DEG)) < 1e-9
    assert rig.call("setTarget", 10 * DEG)[0] == 200
    assert not rig.helm.modes.dodging and rig.call("dodge", None)[0] == 409


def test_alarms_become_signal_k_notifications(rig):
    rig.run(1.0)
    rig.call("engage")
    rig.feed = False  # the gyro goes silent: heading sensor failure, safe action
    rig.run(3.0)
    st = request(rig.ctl, "GET", "/state")[1]
    note = st["notifications"]["headingSensorFail"]
    assert note["state"] == "alarm" and "sound" in note["method"] and "002" in note["message"]
    assert st["state"] == "off-line" and st["engaged"] is True
    assert st["notifications"]["heading"]["state"] == "normal"
    assert set(st["notifications"]) == set(skcontrol.NOTIFICATION.values())
    rig.feed = True
    rig.run(1.0)
    assert skcontrol.status(rig.helm)["state"] == "enabled"
    st = skcontrol.status(rig.helm, gear=False)  # the link to the steering gear down
    assert st["state"] == "off-line" and st["reason"].startswith("the steering gear's link")
    assert len(skcontrol.NOTIFICATION) == len(al.TEXTS)


def test_signal_k_commands_are_recorded_and_replayed(tmp_path):
    path = tmp_path / "sk.jsonl"
    rec = Recorder(str(path), {"autopilot": "pid"})
    rig = Rig(rec)
    try:
        rig.run(1.0)
        rig.call("engage")
        rig.call("setTarget", 30 * DEG)
        rig.run(20)
        rig.call("adjustTarget", 10 * DEG)
        rig.call("dodge", 0)
        rig.call("dodge", 5 * DEG)
        rig.run(10)
        rig.call("tack", "port")
        rig.call("dodge", None)
        rig.run(10)
        rig.call("disengage")
        rig.run(1)
    finally:
        rig.ctl.close()
        rec.close()
    _, events = load(str(path))
    cmds = [(e["s"], e.get("src")) for e in events if e["k"] == "cmd"]
    assert [c for c, _ in cmds][:2] == ["auto", skcontrol.command_text("setTarget", 30 * DEG)]
    assert {s for _, s in cmds} == {"signalk"} and len(cmds) == 8
    fresh = build_helm("pid", "fuji", HelmConfig())
    res = replay(events, fresh)
    assert res["mismatches"] == 0 and res["orders"] == res["recorded_orders"] > 100
    assert [e for _, e in fresh.log] == [e for _, e in rig.helm.log]


@pytest.mark.parametrize("flags, words", [
    (["--signalk-control", "10111"], "needs a token"),
    (["--signalk-token-file", "x"], "without --signalk-control"),
    (["--signalk-control", "70000"], "accepted 1..65535"),
    (["--signalk-control", "10111", "--signalk-token-file", "/nonexistent"], "cannot read"),
])
def test_cli_refuses_a_control_channel_it_cannot_open_safely(flags, words, capsys,
                                                            monkeypatch):
    from coursekeeper.cli import main

    monkeypatch.delenv(skcontrol.TOKEN_ENV, raising=False)
    assert main(["pilot", "--connect", "udp://127.0.0.1:9", *flags, "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and words in err[0], err


def _still_open(s):
    """The peer has not closed ``s`` (no EOF, no reset) - read without waiting."""
    s.setblocking(False)
    try:
        return s.recv(1) != b""
    except BlockingIOError:
        return True
    except OSError:
        return False
    finally:
        s.setblocking(True)


def _eof(s, guard=10.0):
    """Everything ``s`` receives until the peer closes it (a hang guard, not a speed bound)."""
    s.settimeout(guard)
    out = b""
    while True:
        b = s.recv(4096)
        if not b:
            return out
        out += b


def test_idle_and_trickling_clients_cannot_delay_a_state_read():
    """100 connections that send nothing and 10 that send their request a byte at a time,
    with a head timeout of 10 minutes, so that none of them is dropped for being slow while
    the test runs: the authenticated state read is answered all the same, with the state of
    the last tick, and the loop steers every tick meanwhile.  By construction: the reply
    cannot have waited for any of them (none timed out); the connection limit dropped the
    oldest idle ones to make room (exactly as many as were over it), never a request."""
    rig = Rig()
    rig.ctl.close()
    rig.ctl = skcontrol.ControlServer(0, TOKEN, head_timeout=600.0)
    try:
        rig.run(1.0)
        rig.call("engage")
        idle = [socket.create_connection(("127.0.0.1", rig.ctl.port)) for _ in range(100)]
        slow = [socket.create_connection(("127.0.0.1", rig.ctl.port)) for _ in range(10)]
        for s in slow:
            s.sendall(b"GET /state HTTP/1.1\r\nX-Slow: ")
        n0 = len(rig.orders)
        rig.run(2.0)
        for s in slow:
            s.sendall(b"a")  # still trickling
        code, st = request(rig.ctl, "GET", "/state")
        assert code == 200 and st["engaged"] is True
        assert st["t"] == pytest.approx(rig.helm.t_last)  # the last tick's state
        assert len(rig.orders) - n0 == 20 and rig.helm.modes.mode == "AUTO"
        c = rig.ctl.counts
        assert c["dropped_idle"] == 0 and c["timeouts"] == 0
        assert c["evicted"] == 110 + 1 - skcontrol.MAX_CONNECTIONS  # the read got in too
        everyone = idle + slow
        open_now = [_still_open(s) for s in everyone]
        # the oldest went first: the evicted are the first ones opened
        k = c["evicted"]
        assert not any(open_now[:k]) and all(open_now[k:])
        for s in everyone:
            s.close()
    finally:
        rig.ctl.close()


def test_unauthenticated_connections_closed_at_once_and_slow_ones_dropped():
    """Without the token: the 401 and the connection closed behind it, on an HTTP/1.1
    keep-alive request (the head timeout is 10 minutes, so the close is the reply's, not a
    timer's).  A client that trickles its request head is dropped at the head timeout."""
    ctl = skcontrol.ControlServer(0, TOKEN, head_timeout=600.0)
    try:
        with socket.create_connection(("127.0.0.1", ctl.port)) as s:
            s.sendall(b"GET /state HTTP/1.1\r\nHost: x\r\nConnection: keep-alive\r\n\r\n")
            out = _eof(s)
        assert out.startswith(b"HTTP/1.1 401") and ctl.counts["unauthorised"] == 1
        with socket.create_connection(("127.0.0.1", ctl.port)) as s:  # with it: closed too
            s.sendall(b"GET /state HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer "
                      + TOKEN.encode() + b"\r\n\r\n")
            assert _eof(s).startswith(b"HTTP/1.1 503")  # no tick yet
    finally:
        ctl.close()
    ctl = skcontrol.ControlServer(0, TOKEN, head_timeout=0.3)
    try:
        with socket.create_connection(("127.0.0.1", ctl.port)) as s:
            s.settimeout(10.0)
            got = b"x"
            for _ in range(200):  # a byte every 50 ms: never a whole head
                try:
                    s.sendall(b"G")
                    got = s.recv(1)
                except socket.timeout:
                    continue
                except OSError:
                    got = b""
                if not got:
                    break
            assert got == b"" and ctl.counts["dropped_idle"] == 1
        # a body promised and not sent: dropped after the same time, 408
        with socket.create_connection(("127.0.0.1", ctl.port)) as s:
            s.sendall(b"POST /command HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer "
                      + TOKEN.encode() + b"\r\nContent-Length: 100\r\n\r\n{")
            assert _eof(s).startswith(b"HTTP/1.1 408") and ctl.counts["dropped_idle"] == 2
    finally:
        ctl.close()


def test_a_request_in_progress_is_never_the_one_dropped_at_the_limit():
    """A command waiting for the loop holds the oldest connection; 70 idle ones come after
    it, more than the limit: the ones dropped to make room are idle ones, and the command
    gets its answer when the loop serves it."""
    rig = Rig()
    rig.ctl.close()
    rig.ctl = skcontrol.ControlServer(0, TOKEN, head_timeout=600.0)
    idle = []
    try:
        rig.run(1.0)
        out = {}
        th = threading.Thread(target=lambda: out.update(r=request(
            rig.ctl, "POST", "/command", {"method": "engage"})))
        th.start()
        for _ in range(500):  # until the command waits in the queue (a hang guard)
            if rig.ctl.q.qsize():
                break
            th.join(0.01)
        assert rig.ctl.q.qsize() == 1
        idle = [socket.create_connection(("127.0.0.1", rig.ctl.port)) for _ in range(70)]
        request(rig.ctl, "GET", "/state")  # all 70 are in (the server is past them)
        assert rig.ctl.counts["evicted"] == 70 + 1 + 1 - skcontrol.MAX_CONNECTIONS
        rig.step()  # the loop serves the command
        th.join(10)
        assert out["r"][0] == 200 and rig.helm.modes.mode == "AUTO"
    finally:
        for s in idle:
            s.close()
        rig.ctl.close()
