"""The knowledge base and its identifier against the ship's speed (issue 9 items 3-4): Froude
scaling of a yaw model, the speed-normalised fit and on-line identifier (``id_model=froude``)
against the plant that made the data, and tables that follow the measured speed
(``schedule=true``) against a knowledge base built at the new speed."""
import numpy as np
import pytest

from coursekeeper.engine import simulate
from coursekeeper.errors import ConfigError
from coursekeeper.kb.factories import make_fl_adaptive, make_kb_hybrid
from coursekeeper.kb.model import (
    FroudeIdentifier,
    PolyYaw,
    RBFYaw,
    at_speed_ratio,
    f_error,
    fit_froude,
    fit_rbf,
    project,
    yaw_model_of,
)
from coursekeeper.kb.trial import identified_model
from coursekeeper.reproduce.borkowski_adapt import (
    LEG_S,
    ScheduledSwitch,
    _kb,
    _scenario,
    _settle,
    standin,
)
from coursekeeper.steering import SteeringGear
from coursekeeper.units import DEG, KNOT

H = 0.2
U0 = 7.7
#: F at U0: rudder bias, linear damping and r|r| damping (30 % of the linear term at 0.5 deg/s)
PLANT = PolyYaw(np.array([-2e-5, -1.0 / 60.0, -0.01]), 1.5e-3)


def test_froude_scaling_of_a_norrbin_ship_is_its_model_at_the_lower_speed():
    """Nomoto's scaling K ~ U/L, T ~ L/U, n3 ~ (L/U)^2 (the stand-in's own) is f_q(r) =
    q^2 f(r/q), b_q = q^2 b: the 15 kn model scaled to 10 kn equals the 10 kn model."""
    fast, slow = yaw_model_of(standin(15 * KNOT)), yaw_model_of(standin(10 * KNOT))
    sc = at_speed_ratio(fast, 10.0 / 15.0)
    rr = np.linspace(-1, 1, 41) * DEG
    assert sc.b == pytest.approx(slow.b, rel=1e-12)
    assert np.allclose(sc.f(rr), slow.f(rr), rtol=1e-12, atol=1e-18)


def _poly_log(T=1600.0, seed=3):
    """The plant r' = q^2 (F(r/q) + b delta), q = u/U0 falling from 1 to 0.7 in a turn-like
    way (u a function of time), under random rudder steps in +-20 deg, gear 2.5 deg/s."""
    rng = np.random.default_rng(seed)
    r = d = order = 0.0
    rs, ds, us = [], [], []
    for k in range(int(T / H)):
        t = k * H
        q = 1.0 - 0.3 * (0.5 - 0.5 * np.cos(2 * np.pi * t / 800.0))
        if k % 75 == 0:
            order = rng.uniform(-20, 20) * DEG
        for _ in range(10):             # Euler in tenths of a sample: near the continuous ship
            d += 0.1 * H * np.clip(order - d, -2.5 * DEG, 2.5 * DEG)
            r += 0.1 * H * q * q * float(PLANT.rdot(r / q, d))
        rs.append(r), ds.append(d), us.append(q * U0)
    return np.array(rs), np.array(ds), np.array(us)


def test_speed_normalised_fit_finds_the_plant_where_a_one_speed_fit_does_not():
    """The data come from a ship whose speed falls by 30 %: the speed-normalised fit finds its
    model at U0 (b within 1 %, f within 1 % of the plant's on the same RBF basis), the fit at
    one speed (``fit_rbf``) reads the slower ship's weaker rudder (b more than 10 % low)."""
    rs, ds, us = _poly_log()
    fr = fit_froude(rs, ds, us, H, U0)
    one = fit_rbf(rs, ds, H)
    assert fr.b == pytest.approx(PLANT.b, rel=0.01)
    assert f_error(fr, project(PLANT, fr, 1.0 * DEG), 0.5 * DEG) < 0.01
    assert one.b < 0.9 * PLANT.b


def test_froude_identifier_recovers_the_plant_from_a_halved_and_a_doubled_prior():
    """On line, from the plant's model (on the RBF basis) halved or doubled: after the log its
    four parameters are the plant's (b within 1 %, f within 3 %), and the model it hands the
    tables is F at the data's mean speed ratio (q^2 b)."""
    rs, ds, us = _poly_log()
    base = project(PLANT, RBFYaw.zeros(PLANT.b), 1.0 * DEG)
    for fac in (0.5, 2.0):
        prior = base.copy()
        prior.theta *= fac
        prior.b *= fac
        idf = FroudeIdentifier(prior, H, U0=U0, forget=0.999)
        for r, d, u in zip(rs, ds, us):
            idf.update(r, d, u)
        assert idf.n_updates > 0
        assert idf.poly.b == pytest.approx(PLANT.b, rel=0.01)
        assert f_error(idf.poly, PLANT, 0.5 * DEG) < 0.03
        assert idf.model.b == pytest.approx(idf.q_mean ** 2 * idf.poly.b, rel=1e-12)
        assert 0.7 < idf.q_mean < 1.0


def test_froude_identifier_needs_the_speed_and_is_not_scheduled_twice():
    base = project(PLANT, RBFYaw.zeros(PLANT.b), 1.0 * DEG)
    with pytest.raises(ConfigError, match="U0"):
        FroudeIdentifier(base, H, U0=0.0)
    ship = standin()
    with pytest.raises(ConfigError, match="froude"):
        make_kb_hybrid(ship, {"model": identified_model(ship, SteeringGear.of(ship)),
                              "grid": "e_max_deg=30,r_max_deg_s=1",
                              "id_model": "froude", "schedule": True})
    with pytest.raises(ConfigError, match="schedule_tol"):
        make_kb_hybrid(ship, {"grid": "e_max_deg=30,r_max_deg_s=1", "schedule": "true",
                              "schedule_tol": 0.9})
    with pytest.raises(ConfigError, match="true or false"):
        make_kb_hybrid(ship, {"grid": "e_max_deg=30,r_max_deg_s=1", "schedule": "maybe"})


def test_scheduled_tables_follow_a_slowing_ship_like_tables_built_at_its_new_speed():
    """The stand-in slows from 15 to 10 kn at 1600 s (the adaptation experiment's ship); the KB
    was built at 15 kn, identification off.  With ``schedule`` its tables are rebuilt from the
    Froude-scaled model at the speed measured on a steady course, ending within the tolerance
    (2 %) of 10 kn, and the alterations after that settle as fast as with a KB built at 10 kn
    (within 0.3 points of gain over the FL); the stale KB stays more than 1 point behind."""
    fast, slow = standin(15 * KNOT, "fast"), standin(10 * KNOT, "slow")
    ship = ScheduledSwitch(fast, slow, 2 * LEG_S)
    gear = SteeringGear.of(fast)
    m15, m10 = identified_model(fast, gear), identified_model(slow, gear)
    n = 6
    sc = _scenario(gear, n)
    from coursekeeper.kb.autopilots import default_reference
    fl_opts = {"ref": default_reference(r_max=0.3 * DEG)}
    fl = _settle(simulate(ship, make_fl_adaptive(ship, {"gear": gear, **fl_opts}), sc), n)

    def gains(m, **kw):
        ap = make_kb_hybrid(ship, {"gear": gear, "kb": _kb(m, gear), "model": m,
                                   "identify": False, **fl_opts, **kw})
        s = _settle(simulate(ship, ap, sc), n)
        return np.array([100 * (f - h) / f for f, h in zip(fl, s)]), ap

    g10, _ = gains(m10)
    g15, _ = gains(m15)
    gs, ap = gains(m15, schedule=True)
    t_last, u_last = ap.sched_log[-1]
    assert len(ap.sched_log) >= 3 and all(t > 2 * LEG_S for t, _ in ap.sched_log)
    assert abs(u_last / (10 * KNOT) - 1) <= 0.02 and t_last < 4 * LEG_S
    q = u_last / fast.U0
    assert ap.obs.model.b == pytest.approx(q * q * m15.b, rel=1e-12)
    assert np.all(np.abs(gs[3:] - g10[3:]) <= 0.3)
    assert np.all(g10[3:] - g15[3:] > 1.0)
    assert np.array_equal(gs[:2], g15[:2])       # nothing moves before the ship slows


def test_the_tables_speed_is_measured_on_a_steady_course_only():
    """``schedule``: the speed the tables follow is filtered from the speed measured on a
    steady course only; a turn's own speed loss (the Mariner's 18 %) belongs to the ship's
    dynamics and must not move it.  Fed in ship time: 60 s on course at U0, then 300 s in a
    turn (40 deg off the set course, 0.5 deg/s) at 0.8 U0 -- the filtered speed is still
    exactly U0 and nothing is rescheduled; then on course at 0.9 U0 it follows
    (first-order filter, ``schedule_tau`` 30 s: within 1 % after 300 s)."""
    from coursekeeper.autopilots.base import Measurement
    ship = standin()
    ap = make_kb_hybrid(ship, {"grid": "e_max_deg=30,r_max_deg_s=1", "identify": False,
                               "schedule": True})
    U = ship.U0
    ap.reset(meas0=Measurement(0.0, 0.0, 0.0, U))
    t = 0.0

    def feed(seconds, psi, r, d, u):
        nonlocal t
        for _ in range(int(round(seconds / ap.dt))):
            ap.step(t, Measurement(psi, r, d, u), 0.0)
            t += ap.dt

    feed(60.0, 0.0, 0.0, 0.0, U)
    assert ap._u_on == U
    feed(300.0, 40 * DEG, 0.5 * DEG, 10 * DEG, 0.8 * U)
    assert ap._u_on == U and ap.sched_log == []
    feed(300.0, 0.0, 0.0, 0.0, 0.9 * U)
    assert ap._u_on == pytest.approx(0.9 * U, rel=0.01)


@pytest.mark.parametrize("bad, word", [({"schedule": True, "U0": 7.7, "schedule_tau": 0.0},
                                        "schedule_tau"),
                                       ({"schedule": True, "U0": 7.7, "schedule_tol": 0.6},
                                        "schedule_tol"),
                                       ({"schedule": True}, "U0"),
                                       ({"rebuild_at": "never"}, "rebuild_at"),
                                       ({"id_model": "nomoto2"}, "id_model"),
                                       ({"id_sd_max": 0.0}, "id_sd_max"),
                                       ({"dither_hold": 0.0}, "hold")])
def test_the_hybrids_config_names_what_is_wrong(bad, word):
    """``HybridConfig`` (the hybrid's options) refuses a bad value on construction, naming the
    field."""
    from coursekeeper.kb.autopilots import HybridConfig
    with pytest.raises(ConfigError, match=word):
        HybridConfig(**bad)
    HybridConfig(U0=7.7, schedule=True)          # the good neighbours are accepted
