"""The pilot's deciding part (Helm) in software-in-the-loop without sockets or clocks: the
simulated ship's sentences go straight into ``Helm.feed`` and its ROR back to the ship."""
import math
import subprocess
import sys
from dataclasses import replace

import pytest

from coursekeeper.cli.pilot import build_helm
from coursekeeper.errors import ConfigError
from coursekeeper.helm import alarms as al
from coursekeeper.helm import nmea
from coursekeeper.helm.loop import HelmConfig
from coursekeeper.helm.simship import Fault, SimConfig, SimShip
from coursekeeper.helm.transports import LineSplitter, parse_address
from coursekeeper.models import get_ship
from coursekeeper.units import DEG


class Rig:
    """Ship and pilot at 10 Hz on one ship-time axis; ``extra(t)`` adds input lines."""

    def __init__(self, autopilot="pid", cfg=HelmConfig(), psi0=0.0, faults=(),
                 accept_commands=True, **sim_kw):
        self.ship = get_ship("fuji")
        self.sim = SimShip(self.ship, SimConfig(psi0=psi0, **sim_kw), faults=faults)
        # HTC and ACK from the wire are off by default (issue 10 item 5): these tests send them
        self.helm = build_helm(autopilot, "fuji", replace(cfg, accept_commands=accept_commands))
        self.t = 0.0
        self.k = 0
        self.orders = []  # (t, delta_c rad)
        self.sent = []

    def run(self, until, extra=None, cmds=(), ticks=None):
        """Ship and sentences every 0.1 s; the pilot ticks then, or only where
        ``ticks(k)`` is true (a loaded loop that skipped the others)."""
        cmds = sorted(cmds)
        while self.t < until - 1e-9:
            t = self.k * 0.1
            self.sim.advance_to(t)
            for ln in self.sim.sentences():
                self.helm.feed(ln, t + 0.001)
            if extra is not None:
                for ln in extra(t):
                    self.helm.feed(ln, t + 0.002)
            while cmds and cmds[0][0] <= t:
                self.helm.command(t, cmds.pop(0)[1])
            out = self.helm.tick(t + 0.003) if ticks is None or ticks(self.k) else []
            self.sent.extend((t, s) for s in out)
            for s in out:
                o = nmea.parse(s)
                if isinstance(o, nmea.RudderOrder):
                    self.sim.handle(s)
                    self.orders.append((t, o.delta_c))
            self.k += 1
            self.t = self.k * 0.1
        return self


def test_engage_holds_present_heading_and_preset_never_moves_by_itself():
    rig = Rig(psi0=40 * DEG, faults=[Fault("cut", 30, 35), Fault("jump", 50, 51, 20 * DEG),
                                     Fault("invalid", 60, 62), Fault("freeze", 70, 80)])
    noise = [nmea.htd(90 * DEG, "H", 90 * DEG), nmea.frame("IIHTC,V,,,H,N,,,,,120.0,,,T,R"),
             nmea.alr("001", True, False, "X"), b"$GARBAGE*00", nmea.hdt(200 * DEG, "GP")]
    rig.run(1.0, cmds=[(0.0, "auto")])
    assert rig.helm.modes.mode == "AUTO"
    assert rig.helm.modes.psi_set == pytest.approx(40 * DEG, abs=0.3 * DEG)
    first = rig.helm.modes.psi_set
    rig.run(120.0, extra=lambda t: noise if int(t * 10) % 7 == 0 else [])
    assert rig.helm.modes.psi_set == first  # no operator command: not one bit changed
    hist = [(n, e) for _, n, e in rig.helm.alarms.am.history]
    assert (al.HEADING_FAIL, "raised") in hist
    # an operator command (HTC with status C) does change it
    rig.run(121.0, extra=lambda t: [nmea.htc(50 * DEG)])
    assert rig.helm.modes.psi_set == pytest.approx(50 * DEG)


def test_bumpless_engage_from_standby_with_rudder_over():
    rig = Rig(psi0=10 * DEG)
    rig.sim.order(8 * DEG)  # the helmsman's rudder
    rig.sim.x[-1] = 8 * DEG
    rig.run(5.0)
    assert rig.orders == [] and rig.helm.modes.mode == "STANDBY"
    rig.run(40.0, cmds=[(5.0, "auto")])
    o = [d for _, d in rig.orders]
    assert o[0] == pytest.approx(8 * DEG, abs=0.05 * DEG)
    steps = [abs(b - a) for a, b in zip(o, o[1:])]
    assert max(steps) < 0.5 * DEG  # no kick at engage


def test_rudder_mode_and_back_to_auto_are_bumpless_and_limit_is_indicated():
    rig = Rig()
    rig.run(20.0, cmds=[(0.0, "auto")])
    rig.run(30.0, extra=lambda t: [nmea.htc(None, "R", rudder_angle=-6 * DEG)] if t < 20.05 else [])
    assert rig.helm.modes.mode == "RUDDER" and rig.orders[-1][1] == pytest.approx(-6 * DEG)
    n = len(rig.orders)
    rig.run(60.0, extra=lambda t: [nmea.htc(None, "H", rudder_limit=5 * DEG)] if t < 30.05 else [])
    o = [d for _, d in rig.orders[n:]]
    # back in AUTO the first order starts from the last one (-6 deg), within the new 5 deg
    # limit: -5 exactly (without the bumpless start the autopilot, recovering the heading
    # lost to port, would order to starboard)
    assert o[0] == pytest.approx(-5 * DEG, abs=1e-12)
    assert max(abs(b - a) for a, b in zip(o, o[1:])) < 0.6 * DEG
    # a big course change runs into the 5 deg limit: orders limited, HTD says so
    rig.run(80.0, cmds=[(60.0, "+90")])
    o = [d for t, d in rig.orders if t > 60.0]
    assert max(abs(d) for d in o) <= 5 * DEG + 1e-12
    assert rig.helm.steering.at_limit or any(abs(d) == pytest.approx(5 * DEG) for d in o)
    htd = [nmea.parse(s) for t, s in rig.sent if t > 60 and s[3:6] == b"HTD"]
    assert any(h.rudder_status == "V" for h in htd)


def test_heading_failure_safe_action_alarm_and_recovery():
    rig = Rig(faults=[Fault("cut", 20.0, 25.0)])
    rig.run(40.0, cmds=[(0.0, "set 10")])
    hist = rig.helm.alarms.am.history
    t_raise = next(t for t, n, e in hist if n == al.HEADING_FAIL and e == "raised")
    t_clear = next(t for t, n, e in hist if n == al.HEADING_FAIL and e == "cleared")
    assert 2.0 <= t_raise - 19.901 <= 2.2  # last sample before the cut at 19.9 s
    assert 25.0 < t_clear <= 25.4
    during = [d for t, d in rig.orders if t_raise < t < t_clear - 0.01]
    assert during and all(d == 0.0 for d in during)
    assert rig.helm.mode_text == "AUTO"
    assert [e for _, e in rig.helm.log if "resumed" in e]
    # ALR went out for the raise
    alr = [nmea.parse(s) for _, s in rig.sent if s[3:6] == b"ALR"]
    assert any(a.number == al.HEADING_FAIL and a.active for a in alr)


def test_frozen_gyro_during_turn_is_a_failure():
    rig = Rig(faults=[Fault("freeze", 10.0, 60.0)])
    rig.run(40.0, cmds=[(0.0, "set 40")])
    assert rig.helm.alarms.hs.failed and rig.helm.alarms.hs.cause == "frozen"
    assert rig.helm.alarms.am.alerts[al.HEADING_FAIL].text.endswith("FROZEN")


def test_gyro_jump_is_latched_until_the_operator_acknowledges():
    rig = Rig(faults=[Fault("jump", 20.0, 1e9, 25 * DEG)])
    rig.run(30.0, cmds=[(0.0, "auto")])
    assert rig.helm.alarms.hs.failed and rig.helm.alarms.hs.cause == "jump"
    assert all(d == 0.0 for t, d in rig.orders if t > 21.0)
    rig.run(31.0, extra=lambda t: [nmea.ack(al.HEADING_FAIL)] if t < 30.05 else [])
    assert not rig.helm.alarms.hs.failed


def test_off_heading_alarm_escalates_and_ack_sentence_clears_backup():
    cfg = HelmConfig(alarm=al.AlarmSettings(off_heading_limit=5 * DEG, off_heading_delay=5.0))
    rig = Rig(autopilot="none", cfg=cfg)  # open loop rudder 0: ship holds, then we move the set
    rig.run(1.0, cmds=[(0.0, "auto")])
    rig.helm.modes.psi_set = 20 * DEG  # test-only: set without a commanded turn
    rig.helm.steering.setpoint.jump(20 * DEG)
    rig.run(45.0)
    hist = [(round(t), n, e) for t, n, e in rig.helm.alarms.am.history]
    raised = [t for t, n, e in hist if n == al.OFF_HEADING and e == "raised"]
    assert raised and 5 <= raised[0] <= 7
    assert any(n == al.BACKUP and e == "raised" and t >= raised[0] + 30 for t, n, e in hist)
    rig.run(46.0, extra=lambda t: [nmea.frame("IIACN,000000,,001,1,A,C")])
    assert al.BACKUP not in rig.helm.alarms.am.alerts
    assert rig.helm.alarms.am.alerts[al.OFF_HEADING].acknowledged


def test_heading_monitor_alarm_on_compass_disagreement():
    rig = Rig(compass_error=8 * DEG)
    rig.run(15.0, cmds=[(0.0, "auto")])
    assert rig.helm.alarms.am.alerts[al.HEADING_MONITOR].active
    assert rig.helm.alarms.mon.diff == pytest.approx(-8 * DEG, abs=1.5 * DEG)
    ok = Rig(compass_error=2 * DEG).run(15.0, cmds=[(0.0, "auto")])
    assert al.HEADING_MONITOR not in ok.helm.alarms.am.alerts


def test_local_commands_checked():
    rig = Rig()
    rig.run(1.0, cmds=[(0.0, "auto")])
    h = rig.helm
    s0 = h.modes.psi_set
    for bad in ["set nan", "set inf", "set", "fly 20", "+x", "rudder 1e9", "ack 1 2"]:
        assert h.command(1.0, bad).startswith("?")
    assert h.modes.psi_set == s0 and h.counts["commands_rejected"] == 7
    assert h.command(1.0, "+15") == "ok"
    # the set course is a compass course: 359.9 deg + 15 deg is 14.9 deg
    assert math.remainder(h.modes.psi_set - (s0 + 15 * DEG), 2 * math.pi) == \
        pytest.approx(0, abs=1e-12)
    assert h.command(1.0, "standby") == "ok" and h.modes.mode == "STANDBY"


@pytest.mark.parametrize("name", ["pid", "lqr-observer", "lqg", "fl-adaptive", "kb", "kb-hybrid"])
def test_observer_based_autopilots_steer_from_sensor_data(name):
    rig = Rig(autopilot=name, psi0=0.0)
    rig.run(150.0, cmds=[(0.0, "set 20")])
    # the knowledge-base laws settle slowly (they do in the engine too: kb 18.4 deg at 75 s);
    # kb-hybrid wanders within +-3.4 deg at 150 s over the sensor-noise seeds 0..5
    tol = 4.0 if name.startswith("kb") else 1.5
    assert abs(math.remainder(rig.sim.psi / DEG - 20.0, 360)) < tol
    assert rig.helm.counts["autopilot_errors"] == 0


@pytest.mark.parametrize("name", ["state-feedback", "lqr", "no-such-law"])
def test_laws_needing_true_state_or_unknown_are_refused(name):
    with pytest.raises(ConfigError):
        build_helm(name, "fuji", HelmConfig())


@pytest.mark.parametrize("addr", ["udp:/x", "tcp://:99", "tcp://h:x", "tcp://h:70000", "ftp://a:1",
                                  "serial://", "serial:///dev/x?baud=123", "udp://h:1?foo=1",
                                  "tcp-listen://:1/path"])
def test_bad_addresses_are_config_errors(addr):
    with pytest.raises(ConfigError):
        parse_address(addr)


def test_good_addresses():
    a = parse_address("udp://[::1]:10110")
    assert (a.scheme, a.host, a.port) == ("udp", "::1", 10110)
    a = parse_address("tcp-listen://:10110")
    assert a.host == "127.0.0.1"  # loopback unless told otherwise
    a = parse_address("serial:///dev/ttyUSB0?baud=38400")
    assert a.path == "/dev/ttyUSB0" and a.params["baud"] == "38400"


def test_line_splitter_reassembles_stream_chunks_and_drops_overlong():
    data = b"".join(nmea.hdt(i * DEG) for i in range(50)) + b"x" * 5000 + b"\n" + nmea.rot(0.0)
    sp = LineSplitter()
    lines = []
    for i in range(0, len(data), 7):
        lines += sp.feed(data[i:i + 7])
    assert len(lines) == 51 and sp.dropped == 1
    assert all(nmea.parse(ln) for ln in lines)


@pytest.mark.parametrize("argv", [["pilot"], ["pilot", "--connect", "bogus"],
                                  ["pilot", "--replay", "/nonexistent.jsonl"],
                                  ["pilot", "--connect", "udp://127.0.0.1:9", "--autopilot", "lqr"],
                                  ["pilot", "--connect", "udp://127.0.0.1:9", "--rate", "500"],
                                  ["sim-server", "--ship", "nope", "--listen", "udp://127.0.0.1:9"],
                                  ["sim-server", "--ship", "fuji", "--listen", "tcp://h:1"],
                                  ["sim-server", "--ship", "fuji", "--listen",
                                   "udp://127.0.0.1:0", "--fault", "boom@1:2"]])
def test_cli_bad_input_is_a_message_not_a_traceback(cli, argv):
    # in this process (the command's own main); ``pilot`` alone also as a real child process
    p = cli(argv, real=argv == ["pilot"])
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and "error" in p.stderr


def test_serial_transport_on_a_pseudo_terminal():
    import os
    import time

    from coursekeeper.helm.transports import open_transport

    master, slave = os.openpty()
    try:
        tr = open_transport(f"serial://{os.ttyname(slave)}?baud=4800")
        try:
            os.write(master, nmea.hdt(12.5 * DEG) + nmea.rot(0.0)[:8])  # a line and a half
            lines = []
            for _ in range(50):
                lines += tr.poll()
                if lines:
                    break
                time.sleep(0.01)
            assert [nmea.parse(ln).psi for ln in lines] == [pytest.approx(12.5 * DEG)]
            tr.send(nmea.ror(-3 * DEG))
            time.sleep(0.05)
            assert os.read(master, 200).startswith(b"$AGROR,-3.0,A")
        finally:
            tr.close()
    finally:
        os.close(master)
        os.close(slave)


def test_htc_preset_rate_of_turn_moves_the_set_point_at_that_rate():
    rig = Rig(autopilot="lqr-observer")
    rig.run(1.0, cmds=[(0.0, "auto 0")])
    cmd = nmea.htc(30 * DEG, turn_mode="T", turn_rate=12 * DEG / 60)  # 12 deg/min
    rig.run(2.0, extra=lambda t: [cmd] if t < 1.05 else [])
    assert rig.helm.modes.psi_set == pytest.approx(30 * DEG)
    rig.run(51.0)
    # the simulation's RateTurn reference (issue 11: one preset-rate turn, not a plain ramp):
    # it builds the 0.2 deg/s up in max(10 s, T/2) = 10 s (FUJI: T = 8 s), so after 50 s
    # of turning it is 0.2 * (50 - 10 / 2) = 9.0 deg round (a ramp would be at 10.0)
    psi_ref = rig.helm.steering.setpoint.psi_ref
    assert psi_ref / DEG == pytest.approx(0.2 * (50.0 - 10.0 / 2), abs=0.05)
    rig.run(200.0)
    assert rig.helm.steering.setpoint.psi_ref == pytest.approx(30 * DEG)
    assert abs(math.remainder(rig.sim.psi / DEG - 30, 360)) < 1.0
    assert not [n for _, n, e in rig.helm.alarms.am.history if n == al.OFF_HEADING]


@pytest.mark.parametrize("how", ["auto 60", "set 60", "+60"])
def test_every_way_of_commanding_a_turn_suppresses_the_off_heading_alarm(how):
    cfg = HelmConfig(alarm=al.AlarmSettings(off_heading_limit=5 * DEG, off_heading_delay=5.0))
    rig = Rig(cfg=cfg)
    rig.run(150.0, cmds=[(0.0, "auto 0"), (10.0, how)])
    assert rig.helm.modes.psi_set == pytest.approx(60 * DEG)
    assert not [n for _, n, e in rig.helm.alarms.am.history if n == al.OFF_HEADING]
    assert abs(math.remainder(rig.sim.psi / DEG - 60, 360)) < 1.5


def test_stuck_rudder_raises_rudder_not_following():
    rig = Rig(faults=[Fault("rudder-stuck", 5.0, 1e9)])
    rig.run(60.0, cmds=[(0.0, "auto 0"), (6.0, "set 40")])
    hist = [(t, n, e) for t, n, e in rig.helm.alarms.am.history if n == al.RUDDER_STUCK]
    assert hist and hist[0][2] == "raised" and hist[0][0] < 15.0
    ok = Rig().run(60.0, cmds=[(0.0, "auto 0"), (6.0, "set 40")])
    assert not [n for _, n, e in ok.helm.alarms.am.history if n == al.RUDDER_STUCK]


def test_sim_server_in_a_seaway_runs_and_stops_by_itself(tmp_path):
    log = tmp_path / "sim.csv"
    p = subprocess.run([sys.executable, "-m", "coursekeeper", "sim-server", "--ship", "fuji",
                        "--listen", "udp://127.0.0.1:0", "--sea-state", "5", "--time-factor", "50",
                        "--duration", "50", "--log", str(log)], capture_output=True, timeout=60)
    assert p.returncode == 0, p.stderr.decode()
    rows = log.read_text().splitlines()
    assert rows[0].startswith("t_s,psi_deg")
    # judged in ship time: a loaded machine may skip emissions, never the ship's clock
    t = [float(r.split(",")[0]) for r in rows[1:]]
    assert len(t) >= 10 and all(b > a for a, b in zip(t, t[1:]))
    assert t[-1] == pytest.approx(50.0, abs=1e-3)  # it ran to its duration, logged its end


def test_a_failing_autopilot_raises_a_fault_and_the_order_is_held():
    from coursekeeper.autopilots.base import Autopilot
    from coursekeeper.helm.loop import Helm

    class Flaky(Autopilot):
        def step(self, t, meas, psi_set):
            if 5.0 <= t < 6.0:
                return float("nan")
            if 7.0 <= t < 7.5:
                raise ZeroDivisionError("boom")
            return 0.02

    helm = Helm(Flaky(dt=0.1), HelmConfig(), get_ship("fuji"))
    out = []
    for k in range(100):
        t = k * 0.1
        helm.feed(nmea.hdt(10 * DEG), t)
        if k == 1:
            helm.command(t, "auto")
        out.append((t, helm.tick(t + 0.001)))
    hist = [(round(t, 1), n, e) for t, n, e in helm.alarms.am.history if n == al.AUTOPILOT_FAULT]
    assert [e for _, _, e in hist] == ["raised", "cleared", "raised", "cleared"]
    assert helm.counts["autopilot_errors"] == 15
    rors = [nmea.parse(s).delta_c for t, o in out for s in o if s[3:6] == b"ROR"]
    # the first heading is confirmed by three samples (issue 10 item 3): AUTO from tick 2
    assert all(math.isfinite(d) for d in rors) and len(rors) == 98


def test_htc_off_heading_limit_outside_5_30_is_refused():
    rig = Rig()
    rig.run(1.0, extra=lambda t: [nmea.htc(None, "H", off_heading_limit=15 * DEG)])
    assert rig.helm.alarms.off.s.off_heading_limit == pytest.approx(15 * DEG)
    n = rig.helm.counts["commands_rejected"]
    rig.run(1.2, extra=lambda t: [nmea.htc(None, "H", off_heading_limit=40 * DEG)])
    assert rig.helm.alarms.off.s.off_heading_limit == pytest.approx(15 * DEG)
    assert rig.helm.counts["commands_rejected"] > n


@pytest.mark.parametrize("host", ["127.0.0.1", "[::1]"])
def test_udp_and_tcp_transports_in_process(host):
    import socket
    import time

    from coursekeeper.helm.transports import open_transport, wait

    if host == "[::1]" and not socket.has_ipv6:
        pytest.skip("no IPv6")

    def pump(a, b, n=50):
        got = []
        for _ in range(n):
            wait([a, b], 0.02)
            got += b.poll()
            a.poll()
            if got:
                return got
        return got

    try:
        srv = open_transport(f"udp-listen://{host}:0")
    except ConfigError:
        pytest.skip(f"cannot bind {host}")
    port = srv.local_address[1]
    cli = open_transport(f"udp://{host}:{port}")
    cli.send(nmea.hdt(1.0))
    assert [nmea.parse(x).psi for x in pump(cli, srv)] == [pytest.approx(1.0, abs=1e-3)]
    srv.send(nmea.ror(0.05))  # to every peer heard from
    assert nmea.parse(pump(srv, cli)[0]).delta_c == pytest.approx(0.05, abs=1e-3)
    # a fixed destination with ?send=
    third = open_transport(f"udp-listen://{host}:0")
    fwd = open_transport(f"udp-listen://{host}:0?send={host}:{third.local_address[1]}")
    fwd.send(nmea.rot(0.0))
    assert pump(fwd, third)
    for t in (srv, cli, third, fwd):
        t.close()
    ts = open_transport(f"tcp-listen://{host}:0")
    tc = open_transport(f"tcp://{host}:{ts.local_address[1]}")
    for _ in range(50):
        ts.poll()
        tc.poll()
        if tc.connected and ts.connected:
            break
        time.sleep(0.01)
    tc.send(nmea.hdt(2.0) + nmea.hdt(3.0)[:5])
    assert len(pump(tc, ts)) == 1
    ts.send(nmea.ror(-0.05))
    assert nmea.parse(pump(ts, tc)[0]).delta_c == pytest.approx(-0.05, abs=1e-3)
    tc.close()
    ts.close()


def test_alf_alerts_follow_the_alert_states():
    cfg = HelmConfig(alerts="both")
    rig = Rig(cfg=cfg, faults=[Fault("cut", 10.0, 15.0)])
    rig.run(40.0, cmds=[(0.0, "auto"), (20.0, "ack 002")])
    alf = [nmea.parse(s) for _, s in rig.sent if s[3:6] == b"ALF" and b",002," in s]
    states = [a.state for a in alf]
    # raised (V, unacknowledged), rectified before the ack (U), normal after it (N)
    assert states[0] == "V" and "U" in states and states[-1] == "N"
    revs = [a.revision for a in alf]
    assert revs == sorted(revs[:-1]) + [revs[-1]] and alf[0].priority == "A"
    assert any(s[3:6] == b"ALR" for _, s in rig.sent)
