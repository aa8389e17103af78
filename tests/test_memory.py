"""Every accepted input runs within its memory: measured peak RSS, extrapolated by a model.

Running the accepted limits themselves would cost minutes and gigabytes, so each test measures
the peak resident memory (``ru_maxrss``) of a fresh process at two small sizes, takes the cost
per unit of size from them (per byte of log, per run) and extrapolates it linearly to the
accepted limit.  The costs are linear by construction (the log, the per-run results; chunks of
runs have a fixed size), which the two points check only roughly; the margins below are wide.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from coursekeeper.engine import MAX_LOG_BYTES

ROOT = Path(__file__).resolve().parents[1]
GB = 1e9


#: the measuring script's start: the kernel loaded (or compiled: a compile's own peak must not
#: mask what is measured), then the peak of resident memory (VmHWM) reset, read by peak()
PRELUDE = """import json, resource
from coursekeeper.engine import Scenario, simulate
from coursekeeper.models import get_ship
from coursekeeper.autopilots.registry import make_autopilot
_s = get_ship("fuji")
simulate(_s, make_autopilot("pid", _s), Scenario(duration=10.0), metrics_only=True)
def reset_peak():
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
    except OSError:
        pass
def peak():
    try:
        for line in open("/proc/self/status"):
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) * 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024.0
reset_peak()
"""


def _peaks(code: str, tmp_path: Path) -> list:
    """Run ``code`` in a fresh interpreter; it prints a JSON list of values (peak RSS in
    bytes and whatever it measured)."""
    script = tmp_path / "measure.py"
    script.write_text(PRELUDE + code)
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, check=True,
                         capture_output=True, text=True, timeout=300)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_simulate_with_out_at_the_longest_accepted_log_fits_in_2_gb(tmp_path):
    """``simulate --out`` keeps the log, writes CSV/NPZ/JSON and figures: peak RSS grows by
    ~1.2 bytes per byte of log (CSV written in blocks, metrics in blocks, figures of at most
    10^5 samples); at the accepted log (MAX_LOG_BYTES) the model stays below 2 GB."""
    points = []
    for d in (20000.0, 40000.0):   # both beyond the fixed blocks (CSV, metrics, figures)
        code = f"""
from coursekeeper.cli import main
from coursekeeper.engine import _log_shape, Scenario
from coursekeeper.models import get_ship
from coursekeeper.autopilots.registry import make_autopilot
main(["simulate", "--ship", "fuji", "--duration", "{d}", "--out", "out{int(d)}"])
s = get_ship("fuji")
n_t, n_sig = _log_shape(s, make_autopilot("pid", s), Scenario(duration={d}))
print(json.dumps([peak(), 8.0 * n_t * n_sig]))
"""
        points.append(_peaks(code, tmp_path))
    (p1, l1), (p2, l2) = points
    per_byte = (p2 - p1) / (l2 - l1)
    assert 1.0 <= per_byte <= 1.5, per_byte   # the log itself, and a little more
    at_limit = p2 + per_byte * (MAX_LOG_BYTES - l2)
    print(f"simulate --out: peaks {p1 / 1e6:.0f}, {p2 / 1e6:.0f} MB at logs {l1 / 1e6:.0f}, "
          f"{l2 / 1e6:.0f} MB: {per_byte:.2f} B per log byte -> "
          f"{at_limit / GB:.2f} GB at the limit")
    assert at_limit <= 2 * GB, f"{at_limit / GB:.2f} GB at the accepted log"
    assert (tmp_path / "out40000" / "trajectory.csv").stat().st_size > 0


def test_metrics_only_runs_cost_under_2_kb_each_and_a_million_fit_in_1_gb(tmp_path):
    """Metrics-only batches in chunks: beyond the chunk a run keeps its metrics (~0.2 kB);
    the chunk itself is bounded (max_bytes, MAX_CHUNK_RUNS).  10^6 runs: the peak of one
    full chunk plus 10^6 times the per-run cost, under 1 GB."""
    code = """
from coursekeeper.engine import Scenario, simulate_batch, bytes_per_run, MAX_CHUNK_RUNS
from coursekeeper.models import get_ship
from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.sensors import heading_sensor, rate_sensor
from coursekeeper.units import DEG
s = get_ship("fuji")
ap = make_autopilot("pid", s)
sc = Scenario(duration=3.0, course_changes=((0.0, 0.0), (1.0, 20 * DEG)),
              heading_sensor=heading_sensor(0.5), rate_sensor=rate_sensor(0.05))
small = 500 * bytes_per_run(s, ap, sc, True)
res = []
for n, mb in ((1000, small), (6000, small), (MAX_CHUNK_RUNS, 2.5e8)):
    m = simulate_batch(s, ap, sc, seeds=range(n), metrics_only=True, max_bytes=mb)
    assert len(m["J"]) == n and m["kernel"] == "numba"
    res.append(peak())
    del m
print(json.dumps(res))
"""
    p1, p2, p_chunk = _peaks(code, tmp_path)
    per_run = (p2 - p1) / 5000
    print(f"metrics-only batch: peaks {p1 / 1e6:.0f}, {p2 / 1e6:.0f} MB, one full chunk "
          f"{p_chunk / 1e6:.0f} MB: {per_run:.0f} B per run -> 10^6 runs "
          f"{(p_chunk + 1e6 * per_run) / GB:.2f} GB")
    assert per_run <= 2000, f"{per_run:.0f} bytes per run"
    assert p_chunk + 1e6 * per_run <= 1 * GB, f"{(p_chunk + 1e6 * per_run) / GB:.2f} GB"


@pytest.mark.slow
def test_a_sweep_task_of_the_largest_accepted_size_fits_in_2_gb(tmp_path):
    """A sweep task of runs_per_task = 10^6 (the accepted maximum) runs its batch in chunks;
    its memory beyond the chunk is the per-run metrics it returns."""
    code = """
from coursekeeper.sweep import SweepSpec, run_task
spec = SweepSpec(duration_s=2.0, course_change_t_s=1.0).as_dict()
cell = SweepSpec().cells()[0]
res = []
for n in (9000, 18000):
    out = run_task(spec, cell, range(n))
    assert len(out["J"]) == n
    res.append(peak())
    del out
print(json.dumps(res))
"""
    p1, p2 = _peaks(code, tmp_path)
    per_run = (p2 - p1) / 9000
    at_max = p2 + (10 ** 6 - 18000) * per_run
    print(f"sweep task: peaks {p1 / 1e6:.0f}, {p2 / 1e6:.0f} MB: {per_run:.0f} B per run -> "
          f"runs_per_task = 10^6: {at_max / GB:.2f} GB")
    assert per_run <= 2000, f"{per_run:.0f} bytes per run"
    assert at_max <= 2 * GB
