"""``identify nomoto`` says when a fit means nothing: noise, noise-free data, T1 = T3."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from coursekeeper.cli import main
from coursekeeper.identification import MIN_EXPLAINED, TrialLog, fit_nomoto, simulate_nomoto
from coursekeeper.units import DEG


def _zigzag_rudder(t: np.ndarray, amp: float = 10 * DEG, half_period: float = 40.0) -> np.ndarray:
    """A square-wave rudder (a crude zig-zag), rad."""
    return amp * np.where((t // half_period) % 2 == 0, 1.0, -1.0)


def test_uniform_noise_is_refused_and_no_ship_file_is_written(tmp_path: Path, capsys) -> None:
    rng = np.random.default_rng(3)
    n = 600
    a = rng.uniform(size=(n, 4))
    a[:, 0] = 0.5 * np.arange(n)
    log = tmp_path / "noise.csv"
    np.savetxt(log, a, delimiter=",", header="t_s,psi_deg,delta_deg,r_deg_s", comments="")
    ship = tmp_path / "noise.toml"
    rc = main(["identify", "nomoto", str(log), "--order", "1", "--ship-out", str(ship),
               "--L-m", "100", "--U-kn", "15"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith(f"error: {log}: the model explains only") and err.count("\n") == 1
    assert not ship.exists()


def test_explained_variance_is_one_minus_ssr_over_sst() -> None:
    t = np.arange(0.0, 300.0, 0.5)
    d = _zigzag_rudder(t)
    psi, r = simulate_nomoto((0.1, 8.0, 0.0, 0.0, 0.0), 1, t, d)
    rng = np.random.default_rng(1)
    psi_m = psi + rng.normal(0, 0.5 * DEG, t.size)
    fit = fit_nomoto(TrialLog(t, psi_m, d, source="synthetic"), 1)
    e = psi_m - fit.psi_sim
    sst = np.sum((psi_m - psi_m.mean()) ** 2)
    assert fit.explained["psi"] == pytest.approx(1 - np.sum(e ** 2) / sst, rel=1e-9)
    assert fit.explained["psi"] > 0.99 and not fit.explains_nothing
    assert MIN_EXPLAINED == 0.5
    # the intervals hold the truth and no noise-free note appears on noisy data
    lo, hi = fit.ci95["K"]
    assert lo < 0.1 < hi
    assert not any("noise-free" in w for w in fit.warnings)


def test_noise_free_data_say_the_intervals_mean_nothing() -> None:
    t = np.arange(0.0, 300.0, 0.5)
    d = _zigzag_rudder(t)
    psi, r = simulate_nomoto((0.1, 8.0, 0.0, 0.0, 0.0), 1, t, d)
    fit = fit_nomoto(TrialLog(t, psi, d, r=r, source="synthetic"), 1)
    assert fit.K == pytest.approx(0.1, rel=1e-6)
    assert any("noise-free" in w and "mean nothing" in w for w in fit.warnings)


def test_T1_close_to_T3_warns_of_a_pole_zero_cancellation() -> None:
    # T1 = 60 s, T3 = 58 s: K (1 + 58 s) / (s (1 + 60 s)(1 + 5 s)) is almost K / (s (1 + 5 s))
    t = np.arange(0.0, 400.0, 0.5)
    d = _zigzag_rudder(t, half_period=25.0)
    theta = (0.1, 60.0, 5.0, 58.0, 0.0, 0.0, 0.0, 0.0)
    psi, r = simulate_nomoto(theta, 2, t, d)
    rng = np.random.default_rng(2)
    log = TrialLog(t, psi + rng.normal(0, 0.1 * DEG, t.size), d,
                   r=r + rng.normal(0, 0.01 * DEG, t.size), source="synthetic")
    fit = fit_nomoto(log, 2)
    assert any("nearly cancel" in w and "pole-zero" in w for w in fit.warnings), fit.warnings
    # what is determined is the product K T3 / T1 of the cancelling pair and T2
    assert fit.K * fit["T3"] / fit["T1"] == pytest.approx(0.1 * 58 / 60, rel=0.05)
