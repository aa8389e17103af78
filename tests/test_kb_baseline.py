"""The FL baseline of ``reproduce borkowski`` tuned to its best (issue 18): the pattern search
stops only where its best is interior (or names the edge), and the continuous measures of a run
agree with independent computations."""
import math

import numpy as np
import pytest

from coursekeeper.reproduce import borkowski_fl as bf
from coursekeeper.units import DEG


def _bowl(best: dict, overshoot_at: dict | None = None):
    """A synthetic FL: settling grows with the lattice distance from ``best`` (per axis index);
    settings with ``overshoot_at`` on an axis beyond a value overshoot by 2 deg."""
    idx = {n: {v: i for i, v in enumerate(vs)} for n, vs in bf.AXES.items()}
    calls = []

    def run(s):
        calls.append(dict(s))
        d = sum((idx[n][s[n]] - idx[n][best[n]]) ** 2 for n in bf.AXES)
        t1 = 100.0 + 5.0 * d
        over = 0.5
        if overshoot_at and any(s[n] > v for n, v in overshoot_at.items()):
            over, t1 = 2.0, t1 - 50.0       # faster, but overshooting: not eligible
        return {"settling_s": [{"1deg": t1, "0.5deg": t1 + 20}] * 2, "overshoot_deg": over}
    return run, calls


def test_search_walks_to_an_interior_best_and_shows_its_neighbours():
    best = {"omega_d": 0.07, "r_max_deg_s": 0.8, "a_max_deg_s2": 0.10, "zeta": 1.0}
    run, calls = _bowl(best)
    out = bf.search(run)
    assert {k: out["best"][k] for k in bf.AXES} == best
    assert out["interior"] and not out["edges"] and out["feasible"]
    assert len(out["neighbours"]) == 8  # one step each way on each of the four axes
    assert all(bf.score(x) > bf.score(out["best"]) for x in out["neighbours"])
    assert len(calls) == len({tuple(sorted(c.items())) for c in calls})  # each setting once
    # three moves from the start (0.10, 0.6, 0.05, 1; omega_d is 3 steps away), then the best
    # confirmed: it stops
    assert len(out["path"]) == 4 and out["path"][-1] is out["path"][-2]


def test_search_names_a_low_edge_too():
    best = {"omega_d": 0.03, "r_max_deg_s": 0.6, "a_max_deg_s2": 0.05, "zeta": 0.6}
    run, _ = _bowl(best)
    out = bf.search(run)
    assert set(out["edges"]) == {("omega_d", "lo"), ("zeta", "lo")}


def test_the_best_is_judged_by_the_1_deg_band_then_the_half_degree_band():
    """A setting faster to the 1 deg band wins over one faster to the 0.5 deg band."""
    fast1 = {"settling_s": [{"1deg": 120.0, "0.5deg": 200.0}] * 2, "overshoot_deg": 0.5}
    fast05 = {"settling_s": [{"1deg": 125.0, "0.5deg": 130.0}] * 2, "overshoot_deg": 0.5}
    tie = {"settling_s": [{"1deg": 120.0, "0.5deg": 190.0}] * 2, "overshoot_deg": 0.5}
    assert bf.score(fast1) < bf.score(fast05) and bf.score(tie) < bf.score(fast1)
    unsettled = {"settling_s": [{"1deg": None, "0.5deg": None}] * 2, "overshoot_deg": 0.0}
    assert bf.score(unsettled)[0] == 1


def test_search_names_the_edge_it_stops_at():
    best = {"omega_d": 0.30, "r_max_deg_s": 1.4, "a_max_deg_s2": 0.05, "zeta": 1.0}
    run, _ = _bowl(best)
    out = bf.search(run, start={"omega_d": 0.20, "r_max_deg_s": 1.1, "a_max_deg_s2": 0.05,
                                "zeta": 1.0})
    assert not out["interior"]
    assert set(out["edges"]) == {("omega_d", "hi"), ("r_max_deg_s", "hi")}
    assert all(e in bf.BOUNDS for e in out["edges"])


def test_a_faster_setting_that_overshoots_is_not_the_best():
    best = {"omega_d": 0.07, "r_max_deg_s": 0.8, "a_max_deg_s2": 0.10, "zeta": 1.0}
    run, _ = _bowl(best, overshoot_at={"omega_d": 0.07})
    out = bf.search(run)
    assert out["best"]["omega_d"] == 0.07 and out["best"]["overshoot_deg"] <= 1.0


@pytest.mark.slow
def test_measures_of_a_run_agree_with_independent_computations():
    """On the Mariner's FL run: int |e| dt by a plain rectangle sum, Delta T from the surge,
    sway and heading states integrated independently (made good along the new course), the
    reversals at 0.5 deg as the metrics' count, and fewer at 0.5 than at 0.05 deg."""
    from coursekeeper.engine import simulate
    from coursekeeper.kb.factories import make_fl_adaptive
    from coursekeeper.metrics import compute_metrics
    from coursekeeper.models import get_ship
    from coursekeeper.reproduce.borkowski import FL_BEST, _fl_setting_opts, _scenario
    from coursekeeper.steering import SteeringGear

    ship = get_ship("mariner")
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    sc = _scenario(gear, log_states=True)
    res = simulate(ship, make_fl_adaptive(ship, {"gear": gear, **_fl_setting_opts(FL_BEST)}), sc)
    m = bf.measures(res, ship.U0)
    t, dt = res.t, float(res.t[1] - res.t[0])
    e = np.abs(np.remainder(res["psi"] - res["psi_set"] + math.pi, 2 * math.pi) - math.pi)
    psi, u, v = res["psi"], res["state.u"], res["state.v"]  # surge, sway (body axes)
    for i, (t0, course) in enumerate(((0.0, 90 * DEG), (800.0, 0.0))):
        k = (t >= t0 - 1e-9) & (t < t0 + 800.0 - 1e-9)
        assert m["legs"][i]["iae_deg_s"] == pytest.approx(np.sum(e[k]) * dt / DEG, rel=2e-3)
        along = u * np.cos(psi - course) - v * np.sin(psi - course)   # ground speed on course
        lost = t[k][-1] - t[k][0] - np.trapezoid(along[k], t[k]) / ship.U0
        assert m["legs"][i]["dT_s"] == pytest.approx(lost, abs=0.05)
        assert 30.0 < m["legs"][i]["dT_s"] < 200.0
    assert m["reversals"]["0.5"] == compute_metrics(res)["rudder_reversals"]
    assert m["reversals"]["0.05"] >= m["reversals"]["0.5"]


@pytest.mark.slow
def test_hybrid_on_course_without_micro_reversals():
    """Issue 18 item 2 on the Mariner's 90/90 experiment with the tuned FL: the hybrid's rudder
    reversals at 0.05 deg within 3 x the FL's + 10, and on course (the last 400 s) the rudder
    stays put, while its decision rule keeps its speed in the turn (the 1 deg band as the tuned
    FL's, 5 %, with the KB's model as built: identification off).  The default time-scale
    identifier moves the correct model to the closed-loop time scale (c 0.69 at 258 s) and
    costs the second alteration 3.2 s (137.8 against 134.6 s, 5.7 % behind the tuned FL):
    the price of meeting issue 18's target (c) from wrong models, pinned here at 3 %."""
    from coursekeeper.engine import simulate
    from coursekeeper.kb.factories import make_fl_adaptive, make_kb_hybrid
    from coursekeeper.kb.region import KnowledgeBase
    from coursekeeper.kb.tables import Grid, build_tables
    from coursekeeper.kb.trial import identified_model
    from coursekeeper.models import get_ship
    from coursekeeper.reproduce.borkowski import FL_BEST, _fl_setting_opts, _on_course, _scenario
    from coursekeeper.steering import SteeringGear

    ship = get_ship("mariner")
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    prior = identified_model(ship, gear, seed=0)
    kb = KnowledgeBase.build(build_tables(prior, Grid(delta_max=gear.delta_max), gear), {})
    sc = _scenario(gear)
    opts = {"gear": gear, **_fl_setting_opts(FL_BEST)}
    fl = simulate(ship, make_fl_adaptive(ship, opts), sc)
    hy = simulate(ship, make_kb_hybrid(ship, {**opts, "kb": kb, "model": prior}), sc)
    rule = simulate(ship, make_kb_hybrid(ship, {**opts, "kb": kb, "model": prior,
                                                "identify": False}), sc)
    mf, mh, mr = (bf.measures(x, ship.U0) for x in (fl, hy, rule))
    for m in (mh, mr):
        assert m["reversals"]["0.05"] <= 3 * mf["reversals"]["0.05"] + 10
    travel, _ = _on_course(hy)
    assert travel < 0.2  # deg of rudder travel in the last 400 s
    for lf, lh, lr in zip(mf["legs"], mh["legs"], mr["legs"]):
        assert lr["settling_s"]["1deg"] <= 1.05 * lf["settling_s"]["1deg"]
        assert lh["settling_s"]["1deg"] <= 1.03 * lr["settling_s"]["1deg"]
