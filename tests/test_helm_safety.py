"""The pilot's parts under load and hostile input, in ship time (no clocks, no sockets):
the autopilot stepped with the time that passed, bumpless transfer, source selection, the
rudder limit, commands from the wire, alarm sentences, bounded logs, input overload."""
import math
import random

import pytest
from pynmeagps import NMEAReader

from coursekeeper.autopilots.base import Autopilot
from coursekeeper.cli.pilot import accept_commands_default, build_helm, config_from_meta
from coursekeeper.errors import ConfigError
from coursekeeper.eventlog import KEEP
from coursekeeper.helm import alarms as al
from coursekeeper.helm import nmea
from coursekeeper.helm.commands import parse_command
from coursekeeper.helm.loop import Helm, HelmConfig
from coursekeeper.models import get_ship
from coursekeeper.units import DEG
from test_helm_loop import Rig


class Recording(Autopilot):
    """A constant order that records the times it is stepped at."""

    def __init__(self, dt=0.1, order=0.0):
        super().__init__(dt)
        self.order, self.times, self.resets = order, [], 0

    def reset(self, ops=None, n_runs=None, meas0=None, psi_set0=0.0):
        self.resets += 1

    def step(self, t, meas, psi_set):
        self.times.append(t)
        return self.order


def steady_helm(ap, cfg=HelmConfig(), psi=10 * DEG):
    helm = Helm(ap, cfg, get_ship("fuji"))
    for k in range(3):
        helm.feed(nmea.hdt(psi), 0.1 * k)
    helm.command(0.2, "auto")
    return helm


def irregular_ticks(seed, t0, t1, dt=0.1, skip=0.45, jitter=0.02):
    """Tick times of a loaded loop: about ``skip`` of the periods missed, each tick late by
    up to ``jitter`` seconds."""
    rng = random.Random(seed)
    k0, k1 = round(t0 / dt), round(t1 / dt)
    return [k * dt + rng.uniform(0, jitter) for k in range(k0, k1) if rng.random() > skip]


def test_autopilot_is_stepped_once_for_every_dt_that_passed():
    ap = Recording()
    helm = steady_helm(ap)
    times = irregular_ticks(1, 0.3, 30.0)
    for t in times:
        helm.feed(nmea.hdt(10 * DEG), t - 0.001)
        helm.tick(t)
    assert len(times) < 0.65 * 297  # the loop really skipped ticks
    # one step per 0.1 s of ship time from the first tick to the last, none missed
    assert len(ap.times) == round((times[-1] - times[0]) / 0.1) + 1
    steps = [b - a for a, b in zip(ap.times, ap.times[1:])]
    assert all(s == pytest.approx(0.1, abs=0.021) for s in steps)
    assert ap.times[-1] == times[-1]  # the last step of a tick is at the tick's own time
    assert helm.counts["autopilot_steps"] == len(ap.times) and ap.resets == 1


def test_a_tick_that_comes_early_holds_the_order_without_stepping():
    ap = Recording(order=0.01)
    helm = steady_helm(ap)
    helm.tick(0.3)
    assert helm.steering.order == 0.0  # bumpless from the rudder amidships
    helm.tick(0.33)  # a heading-synchronised tick 0.03 s after the last
    # not stepped: the autopilot's 0.01 held, the bump decayed over the 0.03 s that passed
    assert ap.times == [0.3]
    assert helm.steering.order == pytest.approx(0.01 - 0.01 * math.exp(-0.03 / 5.0), rel=1e-12)
    helm.tick(0.4)
    assert ap.times == [0.3, 0.4]


def test_after_a_gap_beyond_max_gap_the_autopilot_resumes_with_its_state():
    ap = Recording(order=0.05)
    helm = steady_helm(ap, HelmConfig(max_gap=2.0))
    for k in range(3, 60):
        helm.feed(nmea.hdt(10 * DEG), 0.1 * k)
        helm.tick(0.1 * k + 0.001)
    n_steps = len(ap.times)
    helm.feed(nmea.hdt(10 * DEG), 8.0)
    helm.tick(8.001)  # 2.1 s without a tick
    assert helm.counts["autopilot_reinit"] == 1
    assert ap.resets == 1  # not reset: a reset drops the integral, the rudder the ship needs
    assert len(ap.times) == n_steps + 1  # not caught up over 21 periods: stepped once
    twin = steady_helm(Recording(order=0.05), HelmConfig(max_gap=2.0))
    for k in range(3, 81):  # the same without the gap, to the same tick at 8.001 s
        twin.feed(nmea.hdt(10 * DEG), 0.1 * k)
        twin.tick(0.1 * k + 0.001)
    # no bump of its own
    assert helm.steering.order == pytest.approx(twin.steering.order, rel=1e-12)
    assert any("state kept" in e for _, e in helm.log)
    helm.tick(8.101)
    assert len(ap.times) == n_steps + 2  # and on at the loop's period


@pytest.mark.parametrize("seed", [0, 1])
def test_bumpless_transfer_decays_with_5_s_in_ship_time_at_any_tick_spacing(seed):
    """From standby with the helmsman's rudder at 8 deg into AUTO with a law that orders 0:
    the order is 8 deg * exp(-(t - t0) / 5 s), however irregular the ticks."""
    helm = Helm(Recording(order=0.0), HelmConfig(), get_ship("fuji"))
    for k in range(3):
        helm.feed(nmea.hdt(10 * DEG), 0.1 * k)
        helm.feed(nmea.rsa(8 * DEG), 0.1 * k)
    helm.tick(0.25)
    helm.command(0.3, "auto")
    got = []
    for t in [0.3] + irregular_ticks(seed, 0.4, 20.0):
        helm.feed(nmea.hdt(10 * DEG), t - 0.001)
        helm.tick(t)
        got.append((t, helm.steering.order))
    t0 = got[0][0]
    assert got[0][1] == pytest.approx(8 * DEG, rel=1e-9)
    for t, d in got:
        assert d == pytest.approx(8 * DEG * math.exp(-(t - t0) / 5.0), rel=1e-6, abs=2e-6)


def test_ship_reaches_the_set_course_when_the_loop_skips_ticks():
    """The issue's case: under load only ~60 % of the ticks ran.  Stepped with the time that
    passed, the PID (its integrator, filter and reference model) runs in ship time: the turn
    follows the regular run and the steady heading is the set course."""
    regular = Rig(psi0=0.0).run(150.0, cmds=[(0.0, "auto 0"), (10.0, "set 30")])
    rng = random.Random(5)
    keep = {k for k in range(1500) if k < 5 or rng.random() > 0.41}
    loaded = Rig(psi0=0.0).run(150.0, cmds=[(0.0, "auto 0"), (10.0, "set 30")],
                               ticks=lambda k: k in keep)
    assert len(keep) < 0.62 * 1500
    assert abs(math.remainder(loaded.sim.psi / DEG - 30.0, 360)) < 0.3
    assert abs(math.remainder(loaded.sim.psi / DEG - regular.sim.psi / DEG, 360)) < 0.3
    assert loaded.helm.counts["autopilot_steps"] == pytest.approx(
        regular.helm.counts["autopilot_steps"], abs=2)


def test_preset_rate_reference_moves_in_ship_time_with_skipped_ticks():
    rig = Rig(autopilot="lqr-observer")
    rig.run(1.0, cmds=[(0.0, "auto 0")])
    cmd = nmea.htc(30 * DEG, turn_mode="T", turn_rate=12 * DEG / 60)
    rig.run(1.1, extra=lambda t: [cmd])
    rng = random.Random(2)
    rig.run(51.0, ticks=lambda k: k % 10 == 0 or rng.random() > 0.5)
    # RateTurn: 0.2 deg/s reached in 10 s, then constant: 0.2 * (50 - 5) deg after 50 s
    psi_ref = rig.helm.steering.setpoint.psi_ref
    assert psi_ref / DEG == pytest.approx(0.2 * (50.0 - 10.0 / 2), abs=0.05)


# ---------------------------------------------------------------- heading sources
def two_gyros(rig_kw=None, **cfg):
    """The ship's gyro (HE) at the true heading and a second talker (GP) 30 deg off that
    starts first."""
    rig = Rig(cfg=HelmConfig(monitor_source=None, **cfg), psi0=30 * DEG, **(rig_kw or {}))
    bad = lambda t: [nmea.hdt((rig.sim.psi + 30 * DEG) % (2 * math.pi), "GP")]
    rig.helm.feed(bad(0.0)[0], 0.0)  # the wrong one is heard first
    return rig, bad


def test_selected_talker_is_followed_and_the_others_ignored_and_counted():
    rig, bad = two_gyros(heading_source="HEHDT")
    rig.run(30.0, extra=bad, cmds=[(0.5, "auto")])
    assert rig.helm.modes.psi_set == pytest.approx(30 * DEG, abs=0.3 * DEG)
    assert abs(math.remainder(rig.sim.psi / DEG - 30, 360)) < 0.5
    s = rig.helm.summary()["heading_source"]
    assert s["selected"] == "HEHDT" and s["ignored"]["GPHDT"] == 301
    assert "HEHDT" in rig.helm.status_line(30.0)


def test_with_only_the_sentence_the_first_talker_is_latched_and_a_conflict_raised():
    rig, bad = two_gyros(heading_source="HDT")
    rig.run(30.0, extra=bad, cmds=[(0.5, "auto")])
    s = rig.helm.summary()
    assert s["heading_source"]["selected"] == "GPHDT"  # the first seen, shown as latched
    assert s["heading_source"]["ignored"]["HEHDT"] > 250
    assert "GPHDT" in rig.helm.status_line(30.0)
    # the two talkers of HDT differ by 30 deg: the conflict is raised after the 5 s delay
    hist = [(t, e) for t, n, e in rig.helm.alarms.am.history if n == al.SOURCE_CONFLICT]
    assert hist and hist[0][1] == "raised" and 5.0 <= hist[0][0] <= 5.5
    assert not [n for _, n, e in rig.helm.alarms.am.history if n == al.HEADING_FAIL]


def test_one_wild_first_sample_is_not_a_reference_for_jumps():
    """A single 200 deg sample, then good 30 deg data: no failure, the good data is used."""
    helm = build_helm("pid", "fuji", HelmConfig(monitor_source=None))
    helm.feed(nmea.hdt(200 * DEG), 0.0)
    helm.command(0.0, "auto")
    for k in range(1, 100):
        helm.feed(nmea.hdt(30 * DEG), 0.1 * k)
        helm.tick(0.1 * k + 0.001)
    assert helm.mode_text == "AUTO" and not helm.alarms.hs.failed
    assert helm.modes.psi_set == pytest.approx(30 * DEG)
    assert helm.alarms.hs.counts["jump"] == 0 and helm.alarms.hs.counts["unconfirmed"] == 1
    assert not [n for _, n, e in helm.alarms.am.history if n == al.HEADING_FAIL]


def test_a_heading_older_than_the_timeout_is_not_used_as_fresh():
    helm = steady_helm(Recording(), HelmConfig(alarm=al.AlarmSettings(heading_timeout=2.0)))
    helm.feed(nmea.hdt(10 * DEG), 1.0)  # arrived at 1.0 s (however late the loop reads it)
    assert helm.estimate(2.9) is not None
    assert helm.estimate(3.05) is None and helm.alarms.hs.failed
    helm.decide(3.05)
    assert helm.mode_text == "AUTO-FAIL" and helm.steering.order == 0.0


# ---------------------------------------------------------------- the rudder limit
def test_htc_cannot_raise_the_rudder_order_beyond_the_configured_limit():
    rig = Rig(cfg=HelmConfig(rudder_limit=20 * DEG))
    rig.run(5.0, cmds=[(0.0, "auto")])
    htc = nmea.frame("IIHTC,V,80.0,R,R,N,80.0,,,,,,,T,C")  # rudder 80 R, limit 80
    rig.run(15.0, extra=lambda t: [htc] if t < 5.05 else [])
    assert rig.helm.modes.mode == "RUDDER" and rig.helm.limit.value == pytest.approx(20 * DEG)
    rors = [nmea.parse(s).delta_c for t, s in rig.sent if s[3:6] == b"ROR" and t > 5]
    assert max(rors) == pytest.approx(20 * DEG)
    # back to AUTO with the same limit field and a big turn: never beyond 20 deg, and the
    # status says 20
    htc_h = nmea.frame("IIHTC,V,,,H,N,80.0,,,,250.0,,,T,C")  # heading 250, limit 80
    rig.run(60.0, extra=lambda t: [htc_h] if t < 15.05 else [])
    assert rig.helm.modes.mode == "AUTO" and rig.helm.modes.psi_set == pytest.approx(250 * DEG)
    assert max(abs(d) for t, d in rig.orders if t > 15) <= 20 * DEG + 1e-12
    htd = [nmea.parse(s) for t, s in rig.sent if s[3:6] == b"HTD" and t > 15]
    assert htd and all(h.rudder_limit == pytest.approx(20 * DEG) for h in htd)
    # a local order too
    assert rig.helm.command(60.0, "rudder 80") == "ok"
    rig.run(61.0)
    assert rig.orders[-1][1] == pytest.approx(20 * DEG)
    # an HTC may lower it
    rig.run(62.0, extra=lambda t: [nmea.htc(None, "R", rudder_angle=30 * DEG,
                                            rudder_limit=10 * DEG)])
    assert rig.orders[-1][1] == pytest.approx(10 * DEG)


def test_no_order_beyond_the_ship_models_gear():
    rig = Rig()  # no --rudder-limit: FUJI's gear, 35 deg
    rig.run(2.0, cmds=[(0.0, "auto")],
            extra=lambda t: [nmea.frame("IIHTC,V,80.0,R,R,N,80.0,,,,,,,T,C")])
    assert rig.orders[-1][1] == pytest.approx(35 * DEG)
    with pytest.raises(ConfigError, match="beyond the steering gear"):
        build_helm("pid", "fuji", HelmConfig(rudder_limit=40 * DEG))


# ---------------------------------------------------------------- commands from the wire
def test_commands_from_the_wire_are_refused_unless_opened():
    rig = Rig(accept_commands=False)
    rig.run(5.0, cmds=[(0.0, "auto 10")])
    cmds = [nmea.htc(200 * DEG), nmea.htc(None, "M"), nmea.ack("002"),
            nmea.frame("IIACN,000000,,002,1,A,C")]
    rig.run(10.0, extra=lambda t: cmds)
    h = rig.helm
    assert h.modes.mode == "AUTO" and h.modes.psi_set == pytest.approx(10 * DEG)
    assert h.counts["commands_refused"] == 50 * 4
    assert len([e for _, e in h.log if "refused" in e]) == 2  # once for HTC, once for ACK
    assert h.feed(cmds[0], 10.0) == "refused"
    assert h.counts["rx"] == h.counts["accepted"] + h.counts["ignored"] + sum(
        h.rejected.values())
    # a status reflection is no command: ignored, not refused
    assert h.feed(nmea.htc(20 * DEG, status="R"), 10.0) == "ignored"


def test_accept_commands_default_and_record_meta():
    assert accept_commands_default("serial:///dev/ttyUSB0?baud=4800")
    for a in ("udp://127.0.0.1:1", "udp-listen://:1", "tcp://h:1", "tcp-listen://:1", None):
        assert not accept_commands_default(a)
    from coursekeeper.cli import build_parser
    from coursekeeper.cli.pilot import _config, _meta

    for argv, want in ((["--connect", "udp://127.0.0.1:1"], False),
                       (["--connect", "udp://127.0.0.1:1", "--accept-commands"], True),
                       (["--connect", "serial:///dev/x"], True),
                       (["--connect", "serial:///dev/x", "--no-accept-commands"], False)):
        args = build_parser().parse_args(["pilot", *argv])
        cfg = _config(args)
        assert cfg.accept_commands is want
        args.autopilot = "pid"
        meta = _meta(args, cfg)
        assert meta["accept_commands"] is want
        assert config_from_meta(meta).accept_commands is want  # a replay opens the same door
    old = dict(meta)
    del old["accept_commands"]
    assert config_from_meta(old).accept_commands  # older records obeyed every command


def test_scheduled_commands_are_checked_at_start_with_one_line(cli):
    p = cli(["pilot", "--connect", "udp://127.0.0.1:9", "--at", "1:sett"])  # in this process
    assert p.returncode == 2
    err = p.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --at '1:sett'")
    for good in ("set 30", "+10", "-5", "auto", "auto 90", "standby", "rudder -5", "ack",
                 "ack 002"):
        assert parse_command(good) is not None
    for bad in ("sett", "set", "set x", "fly 20", "rudder", "set nan", "+1e9"):
        with pytest.raises(ValueError):
            parse_command(bad)


# ---------------------------------------------------------------- sentences and logs
FIELDS = {"ALR": 5, "ALF": 13}  # data fields after the address (pynmeagps' definitions)


def check_sentence(s: bytes):
    body = s.strip()[1:-3].decode("ascii")
    mid = body[2:5]
    assert len(body.split(",")) == 1 + FIELDS[mid], s
    m = NMEAReader.parse(s.strip(), validate=1)  # checksum verified
    assert m.msgID == mid
    return m


def test_every_alarm_sentence_has_its_field_count():
    texts = list(al.TEXTS.values()) + [
        al.TEXTS[al.HEADING_FAIL] + ": " + c for c in ("TIMEOUT", "INVALID", "FROZEN", "JUMP")]
    texts += [al.TEXTS[al.HEADING_MONITOR] + ": SOURCE LOST", "A,B*C$D!E\\F^G~H\x01\xe9"]
    am = al.AlertManager(al.AlarmSettings())
    for n in (al.OFF_HEADING, al.HEADING_FAIL, al.ROT_FAIL, al.RUDDER_FAIL):
        am.set(0.0, n, True)
    am.update(31.0)  # escalated: "BACKUP: 001 002 004 005"
    texts.append(am.alerts[al.BACKUP].text)
    assert "," not in am.alerts[al.BACKUP].text
    for text in texts:
        for n in al.TEXTS:
            m = check_sentence(nmea.alr(n, True, False, text))
            assert m.alarmnum == n and m.alarmtext == nmea.text_field(text)[:40]
            check_sentence(nmea.alf(n, "V", al.PRIORITY[n], text, 3, 1))
    assert nmea.text_field("BACKUP: 002,003") == "BACKUP: 002 003"


def test_every_alarm_sentence_the_pilot_sends_parses():
    cfg = HelmConfig(alerts="both", alarm=al.AlarmSettings(off_heading_limit=5 * DEG,
                                                          off_heading_delay=2.0))
    from coursekeeper.helm.simship import Fault

    rig = Rig(cfg=cfg, faults=[Fault("cut", 5.0, 50.0), Fault("rudder-stuck", 1.0, 1e9)])
    rig.helm.input_dropped(0.0, 7)
    rig.run(60.0, cmds=[(0.0, "auto"), (1.0, "set 60")])
    sent = [s for _, s in rig.sent if s[3:6] in (b"ALR", b"ALF")]
    nums = {check_sentence(s).alarmnum for s in sent if s[3:6] == b"ALR"}
    assert {al.HEADING_FAIL, al.BACKUP, al.INPUT_OVERLOAD} <= nums
    assert any(b"BACKUP: " in s for s in sent)


def encapsulated(body):
    return f"!{body}*{nmea.checksum(body)}\r\n".encode()


def test_aivdm_and_proprietary_sentences_are_ignored_not_framing_errors():
    helm = build_helm("pid", "fuji", HelmConfig())
    ais = "AIVDM,1,1,,A,13aG?P0P00PD;88MD5MTDww@2<0L,0"
    good = [nmea.frame("PGRME,15.0,M,45.0,M,25.0,M"), nmea.frame("PSXN,23,0.30,-0.97,298.57"),
            nmea.frame("PSTMVER,GNSSLIB_8.4.9.7_ARM"), encapsulated(ais),
            encapsulated("AIVDO,1,1,,,B>qc:003wk?8mP=18D3Q3wgTiT;T,0")]
    for line in good:
        assert helm.feed(line, 0.0) == "ignored", line
    assert helm.feed(encapsulated(ais)[:-4] + b"00\r\n", 0.0) == "checksum"
    assert helm.feed(encapsulated("AI VDM,1,1"), 0.0) == "framing"
    assert helm.rejected["framing"] == 1 and helm.counts["ignored"] == len(good)


def test_event_log_and_alarm_history_are_bounded_with_totals():
    helm = steady_helm(Recording())
    n = 3 * KEEP
    for k in range(n):
        helm.command(1.0 + k * 1e-3, f"set {10 + (k % 2)}")
        helm.alarms.am.set(1.0 + k * 1e-3, al.ROT_FAIL, k % 2 == 0)
    s = helm.summary()
    assert len(s["events"]) == KEEP and s["events_total"] >= n
    assert len(s["alarm_history"]) == KEEP and s["alarm_history_total"] == n
    assert s["events"][-1][1].startswith("set course 11.0")  # the newest are kept


def test_input_overload_alarm_active_5_s_after_the_last_drop():
    helm = steady_helm(Recording())
    raised = cleared = None
    for k in range(3, 200):
        t = 0.1 * k
        helm.feed(nmea.hdt(10 * DEG), t)
        if 5.0 <= t < 8.0:
            helm.input_dropped(t, 100)
        helm.tick(t + 0.001)
        a = helm.alarms.am.alerts.get(al.INPUT_OVERLOAD)
        if a is not None and a.active and raised is None:
            raised = t
        if raised is not None and cleared is None and (a is None or not a.active):
            cleared = t
    # raised at the first drop, cleared at the first tick more than 5 s after the last (7.9 s)
    assert raised == pytest.approx(5.0) and cleared == pytest.approx(7.9 + 5.0)
    assert helm.counts["input_dropped"] == 30 * 100
    assert al.PRIORITY[al.INPUT_OVERLOAD] == "W" and "," not in al.TEXTS[al.INPUT_OVERLOAD]


def test_link_state_is_shown():
    import json

    helm = steady_helm(Recording())
    helm.tick(0.3)
    helm.link = "cannot connect: connection refused"
    assert helm.status_line(1.0).endswith("| cannot connect: connection refused")
    assert json.loads(json.dumps(helm.summary()))["link"] == "cannot connect: connection refused"


def test_replay_of_irregular_ticks_with_commands_gives_the_same_orders(tmp_path):
    """A record of a loaded run (skipped ticks, a catch-up, a re-initialisation, HTC turn at a
    preset rate, dropped input) replays into a fresh pilot with every order bit for bit."""
    from coursekeeper.helm.record import Recorder, load, replay
    from coursekeeper.helm.simship import SimConfig, SimShip

    cfg = HelmConfig(accept_commands=True)
    ship = get_ship("fuji")
    sim, helm = SimShip(ship, SimConfig(psi0=0.0)), build_helm("pid", "fuji", cfg)
    events, n_orders = [], 0
    rng = random.Random(11)
    htc = nmea.htc(40 * DEG, turn_mode="T", turn_rate=30 * DEG / 60)
    for k in range(900):
        t = 0.1 * k
        sim.advance_to(t)
        lines = sim.sentences() + ([htc] if k == 100 else [])
        for ln in lines:
            events.append({"t": t + 0.001, "k": "rx", "s": ln.decode("latin-1")})
            helm.feed(ln, t + 0.001)
        if k == 5:
            events.append({"t": t, "k": "cmd", "s": "auto"})
            helm.command(t, "auto")
        if 300 <= k < 320:
            events.append({"t": t + 0.001, "k": "drop", "n": 40})
            helm.input_dropped(t + 0.001, 40)
        if (rng.random() < 0.4 or 500 <= k < 530) and k > 10:
            continue  # a skipped tick (and a 3 s gap: re-initialised)
        tt = t + rng.uniform(0.002, 0.03)
        events.append({"t": tt, "k": "tick"})
        data = b"".join(helm.tick(tt))
        for s in data.split(b"\r\n"):
            if s[3:6] == b"ROR":
                sim.handle(s + b"\r\n")
                n_orders += 1
        if data:
            events.append({"t": tt, "k": "tx", "s": data.decode("latin-1")})
    assert helm.counts["autopilot_reinit"] == 1 and n_orders > 400
    rec = Recorder(str(tmp_path / "r.jsonl"), {"autopilot": "pid"})
    for ev in events:  # through the file format: what a real record holds
        {"rx": lambda e: rec.rx(e["t"], e["s"].encode("latin-1")),
         "cmd": lambda e: rec.cmd(e["t"], e["s"]), "tick": lambda e: rec.tick(e["t"]),
         "tx": lambda e: rec.tx(e["t"], e["s"].encode("latin-1")),
         "drop": lambda e: rec.dropped(e["t"], e["n"])}[ev["k"]](ev)
    rec.close()
    _, loaded = load(str(tmp_path / "r.jsonl"))
    assert loaded == events
    again = build_helm("pid", "fuji", cfg)
    res = replay(loaded, again)
    assert res["mismatches"] == 0 and res["orders"] == res["recorded_orders"] == n_orders
    assert again.summary()["alarm_history"] == helm.summary()["alarm_history"]
    assert [n for _, n, e in again.alarms.am.history if e == "raised"].count(al.INPUT_OVERLOAD) == 1
