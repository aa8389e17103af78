"""Files and output for people: degrees and knots with named units, one heading convention,
one missing-value convention, converted values rounded."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from coursekeeper.autopilots import PID
from coursekeeper.cli import main
from coursekeeper.engine import Scenario, simulate
from coursekeeper.models import get_ship
from coursekeeper.results import MISSING, SimResult, fmt, is_heading, load_csv, meta_for_people
from coursekeeper.units import DEG, KNOT


def test_meta_for_people_degrees_knots_and_unit_keys() -> None:
    ship = get_ship("fuji")
    sc = Scenario(duration=20.0, course_changes=((0.0, 0.0), (5.0, -20 * DEG)))
    res = simulate(ship, PID.for_ship(ship), sc, seed=1)
    m = meta_for_people(res.meta)
    assert m["U0_kn"] == pytest.approx(ship.U0 / KNOT, rel=1e-12)
    assert m["gear"]["delta_max_deg"] == 35.0  # rounded: not 34.99999999999999
    assert m["scenario"]["duration_s"] == 20.0
    # set course -20 deg is the compass heading 340 deg, as in the CSV
    assert m["scenario"]["course_changes"][1] == {"t_s": 5.0, "psi_set_deg": 340.0}
    text = json.dumps(m)
    for si_key in ('"delta_max"', '"U0"', '"duration"', '"sigma"'):
        assert si_key not in text


def test_csv_headings_in_0_360_other_angles_signed_and_missing_as_n_a(tmp_path) -> None:
    t = np.arange(0.0, 1.0, 0.1)
    psi = np.full_like(t, -10 * DEG)
    sig = {"psi": psi, "psi_set": psi, "ap.psi_d": psi, "delta": psi, "ap.e": psi,
           "u": np.where(t > 0.5, np.nan, 7.0)}
    units = {"psi": "rad", "psi_set": "rad", "ap.psi_d": "rad", "delta": "rad", "ap.e": "rad",
             "u": "m/s"}
    res = SimResult(t, sig, units, {})
    p = res.to_csv(tmp_path / "r.csv")
    lines = p.read_text().splitlines()
    header, row = lines[1].split(","), lines[-1].split(",")
    val = dict(zip(header, row))
    for h in ("psi_deg", "psi_set_deg", "ap_psi_d_deg"):
        assert float(val[h]) == pytest.approx(350.0)
    for a in ("delta_deg", "ap_e_deg"):
        assert float(val[a]) == pytest.approx(-10.0)
    assert val["u_m_s"] == MISSING == "n/a"
    back = load_csv(p)
    assert math.isnan(back["u"][-1]) and back["u"][0] == pytest.approx(7.0)
    assert is_heading("psi_m") and is_heading("ap.psi_d") and not is_heading("psi_w")


def test_fmt_has_one_missing_value() -> None:
    assert fmt(float("nan")) == fmt(None) == "n/a"
    assert fmt(0.0) == "0" and fmt(12.345, ".1f") == "12.3" and fmt(3.0, "d") == "3"


def test_ships_json_rounds_converted_values(capsys) -> None:
    assert main(["ships", "--json"]) == 0
    cat = json.loads(capsys.readouterr().out)
    frigate = next(c for c in cat if c["name"] == "frigate")
    assert frigate["delta_max_deg"] == 30.0
    assert frigate["U_kn"] == pytest.approx(9.0 / KNOT, rel=1e-11)
    for c in cat:
        for k, v in c.items():
            if k.endswith(("_deg", "_deg_s", "_kn")):
                assert len(repr(v).replace("-", "").replace(".", "").lstrip("0")) <= 13, (k, v)


def test_course_keeping_has_no_fake_settling_or_overshoot(capsys) -> None:
    assert main(["simulate", "--ship", "fuji", "--duration", "30", "--json"]) == 0
    m = json.loads(capsys.readouterr().out)["metrics"]
    assert m["settling_s"] is None and m["overshoot_deg"] is None


def test_plots_know_the_gear_limit_of_a_run(tmp_path) -> None:
    from coursekeeper.plots import gear_limit, plot_runs

    ship = get_ship("fuji")
    sc = Scenario(duration=30.0, course_changes=((0.0, 0.0), (1.0, 90 * DEG)))
    res = simulate(ship, PID.for_ship(ship), sc, seed=1)
    assert gear_limit(res) == pytest.approx(ship.steering.delta_max)
    assert plot_runs({"pid": res}, tmp_path / "a.png", measured=True).stat().st_size > 1000
