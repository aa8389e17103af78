"""Identification that cannot be fooled (issue 22): the heading's explained variance is taken
on the wrapped heading, a log that is not the manoeuvre the identifier needs is refused or
warned about, and a --zigzag log of another ship is refused."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

import coursekeeper.maneuvers as M
from coursekeeper.cli import main as _main
from coursekeeper.identification import (
    _heading_spread,
    fit_nomoto,
    log_from_result,
    rudder_side_changes,
)
from coursekeeper.models import get_ship
from coursekeeper.units import DEG


def main(argv):
    try:
        return _main(argv)
    except SystemExit as e:
        return int(e.code)


def test_the_heading_spread_of_a_spinning_ship_is_that_of_a_uniform_angle() -> None:
    # ten full turns: the wrapped deviations are uniform on [-pi, pi): variance pi^2 / 3
    psi = np.linspace(0.0, 20 * math.pi, 20001)
    assert np.var(_heading_spread(psi)) == pytest.approx(math.pi ** 2 / 3, rel=2e-3)
    # a heading that stays within +-30 deg of 350 deg: its deviations about 350 deg
    small = (350 + 30 * np.sin(np.linspace(0, 6 * math.pi, 600, endpoint=False))) * DEG
    assert np.allclose(_heading_spread(small), wrap_deg(small - 350 * DEG), atol=0.05 * DEG)


def wrap_deg(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


@pytest.fixture(scope="module")
def spiral_log():
    ship = get_ship("frigate-unstable")
    rudders = np.array([30, 20, 10, 5, 0, -5, -10, -20, -30]) * DEG
    sp = M.spiral(ship, rudders=rudders, hold=500.0, dt=1.0)
    return log_from_result(sp.result, signals="true", source="spiral")


def test_nomoto_on_a_spiral_is_refused_although_the_unwrapped_variance_is_huge(spiral_log):
    fit = fit_nomoto(spiral_log, 1)
    assert np.ptp(spiral_log.psi) > 20 * 2 * math.pi          # the heading turns > 20 times
    assert fit.rmse_psi > 70 * DEG                             # a residual no better than a guess
    # against the unwrapped heading this fit "explains" > 99.9 %; refused now
    assert 1 - np.mean(wrap_deg(spiral_log.psi - fit.psi_sim) ** 2) / np.var(spiral_log.psi) \
        > 0.998
    assert fit.explained["psi"] < 0.5 and fit.explains_nothing
    assert any(w.startswith("the rudder changes side 2 time(s)") for w in fit.warnings)


def test_nomoto_on_a_zigzag_is_accepted_without_the_manoeuvre_warning() -> None:
    zz = M.zigzag(get_ship("fuji"), 10 * DEG, dt=0.2)
    log = log_from_result(zz.result, signals="true", source="zigzag")
    # one change of side per switch of the zig-zag (after the first order to starboard)
    assert abs(rudder_side_changes(log.delta) - len(zz.switch_times)) <= 1
    fit = fit_nomoto(log, 1)
    assert not fit.explains_nothing and fit.explained["psi"] > 0.99
    assert not any(w.startswith("the rudder changes side") for w in fit.warnings)


def _spiral_json(path, ship, name):
    """Steady points of the Norrbin ship's stable branches (delta from n3 r^3 + n1 r = K d)."""
    r = np.concatenate([np.linspace(0.2, 0.8, 6), -np.linspace(0.2, 0.8, 6)]) * DEG
    d = (ship.n1 * r + ship.n3 * r ** 3) / ship.K
    half = r.size // 2
    path.write_text(json.dumps({"maneuver": "spiral", "ship": name,
                                "delta_down_deg": list(d[:half] / DEG),
                                "r_down_deg_s": list(r[:half] / DEG),
                                "delta_up_deg": list(d[half:] / DEG),
                                "r_up_deg_s": list(r[half:] / DEG)}))


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("norrbin")
    fr = get_ship("frigate-unstable")
    _spiral_json(d / "spiral.json", fr, "frigate-unstable")
    _spiral_json(d / "spiral_unnamed.json", fr, None)
    for name in ("frigate-unstable", "fuji"):
        assert main(["maneuver", "zigzag", "--ship", name, "--out", str(d / name)]) == 0
        lines = (d / name / "trajectory.csv").read_text().splitlines()
        (d / f"{name}_unnamed.csv").write_text("\n".join(lines[1:]) + "\n")  # no meta line
    return d


def test_norrbin_refuses_a_time_log_as_spiral_points(logs, capsys) -> None:
    assert main(["identify", "norrbin", str(logs / "fuji" / "trajectory.csv")]) == 2
    assert "a time log (column t_s" in capsys.readouterr().err


def test_norrbin_T_from_the_same_ship_is_accepted(logs, capsys) -> None:
    rc = main(["identify", "norrbin", str(logs / "spiral.json"), "--zigzag",
               str(logs / "frigate-unstable" / "trajectory.csv"), "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and doc["T_explained"] > 0.99 and doc["warnings"] == []
    assert doc["T"] == pytest.approx(get_ship("frigate-unstable").T, rel=0.05)


def test_norrbin_T_from_another_ships_log_is_refused(logs, capsys) -> None:
    # named ships differ: refused before any fit
    assert main(["identify", "norrbin", str(logs / "spiral.json"), "--zigzag",
                 str(logs / "fuji" / "trajectory.csv")]) == 2
    err = capsys.readouterr().err
    assert "ship 'frigate-unstable'" in err and "ship 'fuji'" in err
    # no names (a user's own files): the spiral's model cannot follow the other ship's yaw
    assert main(["identify", "norrbin", str(logs / "spiral_unnamed.json"), "--zigzag",
                 str(logs / "fuji_unnamed.csv")]) == 2
    err = capsys.readouterr().err
    assert "not of one ship" in err and err.count("\n") == 1
    # the same without names but of one ship: accepted
    assert main(["identify", "norrbin", str(logs / "spiral_unnamed.json"), "--zigzag",
                 str(logs / "frigate-unstable_unnamed.csv")]) == 0
