"""Benchmark: Region cube build (bit-packed reverse BFS vs plain numpy value iteration on the
same tables, checking they agree) for 3 grid sizes, and the time of one KB decision.

Also the hybrid's on-line rebuild (tables + cube from an identified model, on the coarse grid
of ``tests/test_kb_controller_fl.py``), against the same rebuild with the plain cube builder.

Run: ``.venv/bin/python bench/kb.py``.  Goals (issue 4): default grid (81 x 241 x 29 nodes,
5 decisions) <= 0.1 s with cost linear in nodes; one decision (K, J, K*) <= 100 us; one
on-line rebuild on the coarse grid <= 0.5 s (a KB period is 2 s).
"""
from __future__ import annotations

import time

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

    g = Grid()
    tb = build_tables(MODEL, g, GEAR)
    kb = KnowledgeBase(tb, build_region(tb))
    rng = np.random.default_rng(0)
    n = 4000
    rs = rng.uniform(-0.6, 0.6, n) * DEG
    es = rng.uniform(-25, 25, n) * DEG
    ds = rng.uniform(-30, 30, n) * DEG
    for mode in ("lookahead", "literal"):
        ctl = KBController(kb, GEAR.delta_rate_max, j_mode=mode)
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
        print(f"one decision, J {mode:9s}: mean {1e6 * dt:6.1f} us over {n} random states "
              f"(rules {rules}); K* cases alone {1e6 * dks:6.1f} us")

    rebuild()


def rebuild():
    """Time ``KBHybrid._maybe_rebuild`` as ``test_identifier_and_rebuild_under_excitation``
    triggers it (window RLS after 3000 s of random rudder steps on a ship with a 1.5x stronger
    rudder), against the same tables + the plain cube builder."""
    from coursekeeper.kb.autopilots import make_kb_hybrid, ship_model
    from coursekeeper.kb.model import WindowRLS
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

if __name__ == "__main__":
    main()
