"""``coursekeeper simulate --route`` and the route sweep: the metrics and files they promise,
the same numbers for the same seed, and one-line errors for bad route files."""
import json
from pathlib import Path

import numpy as np
import pytest

from coursekeeper.cli import main
from coursekeeper.sweep import TRACK_METRICS, read_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[1]
ROUTE = ROOT / "examples" / "route.csv"


def test_simulate_route_json(capsys):
    assert main(["simulate", "--ship", "mariner", "--route", str(ROUTE), "--guidance", "alos",
                 "--current", "0.5,45", "--json"]) == 0
    m = json.loads(capsys.readouterr().out)["metrics"]
    for k in ("xte_rms_m", "xte_max_m", "xte_steady_m", "time_to_track_s"):
        assert isinstance(m[k], float) and m[k] >= 0.0
    assert m["xte_max_m"] >= m["xte_rms_m"] >= 0.0
    assert len(m["turn_overshoot_m"]) == 2 and all(o < 100.0 for o in m["turn_overshoot_m"])
    names = [n for _, n in m["track_alarms"]]
    assert names.count("END OF TRACK") == 1   # the helm's alarms (track.alarms.TrackAlarms)
    assert names.count("WHEEL OVER: CONFIRM") == 2 and names.count("EARLY COURSE CHANGE") == 2


def test_simulate_route_files(tmp_path, capsys):
    leg = tmp_path / "leg.csv"
    leg.write_text("name,lat_deg,lon_deg\nA,60.0,5.0\nB,60.005,5.0\n")
    out = tmp_path / "out"
    assert main(["simulate", "--ship", "fuji", "--route", str(leg), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "xte_steady_m" in text and "track alarms" in text
    assert (out / "track.png").stat().st_size > 10_000
    saved = json.loads((out / "metrics.json").read_text())["metrics"]
    assert saved["xte_max_m"] < 1.0 and saved["turn_overshoot_m"] == []


@pytest.mark.parametrize("args, text", [
    (["--route", "nowhere.csv"], "nowhere.csv"),
    (["--route", "BAD"], ":3: lat_deg '6O.1': not a number"),
    (["--guidance", "ilos"], "--guidance needs a route"),
    (["--route", str(ROUTE), "--turn-rate", "0.5"], "the route's radii"),
])
def test_route_errors_are_one_line(tmp_path, capsys, args, text):
    bad = tmp_path / "bad.csv"
    bad.write_text("name,lat_deg,lon_deg\nA,60.0,5.0\nB,6O.1,5.0\n")
    args = [str(bad) if a == "BAD" else a for a in args]
    assert main(["simulate", "--ship", "mariner", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and text in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_route_sweep_over_current_directions(tmp_path):
    (tmp_path / "leg.csv").write_text("name,lat_deg,lon_deg\nA,60.0,5.0\nB,60.018,5.0\n")
    f = tmp_path / "sweep.toml"
    f.write_text('[sweep]\nname = "route"\nseeds = 2\nroute = "leg.csv"\nguidance = "ilos"\n'
                 'current_kn = 1.0\n[grid]\nautopilots = ["pid"]\nships = ["mariner"]\n'
                 "sea_states = [0]\ncurrent_dirs_deg = [90, 270]\n")
    spec = read_sweep(f)
    res = run_sweep(spec, tmp_path / "out", workers=0, progress=False)
    cells = {c["cell"]["current_dir_deg"]: c for c in res.per_cell.values()}
    assert sorted(cells) == [90.0, 270.0]
    for c in cells.values():
        assert c["xte_steady_m"].shape == (2,) and np.all(c["xte_steady_m"] <= 5.0)
        assert np.all(np.isnan(c["turn_overshoot_max_m"]))          # a leg without turns
    # a current from either beam gives the same figures within the ship's own asymmetry
    assert cells[90.0]["xte_max_m"].mean() == pytest.approx(cells[270.0]["xte_max_m"].mean(),
                                                             rel=0.15)
    again = run_sweep(spec, tmp_path / "out", workers=0, progress=False)
    assert again.tasks_reused == 2
    for k in TRACK_METRICS[:-1]:
        for key, c in res.per_cell.items():
            assert np.array_equal(again.per_cell[key][k], c[k])
    assert "xte steady" in (tmp_path / "out" / "summary.md").read_text()
    with pytest.raises(Exception, match="needs a route"):
        f.write_text('[sweep]\ncurrent_kn = 1.0\n[grid]\nautopilots = ["pid"]\n'
                     'ships = ["fuji"]\n')
        read_sweep(f)


@pytest.mark.slow
@pytest.mark.parametrize("ship", ["kvlcc2"])
def test_benchmark_ships_follow_the_example_route(capsys, ship):
    """KVLCC2 (MMG) follows the example route's 800 m turns inside its 100 m cross-track limits
    to the end of the track (so does the container ship; the Esso Osaka, whose 10 deg steady
    radius is 880 m, cannot: docs/ships.md)."""
    assert main(["simulate", "--ship", ship, "--route", str(ROUTE), "--json"]) == 0
    m = json.loads(capsys.readouterr().out)["metrics"]
    assert m["xte_max_m"] < 100.0 and m["xte_steady_m"] < 10.0
    names = [n for _, n in m["track_alarms"]]
    assert names.count("END OF TRACK") == 1 and "CROSS TRACK" not in names
