"""Seaway: spectra, shaping filter, encounter frequency, seeds and batch, wind and current."""
import math

import numpy as np
import pytest

from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.engine import Scenario, simulate, simulate_batch
from coursekeeper.environment.current import Current
from coursekeeper.environment.seaway import Seaway
from coursekeeper.environment.waves import (
    G,
    WaveField,
    WaveYaw,
    encounter_frequency,
    jonswap,
    pierson_moskowitz,
    sea_state,
    sea_state_of,
)
from coursekeeper.environment.wind import Wind, WindAreas, apparent_wind, blendermann
from coursekeeper.errors import ConfigError
from coursekeeper.models import get_ship
from coursekeeper.units import DEG, KNOT

W = np.linspace(1e-3, 12.0, 200001)


@pytest.mark.parametrize("code", [3, 4, 5, 6, 7])
def test_pm_integrates_to_hs2_over_16(code):
    Hs, Tp = sea_state(code)
    m0 = np.trapezoid(pierson_moskowitz(W, Hs, Tp), W)
    assert m0 == pytest.approx(Hs * Hs / 16.0, rel=1e-4)


@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0])
def test_jonswap_integrates_to_hs2_over_16(gamma):
    Hs, Tp = 3.25, 9.7
    # DNV's A_gamma normalisation is an approximation (about 1 %), the exact one is exact
    assert np.trapezoid(jonswap(W, Hs, Tp, gamma), W) == pytest.approx(Hs * Hs / 16, rel=0.015)
    assert np.trapezoid(jonswap(W, Hs, Tp, gamma, exact_norm=True), W) == \
        pytest.approx(Hs * Hs / 16, rel=2e-4)


def test_jonswap_gamma1_is_pm_and_peak_at_tp():
    assert np.allclose(jonswap(W, 2.0, 8.0, 1.0), pierson_moskowitz(W, 2.0, 8.0))
    S = jonswap(W, 2.0, 8.0, 3.3)
    assert W[np.argmax(S)] == pytest.approx(2 * math.pi / 8.0, rel=1e-3)


def test_sea_state_code():
    assert sea_state(5) == (3.25, 9.7)
    # Bales (1983), open ocean, North Atlantic: band means and most probable modal periods
    bales = {2: (0.3, 7.5), 3: (0.88, 7.5), 4: (1.88, 8.8), 5: (3.25, 9.7), 6: (5.0, 12.4),
             7: (7.5, 15.0), 8: (11.5, 16.4), 9: (14.0, 20.0)}
    assert {c: sea_state(c) for c in bales} == bales
    assert [sea_state_of(h) for h in (0.0, 0.3, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 20.0)] == \
        [0, 2, 3, 4, 5, 6, 7, 8, 9]
    with pytest.raises(ConfigError):
        sea_state(10)


def test_encounter_frequency_head_following_beam():
    w, U = np.array([0.4, 0.6, 1.0]), 7.7175
    assert np.allclose(encounter_frequency(w, U, math.pi), w + w * w * U / G)   # head
    assert np.allclose(encounter_frequency(w, U, 0.0), w - w * w * U / G)       # following
    assert np.allclose(encounter_frequency(w, U, math.pi / 2), w)               # beam
    # following sea: waves with w > g/(U cos beta) are slower than the ship and overtaken
    assert encounter_frequency(2 * G / U, U, 0.0) < 0
    # head-sea encounter angle from directions
    f = WaveField(2.0, 8.0, dir_from=30 * DEG)
    assert f.beta(30 * DEG) == pytest.approx(math.pi)
    assert f.beta(210 * DEG) == pytest.approx(0.0, abs=1e-12)


def test_shaping_filter_variance_matches_spectrum():
    """The fitted filter's output variance is the yaw spectrum's, in closed form and in a
    simulation of its exact discretisation (driven by unit white noise)."""
    ship = get_ship("mariner")
    wy = WaveYaw(WaveField.from_sea_state(5, dir_from=45 * DEG), ship.L_m, ship.U0, 0.0,
                 T_yaw=107.0, method="filter")
    f = wy.filter
    we, S = wy.yaw_spectrum()
    m0 = np.trapezoid(S, we)
    assert m0 == pytest.approx(wy.variance(), rel=0.01)
    assert f.variance == pytest.approx(m0, rel=1e-9)
    wl = np.geomspace(1e-5, 1e5, 400001)
    assert np.trapezoid(f.psd(wl), wl) == pytest.approx(f.variance, rel=1e-3)
    # the filter's peak frequency is the spectrum's
    assert we[np.argmax(S)] == pytest.approx(f.w0)
    # simulate: 64 runs x 3000 s through the engine-facing interface
    n = 30000
    wy.start(list(range(64)), 0.1)
    acc = np.zeros(64)
    for k in range(n):
        p, _ = wy.at(k)
        acc += p * p
    var = acc.mean() / n
    assert var == pytest.approx(m0, rel=0.06)


def test_sum_of_sinusoids_variance_matches_spectrum():
    ship = get_ship("fuji")
    wy = WaveYaw(WaveField.from_sea_state(6, dir_from=45 * DEG), ship.L_m, ship.U0, 0.0, T_yaw=8.0)
    seeds = list(range(200))
    var = np.mean([np.sum(wy.components(s)[1] ** 2) / 2 for s in seeds])
    assert var == pytest.approx(wy.variance(), rel=0.05)
    # time average of one long record
    wy.start(seeds[:16], 0.1)
    ps = np.array([wy.at(k)[0] for k in range(0, 20000)])
    assert np.mean(ps ** 2) == pytest.approx(wy.variance(), rel=0.2)


def test_wave_rate_is_derivative_of_wave_yaw():
    ship = get_ship("fuji")
    wy = WaveYaw(WaveField.from_sea_state(5, dir_from=60 * DEG), ship.L_m, ship.U0, 0.0, T_yaw=8.0)
    wy.start(3, 0.05)
    p = np.array([wy.at(k)[0] for k in range(2001)])
    r = np.array([wy.at(k)[1] for k in range(2001)])
    dp = np.gradient(p, 0.05)
    assert np.max(np.abs(dp[5:-5] - r[5:-5])) < 0.01 * np.max(np.abs(r))


def _seaway(ship, method="sinusoids"):
    return Seaway(ship, WaveField.from_sea_state(5, dir_from=40 * DEG),
                  Wind(25 * KNOT, 80 * DEG), Current(1.0 * KNOT, 200 * DEG, sigma=0.05),
                  course=0.0, wave_method=method)


@pytest.mark.parametrize("method", ["sinusoids", "filter"])
@pytest.mark.parametrize("name", ["fuji", "mariner"])
def test_seeds_reproducible_and_batch_equals_single(name, method):
    ship = get_ship(name)
    ap = make_autopilot("pid", ship, {})
    sc = Scenario(duration=60.0, dt=0.1, disturbance=_seaway(ship, method))
    a = simulate(ship, ap, sc, seed=5)
    b = simulate(ship, ap, sc, seed=5)
    c = simulate(ship, ap, sc, seed=6)
    assert np.array_equal(a["psi_m"], b["psi_m"])
    assert not np.array_equal(a["psi_m"], c["psi_m"])
    assert np.std(a["psi_m"] - a["psi"]) > 1e-4          # the gyro sees the wave yaw
    bb = simulate_batch(ship, ap, sc, seeds=[6, 5, 7])
    for key in ("psi", "psi_m", "r_m", "delta", "x", "y"):
        assert np.array_equal(bb[key][1], a[key]), key
        assert np.array_equal(bb[key][0], c[key]), key


def test_blendermann_signs_and_symmetry():
    ar = WindAreas(300.0, 1600.0, 0.0, 167.0)
    X0, Y0, N0 = blendermann(0.0, 20.0, ar)
    assert X0 < 0 and abs(Y0) < 1e-9 and abs(N0) < 1e-6       # head wind: drag only
    X, Y, N = blendermann(60 * DEG, 20.0, ar)
    assert Y < 0 and N < 0                                    # from starboard bow: to port, bow off
    Xm, Ym, Nm = blendermann(-60 * DEG, 20.0, ar)
    assert (Xm, Ym, Nm) == pytest.approx((X, -Y, -N))
    Xs, Ys, Ns = blendermann(150 * DEG, 20.0, ar)
    assert Xs > 0 and Ys < 0 and Ns > 0                       # from the quarter: stern pushed off
    g, Vr = apparent_wind(10.0, 0.0, 0.0, 5.0)                # head wind plus the ship's speed
    assert g == pytest.approx(0.0) and Vr == pytest.approx(15.0)
    g, Vr = apparent_wind(10.0, 90 * DEG, 0.0, 0.0)           # from the east on a northern course
    assert g == pytest.approx(90 * DEG) and Vr == pytest.approx(10.0)


def test_beam_wind_needs_rudder_and_current_drifts():
    """A steady beam wind makes the PID hold a standing rudder; a current moves the ship."""
    for name in ("fuji", "mariner"):
        ship = get_ship(name)
        ap = make_autopilot("pid", ship, {})
        sw = Seaway(ship, wind=Wind(30 * KNOT, 90 * DEG, I_u=0.0),
                    current=Current(2 * KNOT, 90 * DEG))
        res = simulate(ship, ap, Scenario(duration=900.0, dt=0.1, disturbance=sw))
        calm = simulate(ship, ap, Scenario(duration=900.0, dt=0.1))
        d_end = np.mean(res["delta"][-1000:] - calm["delta"][-1000:])
        assert abs(d_end) > 0.2 * DEG, name
        assert abs(res["psi"][-1]) < 0.5 * DEG, name                # the course is held
        drift = res["y"][-1] - calm["y"][-1]
        assert drift > 0.8 * 2 * KNOT * 900.0, name                 # east, with the current


@pytest.mark.parametrize("method", ["sinusoids", "filter"])
def test_course_change_meets_the_waves_at_the_new_angle(method):
    """After a set-course change the wave yaw has the new encounter spectrum, the record is
    continuous at the change, and a rerun (or a batch member) gives the same numbers."""
    ship = get_ship("fuji")
    sched = ((0.0, 0.0), (300.0, 180 * DEG))   # waves from 045: bow seas, then quartering
    sw = Seaway(ship, WaveField.from_sea_state(5, dir_from=45 * DEG), course=sched,
                wave_method=method)
    sw.reset(list(range(8)), 0.1, 6000)
    rec = np.array([sw.env(k, k * 0.1).psi_w for k in range(6000)])     # (time, runs)
    before, after = rec[:3000], rec[3000:]

    def crossings(x):   # zero up-crossings per second, a measure of the encounter frequency
        return np.mean(np.sum((x[:-1] < 0) & (x[1:] >= 0), axis=0)) / (0.1 * len(x))

    assert crossings(after) < 0.8 * crossings(before)      # following-ish: met more slowly
    steps = np.abs(np.diff(rec, axis=0))
    assert np.max(steps[2995:3005]) < 3 * np.max(steps[:2990])  # no jump at the change
    ap = make_autopilot("pid", ship, {})
    sc = Scenario(duration=400.0, dt=0.1, course_changes=sched, disturbance=sw)
    a = simulate(ship, ap, sc, seed=2)
    assert np.array_equal(a["psi_m"], simulate(ship, ap, sc, seed=2)["psi_m"])
    b = simulate_batch(ship, ap, sc, seeds=[1, 2])
    assert np.array_equal(b["psi_m"][1], a["psi_m"])


def test_equivalent_rudder_of_the_mariner_matches_its_rudder_moment():
    """The 1-DOF conversion N_delta = b I_eff, applied to the Mariner's Nomoto fit, is within
    4 % of the rudder moment of its own coefficients, rho/2 L^3 U^2 |N_delta'|."""
    from coursekeeper.environment.wind import RHO_WATER, rudder_moment_per_rad
    from coursekeeper.models.mariner import C
    ship = get_ship("mariner")
    physical = 0.5 * RHO_WATER * ship.L_m ** 3 * ship.U0 ** 2 * abs(C["Nd"])
    assert rudder_moment_per_rad(ship) == pytest.approx(physical, rel=0.04)


def test_apparent_wind_follows_the_actual_heading():
    """The engine hands the plant state to the seaway: the wind moment is the one on the
    ship's actual heading and speed, and equals the set-course value when they coincide."""
    import math as _m

    from coursekeeper.environment.seaway import Seaway
    from coursekeeper.environment.wind import Wind, apparent_wind, blendermann
    from coursekeeper.models import get_ship
    from coursekeeper.units import DEG
    ship = get_ship("mariner")
    sea = Seaway(ship, wind=Wind(15.0, 30 * DEG, 0.0, 20.0), course=0.0)
    sea.reset(1, 0.1, 10)
    on_course = ship.initial_state(psi=0.0)
    a = sea.env(0, 0.0, on_course)
    b = sea.env(0, 0.0)
    assert (a.X_w, a.Y_w, a.N_w) == pytest.approx((b.X_w, b.Y_w, b.N_w), rel=1e-12)
    turned = ship.initial_state(psi=_m.radians(70))
    c = sea.env(0, 0.0, turned)
    g, vr = apparent_wind(15.0, 30 * DEG, _m.radians(70), ship.U0)
    assert (c.X_w, c.Y_w, c.N_w) == pytest.approx(tuple(blendermann(g, vr, sea.areas)), rel=1e-12)
    assert abs(c.N_w - a.N_w) > 0.1 * abs(a.N_w)
