"""The seaway and the course-change modes from the CLI flags and scenario files."""
import json

import pytest

from coursekeeper.cli import build_parser, main
from coursekeeper.cli.simulate import build
from coursekeeper.config import read_scenario
from coursekeeper.environment.seaway import Seaway
from coursekeeper.errors import ConfigError
from coursekeeper.units import DEG, KNOT

SCEN = """
[ship]
name = "fuji"

[autopilot]
name = "lqg"
wave_filter = true
turn_rate_deg_s = 0.4

[scenario]
duration_s = 300
course_changes = [[0, 0], [10, 40]]

[environment]
sea_state = 5
wave_dir_deg = 45
wind_kn = 20
wind_dir_deg = 60
current_kn = 1.5
current_dir_deg = 90
"""


def _args(argv):
    return build_parser().parse_args(["simulate"] + argv)


def test_scenario_file_builds_seaway_wave_filter_and_turn_mode(tmp_path):
    p = tmp_path / "sea.toml"
    p.write_text(SCEN)
    cfg = read_scenario(p)
    assert cfg.seaway["Hs"] == 3.25 and cfg.seaway["wind"] == pytest.approx(20 * KNOT)
    assert cfg.turn == (pytest.approx(0.4 * DEG), None)
    ship, ap, sc, seed = build(_args(["--config", str(p)]))
    sw = sc.disturbance
    assert isinstance(sw, Seaway)
    assert sw.waves.dir_from == pytest.approx(45 * DEG) and sw.wind.V == pytest.approx(20 * KNOT)
    assert sw.current.V == pytest.approx(1.5 * KNOT)
    assert sw.current.dir_to == pytest.approx(90 * DEG)
    assert ap.w0 == pytest.approx(sw.wave_filter.w0)        # tuned to the sea
    assert ap.ref.r_max == pytest.approx(0.4 * DEG)


def test_flags_override_and_turn_radius():
    ship, ap, sc, _ = build(_args(["--ship", "fuji", "--autopilot", "pid", "--sea-state", "4",
                                   "--wind", "15,270", "--current", "2,180",
                                   "--turn-radius", "1000"]))
    sw = sc.disturbance
    assert sw.waves.Hs == 1.88 and sw.waves.dir_from == 0.0    # from ahead on course 0
    assert sw.wind.dir_from == pytest.approx(270 * DEG)
    assert ap.ref.r_max == pytest.approx(ship.U0 / 1000.0)


def test_bad_seaway_input_is_a_clear_error(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text(SCEN.replace("sea_state = 5", "sea_state = 5\nHs_m = 2.0"))
    with pytest.raises(ConfigError, match="sea_state or Hs_m"):
        read_scenario(p)
    p.write_text(SCEN.replace('wave_dir_deg = 45', 'wave_method = "fourier"'))
    with pytest.raises(ConfigError, match="wave_method"):
        read_scenario(p)
    assert main(["simulate", "--ship", "fuji", "--autopilot", "pid", "--wave-filter"]) == 2
    assert "lqg" in capsys.readouterr().err


def test_simulate_json_in_a_seaway(capsys):
    rc = main(["simulate", "--ship", "fuji", "--autopilot", "lqg", "--wave-filter",
               "--sea-state", "6", "--wave-dir", "45", "--wind", "25,60", "--duration", "300",
               "--json"])
    assert rc == 0
    m = json.loads(capsys.readouterr().out)["metrics"]
    assert m["heading_rms_deg"] < 0.5 and m["rudder_travel_deg"] < 30


def test_example_scenario_builds():
    from pathlib import Path
    p = Path(__file__).resolve().parents[1] / "examples" / "seaway.toml"
    ship, ap, sc, seed = build(_args(["--config", str(p)]))
    assert isinstance(sc.disturbance, Seaway) and ap.ref.r_max == pytest.approx(0.4 * DEG)
