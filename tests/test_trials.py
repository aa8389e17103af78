"""Speed loss from trials (Lee eqs 7-10): fit, confidence interval, file formats, errors."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from coursekeeper.cli import main
from coursekeeper.errors import DataError
from coursekeeper.models import get_ship
from coursekeeper.trials import (
    TrialPoint,
    fit_files,
    fit_speed_loss,
    read_log,
    read_summary,
    simulate_trials,
    synthetic_trials,
    write_log,
    write_summary,
)
from coursekeeper.units import DEG, KNOT

DATA = Path(__file__).resolve().parent.parent / "src" / "coursekeeper" / "data"


@pytest.fixture(scope="module")
def fuji_sims():
    return simulate_trials(get_ship("fuji"))


def test_fit_against_independent_least_squares():
    rng = np.random.default_rng(3)
    x = (np.array([3, 6, 9, 12, 15, 18, 21, 24]) * DEG) ** 2
    s = 2.3 * x + 1e-3 * rng.standard_normal(x.size)
    pts = [TrialPoint("p", "spiral", xi, 7.0, 7.0 * (1 - si)) for xi, si in zip(x, s)]
    f = fit_speed_loss(pts)
    (k,), res, *_ = np.linalg.lstsq(x[:, None], s, rcond=None)
    assert f.k_sigma == pytest.approx(k, rel=1e-9)
    se = math.sqrt(float(res[0]) / (x.size - 1) / float(x @ x))
    half = stats.t.ppf(0.975, x.size - 1) * se
    assert f.k_sigma_ci95 == pytest.approx((k - half, k + half), rel=1e-9)
    assert f.rho == pytest.approx(2 * k)
    np.testing.assert_allclose(f.residuals, s - k * x, atol=1e-15)


def test_exact_points_give_exact_k():
    pts = [TrialPoint("p", "spiral", (d * DEG) ** 2, 7.5, 7.5 * (1 - 2.0 * (d * DEG) ** 2))
           for d in (5, 10, 20)]
    f = fit_speed_loss(pts)
    assert f.k_sigma == pytest.approx(2.0, rel=1e-12) and f.residual_rms < 1e-15


def test_synthetic_fuji_trials_give_back_k_sigma(fuji_sims):
    ship = get_ship("fuji")
    clean = fit_speed_loss(synthetic_trials(ship, sims=fuji_sims))
    assert clean.k_sigma == pytest.approx(ship.speed_loss.K2, rel=2e-3)
    hits = 0
    for seed in range(5):
        f = fit_speed_loss(synthetic_trials(ship, speed_noise_kn=0.05, seed=seed, sims=fuji_sims))
        lo, hi = f.k_sigma_ci95
        assert hi - lo < 0.2
        hits += lo <= ship.speed_loss.K2 <= hi
    assert hits >= 4                                # a 95 % interval


def test_spiral_points_follow_eq8(fuji_sims):
    sp, _ = fuji_sims
    ship = get_ship("fuji")
    for i, d in enumerate((5, 10, 15, 20, 25)):
        u_end = sp["u"][i][-1]
        assert u_end == pytest.approx(ship.U0 * (1 - 2.0 * (d * DEG) ** 2), rel=1e-4)


def test_summary_and_log_round_trip(tmp_path, fuji_sims):
    ship = get_ship("fuji")
    pts = synthetic_trials(ship, sims=fuji_sims)
    p = write_summary(pts, tmp_path / "s.csv", "test file")
    back = read_summary(p)
    assert [b.kind for b in back] == [q.kind for q in pts]
    np.testing.assert_allclose([b.sigma for b in back], [q.sigma for q in pts], atol=1e-5)
    _, zz = fuji_sims
    lg = write_log(zz.run(1), tmp_path / "z.csv", ship.U0, every=2, t_start=600.0)
    pt = read_log(lg)
    zz_pt = [q for q in pts if q.kind == "zigzag"][1]
    assert pt.sigma == pytest.approx(zz_pt.sigma, rel=0.01)
    assert pt.delta_ms == pytest.approx(zz_pt.delta_ms, rel=0.01)


def test_summary_with_log_distance_and_duration(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("# comment\nkind,delta_rms_deg,u0_kn,log_m,duration_s\n"
                 "zigzag,10,15,7000,1000\nspiral,20,15,,\n".replace(",,\n", ",5000,800\n"))
    pts = read_summary(f)
    assert pts[0].u == pytest.approx(7.0) and pts[0].u0 == pytest.approx(15 * KNOT)
    assert pts[1].u == pytest.approx(6.25)
    assert pts[0].delta_ms == pytest.approx((10 * DEG) ** 2)


@pytest.mark.parametrize("text, msg", [
    ("kind,delta_rms_deg,u_kn\nspiral,5,14\n", r"t\.csv:1: missing column u0_kn"),
    ("kind,delta_rms_deg,u0_kn,u_kn\nspiral,five,15,14\n",
     r"t\.csv:2: field delta_rms_deg = 'five'"),
    ("kind,delta_rms_deg,u0_kn,u_kn\nturn,5,15,14\n", r"t\.csv:2: field kind = 'turn'"),
    ("kind,delta_rms_deg,u0_kn,u_kn\nspiral,5,0,14\n", r"t\.csv:2: field u0_kn = 0 must be > 0"),
    ("kind,delta_rms_deg,u0_kn,u_kn\nspiral,5,15\n", r"t\.csv:2: 3 fields"),
    ("kind,delta_rms_deg,u0_kn,speed\nspiral,5,15,3\n", r"t\.csv:1: need column u_kn"),
    ("# u0_kn = 15\nt_s,delta_deg,u_kn\n0,1,14\n0,1,14\n", r"t\.csv:4: field t_s = 0 does not"),
    ("t_s,delta_deg,u_kn\n0,1,14\n1,1,14\n", r"missing header comment '# u0_kn"),
    ("# u0_kn = 15\nt_s,delta_deg,log_m\n0,1,10\n1,1,5\n", r"t\.csv:4: field log_m decreases"),
    ("# u0_kn = 15\nt_s,delta_deg,u_kn\n0,1,nan\n", r"t\.csv:3: field u_kn = 'nan' must be finite"),
])
def test_bad_files_name_file_line_and_field(tmp_path, text, msg):
    f = tmp_path / "t.csv"
    f.write_text(text)
    with pytest.raises(DataError, match=msg):
        fit_files([f, f])


def test_too_few_points():
    with pytest.raises(DataError, match="at least 2"):
        fit_speed_loss([TrialPoint("p", "spiral", 0.01, 7.0, 6.9)])


def test_shipped_examples_fit_fuji(capsys):
    files = [str(DATA / "fuji_trials_synthetic.csv"), str(DATA / "fuji_zigzag20_synthetic_log.csv")]
    assert main(["identify", "speed-loss", *files, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"k_sigma", "k_sigma_ci95", "rho", "n_points", "residual_rms"}
    assert out["n_points"] == 8
    lo, hi = out["k_sigma_ci95"]
    assert lo <= 2.0 <= hi and out["rho"] == pytest.approx(2 * out["k_sigma"])
    assert "SYNTHETIC" in (DATA / "fuji_trials_synthetic.csv").read_text().splitlines()[0]


def test_identify_cli_errors_are_one_line(tmp_path, capsys):
    f = tmp_path / "bad.csv"
    f.write_text("kind,delta_rms_deg,u0_kn,u_kn\nspiral,x,15,14\n")
    assert main(["identify", "speed-loss", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.csv:2" in err[0] and "delta_rms_deg" in err[0]
    assert main(["identify", "speed-loss", str(tmp_path / "missing.csv")]) == 2
    assert "cannot read" in capsys.readouterr().err
