"""IMO standard manoeuvres: physics, agreement with independent computations, CLI contract."""
import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from coursekeeper import maneuvers as M
from coursekeeper.cli import main
from coursekeeper.engine import Scenario, simulate, simulate_batch
from coursekeeper.errors import ConfigError
from coursekeeper.models import Norrbin, SteeringLimits, catalogue, get_ship
from coursekeeper.units import DEG


# ---- turning circle -------------------------------------------------------------------------
@pytest.mark.parametrize("rudder_deg", [5.0, 35.0])
def test_nomoto_steady_turn_rate_is_K_delta(rudder_deg):
    ship = get_ship("fuji")
    tc = M.turning_circle(ship, rudder_deg * DEG)
    assert tc.steady_r == pytest.approx(ship.K * rudder_deg * DEG, rel=1e-6)
    U = tc.result["u"][-1]
    assert tc.steady_radius == pytest.approx(U / tc.steady_r, rel=1e-3)
    assert tc.speed_loss == pytest.approx(1 - U / ship.U0, abs=1e-3)


def test_norrbin_is_linear_at_small_rudder_and_obeys_H_at_large():
    ship = get_ship("frigate")
    small = M.turning_circle(ship, 1.0 * DEG)
    assert small.steady_r == pytest.approx(ship.K * 1.0 * DEG / ship.n1, rel=1e-3)
    big = M.turning_circle(ship, 30 * DEG)
    r = big.steady_r
    assert ship.H(r) == pytest.approx(ship.K * 30 * DEG, rel=1e-4)  # n3 r^3 + n1 r = K delta
    assert r < ship.K * 30 * DEG  # the cubic damping lowers the rate


def test_turning_circle_geometry_of_a_constant_speed_nomoto1_ship():
    """Independent quadrature of the same ODE (scipy, events): advance, transfer, diameter."""
    ship = get_ship("fuji1")
    tc = M.turning_circle(ship, 20 * DEG, dt=0.05)
    K, T, U0 = ship.K, ship.T, ship.U0
    g, sl = ship.steering, ship.speed_loss

    def f(t, z):
        psi, r, u, x, y, d = z
        dd = max(-g.delta_rate_max, min(g.delta_rate_max, (20 * DEG - d) / g.T_delta))
        return [r, (K * d - r) / T, (U0 * (1 - sl.K1 * r * r - sl.K2 * d * d) - u) / sl.T0,
                u * math.cos(psi), u * math.sin(psi), dd]

    ev = [lambda t, z, a=a: z[0] - a for a in (math.pi / 2, math.pi)]
    sol = solve_ivp(f, (0, 400), [0, 0, U0, 0, 0, 0], events=ev, rtol=1e-10, atol=1e-9,
                    max_step=0.5)
    z90, z180 = sol.y_events[0][0], sol.y_events[1][0]
    assert tc.advance == pytest.approx(z90[3], abs=0.05)
    assert tc.transfer == pytest.approx(z90[4], abs=0.05)
    assert tc.tactical_diameter == pytest.approx(z180[4], abs=0.05)


@pytest.mark.parametrize("name", [c["name"] for c in catalogue()])
def test_every_catalogue_ship_turns_to_starboard_with_imo_checks(name):
    ship = get_ship(name)
    tc = M.turning_circle(ship, dt=0.5)      # signs, bounds and the IMO record: a coarse step
    assert tc.rudder == pytest.approx(min(35 * DEG, ship.steering.delta_max))
    assert tc.advance > 0 and tc.transfer > 0 and tc.tactical_diameter > 0
    assert 0 < tc.initial_turning < 10 * ship.L_m
    d = tc.as_dict()
    assert set(d["imo"]) == {"advance", "tactical_diameter", "initial_turning"}
    for c in d["imo"].values():
        assert set(c) == {"value", "limit", "pass", "unit"}
        assert c["pass"] == (c["value"] <= c["limit"])
    assert d["imo"]["advance"]["limit"] == pytest.approx(4.5 * ship.L_m)


def test_mariner_turning_circle_at_35_deg():
    """Values of our implementation (docs/mariner.md).  The steady rate is the prototype's
    0.62 deg/s (Borkowski spec §5); the speed loss and radius follow from it."""
    ship = get_ship("mariner")
    tc = M.turning_circle(ship)
    assert tc.steady_r / DEG == pytest.approx(0.62, rel=0.05)
    assert tc.steady_radius == pytest.approx(tc.result["u"][-1] / tc.steady_r, rel=1e-3)
    assert 3.0 < tc.advance / ship.L_m < 4.5  # IMO pass
    assert tc.tactical_diameter / ship.L_m > 5.0  # IMO fail: the MSS Mariner turns wide
    assert not tc.imo["tactical_diameter"].passed and tc.imo["advance"].passed
    assert 0.15 < tc.speed_loss < 0.30


# ---- IMO limits -----------------------------------------------------------------------------
@pytest.mark.parametrize("LV, a1, a2", [(5, 10, 25), (10, 10, 25), (20, 15, 32.5),
                                         (29.9, 19.95, 39.925), (30, 20, 40), (50, 20, 40)])
def test_zigzag_limits_by_L_over_V(LV, a1, a2):
    lim = M.zigzag_limits(LV * 10.0, 10.0, 10 * DEG)
    assert lim["overshoot1"] / DEG == pytest.approx(a1)
    assert lim["overshoot2"] / DEG == pytest.approx(a2)
    assert M.zigzag_limits(LV * 10.0, 10.0, 20 * DEG) == {"overshoot1": pytest.approx(25 * DEG)}


def test_criterion_nan_fails():
    c = M.Criterion(math.nan, 1.0, "m")
    assert not c.passed and c.as_dict()["pass"] is False


# ---- zig-zag --------------------------------------------------------------------------------
def reference_zigzag(ship, rudder, heading, t_end=200.0):
    """Nomoto-1 zig-zag by scipy with exact switching at the heading crossings (events)."""
    K, T, g = ship.K, ship.T, ship.steering
    order = [rudder]

    def f(t, z):
        psi, r, d = z
        dd = max(-g.delta_rate_max, min(g.delta_rate_max, (order[0] - d) / g.T_delta))
        return [r, (K * d - r) / T, dd]

    t0, z0, ts, ys, sw = 0.0, [0.0, 0.0, 0.0], [], [], []
    while t0 < t_end and len(sw) < 3:
        level = heading if order[0] > 0 else -heading

        def ev(t, z, level=level):
            return z[0] - level
        ev.terminal = True
        sol = solve_ivp(f, (t0, t_end), z0, events=ev, rtol=1e-10, atol=1e-12, max_step=0.02)
        ts.append(sol.t)
        ys.append(sol.y[0])
        if sol.t_events[0].size == 0:
            break
        t0, z0 = sol.t_events[0][0], sol.y_events[0][0]
        sw.append(sum(len(a) for a in ts) - 1)  # index of the switch (the event sample)
        order[0] = -order[0]
    t = np.concatenate(ts)
    e = np.concatenate(ys)
    return M.zigzag_metrics(t, e, sw, heading)


@pytest.mark.parametrize("angle_deg", [10, 20])
def test_zigzag_agrees_with_exact_switching(angle_deg):
    ship = get_ship("fuji1")
    a = angle_deg * DEG
    zz = M.zigzag(ship, a, dt=0.01)
    ref = reference_zigzag(ship, a, a)
    # the engine reverses at the first sample past the crossing (dt = 0.01 s): at yaw rates
    # of ~2 deg/s each reversal is late by up to 0.02 deg of heading
    assert zz.overshoot1 / DEG == pytest.approx(ref["overshoot1"] / DEG, abs=0.03)
    assert zz.overshoot2 / DEG == pytest.approx(ref["overshoot2"] / DEG, abs=0.05)
    assert zz.t_execute == pytest.approx(ref["t_execute"], abs=0.02)
    assert zz.period == pytest.approx(ref["period"], abs=0.05)
    assert zz.overshoot1 > 0 and zz.overshoot2 > 0


def test_zigzag_pilot_vectorised_equals_single_runs():
    ship = get_ship("mariner")
    ap = M.ZigZagPilot(10 * DEG, 10 * DEG, dt=0.2)
    psi0 = np.array([0.0, 1.0, 6.0])
    batch = simulate_batch(ship, ap, Scenario(duration=250.0, dt=0.2, psi0=psi0),
                           seeds=range(3))
    for i, p in enumerate(psi0):
        one = simulate(ship, ap, Scenario(duration=250.0, dt=0.2, psi0=float(p)))
        assert np.array_equal(batch.run(i)["ap.sign"], one["ap.sign"])
        assert np.allclose(batch.run(i)["psi"], one["psi"], rtol=0, atol=1e-9)


def test_mariner_zigzags_and_imo():
    ship = get_ship("mariner")
    z10, z20 = M.zigzag(ship, 10 * DEG), M.zigzag(ship, 20 * DEG)
    assert 0 < z10.overshoot1 < z20.overshoot1
    assert set(z10.imo) == {"overshoot1_10_10", "overshoot2_10_10"}
    assert set(z20.imo) == {"overshoot1_20_20"}
    LV = ship.L_m / ship.U0
    assert z10.imo["overshoot1_10_10"].limit / DEG == pytest.approx(5 + LV / 2)
    assert all(c.passed for c in (*z10.imo.values(), *z20.imo.values()))


def test_zigzag_of_a_ship_that_cannot_check_its_yaw():
    """The linear course-unstable tanker never comes back: no 2nd overshoot, IMO fails."""
    zz = M.zigzag(get_ship("tanker"), 10 * DEG, dt=0.5)   # runs to T_MAX: a coarse step suffices
    assert math.isnan(zz.overshoot2) and not zz.imo["overshoot2_10_10"].passed


# ---- spiral and pull-out --------------------------------------------------------------------
def unstable_norrbin():
    """Course-unstable Norrbin ship whose loop fits in the rudder range: n1 = -1 and
    r* = sqrt(1/(3 n3)), delta* = 2 r*/(3 K) = 3.12 deg."""
    return Norrbin("unstable-test", K=0.05, T=20.0, n1=-1.0, n3=2.0e4, L_m=100.0, U0=8.0,
                   steering=SteeringLimits(20 * DEG, 10 * DEG, 1.0))


def test_course_stable_spiral_has_no_hysteresis():
    ship = get_ship("frigate")
    sp = M.spiral(ship, np.arange(10, -10.1, -2.5) * DEG)
    assert sp.hysteresis is False and sp.loop_width == 0.0
    assert np.all(sp.converged_down) and np.all(sp.converged_up)
    assert np.allclose(ship.H(sp.r_down), ship.K * sp.delta_down, rtol=1e-3, atol=1e-4)


def test_course_unstable_spiral_has_the_predicted_loop():
    ship = unstable_norrbin()
    grid = np.arange(6.0, -6.01, -0.5) * DEG
    sp = M.spiral(ship, grid, hold=250.0)
    r_star = math.sqrt(-ship.n1 / (3 * ship.n3))
    d_star = abs(ship.H(r_star)) / ship.K
    assert d_star / DEG == pytest.approx(3.12, abs=0.01)
    assert sp.hysteresis is True
    assert sp.loop_width / 2 == pytest.approx(d_star, abs=0.5 * DEG)  # grid resolution
    # at zero rudder the two sweeps sit on opposite branches, r = +-sqrt(-n1/n3)
    i0 = int(np.argmin(np.abs(grid)))
    r0 = math.sqrt(-ship.n1 / ship.n3)
    assert sp.r_down[i0] == pytest.approx(r0, rel=1e-3)
    assert sp.r_up[i0] == pytest.approx(-r0, rel=1e-3)


def test_builtin_frigate_unstable_loop_edges_where_theory_puts_them():
    """n3 of the built-in is set for loop edges at |delta*| = 3 deg: the Norrbin fold
    dH/dr = 0 gives r* = sqrt(1/(3 n3)), delta* = (2/3) r*/K (independent of the builder)."""
    ship = get_ship("frigate-unstable")
    r_star = np.sqrt(1.0 / (3.0 * ship.n3))
    d_star = 2.0 / 3.0 * r_star / ship.K
    assert d_star / DEG == pytest.approx(3.0, rel=1e-9)
    sweep = np.concatenate([np.arange(6, -6.01, -0.5)]) * DEG
    sp = M.spiral(ship, sweep, dt=0.5)       # 486 s holds: the branches are the same at 0.2 s
    assert sp.hysteresis
    # swept down from starboard, the ship stays on the starboard branch until just past -d*
    on_stbd = sweep[sp.r_down > 0]
    assert on_stbd.min() / DEG == pytest.approx(-3.0, abs=0.5 + 1e-9)
    po = M.pull_out(ship)
    assert not po.stable and po.r_residual_stbd > 0 > po.r_residual_port


def test_pull_out_of_stable_ships():
    fr = M.pull_out(get_ship("frigate"), hold=200.0, after=300.0)
    assert fr.stable and abs(fr.r_residual_stbd) < 1e-3 * DEG
    ma = M.pull_out(get_ship("mariner"))
    # one equilibrium: the propeller asymmetry leaves ~0.17 deg/s to starboard at midships
    assert ma.stable and ma.r_residual_stbd == pytest.approx(ma.r_residual_port, abs=0.002 * DEG)
    assert ma.r_residual_stbd / DEG == pytest.approx(0.17, abs=0.01)


def test_bad_arguments_raise_config_errors():
    ship = get_ship("frigate")
    with pytest.raises(ConfigError, match="rudder"):
        M.turning_circle(ship, 31 * DEG)
    with pytest.raises(ConfigError, match="side"):
        M.turning_circle(ship, side=2)
    with pytest.raises(ConfigError, match="decreasing"):
        M.spiral(ship, [0.0, 0.1, 0.2])
    with pytest.raises(ConfigError, match="first"):
        M.ZigZagPilot(0.1, 0.1, first=0)


# ---- CLI ------------------------------------------------------------------------------------
def run_cli(capsys, *argv):
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_cli_turning_circle_json(capsys):
    rc, out, _ = run_cli(capsys, "maneuver", "turning-circle", "--ship", "fuji", "--json")
    assert rc == 0
    d = json.loads(out)
    for k in ("advance_m", "transfer_m", "tactical_diameter_m", "imo"):
        assert k in d
    assert d["imo"]["tactical_diameter"]["limit"] == pytest.approx(5 * 125.0)
    assert isinstance(d["imo"]["advance"]["pass"], bool)


def test_cli_zigzag_json_and_out(capsys, tmp_path):
    rc, out, _ = run_cli(capsys, "maneuver", "zigzag", "--ship", "frigate", "--rudder", "20",
                         "--json", "--out", str(tmp_path))
    assert rc == 0
    d = json.loads(out)
    assert d["overshoot1_deg"] > 0 and d["overshoot2_deg"] > 0
    assert d["imo"]["overshoot1_20_20"]["limit"] == pytest.approx(25.0)
    assert {p.name for p in tmp_path.iterdir()} == {"zigzag.png", "trajectory.csv",
                                                    "result.json"}
    assert json.loads((tmp_path / "result.json").read_text()) == d
    assert (tmp_path / "zigzag.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("argv, msg", [
    (("--ship", "nosuch"), "unknown ship"),
    (("--ship", "frigate", "--rudder", "35"), "rudder"),
    (("--ship", "fuji", "--angle", "5"), "--angle"),
])
def test_cli_bad_input_is_one_line(capsys, argv, msg):
    rc, out, err = run_cli(capsys, "maneuver", "turning-circle", *argv)
    assert rc == 2 and out == ""
    assert err.startswith("error:") and msg in err and err.count("\n") == 1
    assert "Traceback" not in err


@pytest.mark.parametrize("argv", [("--rudder", "-5"), ("--rudder", "abc"), ("--dt", "0")])
def test_cli_bad_flag_values_are_argparse_errors(capsys, argv):
    with pytest.raises(SystemExit) as e:
        main(["maneuver", "zigzag", *argv])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "error:" in err and "Traceback" not in err
