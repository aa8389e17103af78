"""CLI contracts and clear errors for bad TOML and bad flags (never a traceback)."""
import json

import pytest

from coursekeeper.cli import main
from coursekeeper.config import load_ship, read_scenario
from coursekeeper.errors import ConfigError

GOOD = """
[ship]
name = "fuji"

[autopilot]
name = "pid"
dt_s = 0.1

[scenario]
duration_s = 120
course_changes = [[0, 0], [10, 25]]
seed = 3

[sensors.heading]
sigma_deg = 0.5

[sensors.rate]
sigma_deg_s = 0.05

[steering]
delta_max_deg = 30
"""


def _write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_scenario_file_runs(tmp_path, capsys):
    p = _write(tmp_path, GOOD)
    assert main(["simulate", "--config", str(p), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"metrics", "final"}
    assert set(out["final"]) == {"t_s", "psi_deg", "r_deg_s", "delta_deg", "u_m_s", "x_m", "y_m"}
    assert out["final"]["t_s"] == pytest.approx(120.0)
    assert abs(out["final"]["psi_deg"] - 25) < 1.5
    assert out["metrics"]["rudder_max_deg"] <= 30 + 1e-9  # the [steering] override took effect


@pytest.mark.parametrize("patch,match", [
    (("duration_s = 120", "duration_s = -5"),
     r"s.toml: \[scenario\] duration_s = -5: accepted a number > 0"),
    (("sigma_deg = 0.5", "sigma_deg = 'x'"), r"\[sensors.heading\] sigma_deg = 'x'"),
    (("seed = 3", "seed = 3\nspeed = 5"), r"\[scenario\] unknown field\(s\) speed; accepted:"),
    (("course_changes = [[0, 0], [10, 25]]", "course_changes = [[0, 0], [10]]"),
     r"course_changes\[1\]"),
    (("delta_max_deg = 30", "delta_max_deg = 120"),
     r"\[steering\] delta_max_deg = 120: accepted a number > 0 and <= 90"),
    (("seed = 3", "seed = 1.5"), r"seed = 1.5: accepted an integer"),
])
def test_bad_scenario_fields_are_named(tmp_path, patch, match):
    p = _write(tmp_path, GOOD.replace(*patch))
    with pytest.raises(ConfigError, match=match):
        read_scenario(p)


def test_toml_syntax_error_names_file(tmp_path):
    p = _write(tmp_path, "[scenario\nduration_s = 1")
    with pytest.raises(ConfigError, match=r"s.toml: not valid TOML"):
        read_scenario(p)


def test_user_ship_file(tmp_path, capsys):
    p = _write(tmp_path, 'name = "mine"\nmodel = "nomoto1"\nL_m = 80\nU_kn = 12\nK_1_s = 0.1\n'
               'T_s = 15\n[speed_loss]\nK2 = 1.5\n', "mine.toml")
    ship = load_ship(p)
    assert ship.K == 0.1 and ship.speed_loss.K2 == 1.5
    assert main(["simulate", "--ship", str(p), "--rudder", "5", "--duration", "300", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["final"]["r_deg_s"] == pytest.approx(0.1 * 5, rel=1e-3)  # K delta in deg/s
    bad = _write(tmp_path, 'name = "m"\nmodel = "nomoto1"\nL_m = 80\nU_kn = 12\nK_1_s = 0.1\n',
                 "bad.toml")
    with pytest.raises(ConfigError, match=r"bad.toml: model 'nomoto1' needs field\(s\) T_s"):
        load_ship(bad)


def test_simulate_out_writes_files(tmp_path, capsys):
    d = tmp_path / "o"
    assert main(["simulate", "--ship", "fuji", "--autopilot", "pid", "--course-change", "20",
                 "--duration", "100", "--out", str(d)]) == 0
    for f in ("trajectory.csv", "trajectory.npz", "metrics.json", "simulation.png", "track.png"):
        assert (d / f).stat().st_size > 0, f
    m = json.loads((d / "metrics.json").read_text())
    assert "settling_s" in m["metrics"] and "final" in m


def test_ships_json_contract(capsys):
    assert main(["ships", "--json"]) == 0
    cat = json.loads(capsys.readouterr().out)
    fuji = next(c for c in cat if c["name"] == "fuji")
    assert fuji["L_m"] == 125.0 and fuji["K"] == 0.16 and fuji["T3"] == 6.0


@pytest.mark.parametrize("argv,match", [
    (["simulate", "--ship", "nope"], "unknown ship 'nope'"),
    (["simulate", "--ship", "fuji", "--autopilot", "zzz"], "--autopilot 'zzz': accepted none, pid"),
    (["simulate", "--ship", "fuji", "--dt", "0"], "--dt 0 out of range"),
    (["simulate", "--ship", "fuji", "--rudder", "5", "--autopilot", "pid"], "cannot be combined"),
    (["simulate", "--ship", "fuji", "--config", "/nonexistent.toml"], "no such file"),
    (["simulate", "--ship", "fuji", "--seed", "-3"], "--seed -3 out of range"),
    (["simulate", "--ship", "fuji", "--duration", "1e7"],
     "--duration 1e+07 s at --dt 0.1 s is 1e+08 steps: accepted at most 5e+07 steps"),
])
def test_bad_cli_input_one_line_no_traceback(cli, argv, match):
    # in this process (the command's own main); the first case also as a real child process
    p = cli(argv, real=argv[-1] == "nope")
    assert p.returncode == 2
    assert match in p.stderr
    assert "Traceback" not in p.stderr


def _readme_toml_blocks():
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "docs" / "files.md").read_text()
    blocks = text.split("```toml")[1:]
    return [b.split("```")[0] for b in blocks]


def test_readme_scenario_and_ship_examples_parse(tmp_path):
    """The formats documented in docs/files.md are the formats the code accepts."""
    scen, ship = _readme_toml_blocks()[:2]
    sf = read_scenario(_write(tmp_path, scen, "scen.toml"))
    assert sf.ship == "fuji" and sf.autopilot == "pid"
    assert sf.scenario_kw["course_changes"][1][0] == 60.0
    s = load_ship(_write(tmp_path, ship, "ship.toml"))
    assert (s.K, s.T1, s.T2, s.T3) == (0.16, 10.0, 4.0, 6.0)


def test_example_files_run(capsys):
    from pathlib import Path
    ex = Path(__file__).resolve().parents[1] / "examples"
    assert main(["simulate", "--config", str(ex / "scenario.toml"), "--duration", "120",
                 "--json"]) == 0
    assert main(["simulate", "--ship", str(ex / "myship.toml"), "--course-change", "30",
                 "--duration", "200", "--json"]) == 0


def test_scenario_autopilot_options_pass_through_and_unknown_ones_are_named(tmp_path, capsys):
    base = ('[ship]\nname = "fuji"\n[autopilot]\nname = "lqr-observer"\npoles = [-0.5, -0.3]\n'
            'order = 2\n{extra}[scenario]\nduration_s = 60\ncourse_change_deg = 10\n')
    ok = _write(tmp_path, base.format(extra=""), "ok.toml")
    assert main(["simulate", "--config", str(ok), "--json"]) == 0
    capsys.readouterr()
    bad = _write(tmp_path, base.format(extra="foo = 1\n"), "bad.toml")
    assert main(["simulate", "--config", str(bad)]) == 2
    assert ("bad.toml: [autopilot] autopilot 'lqr-observer' does not take option(s) foo"
            in capsys.readouterr().err)


def test_demo_quick_runs_and_writes_figures(tmp_path, capsys):
    assert main(["demo", "--quick", "--out", str(tmp_path / "d")]) == 0
    out = capsys.readouterr().out
    assert "pid" in out and "settle [s]" in out
    m = json.loads((tmp_path / "d" / "metrics.json").read_text())
    for case in m.values():
        # every case has a PID row, no significant overshoot
        assert case["pid"]["overshoot_deg"] < 1.0
    assert (tmp_path / "d" / "fuji-20deg.png").stat().st_size > 0


def test_integral_flag_removes_the_offset_of_a_constant_yaw_moment(tmp_path, capsys):
    """Lee eqs 25-29 from the command line: a constant equivalent-rudder disturbance leaves a
    steady heading error with plain LQR and none with --integral."""
    p = _write(tmp_path, '[environment]\ndelta_w_deg = 1.0\n', "env.toml")
    finals = {}
    for extra in ([], ["--integral"]):
        assert main(["simulate", "--ship", "fuji", "--autopilot", "lqr", "--duration", "1500",
                     "--config", str(p), "--json", *extra]) == 0
        finals[bool(extra)] = json.loads(capsys.readouterr().out)["final"]["psi_deg"]
    off = lambda v: (v + 180) % 360 - 180
    assert abs(off(finals[False])) > 0.5
    assert abs(off(finals[True])) < 0.01


def test_maneuver_warns_on_linear_model_extrapolation(capsys):
    assert main(["maneuver", "turning-circle", "--ship", "fuji", "--json"]) == 0
    assert "linear yaw model" in json.loads(capsys.readouterr().out)["warnings"][0]
    assert main(["maneuver", "zigzag", "--ship", "fuji", "--json"]) == 0  # 10/10: small rudder
    assert "warnings" not in json.loads(capsys.readouterr().out)


def test_long_run_with_out_is_refused_before_it_starts_naming_the_flag(tmp_path, capsys):
    """The one memory rule (engine.MAX_LOG_BYTES): a log that would not fit is refused at
    once, with the accepted range of --duration; without --out the run needs no log."""
    from coursekeeper import engine
    out = str(tmp_path / "o")
    assert main(["simulate", "--ship", "fuji", "--duration", "5e6", "--out", out]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("error: --duration 5e+06 with --out")
    assert "accepted --duration <= " in err and "--json" in err
    assert not (tmp_path / "o").exists()    # refused before the run: nothing was written
    from coursekeeper.autopilots.registry import make_autopilot
    from coursekeeper.models import get_ship
    ship = get_ship("fuji")
    ap = make_autopilot("pid", ship)
    longest = engine.max_log_duration(ship, ap, engine.Scenario(dt=0.1))
    engine.check_log_size(ship, ap, engine.Scenario(duration=longest, dt=0.1))
    with pytest.raises(ConfigError, match="accepted duration <="):
        engine.check_log_size(ship, ap, engine.Scenario(duration=longest + 1.0, dt=0.1))


def test_metrics_only_run_streams_the_same_metrics_and_final_state():
    from coursekeeper.autopilots.registry import make_autopilot
    from coursekeeper.engine import Scenario, simulate
    from coursekeeper.metrics import compute_metrics
    from coursekeeper.models import get_ship
    from coursekeeper.sensors import heading_sensor
    from coursekeeper.units import DEG
    ship = get_ship("fuji")
    sc = Scenario(duration=300.0, course_changes=((0.0, 0.0), (20.0, 30 * DEG)),
                  heading_sensor=heading_sensor(0.5))
    full = simulate(ship, make_autopilot("pid", ship), sc, seed=4)
    m = simulate(ship, make_autopilot("pid", ship), sc, seed=4, metrics_only=True)
    ref = compute_metrics(full)
    for k in ("J", "delta_T_s", "heading_rms_deg", "rudder_travel_deg", "settling_s",
              "overshoot_deg", "rudder_reversals"):
        assert m[k] == pytest.approx(ref[k], rel=1e-12), k
    for k in ("psi", "r", "delta", "u", "x", "y"):
        assert m["final"][k] == full[k][-1], k
    assert m["final"]["t"] == full.t[-1]


def test_engine_reports_progress_in_ship_steps(monkeypatch):
    from coursekeeper import engine
    from coursekeeper.autopilots import OpenLoop
    from coursekeeper.models import get_ship
    monkeypatch.setattr(engine, "PROGRESS_STEPS", 100)
    seen = []
    engine.simulate(get_ship("fuji"), OpenLoop.constant(0.0), engine.Scenario(duration=100.0),
                    metrics_only=True, progress=seen.append)
    assert len(seen) == 11 and seen == sorted(seen) and seen[-1] == 1.0


@pytest.mark.parametrize("argv,warning", [
    (["--autopilot", "pid", "--course-change", "20", "--course-change-at", "200"],
     "at t = 200 s is at or after the end of the run (--duration 100 s): it never happens"),
    (["--autopilot", "none", "--course-change", "20"], "does not steer to the set course"),
    (["--rudder", "90"], "--rudder 90 deg at t = 0 s is beyond the steering gear's limit 35 deg"),
    (["--rudder", "30"], "is a linear yaw model"),
    (["--autopilot", "pid", "--sea-state", "0", "--wave-dir", "45"], "in calm water"),
])
def test_simulate_says_what_it_would_ignore(argv, warning, capsys):
    assert main(["simulate", "--ship", "fuji", "--duration", "100", "--json", *argv]) == 0
    err = capsys.readouterr().err
    assert "warning: " in err and warning in err


def test_wave_direction_without_waves_is_an_error(capsys):
    assert main(["simulate", "--ship", "fuji", "--wave-dir", "45", "--duration", "10"]) == 2
    assert "--wave-dir without waves: give a sea state (--sea-state" in capsys.readouterr().err


def test_a_sweep_of_1e8_seeds_plans_its_tasks_without_listing_the_seeds(tmp_path):
    from coursekeeper.sweep import read_sweep
    p = _write(tmp_path, '[sweep]\nseeds = 100000000\nruns_per_task = 1000000\n'
               '[grid]\nautopilots = ["pid"]\nships = ["fuji"]\n', "big.toml")
    tasks = read_sweep(p).tasks()
    assert len(tasks) == 100 and all(isinstance(s, range) for _, s in tasks)
    assert tasks[0][1] == range(0, 1000000) and tasks[-1][1][-1] == 10 ** 8 - 1


def test_progress_line_only_for_long_runs_and_ends_its_line(capsys):
    from coursekeeper.cli.simulate import progress_line
    assert progress_line("simulate", 1000) is None
    p = progress_line("simulate", 10 ** 7)
    for f in (0.0, 0.5, 0.5, 1.0):
        p(f)
    p.close()
    err = capsys.readouterr().err
    assert err == "\rsimulate:   0 %\rsimulate:  50 %\rsimulate: 100 %\n"
