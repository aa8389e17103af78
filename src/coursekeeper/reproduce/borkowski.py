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
from .numbers import fmt as _fmt
from .progress import stages

BANDS = (("1deg", 1.0 * DEG), ("0.5deg", 0.5 * DEG))
PAPER_RANGE_PCT = (1.0, 28.0)

#: the FL's reference model of the fair baseline is searched by borkowski_fl.search (full run);
#: --quick runs only the best that search found (on the lattice borkowski_fl.AXES, interior on
#: every axis) and the previous best, the edge of the earlier 12-point sweep
FL_BEST = {"omega_d": 0.07, "r_max_deg_s": 0.8, "a_max_deg_s2": 0.10, "zeta": 1.0}
FL_QUICK = (FL_BEST, borkowski_fl.START)
#: the best FL is the fastest to the 1 deg band whose overshoot stays within this, deg
FL_OVERSHOOT_MAX_DEG = 1.0
#: targets of the hybrid against an FL (issue 9): settling at least this much shorter (%), at
#: most this many times the rudder travel, reversals at most a x FL + b, |offset| at most (deg)
TARGET_GAIN_PCT = 10.0
TARGET_TRAVEL_X = 2.0
TARGET_REV = (3.0, 10.0)
TARGET_OFFSET_DEG = 0.1
#: the on-course window where chatter is counted (s): the last 400 s of the run
ON_COURSE_S = (1200.0, 1600.0)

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


def _improvement(fl, hy):
    if fl is None or hy is None or not np.isfinite(fl) or not np.isfinite(hy) or fl <= 0:
        return float("nan")
    return 100.0 * (fl - hy) / fl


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


def _pair(xs, nd=1):
    """``"a / b"`` of the starboard and port values."""
    return " / ".join(_fmt(x, nd) for x in xs)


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


def _row_cells(x):
    """Table cells of a :func:`_row`: 1 deg and 0.5 deg settling (stbd / port), overshoot,
    int |e| dt and Delta T (stbd / port), travel, reversals at 0.05 / 0.5 deg, on-course travel
    / reversals, offsets."""
    st = x["settling_s"]
    return (f"{_pair([s['1deg'] for s in st])} | {_pair([s['0.5deg'] for s in st])} | "
            f"{_fmt(x['overshoot_deg'], 2)} | {_pair(x['iae_deg_s'], 0)} | "
            f"{_pair(x['dT_s'])} | {_fmt(x['rudder_travel_deg'])} | "
            f"{x['reversals']['0.05']} / {x['reversals']['0.5']} | "
            f"{_fmt(x['on_course_travel_deg'])} / {x['on_course_reversals']} | "
            f"{_pair(x['offset_deg'], 3)}")


_ROW_HEAD = ("1° [s] | 0.5° [s] | overshoot [°] | ∫\\|e\\|dt [° s] | ΔT [s] | travel [°] | "
             "reversals 0.05° / 0.5° | "
             f"on course {ON_COURSE_S[0]:.0f}–{ON_COURSE_S[1]:.0f} s: travel [°] / reversals | "
             "offset [°]")
#: cells of a row (the escaped bars inside a cell do not count)
_N_CELLS = _ROW_HEAD.count("|") - _ROW_HEAD.count("\\|") + 1


def _report_readings(R) -> list:
    L = ["", "## Readings of the decision rule: chatter on course, the paper-literal combination",
         "", "Hybrid runs of the main experiment (paper-like FL for the hand-overs), one row per "
         "reading; the first is the default, every other row changes what it names. Settling and "
         "offsets are starboard / port; a reversal is a change of direction by more than "
         "the threshold (0.05° and 0.5°; on course: 0.5°).", "",
         f"| reading | {_ROW_HEAD} | KB share | why the default departs from it |",
         "|" + "---|" * (_N_CELLS + 3)]
    for x in R["readings"]:
        L.append(f"| {x['name']} | {_row_cells(x)} | {100 * (x['kb_share'] or 0):.0f} % | "
                 f"{x['why'] or '—'} |")
    fl = R["paper_like"]["fl"]
    L.append(f"| *FL alone (paper-like)* | {_row_cells(fl)} | 0 % | |")
    if R["quick"]:
        L += ["", "*(quick mode: the default, the paper-literal combination and the previous "
              "default only; run without `--quick` for each reading alone.)*"]
    return L + [""]


def _report_targets(T) -> list:
    L = ["| target | measured | met |", "|---|---|---|"]
    return L + [f"| {t['target']} | {t['measured']} | {'yes' if t['met'] else '**no**'} |"
                for t in T]


def _setting(x) -> str:
    return (f"{x['omega_d']:g} | {x['r_max_deg_s']:g} | {x['a_max_deg_s2']:g} | "
            f"{x['zeta']:g}")


def _gain_words(hy, fl, who) -> str:
    """What the hybrid gains or loses against the FL row ``fl``, in the measured numbers."""
    def pct(k, band=None):
        if band:
            v = [_improvement(f[band], h[band]) for f, h in zip(fl[k], hy[k])]
        else:
            v = [_improvement(f, h) for f, h in zip(fl[k], hy[k])]
        return _pair(v) + " %"
    return (f"Against {who}, the hybrid is {pct('settling_s', '1deg')} faster to the 1° band "
            f"and {pct('settling_s', '0.5deg')} to the 0.5° band (stbd / port; negative: "
            f"slower, or larger); ∫\\|e\\|dt {pct('iae_deg_s')} smaller, ΔT {pct('dT_s')} smaller "
            f"({_pair(hy['dT_s'])} s against {_pair(fl['dT_s'])} s lost per alteration); "
            f"it uses {_fmt(hy['rudder_travel_deg'])}° of rudder travel against "
            f"{_fmt(fl['rudder_travel_deg'])}° and makes {hy['reversals']['0.05']} / "
            f"{hy['reversals']['0.5']} reversals at 0.05° / 0.5° against "
            f"{fl['reversals']['0.05']} / {fl['reversals']['0.5']}; overshoot "
            f"{_fmt(hy['overshoot_deg'], 2)}° against {_fmt(fl['overshoot_deg'], 2)}°.")


def _verdict(hy, fl, hy_p, fl_p) -> str:
    """One sentence from the measured gains in the 1 deg band against the tuned and the slow FL."""
    def g(h, f):
        return [_improvement(a["1deg"], b["1deg"])
                for a, b in zip(f["settling_s"], h["settling_s"])]
    tuned, slow = g(hy, fl), g(hy_p, fl_p)
    lo, hi = min(tuned), max(tuned)
    if hi < 0:
        t = f"slower than the tuned FL in both alterations ({_pair(tuned)} %)"
    elif lo < 0:
        t = (f"faster than the tuned FL in one alteration and slower in the other "
             f"({_pair(tuned)} %)")
    else:
        t = f"faster than the tuned FL by {_pair(tuned)} %"
    return (f"So in the 1° band the hybrid is {t}, against {_pair(slow)} % over the paper-like "
            "slow FL: the gain of the paper's kind is a gain over a slow FL's reference model; "
            "an FL whose reference model is tuned to the ship takes most of it.")


def _half_degree_words(B) -> list:
    """The hybrid against the FL run that is fastest to the 0.5 deg band (overshoot <= 1 deg)."""
    L: list = []
    ok = [x for x in B["rows"] if x["overshoot_deg"] <= FL_OVERSHOOT_MAX_DEG
          and all(s_["0.5deg"] is not None and np.isfinite(s_["0.5deg"])
                  for s_ in x["settling_s"])]
    if ok:
        b05 = min(ok, key=lambda x: float(np.mean([s_["0.5deg"] for s_ in x["settling_s"]])))
        g05 = [_improvement(f["0.5deg"], h["0.5deg"])
               for f, h in zip(b05["settling_s"], B["hybrid"]["settling_s"])]
        L += [f"- Judged by the 0.5° band instead, the fastest FL run ({_setting(b05)}".replace(
            " | ", ", ") + f") takes {_pair([s_['0.5deg'] for s_ in b05['settling_s']])} s "
              f"(1° band {_pair([s_['1deg'] for s_ in b05['settling_s']])} s, overshoot "
              f"{_fmt(b05['overshoot_deg'], 2)}°): the hybrid with the 1°-band FL is "
              f"{_pair(g05)} % faster to the 0.5° band than it (negative: slower)."]
    return L


def _disturbed_words(B) -> list:
    """The tuned FL and the hybrid under sensor noise and the wave-like disturbance."""
    L: list = []
    if B.get("disturbed"):
        L += ["", "**Disturbed**: the tuned FL and the hybrid with it on the same scenario with "
              "a disturbance (the rows' columns as above):", "", f"| scenario | {_ROW_HEAD} |",
              "|" + "---|" * (_N_CELLS + 1)]
        for d in B["disturbed"]:
            for who in ("fl", "hybrid"):
                L.append(f"| {d['name']}, {'tuned FL' if who == 'fl' else 'hybrid'} | "
                         f"{_row_cells(d[who])} |")
        L += ["", "Rudder activity under a disturbance (the KB decides every 2 s on an "
              "observer's estimate, the FL every 0.2 s on the measurement): " + "; ".join(
                  f"{d['name'].split(' (')[0]}: {d['hybrid']['reversals']['0.05']} against "
                  f"{d['fl']['reversals']['0.05']} reversals at 0.05°, "
                  f"{_fmt(d['hybrid']['rudder_travel_deg'])}° against "
                  f"{_fmt(d['fl']['rudder_travel_deg'])}° of travel" for d in B["disturbed"])
              + "."]
    return L


def _report_baseline(R) -> list:
    from .borkowski_fl import AXES, BOUNDS, score
    B = R["baseline"]
    b = B["best"]
    head = f"| ω_d [rad/s] | r_max [°/s] | a_max [°/s²] | ζ | {_ROW_HEAD} |"
    sep = "|" + "---|" * (4 + _N_CELLS)
    axes = "; ".join(f"{k} {v[0]:g}…{v[-1]:g} ({len(v)} values)" for k, v in AXES.items())
    L = ["## A fair baseline: the FL at its best", "",
         "The FL's reference model (ω_d, the preset turn rate r_max, the acceleration limit "
         "a_max, the damping ζ) searched on a lattice (" + axes + "): from the previous best "
         "(ω_d 0.10, r_max 0.6°/s, a_max 0.05°/s², ζ 1, the edge of the earlier 12-point sweep) "
         "every point of the 3⁴ neighbourhood is run, the search moves to the best and stops "
         "when the best is the centre of its own neighbourhood. The best is the fastest to the "
         f"1° band (mean of both alterations) whose overshoot stays ≤ {FL_OVERSHOOT_MAX_DEG:g}°. "
         "∫\\|e\\|dt and ΔT are per alteration (stbd / port); ΔT = T_leg − d/U0, d the "
         "distance made good along the new course, is Lee's travel-time increase (eq 13) in "
         "made-good form, finite through the 90° start of an alteration; reversals count "
         "changes of direction by more than 0.05° and 0.5°."]
    if R["quick"]:
        L += ["", "*(quick mode: only the best of the full search and the previous best are "
              "run; run without `--quick` for the search.)*"]
    else:
        n = len(B["rows"])
        if B["interior"]:
            where = ("**interior on every axis**: each one-axis neighbour (rows below) is "
                     "slower or overshoots more than 1°")
        else:
            where = "on the edge of the lattice: " + "; ".join(
                f"{ax} at its {end} end — {BOUNDS[(ax, end)]}" for ax, end in B["edges"])
        L += ["", f"{n} settings run in {len(B['path'])} steps; the best is {where}."]
    L += ["", head, sep]
    shown = []
    if not R["quick"]:
        ranked = sorted(B["rows"], key=lambda x: score(x, FL_OVERSHOOT_MAX_DEG))
        shown = [("best", b)] + [("one-axis neighbour", x) for x in B["neighbours"]] + [
            (f"rank {i + 1}", x) for i, x in enumerate(ranked[:8]) if x is not b]
    else:
        shown = [("best" if x is b else "", x) for x in B["rows"]]
    for tag, x in shown:
        mark = f" *({tag})*" if tag else ""
        L.append(f"| {x['omega_d']:g}{mark} | {x['r_max_deg_s']:g} | {x['a_max_deg_s2']:g} | "
                 f"{x['zeta']:g} | {_row_cells(x)} |")
    P = R["paper_like"]
    L.append(f"| *FL paper-like (0.06, 0.5, 0.05, 1)* | | | | {_row_cells(P['fl'])} |")
    L.append(f"| *hybrid with the best FL* | | | | {_row_cells(B['hybrid'])} |")
    L.append(f"| *hybrid with the paper-like FL* | | | | {_row_cells(P['hybrid'])} |")
    L += ["", "**What the hybrid gains or loses**, from the rows above:", "",
          "- " + _gain_words(B["hybrid"], b, "the tuned FL (" + _setting(b).replace(" | ", ", ")
                             + ")"),
          "- " + _gain_words(P["hybrid"], P["fl"], "the paper-like slow FL"),
          "- " + _verdict(B["hybrid"], b, P["hybrid"], P["fl"])]
    L += _half_degree_words(B) + _disturbed_words(B)
    L += ["", f"**Targets against the best FL** ({_setting(b).replace(' | ', ', ')}; the "
          "hybrid with that same FL):", ""]
    L += _report_targets(B["targets"])
    L += ["", "**The same targets against the paper-like slow FL** (ω_d = 0.06 rad/s, r_max = "
          "0.5°/s; the main experiment):", ""]
    L += _report_targets(P["targets"])
    return L


def _report(R) -> str:
    L = (_report_head(R) + _report_settling(R) + _report_variants(R) + _report_readings(R)
         + _report_baseline(R) + [""] + _report_sweep(R) + _report_differs(R))
    return "\n".join(L) + "\n"


def _report_head(R) -> list:
    """Title, the stand-in and the set-up."""
    L: list = []
    L += ["# Borkowski, *Adaptive ship course-keeping system* — reproduction", ""]
    L += ["**The paper's real object, de Wit & Oppe's ship model, is not available** (its "
          "equations and coefficients were not found). The **Mariner 3-DOF nonlinear model** "
          "(Chislett & Strøm-Tejsen 1965, 160.9 m, 15 kn) stands in for it, with a steering gear "
          "of 35°, 2.5°/s (just above the SOLAS minimum), T_δ = 1 s. The paper's other parameters "
          "(grids, gains, refs [7, 14]) are not given; ours are listed in `docs/borkowski.md`. "
          "Numbers below are therefore *our system on our ship*, to be compared with the paper in "
          "kind, not digit by digit.", ""]
    L += ["## Set-up", "",
          "- Knowledge base built **once beforehand** from an RBF model `r' = θᵀξ(r) + bδ` "
          "fitted to a 1200 s open-loop random-step rudder trial of the Mariner (the controller "
          "never sees the ship's equations). Steady turn rates of that fitted model at 5/10/20/35° "
          "rudder: " + ", ".join(f"{v:.2f}" if np.isfinite(v) else "none below 2"
                                 for v in R["prior_steady_rate_deg_s"].values()) +
          " °/s (the Mariner itself: 0.42, 0.51, 0.59, 0.62 °/s): the 1-DOF fit is poor above 20° "
          "— the KB's model is imperfect, as it would be at sea.",
          f"- Region cube {R['kb']['shape']} = {R['kb']['nodes']} nodes, "
          f"k_max = {R['kb']['k_max']}, finite fraction {R['kb']['finite_fraction']:.3f}, "
          f"built in {1000 * R['kb']['build_s']:.0f} ms.",
          "- Both runs: identical FL (ω_n = 0.05 rad/s, ζ = 1, Γ = 1e-3, γ_b = 1e-4, "
          "b̂(0) = 0.002 s⁻², θ̂(0) = 0), identical reference model (ω_d = 0.06 rad/s, ζ = 1, "
          "r_max = 0.5°/s, a_max = 0.05°/s²), plant step 0.2 s, KB period 2 s, "
          "switching counters 5/5.",
          "- Scenario: 1600 s; ψ_set = 90° at t = 0 (starboard), 0° at t = 800 s (port).", ""]
    return L


def _report_settling(R) -> list:
    """The main experiment: settling, overshoot, rudder, Fig. 3."""
    L: list = []
    A = R["alterations"]
    S = R["summary"]
    L += ["## Settling on the new course", "",
          "| alteration | band | FL [s] | hybrid [s] | hybrid shorter by |",
          "|---|---|---|---|---|"]
    for a in A:
        for k, _ in BANDS:
            L.append(f"| {a['name']} | {k.replace('deg', '°')} | "
                     f"{_fmt(a['settling_s']['fl'][k])} | "
                     f"{_fmt(a['settling_s']['hybrid'][k])} | {_fmt(a['improvement_pct'][k])} % |")
    mi = R["mean_improvement_pct"]
    L += ["", f"Mean improvement: **{_fmt(mi['1deg'])} %** in the 1° band, "
          f"**{_fmt(mi['0.5deg'])} %** in the 0.5° band. The paper reports 1–28 % shorter "
          "settling for its hybrid; ours lands "
          + ("inside" if PAPER_RANGE_PCT[0] <= mi["1deg"] <= PAPER_RANGE_PCT[1] else "outside")
          + " that range in the 1° band.", ""]
    L += ["| | FL | hybrid |", "|---|---|---|"]
    for a in A:
        L.append(f"| overshoot, {a['name']} [°] | {_fmt(a['overshoot_deg']['fl'], 2)} | "
                 f"{_fmt(a['overshoot_deg']['hybrid'], 2)} |")
    for key, lab in (("rudder_max_deg", "max \\|δ\\| [°]"),
                     ("rudder_travel_deg", "rudder travel ∫\\|δ̇\\|dt [°]"),
                     ("rudder_reversals", "rudder reversals"),
                     ("koyama", "∫(e² + 0.1 δ²)dt [rad² s]")):
        nd = 3 if key == "koyama" else 0 if key == "rudder_reversals" else 1
        L.append(f"| {lab} | {_fmt(S['fl'][key], nd)} | {_fmt(S['hybrid'][key], nd)} |")
    L.append(f"| share of time in KB mode | 0 % | {100 * S['hybrid']['kb_share']:.0f} % |")
    L.append(f"| mode switches / table rebuilds | — | "
             f"{S['hybrid']['switches']} / {S['hybrid']['rebuilds']} |")
    L += ["", "![Fig. 3](fig3.png)", "",
          "The FL follows its reference model: a smooth turn at the preset 0.5°/s and a slow, "
          "overshoot-free approach. The hybrid starts in FL and hands over to the knowledge base "
          "(whose cube covers the whole circle of heading errors) once its decisions lead to "
          "lower region indices for 5 consecutive periods (here at "
          + " and ".join(f"{x:.1f}°" for x in R["handover_to_kb_error_deg"])
          + " off course), which then turns harder (up to full rudder) and checks the swing "
          "nearly time-optimally; near the set course it holds the rudder the ship needs (fine "
          "orders, λ on the rudder change, an estimated rudder bias as integral action), at an "
          "offset of " + _pair(R["offset_last_200s_deg"]["hybrid"], 3) + "° (mean over the last "
          "200 s of each leg), "
          "where the FL ends at " + _pair(R["offset_last_200s_deg"]["fl"], 3)
          + "°. It pays for the speed with more rudder travel and a small overshoot.", ""]
    return L


def _report_variants(R) -> list:
    """Robustness rows and how to read them."""
    L: list = []
    A = R["alterations"]
    S = R["summary"]
    L += ["## Robustness and readings (honest results)", "",
          "| variant | alteration | FL 1° [s] | hybrid 1° [s] | impr. 1° | FL 0.5° [s] "
          "| hybrid 0.5° [s] | impr. 0.5° | KB share | switches / rebuilds |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for v in R["variants"]:
        for a in v["alterations"]:
            L.append(f"| {v['name']} | {a['name']} | {_fmt(a['settling_s']['fl']['1deg'])} | "
                     f"{_fmt(a['settling_s']['hybrid']['1deg'])} | "
                     f"{_fmt(a['improvement_pct']['1deg'])} % | "
                     f"{_fmt(a['settling_s']['fl']['0.5deg'])} | "
                     f"{_fmt(a['settling_s']['hybrid']['0.5deg'])} | "
                     f"{_fmt(a['improvement_pct']['0.5deg'])} % | "
                     f"{100 * v['summary']['hybrid'].get('kb_share', 0):.0f} % | "
                     f"{v['summary']['hybrid']['switches']} / "
                     f"{v['summary']['hybrid']['rebuilds']} |")
    def gains(v, band="1deg"):
        return _pair([x["improvement_pct"][band] for x in v["alterations"]], 1) + " %"

    def var(*words):
        return next((v for v in R["variants"] if all(w in v["name"] for w in words)), None)

    calm = _pair([x["improvement_pct"]["1deg"] for x in A], 1) + " %"
    noise, wave = var("sensor noise"), var("wave-like")
    half_on, half_off = var("halved", "on"), var("halved", "off")
    dbl_on, dbl_off = var("doubled", "on"), var("doubled", "off")
    L += ["", "A dash means the run was outside the band at the end of the leg. Gains below are "
          "for the starboard / port alteration.", "", "How to read it:", ""]
    L += [f"- **Sensor noise and the wave-like disturbance**: the gain in the 1° band is "
          f"{gains(noise)} with sensor noise and {gains(wave)} with the wave-like disturbance, "
          f"against {calm} in calm water: the KB's 2 s decisions average the noise out, and the "
          "FL sees the same disturbance."]
    if half_on is not None:
        sw = {k: v["summary"]["hybrid"]["switches"]
              for k, v in (("half", half_off), ("dbl", dbl_off))}
        L += [
          f"- **A KB built from a wrong model** still steers. With the gain and f halved (the KB "
          f"believes the rudder is weaker) the gain in the 1° band is {gains(half_off)}, with "
          f"{sw['half']} mode switches (normal run: {S['hybrid']['switches']}): the KB keeps "
          "lowering the region index, the failure detector does not hand over, and the cost is "
          "a slower approach. With them doubled (the KB over-estimates the rudder) "
          + (f"the detector fires ({sw['dbl']} switches: KB → FL hand-overs near the set course) "
             if sw["dbl"] > S["hybrid"]["switches"] else f"{sw['dbl']} switches ")
          + f"and the gain is {gains(dbl_off)}.",
          f"- **On-line identification** (the default time-scale identifier, one scale on "
          f"the prior's f and b): with it on, the hybrid rebuilt its tables "
          f"{half_on['summary']['hybrid']['rebuilds']} times (halved model) and "
          f"{dbl_on['summary']['hybrid']['rebuilds']} times (doubled); the 1° gains were "
          f"{gains(half_on)} and {gains(dbl_on)}, against {gains(half_off)} and "
          f"{gains(dbl_off)} without identification (0.5° band: {gains(half_on, '0.5deg')} and "
          f"{gains(dbl_on, '0.5deg')} against {gains(half_off, '0.5deg')} and "
          f"{gains(dbl_off, '0.5deg')}). The section \"Adaptation\" judges it on four "
          "alterations by the targets (a)–(c), beside the full identifier (`id_model=full`), "
          "whose excitation check holds its model on this ship, and the dither."]
    return L


def _report_sweep(R) -> list:
    """The grid x reference-model sweep (full run)."""
    L: list = []
    if R["sweep"]:
        L += ["## Sweep: grid and FL reference model", "",
              "| ω_d [rad/s] | grid | nodes | cube build [ms] | FL 1° (stbd/port) [s] "
              "| hybrid 1° [s] | impr. 1° | impr. 0.5° | KB share |",
              "|---|---|---|---|---|---|---|---|---|"]
        for s in R["sweep"]:
            a = s["alterations"]
            L.append(f"| {s['omega_d']} | {s['grid']} | {s['nodes']} | "
                     f"{1000 * s['cube_build_s']:.0f} | "
                     f"{_fmt(a[0]['settling_s']['fl']['1deg'])} / "
                     f"{_fmt(a[1]['settling_s']['fl']['1deg'])} | "
                     f"{_fmt(a[0]['settling_s']['hybrid']['1deg'])} / "
                     f"{_fmt(a[1]['settling_s']['hybrid']['1deg'])} | "
                     f"{_fmt(a[0]['improvement_pct']['1deg'])} / "
                     f"{_fmt(a[1]['improvement_pct']['1deg'])} % | "
                     f"{_fmt(a[0]['improvement_pct']['0.5deg'])} / "
                     f"{_fmt(a[1]['improvement_pct']['0.5deg'])} % | "
                     f"{100 * (s['kb_share'] or 0):.0f} % |")
        by_w: dict[float, list] = {}
        by_g: dict[str, list] = {}
        for s_ in R["sweep"]:
            v = [a["improvement_pct"]["1deg"] for a in s_["alterations"]]
            by_w.setdefault(s_["omega_d"], []).extend(v)
            by_g.setdefault(s_["grid"], []).extend(v)

        def span(d, lab):
            return "; ".join(f"{lab(k)}: {min(v):.1f}…{max(v):.1f} %" for k, v in d.items())
        L += ["", "Gain in the 1° band over grids and alterations, by FL reference model: "
              + span(by_w, lambda w: f"ω_d = {w}") + "; by grid, over reference models and "
              "alterations: " + span(by_g, str) + ". The decision rule's defaults (λ = 5 on the "
              "rudder change, fine orders, λ's scale δ0 = 5°) were chosen on the default grid; on "
              "the coarse grids a run can stay outside the band for hundreds of seconds (the "
              "table's worst cells).", ""]
    else:
        L += ["*(quick mode: the grid / reference-model sweep and the reading variants were "
              "skipped; run without `--quick`.)*", ""]
    return L


def _report_differs(R) -> list:
    """What differs from the paper."""
    L: list = []
    L += ["## What differs from the paper", "",
          "- Stand-in ship (above); the paper's grids, gains and J weight are not published — ours "
          "are listed in docs/borkowski.md.",
          "- FL → KB hand-over: we count the KB's decisions evaluated alongside the FL as 'leading "
          "to a lower region index' (min K < current index). Read literally as drops of the "
          "*measured* index under the FL's own rudder, the condition almost never holds on "
          "approach and the KB takes over late ("
          + ("the row 'hand-over literal' of the readings table)." if not R["quick"] else
             "a row of the readings table without `--quick`)."),
          "- J near the zero region: a look-ahead cost (the heading 20 s ahead, with the yaw "
          "acceleration of the held rudder) whose λ weighs the "
          "rudder *change*, over orders in 0.1° steps, and the KB decides on the rudder angle "
          "plus an estimated bias (integral action); each departure and the paper-literal "
          "combination are rows of the readings table above.",
          "- The FL's estimates are frozen while the KB steers; the on-line identifier (by "
          "default one time scale on the prior's f and b, `id_model=scale`; f and b on the same "
          "base functions with `id_model=full`) runs in every mode and rebuilds tables and cube "
          "at a safe moment when its model moved by more than 10 % and predicts fresh data "
          "better.",
          "- Waves act as an equivalent rudder angle (the engine's disturbance input), "
          "not as a term added to r as in Borkowski 2018.", ""]
    return L
