"""The section "Adaptation" of the Borkowski reproduction's report: the text and tables of the
adaptation experiments' results (:func:`coursekeeper.reproduce.borkowski_adapt.extend`, which
appends :func:`report` to ``report.md``), measured against the targets of issues 9 and 18.
"""
from __future__ import annotations

from ..kb.model import ar1_widening
from ..units import DEG, KNOT
from .borkowski_adapt_runs import GAIN_PP, LEG_S, TOL_PCT
from .borkowski_adapt_spiral import (
    RATE_BAND,
    RUDDER_BAND,
    SPIRAL_DEG,
    STEADY_WIN_S,
    TARGET_IAE_PCT,
    TARGET_NEUTRAL_DEG,
    TARGET_OVERSHOOT_DEG,
    TARGET_RATE_PCT,
    spiral_error,
)
from .numbers import fmt

_f = fmt  #: the reports' number format


def _errs(errs):
    return "; ".join(f"{_f(b)}, {_f(f)}" for b, f in errs) if errs else "— (off)"


def _table(exp, title):
    n = len(exp["fl_settling_s"])
    cl = "closed_loop_fit" in exp
    L = [f"**{title}** (FL to the 1° band: " + " / ".join(_f(s) for s in exp["fl_settling_s"])
         + " s)", "",
         "| KB | " + " | ".join(f"gain alt. {i + 1}" for i in range(n))
         + " | b, f error after each alteration [%] |"
         + (" the same against the closed-loop fit [%] |" if cl else "")
         + " identifier: windows that moved it; b's relative standard error at the end of"
         " each alteration [%] |"
         + " rebuilds at [s] | order change at a swap (KB steering) [°] |"
         + " the swap's own step (new tables' order − old tables' order, same state) [°] |",
         "|---|" + "---|" * n + "---|" + ("---|" if cl else "") + "---|---|---|---|"]
    for name, row in exp["rows"].items():
        at = ", ".join(f"{t:.0f}" for t in row.get("rebuild_t_s", [])) or "—"
        jump = (f"{row['swap_jump_deg']:.3f} (bias not carried: "
                f"{row['swap_jump_no_carry_deg']:.3f})" if "swap_jump_deg" in row else "—")
        L.append(f"| {name} | " + " | ".join(_f(g) + " %" for g in row["gain_pct"])
                 + f" | {_errs(row.get('id_err_pct'))} |"
                 + (f" {_errs(row.get('id_err_cl_pct'))} |" if cl else "")
                 + f" {_pe_cell(row)} |"
                 + f" {row['rebuilds']}: {at} | {jump} | "
                 + (f"{row['swap_step_deg']:.3f}" if "swap_step_deg" in row else "—") + " |")
    return L + [""]


def _pe_cell(row) -> str:
    if "pe" not in row:
        return "— (off)"
    return f"{row['id_updates']}; " + " / ".join(_f(sd) for _, sd in row["pe"])


def _verdict(exp, ref_row="correct, identification off", legs=(2, 3), err="id_err_pct"):
    """Per wrong model: f, b within TOL after <= 2 alterations, gain on the later legs within
    GAIN_PP of the reference row."""
    ref = exp["rows"][ref_row]["gain_pct"]
    out = []
    for name, row in exp["rows"].items():
        if not name.startswith(("halved", "doubled")) or err not in row:
            continue
        b, f = row[err][1]
        dg = [row["gain_pct"][i] - ref[i] for i in legs]
        out.append(f"{name}: after two alterations b {_f(b)} %, f {_f(f)} % "
                   + ("(within" if abs(b) <= TOL_PCT and f <= TOL_PCT else "(outside")
                   + f" {TOL_PCT:.0f} %); gain on alterations 3–4 "
                   + " / ".join(f"{_f(d, 1)}" for d in dg) + f" pp from the {ref_row} KB "
                   + ("(within" if all(abs(d) <= GAIN_PP for d in dg) else "(outside")
                   + f" {GAIN_PP:.0f} pp)")
    return out


def _span(xs, nd=1) -> str:
    lo, hi = min(xs), max(xs)
    if _f(lo, nd) == _f(hi, nd):
        return _f(lo, nd)
    return f"{_f(lo, nd)}{'…' if lo < 0 else '–'}{_f(hi, nd)}"


def _mariner_text(M: dict) -> str:
    """Why the Mariner's wrong-model cases are not recovered in f and b, from the measured
    rows: the full identifier's (held by its check, or moved and worse) and the default
    time-scale identifier's."""
    cl, rows = M["closed_loop_fit"], M["rows"]
    ref = rows["correct, identification off"]["gain_pct"]
    cl_g = rows["closed-loop fit, identification off"]["gain_pct"]
    full = {k: r for k, r in rows.items() if "full identifier" in k and "pe" in r}
    dflt = {k: r for k, r in full.items() if not any(p in k for p in ("budget", "relaxed"))}
    moved = {k: r for k, r in full.items() if r["id_updates"] > 0}
    scl = {k: r for k, r in rows.items() if k.startswith(("halved", "doubled"))
           and "identification on" in k and "pe" in r}
    still = [k for k in dflt if dflt[k]["id_updates"] == 0]
    L = ["On the Mariner the closed-loop data do not determine the trial fit. The trial "
         "swings the rudder over ±35°, where the Mariner's turn rate saturates (0.42°/s at 5°, "
         "0.62°/s at 35°); the closed loop mostly moves it by a few degrees, where the ship "
         "answers the rudder more strongly, and a model `f(r) + bδ`, linear in δ, cannot be "
         "both. The same fit on the log of the correct-model KB's own run of this experiment "
         f"(the closed-loop fit) has b = {cl['b_rel_trial']:.2f} × the trial fit's and f "
         f"{_f(cl['f_err_trial_pct'])} % from it, and a KB built on it gains "
         + " / ".join(_f(g) for g in cl_g) + " % against " + " / ".join(_f(g) for g in ref)
         + " % for the trial fit's. The reason is the ship's second-order yaw dynamics (its "
         "sway): with the published Nomoto fit (K {K_1_s} s⁻¹, T1 {T1_s} s, T2 {T2_s} s, "
         "T3 {T3_s} s) the yaw acceleration per unit rudder at high frequency, K T3/(T1 T2), "
         "is {b_hf_over_b1:.2f} × the first-order K/T (T = T1 + T2 − T3): short corrections "
         "see that gain, the trial's long holds the low-frequency one.".format(**M["nomoto2"])]
    if dflt:
        pe = [x for k in still for x in dflt[k]["pe"]]
        L.append(f" The full identifier (`id_model=full`, f and b free) moved in "
                 f"{len(dflt) - len(still)} of its {len(dflt)} rows"
                 + (" (with and without the dither)" if any("dither" in k for k in dflt)
                    else "")
                 + (f": at the end of each alteration b's conditional information is "
                    f"{_span([i for i, _ in pe], 0)} (the check asks ≥ 2: the data are rich), "
                    f"but its relative standard error is {_span([sd for _, sd in pe])} % (the "
                    "check asks ≤ 3 %): the model misfits the ship, so it holds the model and "
                    "nothing is rebuilt — the wrong KBs keep their own gains." if pe else "."))

    def parts(sel, what, first):
        """Per row: the identified b (or scale) after two alterations and at the end, the
        rebuilds, the gain from alteration ``first`` + 1 on against the reference."""
        return "; ".join(
            f"{k}: {what} {_f(r['id_err_pct'][1][0])} % from the trial fit's after two "
            f"alterations ({_f(r['id_err_pct'][-1][0])} % at the end), rebuilds "
            f"{r['rebuilds']}, gain on alterations {first + 1}–{len(ref)} "
            + " / ".join(_f(g - f) for g, f in zip(r["gain_pct"][first:], ref[first:])) + " pp"
            for k, r in sel.items())
    if moved:
        L.append(" Where it does move it goes towards the closed-loop gain and the rebuilt KB "
                 "is worse (" + parts(moved, "b", 2) + "): its check is right to hold it.")
    if scl:
        L.append(" The default time-scale identifier (`id_model=scale`: the prior's shape "
                 "kept, one scale c on f and b, its check on c's relative standard error at "
                 "15 %) identifies only the scale, which these data determine to "
                 + _span([sd for r in scl.values() for _, sd in r["pe"]])
                 + " % at the end of the alterations: " + parts(scl, "scale", 1) + ".")
    L.append(" The 10 % targets on f and b cannot be met on this ship with this model class "
             "(docs/borkowski.md §8); both references are shown.")
    return "".join(L)


def report(A: dict) -> str:
    """The "Adaptation" section of the reproduction report."""
    L = ["## Adaptation: recovering a wrong model, following a changing ship", "",
         "Identification runs on the data of every mode (the course changes and the KB's own "
         "decisions excite it). The default identifier (`ScaleIdentifier`, `id_model=scale`) "
         "keeps the prior's shape and identifies one time scale c on f and b, moving once 50 "
         "windows are in memory and c's relative standard error is ≤ 15 %; the rows \"full "
         "identifier\" (`PEIdentifier`, `id_model=full`) move f and b only while the data "
         "determine the rudder gain b (its conditional information and its standard error ≤ "
         "3 %). Both forget exponentially (0.995 per 2 s window, memory ≈ 400 s). The tables "
         "are rebuilt "
         "when the identified model is determined on both sides, at a safe moment (three KB "
         "periods in the zero region with the order moving ≤ 0.5° per period, or while FL "
         "steers), built in a worker thread and "
         "swapped 10 s of ship time later with the integral (bias) state carried over "
         "(`rebuild_at=steady`, the default); the rows \"rebuild while FL steers (paper)\" "
         "are the paper's reading (`rebuild_at=fl`). Errors: b relative "
         f"to the reference fit, f as relative RMS over |r| ≤ {A['f_span_deg_s']}°/s. Each "
         "alteration is 90° (to starboard, then back) with 800 s per leg; gains are the hybrid's "
         "shorter settling to the 1° band against the FL alone on the same run.", ""]
    L += _table(A["mariner"], "Mariner, KB built on the trial fit scaled ×0.5 / ×2")
    L += [f"- {v}" for v in _verdict(A["mariner"])] + [""]
    M = A["mariner"]
    L += [f"- {v}" for v in _verdict(M, "closed-loop fit, identification off",
                                     err="id_err_cl_pct")] + [""]
    L += [_mariner_text(M), ""]
    if "froude_trial" in M:
        L += ["Against the speed-normalised identifier's own fit to the trial (its model at "
              "the design speed):", ""]
        L += [f"- {v}" for v in _verdict(M, err="id_err_u0_pct")
              if "speed-normalised" in v] + ["", _froude_text(M), ""]
    if "trial_scatter" in A:
        L += _targets_text(A) + [""]
    L += _table(A["standin"], "1-DOF stand-in (Norrbin, Mariner-like K, T), KB on its trial "
                              "fit scaled ×0.5 / ×2")
    L += [f"- {v}" for v in _verdict(A["standin"])] + [""]
    S = A["speed_change"]
    L += _table(S, f"Stand-in slowing from 15 to 10 kn at {S['t_switch_s']:.0f} s (alterations "
                   "1–2 at 15 kn, 3–6 at 10 kn; FL reference r_max = 0.3°/s, below the 10 kn "
                   "ship's 0.4°/s at full rudder); errors against the trial fit at the speed "
                   "of the alteration")
    ref = next(v for k, v in S["rows"].items() if k.startswith("KB at 10 kn"))
    n15 = int(round(S["t_switch_s"] / LEG_S))
    L += [f"The trial fits give b = {S['b_15kn']:.2e} s⁻² at 15 kn and {S['b_10kn']:.2e} "
          "s⁻² at 10 kn (Froude scaling: ×0.44)."]
    for key, who in (("KB at 15 kn, full identifier (id_model=full)", "the full identifier's"),
                     ("KB at 15 kn, identification on", "the default (time-scale) one's")):
        on = S["rows"].get(key)
        if on is None or "id_err_pct" not in on:
            continue
        L[-1] += (f" After the change {who} b is off by "
                  + " / ".join(_f(b) for b, _ in on["id_err_pct"][n15:]) + " % and f by "
                  + " / ".join(_f(f) for _, f in on["id_err_pct"][n15:]) + " % at the end of "
                  "each 10 kn alteration; its gains differ from those of the KB built at 10 kn "
                  "by " + " / ".join(_f(g - r) for g, r in zip(on["gain_pct"][n15:],
                                                               ref["gain_pct"][n15:])) + " pp.")
    L[-1] += (" The time-scale identifier keeps the prior's steady-turn map, which a change of "
              "speed changes (rates scale with the speed): for a ship that changes speed the "
              "tables follow the speed (`schedule=true`, below) or the full identifier is "
              "chosen (`id_model=full`).")
    L += [""]
    sch = next((v for k, v in S["rows"].items() if "schedule" in k), None)
    if sch is not None:
        st = next(v for k, v in S["rows"].items() if k == "KB at 15 kn, identification off")
        L += [f"With `schedule=true` the tables of the 15 kn KB (identification off) were "
              f"rebuilt {len(sch.get('sched', []))} times from the Froude-scaled model at the "
              "speed measured on a steady course ("
              + ", ".join(f"{u / KNOT:.2f} kn at {t:.0f} s" for t, u in sch.get("sched", []))
              + "); its gains on the 10 kn alterations differ from those of the KB built at "
              "10 kn by "
              + " / ".join(_f(g - r) for g, r in zip(sch["gain_pct"][n15:], ref["gain_pct"][n15:]))
              + " pp (the stale KB's: "
              + " / ".join(_f(g - r) for g, r in zip(st["gain_pct"][n15:], ref["gain_pct"][n15:]))
              + " pp).", ""]
    return "\n".join(L) + "\n"


def _targets_text(A: dict) -> list:
    """Issue 18's adaptation targets (a), (b), (c) per wrong-model row of the Mariner, why (b)
    is not met, and the scatter of the trial fits over seeds (why parameter targets against
    one fit are not used)."""
    M, sp = A["mariner"], A["mariner_spiral"]
    ref = M["rows"]["correct, identification off"]["legs"]
    L = ["**Targets that mean something** (issue 18), from the KB built on the halved and the "
         "doubled model, after two alterations: (a) the identified model within its own 95 % "
         "interval of the batch fit of the same closed-loop data in the same model class "
         "(for the default time-scale identifier; the full identifier carries no interval); "
         "(b) its steady turn rate "
         f"within {TARGET_RATE_PCT:g} % of the Mariner's spiral test at "
         + ", ".join(f"{d:g}" for d in SPIRAL_DEG) + "° of rudder to either side, its neutral "
         f"rudder within {TARGET_NEUTRAL_DEG:g}° of the ship's ({sp['neutral_deg']:.2f}°); (c) "
         f"∫\\|e\\|dt of alterations 3 and 4 within {TARGET_IAE_PCT:g} % of the correct-model "
         f"KB's ({_f(ref[2]['iae_deg_s'], 0)} / {_f(ref[3]['iae_deg_s'], 0)} ° s), overshoot "
         f"≤ {TARGET_OVERSHOOT_DEG:g}°.", "",
         "| KB, identifier | (a) met | (b) largest steady-rate error [%] | (b) neutral rudder "
         "error [°] (with the KB's integral state) | (c) ∫\\|e\\|dt alt. 3 / 4 vs correct [%] "
         "| (c) overshoot alt. 3 / 4 [°] | (c) met | all met |",
         "|---|---|---|---|---|---|---|---|"]
    for name, row in M["rows"].items():
        if not name.startswith(("halved", "doubled")) or "spiral_after_2" not in row:
            continue
        rate_err, neutral_err = spiral_error(row["spiral_after_2"], sp)
        eff = neutral_err - row.get("bias_after_2_deg", 0.0)
        iae = [100.0 * (row["legs"][i]["iae_deg_s"] / ref[i]["iae_deg_s"] - 1.0)
               for i in (2, 3)]
        ov = [row["legs"][i]["overshoot_deg"] for i in (2, 3)]
        ta = row.get("target_a")
        a_ok = ta["met"] if ta else None
        c_ok = (all(abs(x) <= TARGET_IAE_PCT for x in iae)
                and all(x <= TARGET_OVERSHOOT_DEG for x in ov))
        met = (rate_err <= TARGET_RATE_PCT and abs(neutral_err) <= TARGET_NEUTRAL_DEG and c_ok
               and a_ok is not False)
        L.append(f"| {name} | {'—' if ta is None else ('yes' if a_ok else '**no**')} | "
                 f"{_f(rate_err)} | {_f(neutral_err, 2)} ({_f(eff, 2)}) | "
                 f"{' / '.join(_f(x) for x in iae)} | {' / '.join(_f(x, 2) for x in ov)} | "
                 f"{'yes' if c_ok else '**no**'} | {'yes' if met else '**no**'} |")
    L += [""] + _target_a_text(M) + [""] + _target_b_text(A) + [""]
    S = A["trial_scatter"]
    L += ["**Scatter of the trial fit over seeds** (the same 1200 s random-step trial with "
          f"seeds {S[0]['seed']}–{S[-1]['seed']}; b relative to seed {S[0]['seed']}'s, f's "
          f"relative RMS error against seed {S[0]['seed']}'s over \\|r\\| ≤ "
          f"{A['f_span_deg_s']}°/s, the fit's spiral against the Mariner's):", "",
          "| seed | b / b(seed 0) | f error [%] | largest steady-rate error vs the Mariner [%] "
          "| neutral rudder error [°] |", "|---|---|---|---|---|"]
    for x in S:
        L.append(f"| {x['seed']} | {x['b_rel']:.3f} | {_f(x['f_err_pct'])} | "
                 f"{_f(x['rate_err_pct'])} | {_f(x['neutral_err_deg'], 2)} |")
    b = [x["b_rel"] for x in S]
    L += ["", f"The trial fits' b spans {min(b):.3f}–{max(b):.3f} × seed 0's: a target of "
          "\"b within 10 % of the trial fit\" would be a target against one draw of the "
          "trial, which is why the targets above are the ship's spiral and the steering "
          "itself."]
    return L


def _target_a_rows(M: dict) -> dict:
    return {k: r["target_a"] for k, r in M["rows"].items()
            if k.startswith(("halved", "doubled")) and "target_a" in r}


def _target_a_text(M: dict) -> list:
    """Target (a): the time-scale identifier's scale and intervals against the batch fits."""
    rows = _target_a_rows(M)
    if not rows:
        return []
    L = ["**Target (a)** (time-scale identifier): its scale c after two alterations with the "
         "95 % interval it carries (Student t on the forgotten window count, widened by "
         "√((1+a)/(1−a)) for the lag-1 autocorrelation a of its window residuals), against "
         "the batch least-squares scale of the same log up to 1600 s in the same class "
         "(`kb.model.fit_scale`, the identifier's 2 s windows), all windows alike; and with the "
         "identifier's forgetting, which the recursion must equal. Scales relative to the "
         "KB's prior (the halved or doubled trial fit).", "",
         "| KB, identifier | c | c × the prior's scale (the trial fit = 1) | 95 % interval, "
         "widened | plain | a | batch c, all windows | batch c, forgotten | (a) met (plain "
         "interval) |", "|---|---|---|---|---|---|---|---|---|"]
    for k, t in rows.items():
        fac = 0.5 if k.startswith("halved") else 2.0
        L.append(f"| {k} | {t['c']:.3f} | {fac * t['c']:.3f} | "
                 f"[{t['ci95'][0]:.3f}, {t['ci95'][1]:.3f}] | "
                 f"[{t['ci95_plain'][0]:.3f}, {t['ci95_plain'][1]:.3f}] | {t['lag1']:.3f} | "
                 f"{t['batch']:.3f} | {t['batch_forgotten']:.3f} | "
                 f"{'yes' if t['met'] else '**no**'} ({'yes' if t['met_plain'] else 'no'}) |")
    a = [t["lag1"] for t in rows.values()]
    L += ["", f"The window residuals are strongly correlated (a = {_span(a, 3)}): the "
          "one-parameter model misfits the ship slowly (its sway and speed loss), so the plain "
          "interval, which assumes white residuals, is too narrow by the widening factor "
          f"{_span([ar1_widening(x) for x in a])} ×; (a) is judged on the widened one. By it "
          "the scale is determined only to ±"
          + _span([100 * (t["ci95"][1] - t["c"]) / t["c"] for t in rows.values()], 0)
          + " %: the identifier's own 15 % check is a plain-interval check, and (a) holds "
          "because the interval is honest about the misfit, not because the scale is sharp."]
    return L


def _target_b_text(A: dict) -> list:
    """Why target (b) is not met: the class can hold the spiral, the data do not show it."""
    M, sp = A["mariner"], A["mariner_spiral"]
    rows = {k.split(",")[0]: r for k, r in M["rows"].items()
            if k in ("halved, identification on", "doubled, identification on")
            and "coverage_2" in r}
    if not rows or "best_in_class" not in A:
        return []
    bic = spiral_error(A["best_in_class"], sp)
    shf = spiral_error(A["trial_shifted"], sp)
    cov = [r["coverage_2"] for r in rows.values()]
    fb = [spiral_error(r["full_batch_spiral_2"], sp) for r in rows.values()]
    names = " / ".join(f"KB {k}, default identifier" for k in rows)
    big = [100 * c["rudder_share"]["20-40"] for c in cov]
    small = [100 * c["rudder_share"]["0-2"] for c in cov]
    mid = [100 * (c["rudder_share"]["5-10"] + c["rudder_share"]["10-20"]) for c in cov]
    L = ["**Why (b) is not met.** The model class is not the limit: the identifiers' f on "
         "their 11 base functions, fitted directly to the Mariner's exact spiral within ±20°, "
         f"misses its steady rates by at most {_f(bic[0])} % and its neutral rudder by "
         f"{_f(bic[1], 2)}°. The data are: in the two alterations ({names}) the rudder is "
         f"within ±2° {_span(small, 0)} % of the time, beyond 20° {_span(big, 0)} %, and at "
         f"5–20° only {_span(mid, 0)} % (the turns are made by hard rudder and checked by "
         "counter-rudder; the rate peaks at "
         f"{_span([c['r_max_deg_s'] for c in cov], 2)}°/s). Of the quasi-steady stretches "
         f"({STEADY_WIN_S:g} s with the rate within {RATE_BAND / DEG:g}°/s and the rudder "
         f"within {RUDDER_BAND / DEG:g}°) {_span([c['steady_on_course'] for c in cov], 0)} are "
         "on course, at a held rudder of "
         f"{_span([c['steady_rudder_on_course_deg'] for c in cov], 2)}° (the ship's neutral "
         f"rudder is {sp['neutral_deg']:.2f}°), and "
         f"{_span([c['steady_in_turns'] for c in cov], 0)} in a turn: the two alterations "
         "never show a steady turn, so no identifier sees the spiral at 5–20°; the data fix "
         "the neutral rudder only. The time-scale identifier keeps the prior's steady-turn map "
         "(scaling f and b together leaves every steady turn as it was), hence the trial "
         "fit's error; the KB's integral action learns the neutral rudder (the table's "
         "bracketed column), but moving the trial's map to the right neutral rudder still "
         f"leaves {_f(shf[0])} % on the rates (its shape is wrong: too slow at 5°, too fast "
         "at 20°). Fitting the full class (f and b free) in batch to the same logs — what "
         "the full identifier would reach with its check open — gives "
         + " / ".join(_f(e) for e, _ in fb) + " % on the rates and "
         + " / ".join(_f(n, 2) for _, n in fb) + "° on the neutral rudder: the neutral rudder "
         "is met from these data, the steady rates are not (they come out of the turns' "
         "transients, where the class misfits the ship's sway and speed loss). Meeting (b) "
         "needs data with steady turns (e.g. a slower reference that holds the turn, or a "
         "spiral or pull-out trial for the prior), not a different base-function set."]
    return L


def _froude_text(M: dict) -> str:
    """The speed-normalised identifier's rows on the Mariner, in words."""
    ft, rows = M["froude_trial"], M["rows"]
    ref = rows["correct, identification off"]["gain_pct"]
    fr = {k: r for k, r in rows.items() if "speed-normalised" in k}
    parts = []
    for k, r in fr.items():
        b2, f2 = r["id_err_u0_pct"][1]
        parts.append(f"{k}: {r['id_updates']} windows moved it, b's standard error "
                     + " / ".join(_f(sd) for _, sd in r["pe"]) + " % at the ends of the "
                     f"alterations; after two alterations b {_f(b2)} %, f {_f(f2)} % from the "
                     "same fit to the trial (at the design speed), rebuilds "
                     f"{r['rebuilds']}, gain on alterations 3–4 "
                     + " / ".join(_f(g - f) for g, f in zip(r["gain_pct"][2:], ref[2:]))
                     + " pp")
    return ("The speed-normalised identifier (`id_model=froude`: `r' = q² (F(r/q) + bδ)`, "
            "`q = u/U0` from the measured speed, F with three base functions: a rudder bias, "
            "a linear and Norrbin's r|r| damping; the tables get F at the data's mean speed) "
            "takes the turns' speed loss out of the data (the Mariner slows by up to 18 % in "
            "these turns, and a model at one speed reads that as a weaker rudder). Its fit to "
            f"the trial has, at the design speed, b = {ft['b_rel_trial']:.2f} × the RBF trial "
            f"fit's and f {_f(ft['f_err_trial_pct'])} % from it. " + "; ".join(parts) + ". "
            "It does not meet the targets either: the residual misfit (the ship's sway, which "
            "no model of r and δ alone holds) keeps b's standard error above 3 %, and with the "
            "check relaxed its b comes near that fit's while its f does not, and the rebuilt KB "
            "loses points on the later alterations (above).")
