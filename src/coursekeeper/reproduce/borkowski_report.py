"""The report of the Borkowski reproduction (``report.md``): the text and tables of the
results that :func:`coursekeeper.reproduce.borkowski.run` measured (settling, the readings of
the decision rule, the FL baseline, the targets, the variants and the sweep), and what in it
differs from the paper.
"""
from __future__ import annotations

import numpy as np

from .borkowski_targets import (
    BANDS,
    FL_OVERSHOOT_MAX_DEG,
    ON_COURSE_S,
    PAPER_RANGE_PCT,
    _improvement,
    _pair,
)
from .numbers import fmt as _fmt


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
