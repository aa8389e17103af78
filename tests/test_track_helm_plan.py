"""A new plan in track control (``plan FILE`` then ``next``), in software in the loop: SimShip
with its GNSS and ``pilot --route``'s Helm on one ship-time axis, no sockets."""
from __future__ import annotations

import math
from pathlib import Path

from _lockstep import route_csv
from coursekeeper.cli import build_parser
from coursekeeper.cli.pilot import _config, build_helm, track_spec
from coursekeeper.helm.simship import SimConfig, SimShip
from coursekeeper.models import get_ship
from coursekeeper.units import DEG

RATE = 5.0


def csv_route(path: Path, ne: list[tuple[float, float]]) -> Path:
    return route_csv(path, ne, prefix="P")


def test_new_plan_staged_then_followed_with_next(tmp_path: Path) -> None:
    first = csv_route(tmp_path / "First.csv", [(-100.0, 0.0), (5000.0, 0.0)])
    # the new plan: a leg 20 m to starboard of the ship's line, from 400 m ahead, 10 deg off
    second = csv_route(tmp_path / "Second.csv", [(400.0, 20.0), (400.0 + 4000 * math.cos(
        10 * DEG), 20.0 + 4000 * math.sin(10 * DEG))])
    args = build_parser().parse_args(["pilot", "--connect", "udp://127.0.0.1:9", "--rate",
                                      f"{RATE:g}", "--route", str(first)])
    helm = build_helm("pid", "fuji", _config(args), None, track_spec(args))
    sim = SimShip(get_ship("fuji"), SimConfig(psi0=0.0, gnss_rate=1.0, seed=5))
    replies: dict[str, str] = {}
    helm.command(0.0, "auto")
    course_after = []
    for k in range(int(200 * RATE)):
        t = k / RATE
        sim.advance_to(t)
        for ln in sim.sentences():
            helm.feed(ln, t)
        if k == 15:  # 3 s: the first fix is confirmed by the two after it (0, 1, 2 s)
            replies["next0"] = helm.command(t, "next")
            replies["track"] = helm.command(t, "track")
        if k == 50:
            replies["bad"] = helm.command(t, f"plan {tmp_path / 'nothere.csv'}")
            replies["plan"] = helm.command(t, f"plan {second}")
        if k == 60:
            replies["next"] = helm.command(t, "next")
        for ln in helm.tick(t):
            sim.handle(ln)
        if t > 150:
            course_after.append(helm.tracking.cmd.track_course)
    assert replies["track"] == "ok" and helm.modes.mode == "TRACK"
    assert replies["next0"].startswith("refused: the waypoints cannot change")
    assert replies["bad"].startswith("refused:") and "nothere.csv" in replies["bad"]
    assert replies["plan"] == "ok" and replies["next"] == "ok"
    s = helm.summary()
    assert s["track"]["plan"] == str(second)
    assert any("new plan staged" in e for _, e in s["events"])
    # the ship follows the new leg: its course, and within a few metres of it (20 m at 12 s)
    assert all(abs(c - 10 * DEG) < 1e-4 for c in course_after)  # (its own tangent plane)
    assert abs(s["track"]["xte_m"]) < 5.0
    assert helm.command(200.0, "next").startswith("refused: the waypoints cannot change")
