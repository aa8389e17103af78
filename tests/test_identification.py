"""Identification from trials: Nomoto by output error, Norrbin from the spiral, the pipeline."""
import os

# one BLAS thread: the fits call many 5x5 matrix exponentials, which a multithreaded OpenBLAS
# slows ~20x on this shared 2-core machine (only effective if numpy is not imported yet)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import json  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy.signal import lsim  # noqa: E402

from coursekeeper import maneuvers as M  # noqa: E402
from coursekeeper.cli import main  # noqa: E402
from coursekeeper.config import load_ship  # noqa: E402
from coursekeeper.engine import Scenario, simulate, simulate_batch  # noqa: E402
from coursekeeper.errors import DataError  # noqa: E402
from coursekeeper.identification import (  # noqa: E402
    fit_nomoto,
    fit_norrbin,
    linear_response,
    log_from_result,
    nomoto_matrices,
    norrbin_time_constant,
    read_log,
    read_spiral,
    spiral_points,
)
from coursekeeper.models import get_ship  # noqa: E402
from coursekeeper.sensors import Sensor  # noqa: E402
from coursekeeper.units import DEG  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SEEDS = range(8)


@pytest.fixture(scope="module")
def zigzags():
    """Noise-free 20/20 zig-zags of FUJI (2nd order) and FUJI-1 (1st order), as SimResults."""
    return {n: M.zigzag(get_ship(n), 20 * DEG).result for n in ("fuji", "fuji1")}


@pytest.fixture(scope="module")
def zz_csv(zigzags, tmp_path_factory):
    p = tmp_path_factory.mktemp("zz") / "trajectory.csv"
    zigzags["fuji"].to_csv(p)
    return p


def test_response_agrees_with_lsim():
    A, B = nomoto_matrices(0.16, 10.0, 4.0, 6.0)
    t = np.arange(0.0, 300.0, 0.1)
    u = 0.3 * np.sin(0.05 * t) + 0.1 * (t > 50)
    x0 = [0.1, 0.01, 0.002]
    _, _, x = lsim((A, B, np.eye(3), np.zeros((3, 1))), u, t, X0=x0)
    np.testing.assert_allclose(linear_response(A, B, 0.1, u, x0), x[:, :2], atol=1e-9)


@pytest.mark.parametrize("ship,order", [("fuji1", 1), ("fuji", 2)])
def test_noise_free_zigzag_recovers_parameters(zigzags, ship, order):
    fit = fit_nomoto(log_from_result(zigzags[ship]), order)
    s = get_ship(ship)
    true = dict(zip(("K", "T"), s.nomoto1())) if order == 1 else \
        dict(zip(("K", "T1", "T2", "T3"), s.nomoto2()))
    for k, v in true.items():
        assert fit[k] == pytest.approx(v, rel=0.02), k
        assert fit[k] == pytest.approx(v, rel=2e-4), k  # in fact to the engine's RK4 accuracy
    assert fit.rmse_psi < 1e-4 * DEG
    assert fit.T_equiv == pytest.approx(s.nomoto1()[1], rel=1e-3)


def test_first_order_on_second_order_ship_is_its_equivalent(zigzags):
    fit = fit_nomoto(log_from_result(zigzags["fuji"]), 1)
    assert fit.K == pytest.approx(0.16, rel=0.05)
    assert fit.T_equiv == pytest.approx(8.0, rel=0.1)  # T1 + T2 - T3
    assert fit.rmse_psi > 0.05 * DEG  # the wrong order shows in the residuals
    assert any("correlated in time" in w for w in fit.warnings)


@pytest.mark.slow
@pytest.mark.parametrize("ship,order", [("fuji1", 1), ("fuji", 2)])
def test_noisy_zigzags_true_values_within_intervals(ship, order):
    """Gyro 0.2 deg and rate gyro 0.02 deg/s white noise, 8 seeds: each true parameter lies in
    its 95 % interval in >= 6 of 8 runs (P(<= 5 | 95 %) = 0.6 %), never beyond twice it."""
    s = get_ship(ship)
    sc = Scenario(duration=600.0, dt=0.1, heading_sensor=Sensor(sigma=0.2 * DEG),
                  rate_sensor=Sensor(sigma=0.02 * DEG))
    res = simulate_batch(s, M.ZigZagPilot(20 * DEG, 20 * DEG), sc, seeds=SEEDS)
    true = dict(zip(("K", "T"), s.nomoto1())) if order == 1 else \
        dict(zip(("K", "T1", "T2", "T3"), s.nomoto2()))
    inside = {k: 0 for k in true}
    for i in range(len(SEEDS)):
        fit = fit_nomoto(log_from_result(res.run(i)), order)
        assert fit.sigma_psi == pytest.approx(0.2 * DEG, rel=0.1)
        for k, v in true.items():
            lo, hi = fit.ci95[k]
            assert lo < fit[k] < hi
            inside[k] += lo <= v <= hi
            half = 0.5 * (hi - lo)
            assert abs(fit[k] - v) < 2 * half, (k, i)
            assert fit[k] == pytest.approx(v, rel=0.05)
    assert all(n >= 6 for n in inside.values()), inside


def test_norrbin_from_frigate_spiral():
    s = get_ship("frigate")
    g = [30, 25, 20, 15, 10, 6, 3, 1.5, 0]
    rudders = [d * DEG for d in g] + [-d * DEG for d in reversed(g[:-1])]
    # holds of 600 s (22 T): unsettled points bias n3, whose term is only 0.5 % of the
    # frigate's turn rate at 30 deg rudder (with the default 216 s holds n3 comes out +7 %)
    sp = M.spiral(s, rudders, hold=600.0, dt=0.5)
    fit = fit_norrbin(*spiral_points(sp))
    assert fit.n1 == 1.0
    assert fit.K == pytest.approx(0.18, rel=1e-4)
    assert fit.n3 == pytest.approx(0.6, rel=0.01)
    assert fit.ci95["n3"][0] <= 0.6 <= fit.ci95["n3"][1]
    assert abs(fit.b) < 1e-3 * DEG
    # and T from a noisy 20/20 zig-zag, given the spiral's K, n1, n3
    sc = Scenario(duration=600.0, dt=0.1, heading_sensor=Sensor(sigma=0.2 * DEG),
                  rate_sensor=Sensor(sigma=0.02 * DEG))
    res = simulate_batch(s, M.ZigZagPilot(20 * DEG, 20 * DEG), sc, seeds=range(3))
    for i in range(3):
        tc = norrbin_time_constant(log_from_result(res.run(i)), fit)
        assert tc["T_ci95"][0] <= 27.0 <= tc["T_ci95"][1]
        assert tc["T"] == pytest.approx(27.0, rel=0.02)


def test_norrbin_course_unstable_sign_and_cli(tmp_path, capsys):
    s = get_ship("frigate-unstable")
    r = np.linspace(-0.05, 0.05, 11)
    d = (s.n3 * r ** 3 + s.n1 * r) / s.K + 0.5 * DEG  # steady points with a 0.5 deg offset
    f = tmp_path / "spiral.csv"
    f.write_text("# steady spiral points\ndelta_deg,r_deg_s\n"
                 + "".join(f"{a / DEG:.10g},{b / DEG:.10g}\n" for a, b in zip(d, r)))
    assert main(["identify", "norrbin", str(f), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n1"] == -1.0
    assert out["K"] == pytest.approx(s.K, rel=1e-6)
    assert out["n3"] == pytest.approx(s.n3, rel=1e-6)
    assert out["delta_bias_deg"] == pytest.approx(-0.5, abs=1e-6)  # n3 r^3 + n1 r = K (d + b)


def test_cli_json_contract(zz_csv, tmp_path, capsys):
    assert main(["identify", "nomoto", str(zz_csv), "--order", "1", "--json"]) == 0
    d1 = json.loads(capsys.readouterr().out)
    for k in ("K", "T", "rmse_deg", "K_ci95", "T_ci95"):
        assert k in d1
    assert "T1" not in d1
    out = tmp_path / "fit"
    assert main(["identify", "nomoto", str(zz_csv), "--order", "2", "--json", "--out",
                 str(out)]) == 0
    d2 = json.loads(capsys.readouterr().out)
    for k in ("K", "T1", "T2", "T3", "rmse_deg", "T1_ci95", "T3_ci95", "corr_T2_T3",
              "T_equiv_s", "ci_method", "warnings"):
        assert k in d2
    assert d2["K"] == pytest.approx(0.16, rel=0.02) and d2["T3"] == pytest.approx(6, rel=0.02)
    assert d2["columns"]["psi"] == "psi_m_deg"
    assert (out / "fit.png").stat().st_size > 10_000
    assert json.loads((out / "identification.json").read_text())["T2"] == d2["T2"]


def test_simulate_out_log_and_ship_file(tmp_path, capsys):
    sim = tmp_path / "sim"
    assert main(["simulate", "--ship", "fuji1", "--rudder", "10", "--duration", "150",
                 "--out", str(sim)]) == 0
    capsys.readouterr()
    ship_file = tmp_path / "id.toml"
    assert main(["identify", "nomoto", str(sim / "trajectory.csv"), "--order", "1",
                 "--ship-out", str(ship_file), "--name", "fuji1-id", "--L-m", "125",
                 "--trials", str(ROOT / "src/coursekeeper/data/fuji_trials_synthetic.csv"),
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["K"] == pytest.approx(0.16, rel=1e-3) and d["T"] == pytest.approx(8.0, rel=1e-3)
    s = load_ship(ship_file)
    assert (s.model, s.K, s.T) == ("nomoto1", pytest.approx(d["K"], rel=1e-5),
                                   pytest.approx(d["T"], rel=1e-5))
    assert s.U0 == pytest.approx(get_ship("fuji1").U0, rel=1e-6)
    assert s.speed_loss.K2 == pytest.approx(2.0, rel=0.02)


def test_documented_trial_format_without_rate(tmp_path, zigzags):
    res = zigzags["fuji1"]
    f = tmp_path / "trial.csv"
    rows = [f"{t:g},{(p / DEG) % 360:.6f},{dl / DEG:.6f}"
            for t, p, dl in zip(res.t, res["psi"], res["delta"])]
    f.write_text("# a trial log\nt_s,psi_deg,delta_deg\n" + "\n".join(rows) + "\n")
    log = read_log(f)
    assert log.r is None and log.columns["psi"] == "psi_deg"
    fit = fit_nomoto(log, 1)
    assert fit.K == pytest.approx(0.16, rel=1e-3) and fit["T"] == pytest.approx(8.0, rel=1e-3)


@pytest.mark.parametrize("text,match", [
    ("t_s,delta_deg\n0,1\n", "missing column psi_deg"),
    ("t_s,psi_deg,delta_deg\n" + "".join(f"{i},0,{'x' if i == 3 else 1}\n" for i in range(12)),
     r"bad\.csv:5: field delta_deg = 'x' is not a number"),
    ("t_s,psi_deg,delta_deg\n" + "".join(f"{i if i != 6 else 6.5},0,{i}\n" for i in range(12)),
     r"bad\.csv:8: field t_s = 6\.5: the log must be sampled uniformly"),
    ("t_s,psi_deg,delta_deg\n" + "".join(f"{i if i != 6 else 4},0,{i}\n" for i in range(12)),
     r"bad\.csv:8: field t_s = 4 does not increase"),
    ("t_s,psi_deg,delta_deg\n0,0,1\n1,0,1\n", "2 samples; need at least 10"),
    ("t_s,psi_deg,delta_deg\n0,0,1,2\n", r"bad\.csv:2: 4 fields, the header has 3"),
])
def test_bad_logs_name_file_line_field(tmp_path, text, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(DataError, match=match):
        read_log(f)


def test_bad_inputs_via_cli(tmp_path, capsys):
    f = tmp_path / "still.csv"
    f.write_text("t_s,psi_deg,delta_deg\n" + "".join(f"{i},10,0\n" for i in range(20)))
    assert main(["identify", "nomoto", str(f)]) == 2
    assert "rudder moves by 0 deg" in capsys.readouterr().err
    g = tmp_path / "sp.csv"
    g.write_text("delta_deg,rate\n1,2\n")
    with pytest.raises(DataError, match=r"sp\.csv:1: missing column r_deg_s"):
        read_spiral(g)
    assert main(["identify", "nomoto", str(f), "--ship-out", str(tmp_path / "x.toml")]) == 2
    assert "--L-m" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("bash") is None, reason="needs bash")
def test_pipeline_example(tmp_path):
    """examples/pipeline.sh: zig-zag -> Nomoto 2 + rho -> LQR -> simulation in waves."""
    exe = Path(sys.executable).parent / "coursekeeper"
    env = dict(os.environ, COURSEKEEPER=str(exe) if exe.exists() else
               f"{sys.executable} -m coursekeeper")
    subprocess.run(["bash", str(ROOT / "examples/pipeline.sh"), str(tmp_path)], env=env,
                   check=True, capture_output=True, timeout=1800)   # a hang guard, not a speed test
    ident = json.loads((tmp_path / "identified.json").read_text())
    assert ident["T1"] == pytest.approx(10.0, rel=0.02)
    lqr = json.loads((tmp_path / "lqr.json").read_text())
    assert lqr["rho"] == pytest.approx(4.0, rel=0.02)
    # the gains designed on the identified model are FUJI's (W = 0.5, 0.586, 12.35)
    np.testing.assert_allclose(lqr["W"], [0.5, 0.5859, 12.348], rtol=0.01)
    sim = json.loads((tmp_path / "sim.json").read_text())
    assert abs(sim["final"]["psi_deg"] - 20.0) < 2.0
    assert (tmp_path / "sim" / "trajectory.csv").exists()


def test_course_unstable_second_order_ship():
    """T1 < 0 (K < 0, K/(T1 T2) > 0): a 20/5 zig-zag with a 5 deg/s gear keeps it bounded."""
    from coursekeeper.models import Nomoto2, SteeringLimits
    s = Nomoto2("unstable", K=-0.1, T1=-100.0, T2=5.0, T3=8.0, L_m=100.0, U0=8.0,
                steering=SteeringLimits(35 * DEG, 5 * DEG, 1.0))
    # noise-free data: one pass (the ML re-weighting passes have no noise to estimate; the noisy
    # tests above use the default passes), and a 0.2 s log: worst error 2e-4 (0.1 s: 4e-5)
    fit = fit_nomoto(log_from_result(M.zigzag(s, 20 * DEG, 5 * DEG, dt=0.2).result), 2,
                     passes=1)
    for k, v in zip(("K", "T1", "T2", "T3"), s.nomoto2()):
        assert fit[k] == pytest.approx(v, rel=0.02), k


def test_second_order_fit_of_first_order_data_says_so(zigzags):
    # noise-free data: one pass, as above (the default 3 passes drive T2, T3 from 0.04 s to
    # 2e-4 s in 4x the time, with the same warning)
    fit = fit_nomoto(log_from_result(zigzags["fuji1"]), 2, passes=1)
    assert fit.T_equiv == pytest.approx(8.0, rel=1e-3) and fit.K == pytest.approx(0.16, rel=1e-3)
    assert any("the data are first order" in w for w in fit.warnings)


@pytest.mark.parametrize("ship", ["kvlcc2", "container", "esso-osaka-shallow"])
def test_zigzag_of_the_nonlinear_benchmark_ships_is_fitted_and_flagged(ship):
    """A noise-free 10/10 zig-zag of KVLCC2, the container ship (4-DOF) and the Esso Osaka
    (shallow): the first-order fit reproduces the heading (>= 99 % of its variance), its gain
    is that of the swing made - within a factor 2 of the nonlinear steady-turn gain
    r_ss(10 deg)/10 deg - and it says the residuals are coloured (the ship is not Nomoto)."""
    s = get_ship(ship)
    res = simulate(s, M.ZigZagPilot(10 * DEG, 10 * DEG), Scenario(duration=600.0, dt=0.1))
    fit = fit_nomoto(log_from_result(res), 1)
    assert fit.explained["psi"] >= 0.99
    k_ss = s.steady_turn_rate(10 * DEG) / (10 * DEG)
    assert 0.5 * k_ss < fit.K < 2.0 * k_ss
    assert any("correlated in time" in w for w in fit.warnings)
