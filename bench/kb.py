"""Benchmark: Region cube build (bit-packed reverse BFS vs plain numpy value iteration on the
same tables, checking they agree) for 3 grid sizes, the cube's size and the build's peak memory
for the default grid and the reductions considered (docs/borkowski.md §3), and the time of one
KB decision: far from course (K, K*) and near it (J over the fine orders, with and without the
acceleration term), the latter against a plain per-order reference in the same run that must
choose the same order.

Also the hybrid's on-line rebuild (tables + cube from an identified model, on the coarse grid
of ``tests/test_kb_controller_fl.py``), against the same rebuild with the plain cube builder,
and the per-sample cost of the on-line identifiers (``id_model`` full / scale / froude)
against a plain refit of all the data at every window, which must end at the same model.

Run: ``.venv/bin/python bench/kb.py``.  Goals (issue 4): cube build <= 0.1 s with cost linear
in nodes (set for the old 81 x 241 x 29 grid; the default is now 101 x 1441 x 29); one
decision <= 100 us; one on-line rebuild on the coarse grid <= 0.5 s (a KB period is 2 s).
"""
from __future__ import annotations

import math
import time
import tracemalloc

import numpy as np

from coursekeeper.kb.controller import KBController
from coursekeeper.kb.model import NorrbinYaw
from coursekeeper.kb.region import KnowledgeBase, build_region, build_region_plain
from coursekeeper.kb.tables import Grid, build_tables
from coursekeeper.steering import SteeringGear
from coursekeeper.units import DEG

MODEL = NorrbinYaw(K=0.05, T=20.0, n1=1.0, n3=15000.0)   # Mariner-like, 0.63 deg/s at 35 deg
GEAR = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
GRIDS = {
    "coarse (dr x2, de x2)": Grid(dr=0.05 * DEG, de=0.5 * DEG, e0=1.0 * DEG, r0=0.1 * DEG),
    "default": Grid(),
    "fine (de / 2)": Grid(de=0.125 * DEG),
}


def best_of(fn, n):
    ts = []
    out = None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def main():
    print("Region cube build (best of runs; 'plain' = full-cube numpy value iteration)")
    print(f"{'grid':24s} {'shape':>16s} {'nodes':>9s} {'tables ms':>9s} {'fast ms':>8s} "
          f"{'plain ms':>9s} {'speed-up':>8s} {'ns/node':>8s} {'equal':>6s}")
    for name, g in GRIDS.items():
        t_tab, tb = best_of(lambda g=g: build_tables(MODEL, g, GEAR), 3)
        t_fast, fast = best_of(lambda tb=tb: build_region(tb), 5)
        t_plain, plain = best_of(lambda tb=tb: build_region_plain(tb), 1)
        eq = np.array_equal(fast, plain)
        print(f"{name:24s} {str(g.shape):>16s} {g.nodes:9d} {1e3 * t_tab:9.1f} "
              f"{1e3 * t_fast:8.1f} {1e3 * t_plain:9.0f} {t_plain / t_fast:7.0f}x "
              f"{1e9 * t_fast / g.nodes:8.1f} {str(eq):>6s}")
        if not eq:
            raise SystemExit("fast and plain builders disagree")

    cube_budget()
    g = Grid()
    tb = build_tables(MODEL, g, GEAR)
    kb = KnowledgeBase(tb, build_region(tb))
    rng = np.random.default_rng(0)
    n = 4000
    rs = rng.uniform(-0.6, 0.6, n) * DEG
    es = rng.uniform(-25, 25, n) * DEG
    ds = rng.uniform(-30, 30, n) * DEG
    near_course(kb)
    for mode in ("change", "lookahead", "literal"):
        ctl = KBController(kb, GEAR.delta_rate_max, j_mode=mode, orders="relative")
        rules = {}
        for r, e, d in zip(rs, es, ds):
            dec = ctl.decide(r, e, d)
            rules[dec.rule] = rules.get(dec.rule, 0) + 1

        def all_states(ctl=ctl):
            for r, e, d in zip(rs, es, ds):
                ctl.decide(r, e, d)
        dt = best_of(all_states, 3)[0] / n
        # the worst rule (K* needs the second step): time it alone
        kst = [(r, e, d) for r, e, d in zip(rs, es, ds) if ctl.decide(r, e, d).rule == "K*"][:500]

        def kstar_states(ctl=ctl, kst=kst):
            for r, e, d in kst:
                ctl.decide(r, e, d)
        dks = best_of(kstar_states, 3)[0] / max(1, len(kst))
        print(f"one decision, J {mode:9s}, eq (3) orders: mean {1e6 * dt:6.1f} us over {n} "
              f"random states "
              f"(rules {rules}); K* cases alone {1e6 * dks:6.1f} us")
    rebuild()
    identifiers()


#: grids of the cube budget: the default, the previous default and the reductions considered
#: (docs/borkowski.md §3)
BUDGET = {
    "default (|e| <= 180 deg)": Grid(),
    "previous (|e| <= 30, |r| <= 1 deg/s)": Grid(e_max=30 * DEG, r_max=1.0 * DEG),
    "de 0.5 deg": Grid(de=0.5 * DEG),
    "dr 0.05 deg/s": Grid(dr=0.05 * DEG),
    "two cubes: |e| <= 30 + far_de 1 deg": Grid(e_max=30 * DEG, far_de=1.0 * DEG),
}


def cube_budget():
    """Build time (tables; cube or cubes), peak memory of the cube build (tracemalloc) and
    the size of the cube(s) for each grid of BUDGET."""
    print("\ncube budget: tables + cube build (best of 3), peak memory of the cube build, "
          "cube size")
    print(f"{'grid':38s} {'shape':>16s} {'nodes':>9s} {'tables ms':>9s} {'cube ms':>8s} "
          f"{'peak MB':>8s} {'cube MB':>8s}")
    for name, g in BUDGET.items():
        t_tab, tb = best_of(lambda g=g: build_tables(MODEL, g, GEAR), 3)
        t_cube, kb = best_of(lambda tb=tb: KnowledgeBase.build(tb), 3)
        tracemalloc.start()
        KnowledgeBase.build(tb)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        cubes = [kb.region] + ([] if kb.far is None else [kb.far])
        shape = " + ".join(str(c.shape[1]) for c in cubes) + " e" if len(cubes) > 1 else \
            str(g.shape)
        print(f"{name:38s} {shape:>16s} {sum(c.size for c in cubes):9d} {1e3 * t_tab:9.1f} "
              f"{1e3 * t_cube:8.1f} {peak / 2 ** 20:8.1f} "
              f"{sum(c.nbytes for c in cubes) / 2 ** 20:8.1f}")


def plain_fine_order(kb, r, e, delta, tau, lam, step=0.1 * DEG, accel=True):
    """The near-course decision written out order by order (the reference of the fast path):
    for every fine order delta + mu ddelta_dec, mu in steps of ``step``, the state one period
    ahead and the heading ahead by linear interpolation of the decisions' along the decision
    axis, its Region index, J; the smallest J among indices <= min + 1."""
    g, tbl = kb.grid, kb.tables
    m = np.asarray(g.m, float)
    X = tbl.predict(np.array([r]), np.array([delta]))[0].copy()
    X[:, 1] += e
    ahead = X[:, 1] + tau * X[:, 0]
    if accel:
        i0 = list(g.m).index(0)
        R2 = tbl.predict(X[:, 0], X[:, 2])[np.arange(len(m)), i0, 0]
        ahead = ahead + 0.5 * tau * tau / g.dt * (R2 - X[:, 0])
    e0, d0 = max(g.e0, g.de), max(g.delta0, g.ddelta)
    q = step / g.step_dec
    n = int(math.floor((m.max() - m.min()) / q + 1e-9))
    best = []
    o = np.argsort(m)
    for mu in m.min() + q * np.arange(n + 1):
        x = [float(np.interp(mu, m[o], X[o, c])) for c in range(3)]
        a = float(np.interp(mu, m[o], ahead[o]))
        k = int(kb.lookup(x[0], x[1], x[2]))
        J = (a / e0) ** 2 + lam * ((x[2] - delta) / d0) ** 2
        best.append((k, J, mu))
    kmin = min(b[0] for b in best)
    _, _, mu = min((b for b in best if b[0] <= kmin + 1), key=lambda b: b[1])
    return min(max(delta + mu * g.step_dec, -g.delta_max), g.delta_max)


def near_course(kb, n=400):
    """One near-course decision (J over the fine orders): the default (with the acceleration
    term), without it, and the plain per-order reference; all choose the same order."""
    rng = np.random.default_rng(1)
    ctl = KBController(kb, GEAR.delta_rate_max)
    sts = []
    while len(sts) < n:
        r, e, d = rng.uniform(-0.1, 0.1) * DEG, rng.uniform(-1, 1) * DEG, rng.uniform(-5, 5) * DEG
        if ctl.decide(r, e, d).rule == "J":
            sts.append((r, e, d))
    print()
    for accel in (True, False):
        c = KBController(kb, GEAR.delta_rate_max, accel=accel)
        t_fast, fast = best_of(lambda c=c: [c.decide(*s).order for s in sts], 3)
        t_plain, plain = best_of(lambda a=accel, c=c: [
            plain_fine_order(kb, *s, tau=c.tau, lam=c.lam, accel=a) for s in sts], 1)
        same = np.allclose(fast, plain, rtol=0, atol=1e-12)
        print(f"one near-course decision, J change, fine orders, accel {str(accel):5s}: mean "
              f"{1e6 * t_fast / n:6.1f} us over {n} states; plain per-order reference "
              f"{1e6 * t_plain / n:7.1f} us ({t_plain / t_fast:.0f}x); same orders: {same}")
        if not same:
            raise SystemExit("fast and plain near-course decisions disagree")


def rebuild():
    """Time ``KBHybrid._maybe_rebuild`` as ``test_identifier_and_rebuild_under_excitation``
    triggers it (window RLS after 3000 s of random rudder steps on a ship with a 1.5x stronger
    rudder), against the same tables + the plain cube builder."""
    from coursekeeper.kb.factories import make_kb_hybrid
    from coursekeeper.kb.model import WindowRLS
    from coursekeeper.kb.trial import ship_model
    from coursekeeper.models import get_ship

    true = NorrbinYaw(K=0.05 * 1.5, T=20.0, n1=1.0, n3=15000.0 * 1.5)
    ship = get_ship("frigate")
    grid = GRIDS["coarse (dr x2, de x2)"]
    prior = ship_model(ship, GEAR)
    prior.theta[:] = 0.0
    prior.b = 0.5 * true.b
    idf = WindowRLS(prior, 0.2, p0=10.0)
    rng = np.random.default_rng(0)
    h, r, d, order = 0.2, 0.0, 0.0, 0.0
    for k in range(int(3000.0 / h)):
        if k % 75 == 0:
            order = rng.uniform(-20, 20) * DEG
        d += h * np.clip(order - d, -2.5 * DEG, 2.5 * DEG)
        r += h * true.rdot(r, d)
        idf.update(r, d)
    times = []
    for _ in range(3):
        ap = make_kb_hybrid(ship, {"gear": GEAR, "model": prior, "grid": grid, "ref": True})
        ap.reset()
        ap.idf = idf
        ap._maybe_rebuild(100.0)
        if ap.rebuilds != 1:
            raise SystemExit("the rebuild did not happen")
        times.append(ap.rebuild_s[0])
    t_plain, _ = best_of(lambda: build_region_plain(build_tables(idf.model.copy(), grid, GEAR)), 1)
    print(f"on-line rebuild, coarse grid {grid.shape}: best {1e3 * min(times):.0f} ms of 3 "
          f"(goal <= 500 ms); the same tables + plain cube builder {1e3 * t_plain:.0f} ms")

def identifiers(T: float = 1600.0):
    """Per-sample cost of the on-line identifiers (``id_model`` full / scale / froude) on the
    same 1600 s log (random rudder steps, the speed falling by 30 % and back, 0.2 s samples),
    against a plain reference of the froude model's workload: at every window, a fresh
    least-squares fit of all the windows so far (``fit_froude``), which must end at the same
    model (b within 2 %)."""
    from coursekeeper.kb.model import (
        FroudeIdentifier,
        PEIdentifier,
        PolyYaw,
        RBFYaw,
        ScaleIdentifier,
        fit_froude,
        project,
    )

    h, U0 = 0.2, 7.7
    plant = PolyYaw(np.array([-2e-5, -1.0 / 60.0, -0.01]), 1.5e-3)
    rng = np.random.default_rng(3)
    r = d = order = 0.0
    rs, ds, us = [], [], []
    for k in range(int(T / h)):
        q = 1.0 - 0.3 * (0.5 - 0.5 * math.cos(2 * math.pi * k * h / 800.0))
        if k % 75 == 0:
            order = rng.uniform(-20, 20) * DEG
        d += h * float(np.clip(order - d, -2.5 * DEG, 2.5 * DEG))
        r += h * q * q * float(plant.rdot(r / q, d))
        rs.append(r), ds.append(d), us.append(q * U0)
    prior = project(plant, RBFYaw.zeros(plant.b), 1.0 * DEG)
    prior.theta *= 0.5
    prior.b *= 0.5
    print("\non-line identifiers, per sample (0.2 s; a window of 2 s = 10 samples), best of 3")
    res = {}
    for name, make in (("full (PEIdentifier)", lambda: PEIdentifier(prior, h)),
                       ("scale (ScaleIdentifier)", lambda: ScaleIdentifier(prior, h)),
                       ("froude (FroudeIdentifier)", lambda: FroudeIdentifier(prior, h, U0=U0,
                                                                              forget=1.0))):
        best = math.inf
        for _ in range(3):
            idf = make()
            w0 = time.perf_counter()
            for x in zip(rs, ds, us):
                idf.update(*x)
            best = min(best, (time.perf_counter() - w0) / len(rs))
        res[name] = idf
        print(f"  {name:28s} {1e6 * best:7.1f} us a sample, {idf.n_updates} windows moved it")
    n_win = 10
    w0 = time.perf_counter()
    ref = None
    for k in range(2 * n_win, len(rs) + 1, n_win):     # a fresh fit at every window
        ref = fit_froude(rs[:k], ds[:k], us[:k], h, U0)
    t_plain = (time.perf_counter() - w0) / len(rs)
    fr = res["froude (FroudeIdentifier)"]
    assert ref is not None and abs(fr.poly.b / ref.b - 1) < 0.02, (fr.poly.b, ref.b)
    print(f"  plain reference (refit all windows at each window) {1e6 * t_plain:7.1f} us a "
          f"sample; b: on-line {fr.poly.b:.4e}, refit {ref.b:.4e}, plant {plant.b:.4e}")


if __name__ == "__main__":
    main()
