"""Benchmark `single`: one long run, logging every step; engine vs a plain-Python loop.

Run: ``python bench/single.py``.  CPU time (``time.process_time``), best of 3, the engine's
compiled kernel and its numpy path against the plain loop in the same run; checks they agree.
"""
from __future__ import annotations

import time

import numpy as np
from workload import plain_loop, pvs_pattern_loop, scenario, ship_and_pilot

from coursekeeper.engine import simulate

N_STEPS = 36_000


def best_of(fn, n=3):
    best, out = float("inf"), None
    for _ in range(n):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def main():
    sc = scenario(N_STEPS)
    ship, ap = ship_and_pilot()
    simulate(ship, ap, scenario(100), seed=1)   # the kernel loaded from numba's cache
    t_eng, res = best_of(lambda: simulate(ship, ap, sc, seed=1))
    t_np, _ = best_of(lambda: simulate(ship, ap, sc, seed=1, kernel="numpy"))
    t_ref, ref = best_of(lambda: plain_loop(N_STEPS, seed=1))
    worst = max(float(np.max(np.abs(res[k] - np.asarray(ref[k]))))
                for k in ("psi", "r", "delta", "delta_c"))
    pos = max(float(np.max(np.abs(res[k] - np.asarray(ref[k])))) for k in ("x", "y"))
    print(f"single: FUJI, state feedback, noise, RK4 0.1 s, {N_STEPS} steps, log every step")
    print(f"  engine      {N_STEPS / t_eng:10.0f} steps/s  ({t_eng * 1e6 / N_STEPS:.2f} us/step)"
          f"  [{res.meta['kernel']}]")
    print(f"  numpy path  {N_STEPS / t_np:10.0f} steps/s  ({t_np * 1e6 / N_STEPS:.2f} us/step)")
    print(f"  plain loop  {N_STEPS / t_ref:10.0f} steps/s  ({t_ref * 1e6 / N_STEPS:.2f} us/step)")
    print(f"  ratio engine/plain = {t_ref / t_eng:.2f}  (goal >= 1); numpy path/plain = "
          f"{t_ref / t_np:.2f}")
    for n in (3_600, N_STEPS):
        t_pvs, _ = best_of(lambda n=n: pvs_pattern_loop(n, seed=1), n=1)
        print(f"  PVS-pattern loop ({n} steps: numpy 6-vectors, Euler, np.vstack log) "
              f"{n / t_pvs:8.0f} steps/s -> engine is "
              f"{N_STEPS / t_eng / (n / t_pvs):.1f}x per step "
              f"(goal >= 4x)")
    print(f"  agreement: max |diff| psi, r, delta, delta_c = {worst:.2e} rad; x, y = {pos:.2e} m")
    assert worst < 1e-9 and pos < 1e-6, "engine and plain loop disagree"


if __name__ == "__main__":
    main()
