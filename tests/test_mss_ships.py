"""The container ship (Son & Nomoto, 4-DOF with roll) and the Esso Osaka (van Berlekom &
Goddard, with water depth) against reference trajectories computed with MSS itself in GNU
Octave (tests/data/mss/mss_reference.m: MSS's container.m, tanker.m and rk4.m, unchanged).

Our models run through the engine (its plant, the steering gear, RK4 at 0.1 s, the
zig-zag pilot deciding at every step): every state of the MSS rows every 10 s agrees to 1e-9
of its scale (L for positions, U0 for velocities, U0/L for rates, 1 rad for angles, n_c for
the shaft speed).  The tanker's rudder has MSS's opposite sign (its delta = -ours).
"""
import csv
from pathlib import Path

import numpy as np
import pytest

from coursekeeper.autopilots.base import OpenLoop, ZigZagPilot
from coursekeeper.engine import Scenario, simulate
from coursekeeper.models import get_ship
from coursekeeper.models.base import CALM, Env
from coursekeeper.models.fossen import ContainerShip, EssoOsaka
from coursekeeper.ops import ARRAY, SCALAR
from coursekeeper.units import DEG

DATA = Path(__file__).resolve().parent / "data" / "mss"
D10 = 10 * DEG

CASES = {
    # name: (ship, initial surge speed, rudder sign MSS/ours, duration, zig-zag?)
    "container_turn10": (lambda: ContainerShip(n_c=70.0), 7.0, 1.0, 600.0, False),
    "container_zigzag10": (lambda: ContainerShip(n_c=70.0), 7.0, 1.0, 600.0, True),
    "tanker_turn10_deep": (lambda: EssoOsaka(depth=200.0, n_c=80.0), 8.23, -1.0, 1000.0, False),
    "tanker_zigzag10_deep": (lambda: EssoOsaka(depth=200.0, n_c=80.0), 8.23, -1.0, 1200.0,
                             True),
    "tanker_turn10_shallow": (lambda: EssoOsaka(depth=25.0, n_c=80.0), 8.23, -1.0, 1000.0,
                              False),
}


def mss_rows(name):
    with open(DATA / f"{name}.csv") as f:
        head = f.readline()
        assert head.startswith("# MSS") and "736a3d128ccd5ecb3736eba231bbf046de7bdafa" in head
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.mark.parametrize("name", sorted(CASES))
def test_trajectory_equals_mss(name):
    make, u0, sign, T, zz = CASES[name]
    ship = make()
    ref = mss_rows(name)
    ap = ZigZagPilot(D10, D10, first=1, dt=0.1) if zz else OpenLoop.constant(D10, dt=0.1)
    res = simulate(ship, ap, Scenario(duration=T, dt=0.1, u0=u0, log_states=True))
    every = 100
    assert np.allclose(res.t[::every], ref["t"], atol=1e-9)
    L, U, n_c = ship.L_m, u0, ship.n_c
    scales = {"u": U, "v": U, "r": U / L, "x": L, "y": L, "psi": 1.0, "p": U / L, "phi": 1.0,
              "n": n_c}
    for k, scale in scales.items():
        if k not in ref:
            continue
        ours = res[f"state.{k}"][::every]
        assert np.max(np.abs(ours - ref[k])) <= 1e-9 * scale, k
    assert np.max(np.abs(res["delta"][::every] - sign * ref["delta"])) <= 1e-9
    # a real manoeuvre: turned through more than 90 deg, or zig-zagged both ways past 10 deg
    psi = ref["psi"]
    assert (np.max(psi) > 10 * DEG and np.min(psi) < -10 * DEG) if zz else abs(psi[-1]) > 1.6


def test_rhs_on_floats_and_arrays_and_env():
    rng = np.random.default_rng(4)
    for ship in (ContainerShip(), EssoOsaka(), EssoOsaka(depth=25.0)):
        n = ship.n_states
        x0 = ship.initial_state()
        X = [np.full(5, float(v)) for v in x0]
        X[0] = X[0] * rng.uniform(0.7, 1.0, 5)
        X[1] = rng.normal(0, 0.3, 5)
        X[2] = rng.normal(0, 0.003, 5)
        X[5] = rng.normal(0, 1, 5)
        d = rng.normal(0, 0.1, 5)
        env = Env(0.01, 0.3, -0.2, 1e5, -1e5, 1e7)
        arr = ship.rhs(X, d, env, ARRAY)
        for i in range(5):
            one = ship.rhs([float(c[i]) for c in X], float(d[i]), env, SCALAR)
            assert [float(a[i]) for a in arr] == one
        xs = [float(c[0]) for c in X]
        assert ship.rhs(xs, 0.1, Env(0.05), SCALAR) == pytest.approx(
            ship.rhs(xs, 0.15, CALM, SCALAR), rel=1e-13)
        assert len(arr) == n


def test_water_depth_and_equilibria():
    deep, shallow = get_ship("esso-osaka"), get_ship("esso-osaka-shallow")
    assert deep.depth == 200.0 and shallow.depth == 25.0
    # shallow water: a larger hull resistance, a slower ship at the same revolutions, and a
    # wider turn (the classic effect of depth on turning)
    assert shallow.U0 < deep.U0
    assert abs(shallow.steady_turn_rate(D10)) < abs(deep.steady_turn_rate(D10))
    K, T1, _, _ = deep.nomoto2()
    assert T1 < 0  # the Esso Osaka is course-unstable in deep water
    for ship in (deep, shallow, get_ship("container")):
        xd = ship.rhs(ship.initial_state(), 0.0, CALM, SCALAR)
        assert abs(xd[0]) < 1e-12 * ship.U0 and xd[ship.i_n] == 0.0  # U0 holds at n_c
    assert get_ship("container").rhs(get_ship("container").initial_state(), 0.0, CALM,
                                     SCALAR)[1:3] == [0.0, 0.0]
    # the single screw of the tanker pushes sideways at zero rudder: v' = Y_T g_T / m22'
    c, u, n = deep.c, deep.U0, deep.n_c / 60.0
    gT = c["Tuu"] * u * u / deep.L_m + c["Tun"] * u * n + deep.L_m * c["Tnn"] * n * n
    xd = deep.rhs(deep.initial_state(), 0.0, CALM, SCALAR)
    assert xd[1] == pytest.approx(c["YT"] * gT / deep.M22, rel=1e-12) and xd[1] != 0
    with pytest.raises(Exception, match="depth"):
        EssoOsaka(depth=18.0)


def test_container_rolls_out_of_the_turn():
    """Son & Nomoto's coupling: the rudder force, below the centre of gravity, first heels the
    ship into the turn (phi > 0, starboard down, in a starboard turn); then the turn heels it
    outwards (phi < 0), by a few degrees at 10 deg of rudder."""
    ship = get_ship("container")
    res = simulate(ship, OpenLoop.constant(D10, dt=0.1),
                   Scenario(duration=200.0, dt=0.1, log_states=True))
    assert res["r"][-1] > 0
    phi = res["state.phi"]
    assert 0 < phi[:150].max() < 1 * DEG
    assert -10 * DEG < phi[-1] < -2 * DEG


@pytest.mark.parametrize("name,ship,u0,n0,sign", [
    ("container_shaft40", ContainerShip(n_c=70.0), 7.0, 40.0, 1.0),
    ("tanker_shaft50", EssoOsaka(depth=200.0, n_c=80.0), 8.23, 50.0, -1.0)])
def test_shaft_dynamics_equal_mss(name, ship, u0, n0, sign):
    """The shaft speed from below its commanded value (MSS's shaft time constants) in a 10 deg
    turn: the engine's plant from that state (initial states other than the nominal) against
    MSS, every 10 s for 300 s."""
    from coursekeeper.engine import Plant
    from coursekeeper.steering import SteeringGear
    ref = mss_rows(name)
    s0 = ship.initial_state(u=u0) + [0.0]
    s0[ship.i_n] = n0
    gear = SteeringGear.of(ship)
    plant = Plant(ship, gear, s0, 0.1)
    order = gear.order(D10, SCALAR)
    rows = [list(plant.s)]
    for k in range(3000):
        plant.step(order)
        if (k + 1) % 100 == 0:
            rows.append(list(plant.s))
    got = np.array(rows)
    assert ref["n"][0] == n0 and ref["n"][-1] > n0 + 20   # the shaft spun up
    L = ship.L_m
    for k, scale in {"u": u0, "v": u0, "r": u0 / L, "x": L, "y": L, "psi": 1.0, "p": u0 / L,
                     "phi": 1.0, "n": ship.n_c}.items():
        if k in ref:
            i = ship.state_names.index(k)
            assert np.max(np.abs(got[:, i] - ref[k])) <= 1e-9 * scale, k
    assert np.max(np.abs(got[:, -1] - sign * ref["delta"])) <= 1e-9
