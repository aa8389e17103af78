"""Benchmark `batch`: the `single` scenario over 10 000 seeds x 3 600 steps, metrics only.

Run: ``python bench/batch.py [N_RUNS]``.  One core (numpy element-wise ops are single-threaded).
Reference in the same run: the plain-Python loop, run after run (timed on a few runs).  A few
batch members are checked against the plain loop on the same noise.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from workload import plain_loop, scenario, ship_and_pilot

from coursekeeper.engine import simulate_batch
from coursekeeper.metrics import compute_metrics

N_STEPS = 3_600


def main():
    n_runs = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    sc = scenario(N_STEPS)
    ship, ap = ship_and_pilot()
    t0 = time.perf_counter()
    m = simulate_batch(ship, ap, sc, seeds=range(n_runs), metrics_only=True)
    t_b = time.perf_counter() - t0
    n_ref = 5
    t0 = time.perf_counter()
    refs = [plain_loop(N_STEPS, seed=s) for s in range(n_ref)]
    t_r = (time.perf_counter() - t0) / n_ref
    print(f"batch: {n_runs} runs x {N_STEPS} steps, metrics only")
    print(f"  engine batch   {n_runs * N_STEPS / t_b / 1e6:8.2f} M run-steps/s  ({t_b:.2f} s)")
    print(f"  plain loop     {N_STEPS / t_r / 1e6:8.3f} M run-steps/s  (run after run)")
    print(f"  speed-up {n_runs * N_STEPS / t_b / (N_STEPS / t_r):.0f}x   "
          "(goal >= 10 M run-steps/s)")
    # agreement with the plain loop on the same noise
    b = simulate_batch(ship, ap, sc, seeds=range(n_ref))
    worst = max(float(np.max(np.abs(b["psi"][i] - np.asarray(refs[i]["psi"]))))
                for i in range(n_ref))
    mb = compute_metrics(b)
    assert np.allclose(mb["J"], m["J"][:n_ref], rtol=1e-12)
    print(f"  agreement: max |psi_batch - psi_plain| = {worst:.2e} rad over {n_ref} runs; "
          f"metrics-only J == full-log J")
    print(f"  mean heading RMS {np.mean(m['heading_rms_deg']):.3f} deg, "
          f"mean J {np.mean(m['J']):.4f}")
    assert worst < 1e-9


if __name__ == "__main__":
    main()
