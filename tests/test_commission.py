"""``coursekeeper commission`` in the loop: the simulated ship (``serve``) and the commissioning
pilot (``RealTimeLoop`` running the zig-zag program through the Helm) on real loopback UDP, in
lockstep on one fake clock (tests/_lockstep.py), judged in ship time."""
from __future__ import annotations

import io
import math
import socket
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pytest

from _lockstep import Lockstep
from coursekeeper.cli import build_parser, main
from coursekeeper.cli.commission import execute
from coursekeeper.config import get_ship, load_ship
from coursekeeper.helm.simship import Fault, ServeConfig, SimConfig, SimShip, serve
from coursekeeper.helm.transports import open_transport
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
    sim = SimShip(get_ship(ship), SimConfig(psi0=PSI0 * DEG, seed=seed),
                  faults=[Fault.parse(f) for f in faults])
    done = [False]

    def pilot() -> tuple[int, dict]:
        try:
            return execute(args, pilot_tr, ls.clock, ls.wait, io.StringIO())
        finally:
            done[0] = True
            ls.links.clear()  # what the ship sends now is for nobody

    log = tmp / "sim.csv"
    parties = {"ship": lambda: serve(sim, ship_tr, ServeConfig(rate, 1.0, 1e9, log,
                                                           end_sample=False),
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
    # Lee eq 7 on the zig-zag's speed log: FUJI's k_sigma = 2 1/rad^2, T0 = 100 s
    sl = r["speed_loss"]
    assert sl["written"] and sl["k_sigma_ci95"][0] <= 2.0 <= sl["k_sigma_ci95"][1]
    assert sl["k_sigma"] == pytest.approx(2.0, rel=0.02) and 80 <= sl["T0_s"] <= 125
    # the gear (2.5 deg/s): never above it, within 2 % of it, with an interval around the mean
    g = r["gear"]
    assert 0.98 * 2.5 <= r["rudder_rate_deg_s"] <= 2.5
    assert r["rudder_rate_deg_s"] == pytest.approx(g["ci95_deg_s"][0])  # the interval's low end
    assert g["ci95_deg_s"][0] <= g["mean_deg_s"] <= g["ci95_deg_s"][1] and g["rate_limited"]
    assert any("limit was not observed" in w for w in r["warnings"])
    assert r["order_reason"].startswith("order 2: K, T1, T2, T3 each determined")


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
    # coloured residuals widen the intervals the order is judged on (x10.8 with the noise
    # streams before the counter-based ones, which chose order 1; x4.05 with today's, which
    # determine order 2): the reason says so and the report states the other fit
    order, other = r["order"], 3 - r["order"]
    assert order in (1, 2) and "widened" in r["order_reason"]
    text = (mariner["out"] / "report.md").read_text()
    assert f"**order {order}**" in text and f"The other fit, order {other}: K = " in text
    assert "None" not in text
    assert r["rudder_rate_deg_s"] <= 2.5  # the gear's rate, never above it


def test_mariner_ship_file_steers_with_the_lqr(mariner: dict) -> None:
    """The zig-zag's speed log gives k_sigma, so the LQR family builds from the file alone
    (before: "no rudder speed-loss coefficient ... give rho")."""
    from coursekeeper.cli.pilot import _config, build_helm
    from coursekeeper.metrics import speed_loss_rho

    r = mariner["res"]
    sl = r["speed_loss"]
    assert sl["written"] and 0 < sl["k_sigma_ci95"][0] < sl["k_sigma"] < sl["k_sigma_ci95"][1]
    ship = load_ship(Path(r["ship_file"]))
    assert speed_loss_rho(ship) == pytest.approx(2 * sl["k_sigma"], rel=1e-5)
    args = build_parser().parse_args(["pilot", "--connect", "udp://127.0.0.1:9"])
    for ap in ("lqr-observer", "lqg"):  # (plain lqr needs the true state: refused at a helm)
        build_helm(ap, r["ship_file"], _config(args))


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
    d = lqr_for_ship(ship)  # rho = 2 k_sigma from the file's [speed_loss] (Lee eq 14)
    assert all(p.real < 0 for p in d.poles)
    assert d.W[0] == pytest.approx(r["lqr"]["W"][0], rel=1e-5)
    assert r["lqr"]["rho"] == pytest.approx(2 * r["speed_loss"]["k_sigma"], rel=1e-12)
    args = build_parser().parse_args(["pilot", "--connect", "udp://127.0.0.1:9",
                                      "--ship-model", str(path)])
    helm = build_helm("pid", str(path), _config(args))
    assert helm.ap.Kp == pytest.approx(r["pid"]["Kp"], rel=1e-4)
    # the PID the report names for a helm: LQR gains on the file's model, on a Kalman filter
    helm = build_helm("pid", str(path), _config(args), {"kalman": True, "gains": "lqr"})
    assert helm.ap.kf is not None
    assert (helm.ap.Kp, helm.ap.Kd, helm.ap.Ki) == pytest.approx(
        (r["pid_lqr"]["Kp"], r["pid_lqr"]["Kd_s"], r["pid_lqr"]["Ki_1_s"]), rel=1e-4)
    for ap in ("lqr-observer", "lqg"):  # no "give rho": the file has the speed loss
        build_helm(ap, str(path), _config(args))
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
    text = (c["out"] / "report.md").read_text()
    assert "None" not in text and "Back on the initial heading." in text


def test_a_stuck_rudder_aborts_through_the_helms_alarm_and_returns(tmp_path: Path) -> None:
    """The Helm's own RUDDER NOT FOLLOWING (007) reaches the program: a gear that ignores
    orders for 40 s of the zig-zag aborts the trial with the alarm named, and once the gear
    answers again the ship is brought back to the initial heading."""
    c = commission(tmp_path, "fuji", ["--L-m", "125"], faults=["rudder-stuck@30:40"])
    r = c["res"]
    assert c["code"] == 1 and r["aborted"] and "007" in r["reason"]
    assert r["returned"] is True
    assert not (c["out"] / "ship.toml").exists()
    assert abs(((c["sim"].psi / DEG - PSI0) + 180) % 360 - 180) <= 2.0


def test_gear_rate_from_uneven_feedback_is_never_above_the_gear() -> None:
    """A 2.5 deg/s gear swinging +-10 deg, its RSA heard at uneven times (two updates in one
    tick, then none): the per-sample rate read 2x the gear's; the swings' rate does not."""
    from coursekeeper.helm.commission import Sample, ZigZagPlan, ZigZagProgram, gear_seen

    rng = np.random.default_rng(3)
    pr = ZigZagProgram(ZigZagPlan(), 0.1)
    rate, h = 2.5 * DEG, 0.01
    true, heard, t_next = 10 * DEG, 10 * DEG, 0.0
    for k in range(12000):  # 120 s on a 0.01 s clock; order +-10 deg, reversed every 20 s
        t = h * k
        order = (10 if (k // 2000) % 2 == 0 else -10) * DEG
        true += math.copysign(min(abs(order - true), rate * h), order - true)
        if t >= t_next:  # RSA heard at its own uneven times, 0.05-0.25 s apart
            heard, t_next = true, t + rng.uniform(0.05, 0.25)
        if k % 10 == 0:  # the pilot's 10 Hz tick records what it last heard
            pr.samples.append(Sample(t, 0.0, heard, order, None, None))
    g = gear_seen(pr, 35 * DEG)
    assert len(g.swings) == 5 and g.limited
    assert 0.9 * 2.5 * DEG <= g.rate <= 2.5 * DEG


def test_a_gear_that_lags_without_reaching_its_rate_limit_is_said_to() -> None:
    """A gear with a 2 s lag and a 20 deg/s limit never reaches its limit in a 20 deg swing:
    its rudder slows as it closes (20-50 % of the way in 0.94 s, 50-80 % in 1.83 s)."""
    from coursekeeper.helm.commission import Sample, ZigZagPlan, ZigZagProgram, gear_seen

    pr = ZigZagProgram(ZigZagPlan(), 0.1)
    d, h = 10 * DEG, 0.01
    for k in range(6000):
        order = (10 if (k // 2000) % 2 == 0 else -10) * DEG
        d += h * max(-20 * DEG, min(20 * DEG, (order - d) / 2.0))
        if k % 10 == 0:
            pr.samples.append(Sample(h * k, 0.0, d, order, None, None))
    g = gear_seen(pr, 35 * DEG)
    assert g.swings and not g.limited
    assert any("not swing at a constant rate" in w for w in g.warnings)


class _Fit2:
    """A second-order fit's face as :func:`choose` sees it."""

    order, explains_nothing, lag1 = 2, False, {"psi": 0.0}

    def __init__(self, T2, T3, half=0.05):
        self.p = {"K": 0.16, "T1": 10.0, "T2": T2, "T3": T3}
        self.ci95 = {k: (v * (1 - half), v * (1 + half)) for k, v in self.p.items()}

    def model_parameters(self):
        return dict(self.p)

    def __getitem__(self, k):
        return self.p[k]


def test_order_two_only_when_t2_and_t3_do_not_cancel() -> None:
    from coursekeeper.helm.commission import choose

    first = object()
    fit, why = choose(first, _Fit2(4.0, 6.0))
    assert fit is not first and why.startswith("order 2")
    fit, why = choose(first, _Fit2(5.0, 5.3))  # determined each, but T2 - T3 within +-0.5 s
    assert fit is first and "cancel" in why
    fit, why = choose(first, _Fit2(4.0, 6.0, half=0.3))  # half widths 30 %: not determined
    assert fit is first and "does not determine" in why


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


def test_another_rudder_order_from_the_operator_stops_the_program() -> None:
    pr, m, t = _in_zigzag()
    assert pr.step(t, m, "RUDDER", None, [], order=10 * DEG) is None  # the program's own
    assert pr.phase == "zigzag" and pr.reason is None
    assert pr.step(t + 0.1, m, "RUDDER", None, [], order=-3 * DEG) is None  # not ours
    assert pr.phase == "done" and pr.operator
    assert pr.reason == "the operator gave another rudder order"


def test_the_return_ends_only_inside_its_band_and_steady() -> None:
    """Back on the initial heading means within ``return_band`` (2 deg) of it, turning
    slower than 5 x the steady rate, for ``steady_s`` (5 s): 1.5 bands off never ends the
    return; half a band off ends it after 5 s."""
    pr, m, t = _in_zigzag()
    pr.abort(t, "test")
    band = pr.plan.return_band
    assert pr.phase == "return"
    for k in range(300):  # 30 s steady, 1.5 bands off: still returning
        pr.step(t + 0.1 * k, m._replace(psi=pr.psi0 + 1.5 * band, r=0.0), "AUTO", pr.psi0, [])
    assert pr.phase == "return" and pr.returned is None
    t1 = t + 30.0
    k = 0
    while pr.phase == "return" and k < 1000:
        pr.step(t1 + 0.1 * k, m._replace(psi=pr.psi0 - 0.5 * band, r=0.0), "AUTO", pr.psi0, [])
        k += 1
    assert pr.phase == "done" and pr.returned is True
    assert 0.1 * (k - 1) == pytest.approx(pr.plan.steady_s, abs=0.11)


def _speed_log(k: float, T0: float, noise: float, n: int = 3000, h: float = 0.2) -> Any:
    """A zig-zag's rudder (+-10 deg, 2.5 deg/s) and Lee's eq 7 integrated on a 20x finer step
    (independent of the fit's exact discretisation), with white noise on the speed."""
    from coursekeeper.identification import TrialLog

    t = h * np.arange(n)
    order = np.where((t // 40) % 2 == 0, 10 * DEG, -10 * DEG)
    d, x = np.empty(n), 10 * DEG
    for i in range(n):
        x += max(-2.5 * DEG * h, min(2.5 * DEG * h, order[i] - x))
        d[i] = x
    u0, u, v = 7.7, np.empty(n), 7.7
    for i in range(n):
        u[i] = v
        for _ in range(20):
            v += (h / 20) * (u0 * (1 - k * d[i] ** 2) - v) / T0
    u = u + np.random.default_rng(0).normal(0.0, noise, n)
    return TrialLog(t, np.zeros(n), d, None, u, "synthetic", {})


def test_speed_loss_from_a_speed_log_recovers_lee_eq_7() -> None:
    from coursekeeper.helm.commission import speed_loss_seen

    s = speed_loss_seen(_speed_log(2.0, 100.0, 0.002))
    assert s.determined and s.ci95[0] <= 2.0 <= s.ci95[1] and s.k_sigma == pytest.approx(2.0, 0.01)
    assert s.T0 == pytest.approx(100.0, rel=0.06) and s.rho == pytest.approx(2 * s.k_sigma)
    flat = speed_loss_seen(_speed_log(0.0, 100.0, 0.05))  # no speed loss: nothing to write
    assert not flat.determined and flat.ci95[0] <= 0.0 <= flat.ci95[1]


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


def test_speed_loss_interval_clear_of_zero_but_wider_than_half_is_not_determined() -> None:
    """The second half of the rule: a small loss (k_sigma 0.2 1/rad^2) in a noisy log (0.2 m/s)
    gives an interval that excludes 0 but whose half width exceeds half the value: not
    determined (nothing written), although the sign is known."""
    from coursekeeper.helm.commission import speed_loss_seen

    s = speed_loss_seen(_speed_log(0.2, 100.0, 0.2))
    half = 0.5 * (s.ci95[1] - s.ci95[0])
    assert s.ci95[0] > 0.0 and 0.5 * s.k_sigma < half < s.k_sigma
    assert not s.determined
    sure = speed_loss_seen(_speed_log(0.2, 100.0, 0.1))   # half the noise: half width 0.34 k
    assert sure.determined and 0.5 * (sure.ci95[1] - sure.ci95[0]) < 0.5 * sure.k_sigma


def test_the_return_gives_up_at_its_timeout() -> None:
    """Never back in the band: the program ends at ``return_timeout`` after the abort, with
    ``returned`` False and the reason in the events."""
    pr, m, t = _in_zigzag()
    pr.abort(t, "test")
    T = pr.plan.return_timeout
    k = 0
    while pr.phase == "return" and k < 20000:
        pr.step(t + 0.1 * k, m._replace(psi=pr.psi0 + 5 * pr.plan.return_band, r=0.0), "AUTO",
                pr.psi0, [])
        k += 1
    assert pr.phase == "done" and pr.returned is False
    assert 0.1 * (k - 1) == pytest.approx(T, abs=0.11)
    assert "not back within" in pr.events[-1][1]
