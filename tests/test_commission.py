"""``coursekeeper commission`` in the loop: the simulated ship (``serve``) and the commissioning
pilot (``RealTimeLoop`` running the zig-zag program through the Helm) on real loopback UDP, in
lockstep on one fake clock (tests/_lockstep.py), judged in ship time."""
from __future__ import annotations

import io
import socket
from pathlib import Path
from typing import Any, Sequence

import pytest

from _lockstep import Lockstep
from coursekeeper.cli import build_parser, main
from coursekeeper.cli.commission import execute
from coursekeeper.helm.simship import Fault, SimShip, serve
from coursekeeper.helm.transports import open_transport
from coursekeeper.models import get_ship, load_ship
from coursekeeper.units import DEG

PSI0 = 30.0  # deg, the ship's heading when the commissioning starts
RATE = 5.0  # Hz, the ship's sensors and the pilot (ship time; half the steps of 10 Hz)


def _port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def commission(tmp: Path, ship: str, flags: Sequence[str] = (), faults: Sequence[str] = (),
               seed: int = 1, rate: float = RATE) -> dict:
    """Run ``commission`` against ``SimShip(ship)`` (gyro 0.05 deg, rate gyro 0.01 deg/s of
    noise, heading PSI0; sensors and pilot at ``rate``) until the program ends; the result,
    the exit status, the ship's log."""
    pp, sp = _port(), _port()
    ship_tr = open_transport(f"udp-listen://127.0.0.1:{sp}?send=127.0.0.1:{pp}")
    pilot_tr = open_transport(f"udp://127.0.0.1:{sp}?bind=127.0.0.1:{pp}")
    ls = Lockstep(links=[(ship_tr, pilot_tr), (pilot_tr, ship_tr)])
    for tr in (ship_tr, pilot_tr):
        tr.clock = ls.clock
    out = tmp / "out"
    args = build_parser().parse_args(["commission", "--connect", f"udp://127.0.0.1:{sp}",
                                      "--out", str(out), "--yes", "--status-every", "0",
                                      "--rate", f"{rate:g}", *flags])
    sim = SimShip(get_ship(ship), psi0=PSI0 * DEG, faults=[Fault.parse(f) for f in faults],
                  seed=seed)
    done = [False]

    def pilot() -> tuple[int, dict]:
        try:
            return execute(args, pilot_tr, ls.clock, ls.wait, io.StringIO())
        finally:
            done[0] = True
            ls.links.clear()  # what the ship sends now is for nobody

    log = tmp / "sim.csv"
    parties = {"ship": lambda: serve(sim, ship_tr, rate, 1.0, 1e9, log,
                                     clock=lambda: 1e12 if done[0] else ls.clock(),
                                     waiter=ls.wait),
               "pilot": pilot}
    try:
        res = ls.run(parties)
    finally:
        ship_tr.close()
        pilot_tr.close()
    code, r = res["pilot"]
    return {"code": code, "res": r, "out": out, "sim": sim, "log": log}


@pytest.fixture(scope="module")
def fuji(tmp_path_factory: Any) -> dict:
    return commission(tmp_path_factory.mktemp("fuji"), "fuji", ["--L-m", "125", "--reversals", "4"])


@pytest.fixture(scope="module")
def mariner(tmp_path_factory: Any) -> dict:
    return commission(tmp_path_factory.mktemp("mariner"), "mariner",
                      ["--L-m", "160.93", "--reversals", "2"])


def test_fuji_commissioning_recovers_lee_model(fuji: dict) -> None:
    r = fuji["res"]
    assert fuji["code"] == 0 and not r["aborted"] and r["returned"]
    assert {"model", "ci95", "trial_s", "warnings", "ship_file"} <= set(r)
    assert r["order"] == 2 and set(r["model"]) == {"K_1_s", "T1_s", "T2_s", "T3_s"}
    assert r["reversals"] == 4 and r["max_deviation_deg"] < 30
    f2 = r["fits"]["2"]
    for k, true in (("K_1_s", 0.16), ("T1_s", 10.0), ("T2_s", 4.0), ("T3_s", 6.0)):
        lo, hi = f2["ci95"][k]
        assert lo <= true <= hi, (k, f2["model"][k], lo, hi)
    lo, hi = f2["T_equiv_ci95"]
    assert lo <= 8.0 <= hi
    assert r["U_kn"] == pytest.approx(15.0, abs=0.05)  # VHW heard, FUJI at 15 kn


def test_mariner_commissioning_says_what_it_determines(mariner: dict) -> None:
    """The Mariner is nonlinear (strong cubic yaw damping): a 10/10 zig-zag identifies the
    linear model of the swing it made, not the straight-ahead linearisation K, T1, T2, T3 =
    0.185 1/s, 118, 7.8, 18.5 s.  The fit must reproduce the trial, say that its intervals are
    too narrow (coloured residuals), and give an effective gain between the straight-ahead
    one and the steady-turn gain r_ss(10 deg) / 10 deg of the nonlinear ship."""
    r = mariner["res"]
    assert mariner["code"] == 0 and not r["aborted"] and r["returned"]
    assert r["reversals"] == 2
    f1, f2 = r["fits"]["1"], r["fits"]["2"]
    assert f2["explained_variance"]["psi"] >= 0.99 and f2["rmse_deg"] < f1["rmse_deg"]
    assert not f1["intervals_valid"] and not f2["intervals_valid"]
    assert any("residuals are strongly correlated" in w for w in r["warnings"])
    ship = get_ship("mariner")
    k_ss = ship.steady_turn_rate(10 * DEG) / (10 * DEG)
    K_lin, T1_lin = ship.nomoto2()[:2]
    assert k_ss < f1["model"]["K_1_s"] < K_lin
    lo, hi = f2["ci95"]["T1_s"]
    assert not lo <= T1_lin <= hi  # the straight-ahead T1 is not what a 10/10 determines


def test_ship_file_loads_designs_and_steers(fuji: dict, tmp_path: Path) -> None:
    from coursekeeper.cli.pilot import _config, build_helm
    from coursekeeper.design.lqr import lqr_for_ship

    r = fuji["res"]
    path = Path(r["ship_file"])
    ship = load_ship(path)
    K, T1, T2, T3 = ship.nomoto2()
    model = r["model"]
    assert K == pytest.approx(model["K_1_s"], rel=1e-5)
    assert ship.L_m == 125.0 and ship.U0 / 0.514444 == pytest.approx(r["U_kn"], rel=1e-5)
    d = lqr_for_ship(ship, rho=4.0)
    assert all(p.real < 0 for p in d.poles)
    assert d.W[0] == pytest.approx(r["lqr"]["W"][0], rel=1e-9)
    args = build_parser().parse_args(["pilot", "--connect", "udp://127.0.0.1:9",
                                      "--ship-model", str(path)])
    helm = build_helm("pid", str(path), _config(args))
    assert helm.ap.Kp == pytest.approx(r["pid"]["Kp"], rel=1e-4)
    assert main(["simulate", "--ship", str(path), "--autopilot", "pid", "--course-change",
                 "20", "--duration", "60", "--out", str(tmp_path / "sim")]) == 0
    assert main(["sim-server", "--ship", str(path), "--listen", f"udp://127.0.0.1:{_port()}",
                 "--duration", "1", "--time-factor", "20", "--status-every", "0"]) == 0
    text = (fuji["out"] / "report.md").read_text()
    assert "fit.png" in text and "Kp =" in text and "W =" in text
    assert (fuji["out"] / "fit.png").stat().st_size > 10_000


def test_heading_cut_aborts_and_returns(tmp_path: Path) -> None:
    c = commission(tmp_path, "fuji", ["--L-m", "125"], faults=["cut@40:4"])
    r = c["res"]
    assert c["code"] == 1 and r["aborted"] and "002" in r["reason"]
    assert r["returned"] is True
    assert not (c["out"] / "ship.toml").exists()
    assert abs(((c["sim"].psi / DEG - PSI0) + 180) % 360 - 180) <= 2.0


def test_off_heading_limit_aborts_and_returns(tmp_path: Path) -> None:
    c = commission(tmp_path, "fuji", ["--L-m", "125", "--off-limit", "12"])
    r = c["res"]
    assert c["code"] == 1 and r["aborted"] and "off the initial heading" in r["reason"]
    assert 12.0 < r["max_deviation_deg"] < 13.0
    assert r["returned"] is True
    assert abs(((c["sim"].psi / DEG - PSI0) + 180) % 360 - 180) <= 2.0


def test_no_consent_without_a_terminal(tmp_path: Path, capsys: Any) -> None:
    code = main(["commission", "--connect", "udp://127.0.0.1:9", "--out", str(tmp_path / "o"),
                 "--L-m", "100"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "--yes" in err
    assert not (tmp_path / "o").exists()


def _in_zigzag() -> tuple[Any, Any, float]:
    """A program held on 0.5 rad until steady, then in its zig-zag (rudder +10 deg ordered)."""
    from coursekeeper.autopilots.base import Measurement
    from coursekeeper.helm.commission import ZigZagPlan, ZigZagProgram

    pr = ZigZagProgram(ZigZagPlan(), 0.1)
    m = Measurement(0.5, 0.0, 0.0, 7.0)
    assert pr.step(0.0, m, "STANDBY", None, []) == "auto"
    t, cmd = 0.1, None
    while pr.phase == "hold":
        cmd = pr.step(t, m, "AUTO", 0.5, [], order=0.0)
        t += 0.1
    assert cmd == "rudder 10.000" and 5.0 <= t <= 5.3 and pr.psi0 == 0.5
    return pr, m, t


def test_the_operator_taking_control_stops_the_program_without_a_return() -> None:
    pr, m, t = _in_zigzag()
    assert pr.step(t, m, "RUDDER", None, [], order=10 * DEG) is None
    assert pr.step(t + 0.1, m, "STANDBY", None, [], order=None) is None
    assert pr.phase == "done" and pr.operator and "operator" in pr.reason
    assert pr.psi0 == 0.5  # no 'auto' was commanded: the operator's standby stands


def test_rudder_not_following_aborts_only_when_it_lasts() -> None:
    pr, m, t = _in_zigzag()
    k = 0
    while k * 0.1 < 2.9:  # the gear starting to move: flagged for a moment, no abort
        assert pr.step(t + k * 0.1, m, "RUDDER", None, ["007"], order=10 * DEG) is None
        k += 1
    assert pr.phase == "zigzag"
    cmd = pr.step(t + 3.0, m, "RUDDER", None, ["007"], order=10 * DEG)
    assert cmd == f"auto {0.5 / DEG:.3f}" and "007 RUDDER NOT FOLLOWING" in pr.reason
    assert pr.phase == "return" and not pr.operator


@pytest.mark.slow
def test_container_commissioning_finds_the_swing_of_the_4dof_ship(tmp_path: Path) -> None:
    """The SIL commissioning on the Son & Nomoto container ship (4-DOF, rolling, 10 deg of
    rudder): the zig-zag fit reproduces the trial and its gain is that of the swing the ship
    made, near the nonlinear steady-turn gain r_ss(10 deg) / 10 deg (the straight-ahead
    linearisation is course-unstable, K < 0, and says nothing here)."""
    out = commission(tmp_path, "container", ["--L-m", "175", "--reversals", "2"])
    r = out["res"]
    assert out["code"] == 0 and not r["aborted"] and r["returned"] and r["reversals"] == 2
    f1, f2 = r["fits"]["1"], r["fits"]["2"]
    assert f2["explained_variance"]["psi"] >= 0.99
    k_ss = get_ship("container").steady_turn_rate(10 * DEG) / (10 * DEG)
    assert 0.5 * k_ss < f1["model"]["K_1_s"] < 2.0 * k_ss
