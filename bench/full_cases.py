"""Full-size versions of the cases the tests run smaller, and the reproductions' wall time.

The test suite must stay under 5 minutes on 2 shared cores, so some of its cases are smaller
than they were (issue 10); each test says what it used to be.  This script runs the former
sizes, prints the figures each test asserts, whether the test's claim holds at that size, and
the wall time of both sizes (on the same machine, in the same run):

* the wave filter against PID and LQG in sea state 5: 900 s (test: 600 s), seeds 1-3, and
  seeds 1-6 (how far the claim depends on the seeds);
* knowledge-base tables from a recorded log: 3000 blocks (test: 1500);
* second-order Nomoto fits of noise-free data with the default 3 passes (tests: 1 pass);
* the tanker's zig-zag and the catalogue's turning circles at dt = 0.1 s (tests: 0.5 s);
* ``reproduce lee`` (full and ``--quick``) and ``reproduce borkowski --quick`` (``--full``
  also runs ``reproduce borkowski`` without ``--quick``, several minutes).

Run: ``.venv/bin/python bench/full_cases.py [--full]``.
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from coursekeeper import maneuvers as M  # noqa: E402
from coursekeeper.identification import fit_nomoto, log_from_result  # noqa: E402
from coursekeeper.models import Nomoto2, SteeringLimits, catalogue, get_ship  # noqa: E402
from coursekeeper.units import DEG  # noqa: E402


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def verdict(ok):
    return "holds" if ok else "DOES NOT HOLD"


def wave_filter():
    from test_wave_filter import wave_filter_comparison

    for dur, seeds in ((600.0, (1, 2, 3)), (900.0, (1, 2, 3)), (900.0, (1, 2, 3, 4, 5, 6))):
        out, s = timed(lambda dur=dur, seeds=seeds: wave_filter_comparison(dur, seeds))
        wf, lqg, pid = out["wf"], out["lqg"], out["pid"]
        h = wf["heading_rms_deg"] / min(lqg["heading_rms_deg"], pid["heading_rms_deg"])
        a = wf["rudder_travel_deg"] / lqg["rudder_travel_deg"]
        b = wf["rudder_travel_deg"] / pid["rudder_travel_deg"]
        print(f"wave filter, {dur:.0f} s, seeds {seeds}: heading {h:.3f} (< 1.5), travel "
              f"{a:.3f} x LQG (< 0.3), {b:.3f} x PID (< 0.1): "
              f"{verdict(h < 1.5 and a < 0.3 and b < 0.1)}; {s:.1f} s")


def log_tables():
    from test_kb_tables_region import inner_unvisited
    from test_kb_tables_region import log_tables as make

    for n in (1500, 3000):
        (tb, loose, ref), s = timed(lambda n=n: make(n))
        have = tb.log_count > 0
        inner = inner_unvisited(tb)
        err = np.max(np.abs(tb.R[inner] - ref.R[inner])) / DEG
        exact = np.allclose(tb.R[have], ref.R[have], atol=1e-12)
        print(f"tables from a log, {n} blocks: {have.sum()} exact bins (> 50), visited bins "
              f"equal the model's: {exact}, fill error {err:.4f} deg (< 0.02): "
              f"{verdict(have.sum() > 50 and exact and err < 0.02)}; {s:.1f} s")


def nomoto_passes():
    first = log_from_result(M.zigzag(get_ship("fuji1"), 20 * DEG).result)
    s_u = Nomoto2("unstable", K=-0.1, T1=-100.0, T2=5.0, T3=8.0, L_m=100.0, U0=8.0,
                  steering=SteeringLimits(35 * DEG, 5 * DEG, 1.0))
    unst = log_from_result(M.zigzag(s_u, 20 * DEG, 5 * DEG).result)
    for passes in (1, 3):
        fit, s = timed(lambda passes=passes: fit_nomoto(first, 2, passes=passes))
        says = any("the data are first order" in w for w in fit.warnings)
        print(f"order-2 fit of first-order data, {passes} pass(es): T_equiv {fit.T_equiv:.5f} s "
              f"(8 +- 0.1 %), K {fit.K:.6f}, warns 'first order': "
              f"{verdict(says and abs(fit.T_equiv / 8 - 1) < 1e-3)}; {s:.1f} s")
        fit, s = timed(lambda passes=passes: fit_nomoto(unst, 2, passes=passes))
        worst = max(abs(fit[k] / v - 1) for k, v in zip(("K", "T1", "T2", "T3"), s_u.nomoto2()))
        print(f"order-2 fit of a course-unstable ship, {passes} pass(es): worst relative error "
              f"{worst:.2e} (< 0.02): {verdict(worst < 0.02)}; {s:.1f} s")


def coarse_steps():
    for dt in (0.5, 0.1):
        zz, s = timed(lambda dt=dt: M.zigzag(get_ship("tanker"), 10 * DEG, dt=dt))
        print(f"tanker 10/10 zig-zag, dt {dt}: no second overshoot {np.isnan(zz.overshoot2)}, "
              f"IMO fails {not zz.imo['overshoot2_10_10'].passed}; {s:.1f} s")
        t0 = time.perf_counter()
        rows = []
        for c in catalogue():
            ship = get_ship(c["name"])
            tc = M.turning_circle(ship, dt=dt)
            rows.append(f"{c['name']} {tc.advance / ship.L_m:.2f}/"
                        f"{tc.tactical_diameter / ship.L_m:.2f}")
        print(f"turning circles, dt {dt} (advance / tactical diameter in L): {', '.join(rows)}; "
              f"{time.perf_counter() - t0:.1f} s")


def reproductions(full):
    from coursekeeper.reproduce import borkowski, lee

    with tempfile.TemporaryDirectory() as d:
        for name, fn in (("lee --quick", lambda: lee.run(Path(d) / "lq", quick=True)),
                         ("lee", lambda: lee.run(Path(d) / "l")),
                         ("borkowski --quick", lambda: borkowski.run(Path(d) / "bq", quick=True)),
                         *((("borkowski", lambda: borkowski.run(Path(d) / "b")),) if full else ())):
            res, s = timed(fn)
            extra = ""
            if "ideal_linear" in res:
                eq30 = [100 * abs(m["dJ_simulated_s"] / m["dJ_predicted_eq30_s"] - 1)
                        for m in res["ideal_linear"].values() if "dJ_predicted_eq30_s" in m]
                extra = (f": eq 30 on the linear plant within {max(eq30):.2f} % "
                         f"(step {res['readings']['ideal_step_s']:g} s)")
            if "mean_improvement_pct" in res:
                extra = (f": mean improvement {res['mean_improvement_pct']['1deg']:.1f} % "
                         "(1 deg band)")
            print(f"reproduce {name}: {s:.1f} s{extra}")


def main():
    full = "--full" in sys.argv[1:]
    wave_filter()
    log_tables()
    nomoto_passes()
    coarse_steps()
    reproductions(full)


if __name__ == "__main__":
    main()
