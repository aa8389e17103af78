"""The kernel's vectorised layout gives the numbers of the numpy path at every chunk width.

The metrics' sums run on an array of constant width (:data:`coursekeeper.kernel._loop.MW`)
for chunks of up to ``MW_RUNS`` runs, and on one as wide as the chunk beyond; a sensor's
noise is drawn for all runs at once, the ~1.5 % of draws that miss the ziggurat's table
finished one by one; the runs' keys are computed on arrays.  Each is compared with what does
not take that path: the numpy batch (its own sums), the plain-Python definition of the draws
(:func:`coursekeeper.rng.normal_at`) and the seed-by-seed keys.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coursekeeper import engine, rng
from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.engine import Scenario, simulate, simulate_batch
from coursekeeper.kernel import _loop as L
from coursekeeper.models import get_ship
from coursekeeper.rng import _compiled as C
from coursekeeper.sensors import Sensor, heading_sensor, rate_sensor
from coursekeeper.units import DEG

SC = Scenario(duration=30.0, course_changes=((0.0, 0.0), (5.0, 20 * DEG), (20.0, 15 * DEG)),
              heading_sensor=heading_sensor(0.5), rate_sensor=rate_sensor(0.05))

#: metrics of a batch that the kernel and the numpy batch sum in the same order: bit for bit
EXACT = ("J", "heading_rms_deg", "rudder_rms_deg", "heading_max_deg", "rudder_max_deg",
         "rudder_travel_deg", "rudder_reversals", "delta_T_s", "track_offset_m",
         "track_offset_max_m", "settling_s", "overshoot_deg")


def _same_metrics(m, ref):
    for k in EXACT:
        np.testing.assert_array_equal(np.asarray(m[k]), np.asarray(ref[k]), err_msg=k)
    assert len(m["legs"]) == len(ref["legs"]) == 3
    for a, b in zip(m["legs"], ref["legs"]):
        for f in b:
            np.testing.assert_array_equal(np.asarray(a[f]), np.asarray(b[f]), err_msg=f)


@pytest.mark.parametrize("n_runs, chunk", [(L.MW_RUNS, L.MW_RUNS), (L.MW_RUNS + 44, 400)])
def test_full_and_wider_chunks_equal_the_numpy_batch(monkeypatch, n_runs, chunk):
    """A chunk of exactly MW_RUNS runs (the constant-width sums, every lane used) and one
    wider than MW_RUNS (the sums' loop for any width)."""
    monkeypatch.setattr(engine, "KERNEL_CHUNK_RUNS", chunk)
    ship = get_ship("fuji")
    ap = make_autopilot("pid", ship)
    seeds = list(range(100, 100 + n_runs))
    m = simulate_batch(ship, ap, SC, seeds=seeds, metrics_only=True)
    ref = simulate_batch(ship, ap, SC, seeds=seeds, metrics_only=True, kernel="numpy")
    assert m["kernel"] == "numba" and ref["kernel"].startswith("numpy")
    assert len(m["J"]) == n_runs
    _same_metrics(m, ref)
    # and a member equals its single run (a chunk of one, the constant width's padding)
    one = simulate(ship, ap, SC, seed=seeds[-1], metrics_only=True)
    for k in EXACT:
        np.testing.assert_array_equal(np.asarray(m[k])[-1], one[k], err_msg=k)


def test_a_noise_free_sensor_beside_a_noisy_one_equals_the_numpy_path():
    ship = get_ship("mariner")
    sc = dataclasses.replace(SC, rate_sensor=Sensor(0.0, 0.01 * DEG, 0.001 * DEG, 0.0))
    ap = make_autopilot("pid", ship)
    got = simulate_batch(ship, ap, sc, seeds=[3, 8])
    ref = simulate_batch(ship, ap, sc, seeds=[3, 8], kernel="numpy")
    assert got.meta["kernel"] == "numba"
    for k in ("r_m", "psi_m", "delta"):
        scale = np.max(np.abs(ref[k]))
        assert np.max(np.abs(got[k] - ref[k])) <= 1e-12 * scale, k
    # the noise-free rate sensor is the true rate with its bias, quantised
    q = 0.001 * DEG
    assert np.array_equal(got["r_m"], np.rint((got["r"] + 0.01 * DEG) / q) * q)


@pytest.mark.parametrize("n_runs", [C.FEW, 300])
def test_one_draw_of_every_run_equals_the_definition_on_the_rare_path_too(n_runs):
    """The table path vectorised, the misses after it (FEW runs: the fewest that do so)."""
    seeds = list(range(n_runs))
    K = np.array(rng.run_keys(seeds, "rate"), np.uint64)
    out, miss = np.empty(n_runs), np.zeros(n_runs, np.bool_)
    js = [0, 1, 57, 4095] if n_runs > C.FEW else list(range(300))
    n_missed = 0
    for j in js:
        C.draws(K, j, out, miss)
        assert [float(x) for x in out] == [rng.normal_at(s, "rate", j) for s in seeds]
        # a miss: a word whose 52-bit abscissa is not below its layer's bound
        w = [rng.mix64(int(b) + (j + 1) * rng.GOLDEN) for b in K[0]]
        missed = [((x >> 9) & int(rng._tables.MASK52)) >= int(rng.ZIG_KI[x & 0xFF]) for x in w]
        assert list(miss) == missed
        n_missed += sum(missed)
    assert n_missed >= 5


def test_keys_on_arrays_equal_the_keys_seed_by_seed():
    for seeds in ([0, 1, 2, 2 ** 63 - 1], range(7, 50, 3), np.array([2 ** 64 - 1, 5], np.uint64),
                  [2 ** 64 + 3, 5]):
        bases, retries = rng.run_keys(seeds, "heading")
        assert bases.dtype == retries.dtype == np.uint64
        assert [int(b) for b in bases] == [rng.run_key(int(s), "heading") for s in seeds]
        assert [int(r) for r in retries] == [rng.retry_key(int(b)) for b in bases]
    assert rng.run_keys([], "x")[0].shape == (0,)
    for bad in ([1, -2], [True], [1.5]):
        with pytest.raises(ValueError, match="non-negative integer"):
            rng.run_keys(bad, "heading")  # type: ignore[arg-type]


def test_a_course_change_across_180_degrees_equals_the_numpy_batch():
    """The heading is not wrapped in the state: across +-180 deg the error must be."""
    ship = get_ship("fuji")
    ap = make_autopilot("pid", ship)
    sc = dataclasses.replace(SC, psi0=170 * DEG,
                             course_changes=((0.0, 170 * DEG), (5.0, -170 * DEG)))
    m = simulate_batch(ship, ap, sc, seeds=[1, 2], metrics_only=True)
    ref = simulate_batch(ship, ap, sc, seeds=[1, 2], metrics_only=True, kernel="numpy")
    assert m["kernel"] == "numba"
    assert np.all(np.asarray(ref["heading_max_deg"]) < 25.0)   # a 20 deg turn, not 340
    for k in EXACT:
        np.testing.assert_array_equal(np.asarray(m[k]), np.asarray(ref[k]), err_msg=k)
