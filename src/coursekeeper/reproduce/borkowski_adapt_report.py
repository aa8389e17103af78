"""The section "Adaptation" of the Borkowski reproduction's report: the text and tables of the
adaptation experiments' results (:func:`coursekeeper.reproduce.borkowski_adapt.extend`, which
appends :func:`report` to ``report.md``), measured against the targets of issues 9 and 18.
"""
from __future__ import annotations

from ..units import KNOT
from .borkowski_adapt_runs import GAIN_PP, LEG_S, TOL_PCT
from .borkowski_adapt_targets import _froude_text, _span, _targets_text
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


