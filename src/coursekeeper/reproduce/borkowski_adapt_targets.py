"""The targets' paragraphs of the adaptation report (issue 18,
:func:`.borkowski_adapt_report.report`): target A (the identified model against the trial
fit, on what the log showed of the steady turn), target B (the model's spiral against the
ship's), the speed-normalised (Froude) identifier; and the spans of numbers they print.
"""
from __future__ import annotations

from ..kb.model import ar1_widening
from ..units import DEG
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
from .numbers import fmt as _f


def _span(xs, nd=1) -> str:
    lo, hi = min(xs), max(xs)
    if _f(lo, nd) == _f(hi, nd):
        return _f(lo, nd)
    return f"{_f(lo, nd)}{'…' if lo < 0 else '–'}{_f(hi, nd)}"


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
