"""Reproduce Borkowski, "Adaptive ship course-keeping system" (§3, Fig. 3): FL adaptive alone
versus the hybrid (knowledge base + FL + switching) on 90 deg to starboard then 90 deg to port.

The paper's "real object", de Wit & Oppe's model, is not available; the Mariner 3-DOF model
stands in for it (docs/borkowski.md).  The knowledge base is built once beforehand from an
RBF model fitted to an open-loop random-step trial of the ship (the controller does not know
the ship's equations), and both autopilots start from the same FL tuning and adaptive state.

``run(out_dir, quick=False)`` writes ``report.md``, ``fig3.png`` and ``results.json``.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..engine import Scenario, simulate
from ..kb.autopilots import default_reference, identified_model, make_fl_adaptive, make_kb_hybrid
from ..kb.region import KnowledgeBase
from ..kb.switching import KB
from ..kb.tables import Grid, build_tables
from ..metrics import compute_metrics
from ..models import get_ship
from ..models.base import Env
from ..rng import stream
from ..sensors import Sensor
from ..steering import SteeringGear
from ..units import DEG, wrap_pi
from .progress import stages

BANDS = (("1deg", 1.0 * DEG), ("0.5deg", 0.5 * DEG))
PAPER_RANGE_PCT = (1.0, 28.0)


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

    def __init__(self, sigma=1.0 * DEG, omega0=0.5, zeta=0.1):
        self.sigma, self.omega0, self.zeta = float(sigma), float(omega0), float(zeta)

    def reset(self, seeds, dt, n_steps):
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

    def env(self, k, t):
        return Env(delta_w=float(self._d[k]))


def _scenario(gear, duration=1600.0, t2=800.0, **kw):
    return Scenario(duration=duration, dt=0.2, course_changes=((0.0, 90 * DEG), (t2, 0.0)),
                    steering=gear, **kw)


def _metrics(res, t2=800.0):
    """Per alteration: settling time per band, overshoot; and run-level rudder figures."""
    legs = {}
    for key, band in BANDS:
        m = compute_metrics(res, band)
        for i, lg in enumerate(m["legs"]):
            legs.setdefault(i, {"t0_s": lg["t0_s"], "settling_s": {}, "overshoot_deg": lg["overshoot_deg"]})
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


def _mean_impr(alts, key="1deg"):
    v = [a["improvement_pct"][key] for a in alts]
    return float(np.mean(v)) if all(np.isfinite(v)) else float("nan")


def _fig3(fl_res, hy_res, ap, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(12, 9))
    ax1 = fig.add_subplot(3, 2, (1, 5))
    for res, ls, lab in ((hy_res, "-", "hybrid (KB + FL)"), (fl_res, "--", "FL adaptive")):
        ax1.plot(res["y"] / 1000, res["x"] / 1000, ls, color="k" if ls == "-" else "tab:red", label=lab)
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


def _fmt(x, nd=1):
    if x is None or not np.isfinite(x):
        return "—"
    return f"{0.0 if abs(x) < 0.5 * 10.0 ** -nd else x:.{nd}f}"     # no "-0.00"


def run(out_dir, quick: bool = False, clock=time.perf_counter, progress=None) -> dict:
    """Run the experiment; write ``report.md``, ``fig3.png``, ``results.json`` into ``out_dir``.

    ``progress``: optional callable taking one line of text, called as each stage starts
    (the CLI prints these lines on stderr).
    """
    from ..results import write_json
    n_stages = 3 if quick else 4
    stage = stages(progress, n_stages, clock)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ship = get_ship("mariner")
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    stage("identify the Mariner from a 1200 s random-step trial, build the knowledge base")
    t0 = clock()
    prior = identified_model(ship, gear, seed=0)
    grid = Grid(delta_max=gear.delta_max)
    kb = KnowledgeBase.build(build_tables(prior, grid, gear, source="trial fit"), {"ship": "mariner"})
    prep_s = clock() - t0
    sc = _scenario(gear)
    fl_opts = {"ref": default_reference()}
    stage("main experiment: FL and hybrid, 90° to starboard and back (1600 s each)")
    alts, summ, fl_res, hy_res, ap = _compare(ship, gear, kb, prior, fl_opts, {}, sc)
    _fig3(fl_res, hy_res, ap, out / "fig3.png")
    e_hy = wrap_pi(hy_res["psi"] - hy_res["psi_set"])
    handover = [abs(float(e_hy[int(round(t / sc.dt))])) / DEG
                for t, mode, *_ in ap.switch_log if mode == KB]
    offset = {who: [float(np.mean(wrap_pi(r["psi"] - r["psi_set"])[(r.t > t1 - 200)
                                                                    & (r.t <= t1)])) / DEG
                    for t1 in (800.0, 1600.0)]
              for who, r in (("fl", fl_res), ("hybrid", hy_res))}

    # ---- variants ------------------------------------------------------------------------
    variants = []

    def variant(name, **kw):
        sc_v = kw.pop("sc", sc)
        kb_v = kw.pop("kb", kb)
        prior_v = kw.pop("prior", prior)
        flo = kw.pop("fl_opts", fl_opts)
        # the FL run depends only on the scenario and the FL options: reuse the main one
        fl_res_v = fl_res if (sc_v is sc and flo is fl_opts) else None
        a, s, fr, hr, apv = _compare(ship, gear, kb_v, prior_v, flo, kw, sc_v, fl_res_v)
        variants.append({"name": name, "alterations": a, "summary": s})
        return fr

    stage("robustness and reading variants (" + ("6" if quick else "10") + " runs of the hybrid, "
          "2 of the FL)")
    # robustness (always, also in quick mode)
    noisy = _scenario(gear, heading_sensor=Sensor(sigma=0.1 * DEG), rate_sensor=Sensor(sigma=0.01 * DEG))
    variant("sensor noise (gyro 0.1°, rate 0.01°/s rms)", sc=noisy)
    variant("wave-like yaw disturbance (1° rms equivalent rudder, 0.5 rad/s)",
            sc=_scenario(gear, disturbance=WaveYaw(1.0 * DEG)))
    for fac, lab in ((0.5, "halved"), (2.0, "doubled")):
        bad = prior.copy()
        bad.b *= fac
        bad.theta *= fac
        kb_bad = KnowledgeBase.build(build_tables(bad, grid, gear, source="mismatched"), {})
        variant(f"mismatched initial model (b and f {lab}), identification on", kb=kb_bad, prior=bad)
        variant(f"mismatched initial model (b and f {lab}), identification off", kb=kb_bad,
                prior=bad, identify=False)
    sweep = []
    if not quick:
        variant("literal J of the paper (tau = 0, (r/rate_max)^2 weight)", j_mode="literal")
        variant("J candidates: K_i = min K only near O_0 (no slack)", j_slack=0)
        variant("simple switching (KB whenever it has a decision)", rule="simple")
        variant("FL->KB on measured index drops (literal reading)", fl_progress="measured")
        grids = {
            "default 81x241x29, dt 2 s": grid,
            "coarse r, δ 41x241x15 (dr .05, dd 5, m ±1)": Grid(dr=0.05 * DEG, ddelta=5 * DEG,
                                                                m=(-1, 0, 1), r0=0.1 * DEG),
            "coarse e 81x121x29 (de .5, e0 1°)": Grid(de=0.5 * DEG, e0=1.0 * DEG),
            "dt 1 s, dd 2.5 (m ±1)": Grid(dt=1.0, m=(-1, 0, 1)),
        }
        fl_cache = {0.06: fl_res}     # default_reference() is omega = 0.06
        stage(f"sweep: 3 FL reference models x {len(grids)} grids")
        for wd in (0.04, 0.06, 0.08):
            for gname, g in grids.items():
                t1 = clock()
                kb_g = KnowledgeBase.build(build_tables(prior, g, gear), {})
                a, s, fr, _, _ = _compare(ship, gear, kb_g, prior, {"ref": default_reference(omega=wd)},
                                          {}, sc, fl_cache.get(wd))
                fl_cache[wd] = fr
                sweep.append({"omega_d": wd, "grid": gname, "nodes": kb_g.region.size,
                              "cube_build_s": kb_g.build_s, "alterations": a,
                              "kb_share": s["hybrid"].get("kb_share"), "wall_s": clock() - t1})

    res = {
        "paper": "Borkowski, Adaptive ship course-keeping system",
        "ship": "mariner",
        "stand_in": "de Wit-Oppe model unavailable; Mariner 3-DOF (Chislett & Strom-Tejsen 1965) stands in",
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
        "sweep": sweep,
        "prior_steady_rate_deg_s": {str(d): prior.steady_rate(d * DEG) / DEG for d in (5, 10, 20, 35)},
    }
    write_json(out / "results.json", res)
    (out / "report.md").write_text(_report(res))
    return res


def _report(R) -> str:
    L = []
    A = R["alterations"]
    S = R["summary"]
    L += ["# Borkowski, *Adaptive ship course-keeping system* — reproduction", ""]
    L += ["**The paper's real object, de Wit & Oppe's ship model, is not available** (its equations "
          "and coefficients were not found). The **Mariner 3-DOF nonlinear model** (Chislett & "
          "Strøm-Tejsen 1965, 160.9 m, 15 kn) stands in for it, with a steering gear of 35°, "
          "2.5°/s (just above the SOLAS minimum), T_δ = 1 s. The paper's other parameters "
          "(grids, gains, refs [7, 14]) are not given; ours are listed in `docs/borkowski.md`. "
          "Numbers below are therefore *our system on our ship*, to be compared with the paper "
          "in kind, not digit by digit.", ""]
    L += ["## Set-up", "",
          "- Knowledge base built **once beforehand** from an RBF model `r' = θᵀξ(r) + bδ` "
          "fitted to a 1200 s open-loop random-step rudder trial of the Mariner (the controller "
          "never sees the ship's equations). Steady turn rates of that fitted model at 5/10/20/35° "
          "rudder: " + ", ".join(f"{v:.2f}" if np.isfinite(v) else "none below 2"
                                 for v in R["prior_steady_rate_deg_s"].values()) +
          " °/s (the Mariner itself: 0.42, 0.51, 0.59, 0.62 °/s): the 1-DOF fit is poor above 20° "
          "— the KB's model is imperfect, as it would be at sea.",
          f"- Region cube {R['kb']['shape']} = {R['kb']['nodes']} nodes, k_max = {R['kb']['k_max']}, "
          f"finite fraction {R['kb']['finite_fraction']:.3f}, built in {1000 * R['kb']['build_s']:.0f} ms.",
          "- Both runs: identical FL (ω_n = 0.05 rad/s, ζ = 1, Γ = 1e-3, γ_b = 1e-4, b̂(0) = 0.002 s⁻², "
          "θ̂(0) = 0), identical reference model (ω_d = 0.06 rad/s, ζ = 1, r_max = 0.5°/s, "
          "a_max = 0.05°/s²), plant step 0.2 s, KB period 2 s, switching counters 5/5.",
          "- Scenario: 1600 s; ψ_set = 90° at t = 0 (starboard), 0° at t = 800 s (port).", ""]
    L += ["## Settling on the new course", "",
          "| alteration | band | FL [s] | hybrid [s] | hybrid shorter by |", "|---|---|---|---|---|"]
    for a in A:
        for k, _ in BANDS:
            L.append(f"| {a['name']} | {k.replace('deg', '°')} | {_fmt(a['settling_s']['fl'][k])} | "
                     f"{_fmt(a['settling_s']['hybrid'][k])} | {_fmt(a['improvement_pct'][k])} % |")
    mi = R["mean_improvement_pct"]
    L += ["", f"Mean improvement: **{_fmt(mi['1deg'])} %** in the 1° band, **{_fmt(mi['0.5deg'])} %** "
          f"in the 0.5° band. The paper reports 1–28 % shorter settling for its hybrid; ours lands "
          + ("inside" if PAPER_RANGE_PCT[0] <= mi["1deg"] <= PAPER_RANGE_PCT[1] else "outside")
          + " that range in the 1° band.", ""]
    L += ["| | FL | hybrid |", "|---|---|---|"]
    for a in A:
        L.append(f"| overshoot, {a['name']} [°] | {_fmt(a['overshoot_deg']['fl'], 2)} | "
                 f"{_fmt(a['overshoot_deg']['hybrid'], 2)} |")
    for key, lab in (("rudder_max_deg", "max \\|δ\\| [°]"), ("rudder_travel_deg", "rudder travel ∫\\|δ̇\\|dt [°]"),
                     ("rudder_reversals", "rudder reversals"), ("koyama", "∫(e² + 0.1 δ²)dt [rad² s]")):
        nd = 3 if key == "koyama" else 0 if key == "rudder_reversals" else 1
        L.append(f"| {lab} | {_fmt(S['fl'][key], nd)} | {_fmt(S['hybrid'][key], nd)} |")
    L.append(f"| share of time in KB mode | 0 % | {100 * S['hybrid']['kb_share']:.0f} % |")
    L.append(f"| mode switches / table rebuilds | — | {S['hybrid']['switches']} / {S['hybrid']['rebuilds']} |")
    L += ["", "![Fig. 3](fig3.png)", "",
          "The FL follows its reference model: a smooth turn at the preset 0.5°/s and a slow, "
          "overshoot-free approach. The hybrid starts in FL (the cube covers |e| ≤ 30° only), hands "
          "over to the knowledge base once its decisions lead to lower region indices for 5 "
          "consecutive periods (here at " + " and ".join(f"{x:.1f}°"
                                                           for x in R["handover_to_kb_error_deg"])
          + " off course), which then turns harder (up to full rudder) and checks the swing "
          "nearly time-optimally; near the set course it keeps the ship in the zero region with "
          "small rudder moves, at a standing offset of "
          + _pair(R["offset_last_200s_deg"]["hybrid"], 2) + "° (mean over the last 200 s of "
          "each leg; every state inside O_0, |e| <= 0.5°, counts as on course for the cube), "
          "where the FL ends at " + _pair(R["offset_last_200s_deg"]["fl"], 2)
          + "°. It pays for the speed with more rudder travel and a small overshoot.", ""]
    L += ["## Robustness and readings (honest results)", "",
          "| variant | alteration | FL 1° [s] | hybrid 1° [s] | impr. 1° | FL 0.5° [s] | hybrid 0.5° [s] | impr. 0.5° | KB share | switches / rebuilds |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for v in R["variants"]:
        for a in v["alterations"]:
            L.append(f"| {v['name']} | {a['name']} | {_fmt(a['settling_s']['fl']['1deg'])} | "
                     f"{_fmt(a['settling_s']['hybrid']['1deg'])} | {_fmt(a['improvement_pct']['1deg'])} % | "
                     f"{_fmt(a['settling_s']['fl']['0.5deg'])} | {_fmt(a['settling_s']['hybrid']['0.5deg'])} | "
                     f"{_fmt(a['improvement_pct']['0.5deg'])} % | "
                     f"{100 * v['summary']['hybrid'].get('kb_share', 0):.0f} % | "
                     f"{v['summary']['hybrid']['switches']} / {v['summary']['hybrid']['rebuilds']} |")
    def gains(v, band="1deg"):
        return _pair([x["improvement_pct"][band] for x in v["alterations"]], 1) + " %"

    def var(*words):
        return next((v for v in R["variants"] if all(w in v["name"] for w in words)), None)

    calm = _pair([x["improvement_pct"]["1deg"] for x in A], 1) + " %"
    calm05 = _pair([x["improvement_pct"]["0.5deg"] for x in A], 1) + " %"
    noise, wave = var("sensor noise"), var("wave-like")
    half_on, half_off = var("halved", "on"), var("halved", "off")
    dbl_on, dbl_off = var("doubled", "on"), var("doubled", "off")
    sw = {k: v["summary"]["hybrid"]["switches"] for k, v in (("half", half_off), ("dbl", dbl_off))}
    L += ["", "A dash means the run was outside the band at the end of the leg. Gains below are "
          "for the starboard / port alteration.", "", "How to read it:", ""]
    L += [f"- **Sensor noise and the wave-like disturbance**: the gain in the 1° band is "
          f"{gains(noise)} with sensor noise and {gains(wave)} with the wave-like disturbance, "
          f"against {calm} in calm water: the KB's 2 s decisions average the noise out, and the "
          "FL sees the same disturbance.",
          f"- **A KB built from a wrong model** still steers. With the gain and f halved (the KB "
          f"believes the rudder is weaker) the gain in the 1° band is {gains(half_off)}, with "
          f"{sw['half']} mode switches (normal run: {S['hybrid']['switches']}): the KB keeps "
          "lowering the region index, the failure detector does not hand over, and the cost is "
          "a slower approach. With them doubled (the KB over-estimates the rudder) "
          + (f"the detector fires ({sw['dbl']} switches: KB → FL hand-overs near the set course) "
             if sw["dbl"] > S["hybrid"]["switches"] else f"{sw['dbl']} switches ")
          + f"and the gain is {gains(dbl_off)}.",
          f"- **On-line identification does not rescue a wrong model here.** With it on, the "
          f"hybrid rebuilt its tables {half_on['summary']['hybrid']['rebuilds']} times (halved "
          f"model) and {dbl_on['summary']['hybrid']['rebuilds']} times (doubled); the 1° gains "
          f"were {gains(half_on)} and {gains(dbl_on)}, against {gains(half_off)} and "
          f"{gains(dbl_off)} without identification (0.5° band: {gains(half_on, '0.5deg')} and "
          f"{gains(dbl_on, '0.5deg')} against {gains(half_off, '0.5deg')} and "
          f"{gains(dbl_off, '0.5deg')}). While FL steers, the ship turns at a nearly constant "
          "rate with a nearly constant rudder: the data fix `f(r) + b δ = 0` along one line but "
          "do not separate `f` from `b` (no persistent excitation in closed loop). The "
          "identifier is therefore stiff (RLS with a strong prior) and rebuilds only when its "
          "model predicts the last 120 s better than the KB's. A trial-based model (as used for "
          "the main result) or deliberate excitation is needed to adapt the KB properly."]
    lit, meas = var("literal J"), var("FL->KB on measured")
    if lit is not None:
        L += [f"- **The paper's literal J** (`ψ² + λ(r/δ̇max)²δ²`, one step ahead): gains "
              f"{gains(lit)} in the 1° band and {gains(lit, '0.5deg')} in the 0.5° band, "
              f"against {calm} and {calm05} with our J."]
    if meas is not None:
        L += [f"- **Reading the FL → KB condition literally** (a drop of the measured index "
              f"under the FL's rudder): gains {gains(meas)} in the 1° band, KB share "
              f"{100 * meas['summary']['hybrid'].get('kb_share', 0):.0f} % (normal run "
              f"{100 * S['hybrid']['kb_share']:.0f} %)."]
    L += [""]
    if R["sweep"]:
        L += ["## Sweep: grid and FL reference model", "",
              "| ω_d [rad/s] | grid | nodes | cube build [ms] | FL 1° (stbd/port) [s] | hybrid 1° [s] | impr. 1° | impr. 0.5° | KB share |",
              "|---|---|---|---|---|---|---|---|---|"]
        for s in R["sweep"]:
            a = s["alterations"]
            L.append(f"| {s['omega_d']} | {s['grid']} | {s['nodes']} | {1000 * s['cube_build_s']:.0f} | "
                     f"{_fmt(a[0]['settling_s']['fl']['1deg'])} / {_fmt(a[1]['settling_s']['fl']['1deg'])} | "
                     f"{_fmt(a[0]['settling_s']['hybrid']['1deg'])} / {_fmt(a[1]['settling_s']['hybrid']['1deg'])} | "
                     f"{_fmt(a[0]['improvement_pct']['1deg'])} / {_fmt(a[1]['improvement_pct']['1deg'])} % | "
                     f"{_fmt(a[0]['improvement_pct']['0.5deg'])} / {_fmt(a[1]['improvement_pct']['0.5deg'])} % | "
                     f"{100 * (s['kb_share'] or 0):.0f} % |")
        by_w: dict[float, list] = {}
        for s_ in R["sweep"]:
            by_w.setdefault(s_["omega_d"], []).extend(
                a["improvement_pct"]["1deg"] for a in s_["alterations"])
        span = "; ".join(f"ω_d = {wd}: {min(v):.1f}…{max(v):.1f} %" for wd, v in by_w.items())
        L += ["", "The gain depends mostly on how aggressive the FL's reference model is (1° "
              f"band, over grids and alterations: {span}): a slow reference leaves the knowledge "
              "base more to win than a fast one — compare the paper's 1–28 %. The grid matters less, "
              "with one rule: a zero region as wide as the settling band (e0 = 1° with a 1° band, "
              "the coarse-e grid) lets the KB rest just inside O_0 at up to 1° off course, so it may "
              "never settle in the band.", ""]
    else:
        L += ["*(quick mode: the grid / reference-model sweep and the reading variants were skipped; "
              "run without `--quick`.)*", ""]
    L += ["## What differs from the paper", "",
          "- Stand-in ship (above); the paper's grids, gains and J weight are not published — ours "
          "are listed in docs/borkowski.md.",
          "- FL → KB hand-over: we count the KB's decisions evaluated alongside the FL as 'leading "
          "to a lower region index' (min K < current index). Read literally as drops of the "
          "*measured* index under the FL's own rudder, the condition almost never holds on approach "
          "and the KB only takes over once FL has settled ("
          + ("see the variant in the table)." if not R["quick"] else
             "a variant of the full run, without `--quick`)."),
          "- J near the zero region: a look-ahead cost (the heading 20 s ahead, docs/borkowski.md); "
          "the paper's literal cost is a variant "
          + ("above." if not R["quick"] else "of the full run."),
          "- The FL's estimates are frozen while the KB steers; the on-line identifier (window RLS "
          "on the same base functions) runs while FL steers and rebuilds tables and cube when "
          "θ̂ or b̂ moved by more than 10 %.",
          "- Waves act as an equivalent rudder angle (the engine's disturbance input), not as a term "
          "added to r as in Borkowski 2018.", ""]
    return "\n".join(L) + "\n"
