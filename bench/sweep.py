"""Benchmark `sweep`: the `batch` scenario, 10 000 runs x 3 600 steps, through the Dask sweep.

Run: ``python bench/sweep.py [N_RUNS]``.  Compares in the same run: in-process serial tasks
(no Dask), a local Dask cluster of 1 worker and of 2 workers; checks all give the same numbers.
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
from coursekeeper.sweep import SweepSpec, run_sweep  # noqa: E402


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10_000
    spec = SweepSpec(name="bench", autopilots=("state-feedback",), ships=("fuji",),
                     duration_s=360.0, dt_s=0.1, seeds=n, runs_per_task=max(1, n // 8),
                     course_change_deg=40.0, course_change_t_s=0.0)
    print(f"sweep: {n} runs x 3600 steps (FUJI, state feedback, noise), "
          f"tasks of {spec.runs_per_task} runs")
    results = {}
    for label, workers in (("serial, no Dask", 0), ("Dask, 1 worker", 1), ("Dask, 2 workers", 2)):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            r = run_sweep(spec, Path(d), workers=workers, progress=False)
            wall = time.perf_counter() - t0
        results[label] = r
        print(f"  {label:<16} {r.run_steps / wall / 1e6:7.2f} M run-steps/s end to end "
              f"({wall:.1f} s incl. cluster start)")
    base = next(iter(results.values()))
    for label, r in results.items():
        for k in base.per_cell:
            assert np.array_equal(base.per_cell[k]["J"], r.per_cell[k]["J"]), label
    w1, w2 = results["Dask, 1 worker"], results["Dask, 2 workers"]
    print(f"  scaling 1 -> 2 workers: {w1.wall_s / w2.wall_s:.2f}x   "
          "(goal >= 16 M run-steps/s on 2 cores)")
    print("  agreement: per-run J identical in all three")


if __name__ == "__main__":
    main()
