"""Reproduce Borkowski, "Adaptive ship course-keeping system" (§3, Fig. 3): FL adaptive alone
versus the hybrid (knowledge base + FL + switching) on 90 deg to starboard then 90 deg to port.

The paper's "real object", de Wit & Oppe's model, is not available; the Mariner 3-DOF model
stands in for it (docs/borkowski.md).  The knowledge base is built once beforehand from an
RBF model fitted to an open-loop random-step trial of the ship (the controller does not know
the ship's equations), and both autopilots start from the same FL tuning and adaptive state.

``run(out_dir, quick=False)`` writes ``report.md``, ``fig3.png`` and ``results.json``.
"""
from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..engine import Scenario, simulate
from ..kb.autopilots import default_reference
from ..kb.factories import make_fl_adaptive, make_kb_hybrid
from ..kb.region import KnowledgeBase
from ..kb.switching import KB
from ..kb.tables import Grid, build_tables
from ..kb.trial import identified_model
from ..metrics import REVERSAL_DEG, _reversals, compute_metrics
from ..models import get_ship
from ..models.base import Env, ShipModel
from ..ops import SCALAR
from ..reference import ReferenceModel3
from ..rng import stream
from ..sensors import Sensor
from ..steering import SteeringGear
from ..units import DEG, wrap_pi
from . import borkowski_adapt, borkowski_fl
from .borkowski_report import _report
from .borkowski_targets import (  # noqa: F401  (re-exported: importable here as before)
    BANDS,
    FL_BEST,
    FL_OVERSHOOT_MAX_DEG,
    FL_QUICK,
    ON_COURSE_S,
    PAPER_RANGE_PCT,
    TARGET_GAIN_PCT,
    TARGET_OFFSET_DEG,
    TARGET_REV,
    TARGET_TRAVEL_X,
    _improvement,
    _pair,
)
from .progress import stages

#: readings of the decision rule, as rows of the report: (name, hybrid options, grid override
#: (None: the default), why the default departs from it).  The first is the default, the next
#: two are the ones the --quick run keeps.
READINGS: tuple[tuple[str, dict[str, Any], dict[str, Any] | None, str], ...] = (
    ("default of this version", {}, None, ""),
    ("paper-literal: literal J + literal K* + literal hand-over, eq (3) orders, no integral",
     {"j_mode": "literal", "kstar": "literal", "fl_progress": "measured", "orders": "relative",
      "integral": False}, None,
     "each part's reason is on its own row below"),
    ("previous default: look-ahead J (λ = 0.5), eq (3) orders, no integral, cube \\|e\\| ≤ 30°, "
     "\\|r\\| ≤ 1°/s",
     {"j_mode": "lookahead", "orders": "relative", "integral": False},
     {"e_max": 30 * DEG, "r_max": 1.0 * DEG},
     "J pulls δ toward 0 and 2.5° steps cannot hold the ship's neutral rudder: it cycles "
     "around it; the FL turns the ship until 30° off course"),
    ("J literal (ψ′² + λ(r/δ̇max)²δ′²)", {"j_mode": "literal"}, None,
     "one step ahead only and weighing δ, not its change: hovers off course"),
    ("J without the yaw acceleration of the held rudder (heading ahead e′ + τr′ only, "
     "τ = 20 s: issue 9's first fix)",
     {"accel": False, "tau": 20.0}, None,
     "the rudder becomes the sum of past e + τr, not damped by the yaw rate: a slow swing on "
     "course after each alteration (more reversals) and, with 0.5° gyro noise, a weave"),
    ("J look-ahead, λ on δ′ (not its change)", {"j_mode": "lookahead"}, None,
     "pulls the rudder toward 0 instead of the rudder the ship needs"),
    ("fine orders in 0.1° steps (the previous default)", {"fine_step": 0.1 * DEG}, None,
     "corrects a slowly decaying error on course by 0.1° pulses, one period out and one back: "
     "micro-reversals (issue 18)"),
    ("orders of eq (3) only (2.5° steps)", {"orders": "relative"}, None,
     "no order holds the neutral rudder: the KB alternates around it"),
    ("K* literal (count of the second-step minimum)", {"kstar": "literal"}, None,
     "counts the second-step decisions at the minimum of their own vector, which need not "
     "lower the index"),
    ("hand-over literal (measured index drops under FL)", {"fl_progress": "measured"}, None,
     "with the whole-circle cube the measured index falls under FL from the start and this "
     "reading costs nothing; with a cube of \\|e\\| ≤ 30° the FL lowered it too slowly to "
     "hand over before it had settled"),
    ("no integral action", {"integral": False}, None,
     "the KB's model's neutral rudder is not the ship's: a standing offset"),
    ("cube \\|e\\| ≤ 30° (FL turns until 30° off course)", {}, {"e_max": 30 * DEG},
     "the FL's preset turn rate sets the time to the band: no faster than a well-tuned FL"),
)


class WaveYaw:
    """Wave-like yaw disturbance: a 2nd-order forming filter driven by white noise
    (Borkowski, *Algorithms* 2018, symbol list), applied as an equivalent rudder angle.

    Parameters
    ----------
    sigma : rad
        Standard deviation of the equivalent rudder angle.
    omega0 : rad/s
        Peak frequency of the filter.
    zeta : -
        Damping of the filter.
    """

    def __init__(self, sigma: float = 1.0 * DEG, omega0: float = 0.5, zeta: float = 0.1):
        self.sigma, self.omega0, self.zeta = float(sigma), float(omega0), float(zeta)

    def reset(self, seeds: Any, dt: float, n_steps: int) -> None:
        seed = int(np.atleast_1d(seeds)[0])
        w = stream(seed, "wave-yaw").standard_normal(n_steps + 1)
        x = v = 0.0
        out = np.empty(n_steps + 1)
        w0, z = self.omega0, self.zeta
        for k in range(n_steps + 1):
            out[k] = x
            a = -2 * z * w0 * v - w0 * w0 * x + w0 * w0 * w[k] / math.sqrt(dt)
            v += dt * a
            x += dt * v
        out *= self.sigma / (np.std(out) + 1e-30)
        self._d = out

    def env(self, k: int, t: float) -> Env:
        return Env(delta_w=float(self._d[k]))


def _scenario(gear, duration=1600.0, t2=800.0, **kw):
    return Scenario(duration=duration, dt=0.2, course_changes=((0.0, 90 * DEG), (t2, 0.0)),
                    steering=gear, **kw)


def _metrics(res, t2=800.0):
    """Per alteration: settling time per band, overshoot; and run-level rudder figures."""
    legs: dict = {}
    for key, band in BANDS:
        m = compute_metrics(res, band)
        for i, lg in enumerate(m["legs"]):
            legs.setdefault(i, {"t0_s": lg["t0_s"], "settling_s": {},
                                "overshoot_deg": lg["overshoot_deg"]})
            legs[i]["settling_s"][key] = lg["settling_s"]
    m1 = compute_metrics(res, 1.0 * DEG)
    t = res.t
    e = wrap_pi(res["psi"] - res["psi_set"])
    lam = 0.1
    dtt = np.diff(t)
    f = e * e + lam * res["delta"] ** 2
    koyama = float(np.sum(0.5 * (f[1:] + f[:-1]) * dtt))
    out = {"legs": [legs[i] for i in sorted(legs)], "rudder_max_deg": m1["rudder_max_deg"],
           "rudder_travel_deg": m1["rudder_travel_deg"], "rudder_reversals": m1["rudder_reversals"],
           "koyama": koyama}
    if "ap.mode_kb" in res:
        out["kb_share"] = float(np.mean(res["ap.mode_kb"]))
    return out


def _on_course(res, span=ON_COURSE_S):
    """Rudder travel (deg) and reversals (changes of direction by more than REVERSAL_DEG) in the
    on-course window ``span``."""
    d = res["delta"][(res.t > span[0]) & (res.t <= span[1])]
    x0 = float(d[0])
    n = _reversals((0, x0, x0, x0, 0), (float(x) for x in d[1:]), REVERSAL_DEG * DEG, SCALAR)[4]
    return float(np.sum(np.abs(np.diff(d)))) / DEG, int(n)


def _row(res):
    """The figures of one run for the readings and baseline tables (with the continuous
    measures of :func:`~coursekeeper.reproduce.borkowski_fl.measures`)."""
    m = _metrics(res)
    travel, rev = _on_course(res)
    c = borkowski_fl.measures(res, float(res["u"][0]))
    return {"settling_s": [lg["settling_s"] for lg in m["legs"]],
            "overshoot_deg": max(lg["overshoot_deg"] for lg in m["legs"]),
            "rudder_travel_deg": m["rudder_travel_deg"], "rudder_reversals": m["rudder_reversals"],
            "reversals": c["reversals"], "iae_deg_s": [lg["iae_deg_s"] for lg in c["legs"]],
            "dT_s": [lg["dT_s"] for lg in c["legs"]],
            "on_course_travel_deg": travel, "on_course_reversals": rev,
            "offset_deg": _offsets(res), "kb_share": m.get("kb_share")}


def _targets(hy, fl):
    """Issue 9's targets of the hybrid row ``hy`` against the FL row ``fl``."""
    gains = [_improvement(f["1deg"], h["1deg"]) for f, h in zip(fl["settling_s"], hy["settling_s"])]
    a, b = TARGET_REV
    off = max(abs(x) for x in hy["offset_deg"])
    return [
        {"target": f"≥ {TARGET_GAIN_PCT:g} % faster to the 1° band (stbd / port)",
         "measured": _pair(gains) + " %", "met": all(g >= TARGET_GAIN_PCT for g in gains)},
        {"target": f"rudder travel ≤ {TARGET_TRAVEL_X:g} × FL's",
         "measured": f"{hy['rudder_travel_deg']:.1f}° vs {TARGET_TRAVEL_X:g} × "
                     f"{fl['rudder_travel_deg']:.1f}° = "
                     f"{TARGET_TRAVEL_X * fl['rudder_travel_deg']:.1f}°",
         "met": hy["rudder_travel_deg"] <= TARGET_TRAVEL_X * fl["rudder_travel_deg"]},
        *({"target": f"reversals at {th}° ≤ {a:g} × FL's + {b:g}",
           "measured": f"{hy['reversals'][th]} vs {a:g} × {fl['reversals'][th]} + {b:g} = "
                       f"{a * fl['reversals'][th] + b:g}",
           "met": hy["reversals"][th] <= a * fl["reversals"][th] + b} for th in ("0.05", "0.5")),
        {"target": f"\\|offset\\| on course ≤ {TARGET_OFFSET_DEG:g}° (stbd / port legs)",
         "measured": _pair(hy["offset_deg"], 3) + "°", "met": off <= TARGET_OFFSET_DEG},
    ]


def _fl_setting_opts(s: dict) -> dict:
    """FL options of a setting of :data:`borkowski_fl.AXES` (degrees in the names)."""
    return {"ref": ReferenceModel3(omega=s["omega_d"], zeta=s["zeta"],
                                   r_max=s["r_max_deg_s"] * DEG, a_max=s["a_max_deg_s2"] * DEG)}


def _baseline(ship, gear, kb, prior, sc, quick):
    """The fair baseline: search the FL's reference model (borkowski_fl.search) for the fastest
    setting to the 1 deg band whose overshoot stays within FL_OVERSHOOT_MAX_DEG, run the hybrid
    with that same FL."""
    def run_fl(s):
        return run_fl_on(ship, gear, s, sc)

    if quick:
        rows = [{**s, **run_fl(s)} for s in FL_QUICK]
        best = min(rows, key=lambda x: borkowski_fl.score(x, FL_OVERSHOOT_MAX_DEG))
        found: dict = {"rows": rows, "best": best, "path": [], "edges": [], "interior": None,
                 "neighbours": []}
    else:
        found = borkowski_fl.search(run_fl, FL_OVERSHOOT_MAX_DEG)
        best = found["best"]
    ap = make_kb_hybrid(ship, {"gear": gear, "kb": kb, "model": prior, **_fl_setting_opts(best)})
    hy = _row(simulate(ship, ap, sc))
    disturbed = []
    for name, sc_d in (() if quick else _disturbed(gear)):
        fl_d = run_fl_on(ship, gear, best, sc_d)
        hy_d = _row(simulate(ship, make_kb_hybrid(
            ship, {"gear": gear, "kb": kb, "model": prior, **_fl_setting_opts(best)}), sc_d))
        disturbed.append({"name": name, "fl": fl_d, "hybrid": hy_d})
    return {**found, "hybrid": hy, "targets": _targets(hy, best), "disturbed": disturbed}


def _disturbed(gear):
    """The scenarios of the disturbed comparison of the tuned FL and the hybrid."""
    return (("sensor noise (gyro 0.1°, rate 0.01°/s rms)",
             _scenario(gear, heading_sensor=Sensor(sigma=0.1 * DEG),
                       rate_sensor=Sensor(sigma=0.01 * DEG))),
            ("wave-like yaw disturbance (1° rms equivalent rudder)",
             _scenario(gear, disturbance=WaveYaw(1.0 * DEG))))


def run_fl_on(ship: ShipModel, gear: SteeringGear, setting: dict,
              sc: Scenario) -> dict:
    """The row of the FL with the reference model ``setting`` on scenario ``sc``."""
    return _row(simulate(ship, make_fl_adaptive(ship, {"gear": gear,
                                                       **_fl_setting_opts(setting)}), sc))


def _readings(ship, gear, grid, kb, prior, fl_opts, sc, hy_res, quick):
    """The rows of READINGS (the first is the main run ``hy_res``)."""
    rows = []
    for name, opts, g_over, why in (READINGS[:3] if quick else READINGS):
        if not opts and g_over is None:
            res = hy_res
        else:
            kb_r = kb if g_over is None else KnowledgeBase.build(
                build_tables(prior, dataclasses.replace(grid, **g_over), gear), {})
            res = simulate(ship, make_kb_hybrid(ship, {"gear": gear, "kb": kb_r, "model": prior,
                                                       **fl_opts, **opts}), sc)
        rows.append({"name": name, "options": {k: v for k, v in opts.items()},
                     "grid": {k: v / DEG for k, v in (g_over or {}).items()}, "why": why,
                     **_row(res)})
    return rows


def _offsets(res, ends=(800.0, 1600.0), span=200.0):
    """Standing offset of each leg, deg: mean heading error over the last ``span`` s before each
    end, the sample of the set-course change itself excluded (it reads 90 deg off course)."""
    e = wrap_pi(res["psi"] - res["psi_set"])
    return [float(np.mean(e[(res.t > t1 - span) & (res.t < t1 - 1e-9)])) / DEG for t1 in ends]


def _compare(ship, gear, kb, prior, fl_opts, hy_opts, sc, fl_res=None):
    if fl_res is None:
        fl_res = simulate(ship, make_fl_adaptive(ship, {"gear": gear, **fl_opts}), sc)
    ap = make_kb_hybrid(ship, {"gear": gear, "kb": kb, "model": prior, **fl_opts, **hy_opts})
    hy_res = simulate(ship, ap, sc)
    mf, mh = _metrics(fl_res), _metrics(hy_res)
    alts = []
    for lf, lh, name in zip(mf["legs"], mh["legs"], ("90 deg to starboard", "90 deg to port")):
        alts.append({
            "name": name, "t0_s": lf["t0_s"],
            "settling_s": {"fl": lf["settling_s"], "hybrid": lh["settling_s"]},
            "improvement_pct": {k: _improvement(lf["settling_s"][k], lh["settling_s"][k])
                                for k, _ in BANDS},
            "overshoot_deg": {"fl": lf["overshoot_deg"], "hybrid": lh["overshoot_deg"]},
        })
    summ = {"fl": {k: v for k, v in mf.items() if k != "legs"},
            "hybrid": {k: v for k, v in mh.items() if k != "legs"}}
    summ["hybrid"]["rebuilds"] = ap.rebuilds
    summ["hybrid"]["switches"] = len(ap.switch_log)
    summ["hybrid"]["rebuild_s"] = ap.rebuild_s
    return alts, summ, fl_res, hy_res, ap


def _fig3(fl_res, hy_res, ap, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(12, 9))
    ax1 = fig.add_subplot(3, 2, (1, 5))
    for res, ls, lab in ((hy_res, "-", "hybrid (KB + FL)"), (fl_res, "--", "FL adaptive")):
        ax1.plot(res["y"] / 1000, res["x"] / 1000, ls,
                 color="k" if ls == "-" else "tab:red", label=lab)
    ax1.set_xlabel("east y [km]")
    ax1.set_ylabel("north x [km]")
    ax1.set_aspect("equal", "box")
    ax1.set_title("Trajectories (90° to starboard at 0 s, back to 0° at 800 s)")
    ax1.legend(loc="center right")
    ax1.grid(alpha=0.3)
    axes = [fig.add_subplot(3, 2, 2)]
    axes.append(fig.add_subplot(3, 2, 4, sharex=axes[0]))
    for ax, lim, title in ((axes[0], None, "Off-course deviation"),
                           (axes[1], 2.0, "Off-course deviation, zoom (±1° and ±0.5° bands)")):
        for res, ls, col in ((hy_res, "-", "k"), (fl_res, "--", "tab:red")):
            ax.plot(res.t, wrap_pi(res["psi"] - res["psi_set"]) / DEG, ls, color=col)
        if lim:
            ax.axhspan(-1, 1, color="tab:green", alpha=0.10, lw=0)
            ax.axhspan(-0.5, 0.5, color="tab:green", alpha=0.15, lw=0)
            ax.set_ylim(-lim, lim)
        ax.set_ylabel("ψ − ψ_set [°]")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    ax3 = fig.add_subplot(3, 2, 6, sharex=axes[0])
    ax3.plot(hy_res.t, hy_res["delta"] / DEG, "-", color="k", lw=0.8, label="hybrid")
    ax3.plot(fl_res.t, fl_res["delta"] / DEG, "--", color="tab:red", label="FL")
    kb = hy_res["ap.mode_kb"] > 0.5
    ax3.fill_between(hy_res.t, -36, 36, where=kb, color="tab:blue", alpha=0.12, lw=0,
                     label="hybrid in KB mode")
    ax3.set_ylim(-36, 36)
    ax3.set_xlabel("t [s]")
    ax3.set_ylabel("rudder δ [°]")
    ax3.legend(loc="lower right", fontsize=8)
    ax3.grid(alpha=0.3)
    fig.suptitle("Borkowski Fig. 3 reproduced on the Mariner stand-in (solid: hybrid, dashed: FL)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(out_dir: str | Path, quick: bool = False,
        clock: Callable[[], float] = time.perf_counter,
        progress: Callable[[str], Any] | None = None) -> dict:
    """Run the experiment; write ``report.md``, ``fig3.png``, ``results.json`` into ``out_dir``.

    ``progress``: optional callable taking one line of text, called as each stage starts
    (the CLI prints these lines on stderr).
    """
    from ..results import write_json
    stage = stages(progress, 3 if quick else 4, clock)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ship = get_ship("mariner")
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    stage("identify the Mariner from a 1200 s random-step trial, build the knowledge base")
    t0 = clock()
    prior = identified_model(ship, gear, seed=0)
    grid = Grid(delta_max=gear.delta_max)
    kb = KnowledgeBase.build(build_tables(prior, grid, gear, source="trial fit"),
                             {"ship": "mariner"})
    prep_s = clock() - t0
    sc = _scenario(gear)
    fl_opts = {"ref": default_reference()}
    stage("main experiment: FL and hybrid, 90° to starboard and back (1600 s each)")
    alts, summ, fl_res, hy_res, ap = _compare(ship, gear, kb, prior, fl_opts, {}, sc)
    _fig3(fl_res, hy_res, ap, out / "fig3.png")
    e_hy = wrap_pi(hy_res["psi"] - hy_res["psi_set"])
    handover = [abs(float(e_hy[int(round(t / sc.dt))])) / DEG
                for t, mode, *_ in ap.switch_log if mode == KB]
    offset = {who: _offsets(r) for who, r in (("fl", fl_res), ("hybrid", hy_res))}
    n_fl = f"{len(FL_QUICK) + 2}" if quick else "about 270"
    n_hy = (2 if quick else 8) + (3 if quick else len(READINGS))     # variants, readings (-1), best
    stage(f"robustness, readings and the fair baseline ({n_hy} runs of the hybrid, "
          f"{n_fl} of the FL)")
    ctx = (ship, gear, grid, kb, prior, fl_opts, sc, fl_res)
    variants = _variants(ctx, quick)
    readings = _readings(ship, gear, grid, kb, prior, fl_opts, sc, hy_res, quick)
    baseline = _baseline(ship, gear, kb, prior, sc, quick)
    paper_like = {"fl": _row(fl_res), "hybrid": readings[0]}
    paper_like["targets"] = _targets(paper_like["hybrid"], paper_like["fl"])
    if not quick:
        variants += _variants(ctx, quick, late=True)
    sweep = [] if quick else _sweep(ctx, stage, clock)
    res = {
        "paper": "Borkowski, Adaptive ship course-keeping system",
        "ship": "mariner",
        "stand_in": ("de Wit-Oppe model unavailable; Mariner 3-DOF (Chislett & Strom-Tejsen 1965) "
                     "stands in"),
        "gear": {"delta_max_deg": 35.0, "delta_rate_max_deg_s": 2.5, "T_delta_s": 1.0},
        "quick": bool(quick),
        "kb": kb.summary(),
        "prep_s": prep_s,
        "alterations": alts,
        "summary": summ,
        "mean_improvement_pct": {k: float(np.mean([a["improvement_pct"][k] for a in alts]))
                                 for k, _ in BANDS},
        "handover_to_kb_error_deg": handover,
        "offset_last_200s_deg": offset,
        "paper_range_pct": list(PAPER_RANGE_PCT),
        "variants": variants,
        "readings": readings,
        "baseline": baseline,
        "paper_like": paper_like,
        "sweep": sweep,
        "prior_steady_rate_deg_s": {str(d): prior.steady_rate(d * DEG) / DEG
                                    for d in (5, 10, 20, 35)},
    }
    write_json(out / "results.json", res)
    (out / "report.md").write_text(_report(res))
    if not quick:
        borkowski_adapt.extend(out, res, gear, prior, fl_opts, progress)
    return res


def _variants(ctx, quick: bool, late: bool = False) -> list:
    """The hybrid's variant rows on the main scenario's FL run: robustness (noise, a wave-like
    disturbance) and, full run only, the mismatched initial models; with ``late`` the full
    run's J-candidate and switching variants instead."""
    ship, gear, grid, kb, prior, fl_opts, sc, fl_res = ctx
    variants: list = []

    def variant(name, **kw):
        sc_v = kw.pop("sc", sc)
        kb_v = kw.pop("kb", kb)
        prior_v = kw.pop("prior", prior)
        # the FL run depends only on the scenario and the FL options: reuse the main one
        a, s, *_ = _compare(ship, gear, kb_v, prior_v, fl_opts, kw, sc_v,
                            fl_res if sc_v is sc else None)
        variants.append({"name": name, "alterations": a, "summary": s})

    if late:
        variant("J candidates: K_i = min K only near O_0 (no slack)", j_slack=0)
        variant("simple switching (KB whenever it has a decision)", rule="simple")
        return variants
    noisy = _scenario(gear, heading_sensor=Sensor(sigma=0.1 * DEG),
                      rate_sensor=Sensor(sigma=0.01 * DEG))
    variant("sensor noise (gyro 0.1°, rate 0.01°/s rms)", sc=noisy)
    variant("wave-like yaw disturbance (1° rms equivalent rudder, 0.5 rad/s)",
            sc=_scenario(gear, disturbance=WaveYaw(1.0 * DEG)))
    for fac, lab in (() if quick else ((0.5, "halved"), (2.0, "doubled"))):
        bad = prior.copy()
        bad.b *= fac
        bad.theta *= fac
        kb_bad = KnowledgeBase.build(build_tables(bad, grid, gear, source="mismatched"), {})
        variant(f"mismatched initial model (b and f {lab}), identification on", kb=kb_bad,
                prior=bad)
        variant(f"mismatched initial model (b and f {lab}), identification off", kb=kb_bad,
                prior=bad, identify=False)
    return variants


def _sweep(ctx, stage, clock) -> list:
    """Full run: the hybrid on 3 FL reference models x 5 grids."""
    ship, gear, grid, kb, prior, fl_opts, sc, fl_res = ctx
    grids = {
        "default, dt 2 s": grid,
        "coarse r, δ (dr .05, dd 5, m ±1)": Grid(dr=0.05 * DEG, ddelta=5 * DEG,
                                                 m=(-1, 0, 1), r0=0.1 * DEG),
        "coarse e (de .5, e0 1°)": Grid(de=0.5 * DEG, e0=1.0 * DEG),
        "dt 1 s, dd 2.5 (m ±1)": Grid(dt=1.0, m=(-1, 0, 1)),
        "two cubes (\\|e\\| ≤ 30° at 0.25°, whole circle at 1°)": Grid(e_max=30 * DEG,
                                                                      far_de=1.0 * DEG),
    }
    fl_cache = {0.06: fl_res}     # default_reference() is omega = 0.06
    stage(f"sweep: 3 FL reference models x {len(grids)} grids")
    sweep = []
    for wd in (0.04, 0.06, 0.08):
        for gname, g in grids.items():
            t1 = clock()
            kb_g = KnowledgeBase.build(build_tables(prior, g, gear), {})
            a, s, fr, _, _ = _compare(ship, gear, kb_g, prior,
                                      {"ref": default_reference(omega=wd)},
                                      {}, sc, fl_cache.get(wd))
            fl_cache[wd] = fr
            sweep.append({"omega_d": wd, "grid": gname, "nodes": kb_g.summary()["nodes"],
                          "cube_build_s": kb_g.build_s, "alterations": a,
                          "kb_share": s["hybrid"].get("kb_share"), "wall_s": clock() - t1})
    return sweep


