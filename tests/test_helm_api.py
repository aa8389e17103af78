"""The Helm's own API (issue 23): its parts own their state and are read directly
(``helm.modes.mode``, ``helm.steering.order``, ``helm.estimator.meas``, ``helm.alarms.am``,
...); the Helm keeps only the views no part owns, and what it shows of the parts (status
line, summary, the last sentences) is the parts' own values, in the units of the edge."""
import pytest

from coursekeeper.autopilots.base import OpenLoop
from coursekeeper.helm import alarms as al
from coursekeeper.helm import nmea
from coursekeeper.helm.loop import Helm, HelmConfig
from coursekeeper.models import get_ship
from coursekeeper.units import DEG, wrap_pi


def _helm(order=0.0, cfg=HelmConfig(), headings=3, psi=10 * DEG):
    helm = Helm(OpenLoop([0.0], [order], dt=cfg.dt), cfg, get_ship("fuji"))
    for k in range(headings):
        helm.feed(nmea.hdt(psi), 0.1 * k)
    return helm


def test_the_helm_forwards_no_part_state():
    props = {n for n, v in vars(Helm).items() if isinstance(v, property)}
    # counts: gathers every part's counters; mode_text: joins modes, heading failure, estimate
    assert props == {"counts", "mode_text"}
    gone = ("mode", "psi_set", "psi_ref", "delta_c", "at_limit", "rudder_limit", "meas",
            "settings", "hs", "am", "mon", "heading_source")
    assert [n for n in gone if hasattr(Helm, n)] == []


def test_mode_text_marks_a_steering_mode_without_a_heading():
    """AUTO and TRACK without a valid heading show as failed; STANDBY and RUDDER need none."""
    helm = _helm(headings=0)
    assert helm.estimator.meas is None and not helm.alarms.hs.failed
    seen = {}
    for mode in ("STANDBY", "RUDDER", "AUTO", "TRACK"):
        helm.modes.mode = mode          # the view alone: no command, no tick
        seen[mode] = helm.mode_text
    assert seen == {"STANDBY": "STANDBY", "RUDDER": "RUDDER", "AUTO": "AUTO-FAIL",
                    "TRACK": "TRACK-FAIL"}
    for k in range(3):
        helm.feed(nmea.hdt(10 * DEG), 0.1 * k)
    assert helm.estimate(0.25) is not None
    for mode in ("AUTO", "TRACK"):
        helm.modes.mode = mode
        assert helm.mode_text == mode


def test_status_line_and_summary_show_the_parts_values():
    cfg = HelmConfig(rudder_limit=20 * DEG)
    helm = _helm(order=0.5, cfg=cfg, psi=12 * DEG)     # 0.5 rad: beyond the 20 deg limit
    assert helm.command(0.2, "auto 30") == "ok"
    for k in range(3, 150):                 # the order moves at the gear's rate to the limit
        helm.feed(nmea.hdt(12 * DEG), 0.1 * k - 0.01)
        helm.tick(0.1 * k)
    line = helm.status_line(15.0)
    helm.alarms.am.set(15.0, al.ROT_FAIL, True)         # one alarm in the history
    assert "AUTO " in line and " HDG   12.0 " in line and " SET   30.0 " in line
    assert "ORD  20.0 LIMIT deg" in line and helm.inputs.primary.name in line
    s = helm.summary()
    assert s["mode"] == "AUTO" and s["psi_set_deg"] == pytest.approx(30.0)
    assert s["heading_deg"] == pytest.approx(12.0)
    assert s["heading_source"]["selected"] == helm.inputs.primary.name != \
        s["heading_source"]["configured"]
    assert s["rudder_limit_deg"] == pytest.approx(20.0)
    assert s["heading_samples"] == dict(helm.alarms.hs.counts) and sum(
        s["heading_samples"].values()) > 0
    assert s["alarm_history_total"] == helm.alarms.am.history.total > 0


def test_shutdown_orders_amidships_once_from_a_steering_mode():
    cfg = HelmConfig(rudder_limit=20 * DEG)
    idle = _helm(cfg=cfg)
    assert idle.shutdown(1.0, "quit") == []            # standby: nothing to stop
    helm = _helm(order=0.1, cfg=cfg)
    helm.command(0.2, "auto")
    helm.tick(0.3)
    ror, htd = (nmea.parse(s) for s in helm.shutdown(1.0, "SIGTERM"))
    assert ror.delta_c == 0.0 and helm.modes.mode == "STANDBY"
    assert htd.steer_mode == "M" and htd.rudder_limit == pytest.approx(20 * DEG, abs=0.06 * DEG)
    assert htd.off_heading_limit == pytest.approx(helm.alarms.off.s.off_heading_limit,
                                                  abs=0.06 * DEG) and htd.off_heading_limit > 0
    assert helm.shutdown(1.1, "SIGTERM") == []         # once


def test_in_track_the_htd_and_the_status_line_show_the_tracks_course(tmp_path):
    """In TRACK the commanded heading (HTD) and the status line's SET are this tick's course
    from track control, not the preset heading of AUTO."""
    from _lockstep import route_csv
    from coursekeeper.cli import build_parser
    from coursekeeper.cli.pilot import _config, build_helm, track_spec
    from coursekeeper.helm.simship import SimConfig, SimShip

    route = route_csv(tmp_path / "Off.csv", [(-100.0, 150.0), (5000.0, 150.0)], prefix="P")
    args = build_parser().parse_args(["pilot", "--connect", "udp://127.0.0.1:9", "--rate", "5",
                                      "--route", str(route)])
    helm = build_helm("pid", "fuji", _config(args), None, track_spec(args))
    sim = SimShip(get_ship("fuji"), SimConfig(psi0=0.0, gnss_rate=1.0, seed=5))
    helm.command(0.0, "auto")
    pairs = []
    for k in range(150):
        t = k / 5.0
        sim.advance_to(t)
        for ln in sim.sentences():
            helm.feed(ln, t)
        if k == 15:
            assert helm.command(t, "track") == "ok"
        out = helm.tick(t)
        for ln in out:
            sim.handle(ln)
        if k > 20:          # the commanded heading of each HTD in TRACK: this tick's course
            pairs += [(nmea.parse(s).heading, helm.modes.track_course) for s in out
                      if s[3:6] == b"HTD"]
    md = helm.modes
    assert md.mode == "TRACK" and md.track_course is not None
    assert md.track_course > 5 * DEG and abs(wrap_pi(md.psi_set)) < 1 * DEG   # 150 m to port
    assert len(pairs) > 3 and all(h == pytest.approx(c, abs=0.06 * DEG) for h, c in pairs)
    assert f"SET {md.track_course / DEG:6.1f} " in helm.status_line(t)
