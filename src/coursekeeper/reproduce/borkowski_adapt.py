"""Adaptation experiments of Borkowski's system (§2.4): does on-line identification recover a
knowledge base built on a wrong model, and does it follow a ship that changes mid-run?

Three experiments, each a sequence of 90 deg alterations (to starboard and back, 800 s each),
FL alone against the hybrid (knowledge base + FL + switching, identification on in every mode):

1. **Wrong model, Mariner**: the KB built on the trial fit with ``f`` and ``b`` halved or
   doubled; the identified ``f, b`` after each alteration against the trial fit, and the gain
   against that of the KB built on the trial fit itself (identification off); also against a
   second reference, the same fit to the correct-model KB's own closed-loop log (on this ship
   the rudder gain seen in closed loop is not the trial's).
2. **Wrong model, 1-DOF stand-in**: the same on a Norrbin ship with Mariner-like ``K, T`` (the
   KB's model class contains it, so the trial fit is a fair target).
3. **Ship that changes mid-run**: the stand-in at 15 kn slows to 10 kn at 1600 s (a scheduled
   model switch, Froude scaling ``K ~ U/L``, ``T ~ L/U``, ``n3 ~ (L/U)^2``); the KB was built
   at 15 kn.  Identified ``f, b`` against a trial fit at 10 kn; gains against a KB built at
   10 kn, and against the stale 15 kn KB with identification off.

:func:`extend` runs them after the main reproduction (full run only) and appends the section
"Adaptation" to ``report.md`` and the key ``adaptation`` to ``results.json``.  Every wrong-model
and changing-ship case runs with the default rebuild policy (``steady``) and with the paper's
(``fl``: rebuild while FL steers); the wrong-model cases also with the time-scale identifier
(``id_model=scale``), and on the Mariner with the dither at its budget's maximum and with the
excitation check relaxed (what happens when the identifier is let move there).
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..engine import simulate
from ..kb.autopilots import default_reference
from ..kb.factories import make_fl_adaptive, make_kb_hybrid
from ..kb.model import RBFYaw, f_error, fit_froude, fit_rbf
from ..kb.trial import identified_model, trial_log
from ..models import get_ship
from ..models.base import ShipModel
from ..steering import SteeringGear
from ..units import DEG, KNOT
from .borkowski_adapt_fits import (  # noqa: F401  (re-exported: importable here as before)
    id_variants,
    id_variants_table,
    svf_fit,
)
from .borkowski_adapt_report import (  # noqa: F401  (re-exported: importable here as before)
    report,
)
from .borkowski_adapt_runs import (  # noqa: F401  (re-exported: importable here as before)
    _U15,
    LEG_S,
    ScheduledSwitch,
    _kb,
    _run,
    _scaled,
    _scenario,
    _settle,
    standin,
)
from .borkowski_adapt_spiral import (  # noqa: F401  (re-exported: importable here as before)
    F_SPAN,
    SPIRAL_DEG,
    best_in_class,
    coverage,
    model_spiral,
    neutral_rudder,
    shifted,
    spiral,
    spiral_error,
    trial_scatter,
)


def closed_loop_fit(ship: ShipModel, gear: SteeringGear, trial: RBFYaw, fl_opts: dict,
                    n_legs: int, dither_deg: float) -> RBFYaw:
    """The RBF fit (:func:`fit_rbf`, as for the trial) to the log of the correct-model KB's own
    run of the experiment (identification off, with the dither): the model of the data the
    identifier sees, which on a nonlinear ship is not the trial's."""
    ap = make_kb_hybrid(ship, {"gear": gear, "kb": _kb(trial, gear), "model": trial,
                               "identify": False, "dither_deg": dither_deg, **fl_opts})
    res = simulate(ship, ap, _scenario(gear, n_legs))
    return fit_rbf(res["r"], res["delta"], float(res.t[1] - res.t[0]))


def wrong_model(ship: ShipModel, gear: SteeringGear, trial: RBFYaw, fl_opts: dict,
                n_legs: int = 4, dither_deg: float = 0.0,
                closed_loop: bool = False, probe: bool = False, full: bool = False,
                froude: bool = False) -> dict:
    """Experiments 1/2 on ``ship``: KBs on the trial fit scaled by 0.5 and 2, identification
    on (the default identifier, time-scale, with the default rebuild policy, ``steady``, and
    the paper's ``fl``, and with the dither if ``dither_deg``); the correct-model KB with
    identification off (the reference gain) and on.  With ``closed_loop`` also the closed-loop
    fit (:func:`closed_loop_fit`) as a second reference, its KB's gain as a row.  With ``full``
    rows with the full identifier (``id_model=full``: f and b free), with the dither too if
    ``dither_deg``.  With ``probe`` two more full-identifier rows per wrong model that let it
    move where its excitation check holds it: the dither at its budget's maximum (a tenth of
    the rudder limit), and the check on b's relative standard error relaxed from 3 to 6 %.
    With ``froude`` rows with the speed-normalised identifier (``id_model=froude``), its
    default check and the check relaxed to 7 %, its model at the design speed also against
    the same fit to the trial (:func:`~coursekeeper.kb.model.fit_froude`)."""
    sc = _scenario(gear, n_legs)
    fl_s = _settle(simulate(ship, make_fl_adaptive(ship, {"gear": gear, **fl_opts}), sc), n_legs)
    refs = [trial] * n_legs
    cl = closed_loop_fit(ship, gear, trial, fl_opts, n_legs, dither_deg) if closed_loop else None
    fr = None
    if froude:
        tl = trial_log(ship, gear)
        fr = fit_froude(tl["r"], tl["delta"], tl["u"], float(tl.t[1] - tl.t[0]), ship.U0)
    kw = {"fl_opts": fl_opts, "cl_ref": cl, "froude_ref": fr}
    rows = {"correct, identification off": _run(ship, gear, trial, sc, fl_s, n_legs,
                                                fl_opts=fl_opts, identify=False),
            "correct, identification on": _run(ship, gear, trial, sc, fl_s, n_legs, refs, **kw)}
    if cl is not None:
        rows["closed-loop fit, identification off"] = _run(ship, gear, cl, sc, fl_s, n_legs,
                                                           fl_opts=fl_opts, identify=False)
    dith = (0.0, dither_deg) if dither_deg > 0 else (0.0,)
    for fac, lab in ((0.5, "halved"), (2.0, "doubled")):
        bad = _scaled(trial, fac)

        def row(name, lab=lab, bad=bad, **o):
            rows[f"{lab}, {name}"] = _run(ship, gear, bad, sc, fl_s, n_legs, refs, **kw, **o)

        row("identification on")
        row("identification on, rebuild while FL steers (paper)", rebuild_at="fl")
        if dither_deg > 0:
            row(f"identification on, dither {dither_deg}°", dither_deg=dither_deg)
        for dd in (dith if full else ()):
            row("full identifier" + (f", dither {dd}°" if dd else ""), id_model="full",
                **({"dither_deg": dd} if dd else {}))
        if probe:
            top = 0.1 * gear.delta_max / DEG
            row(f"full identifier, dither {top:.1f}° (the budget's maximum)", id_model="full",
                dither_deg=top)
            row("full identifier, check relaxed (b's standard error ≤ 6 %)", id_model="full",
                id_sd_max=0.06)
        if froude:
            row("speed-normalised identifier", id_model="froude")
            row("speed-normalised identifier, check relaxed (b's standard error ≤ 7 %)",
                id_model="froude", id_sd_max=0.07)
    out = {"ship": ship.name, "fl_settling_s": fl_s, "rows": rows}
    if fr is not None:
        out["froude_trial"] = {"b_rel_trial": fr.b / trial.b,
                               "f_err_trial_pct": 100.0 * f_error(fr, trial, F_SPAN)}
    if cl is not None:
        out["closed_loop_fit"] = {"b_rel_trial": cl.b / trial.b,
                                  "f_err_trial_pct": 100.0 * f_error(cl, trial, F_SPAN)}
        K, T1, T2, T3 = ship.nomoto2()
        # r' per unit rudder at high frequency, K T3 / (T1 T2), over the first-order K / T
        # with T = T1 + T2 - T3: what short windows of small corrections see, against a trial
        out["nomoto2"] = {"K_1_s": K, "T1_s": T1, "T2_s": T2, "T3_s": T3,
                          "b_hf_over_b1": T3 * (T1 + T2 - T3) / (T1 * T2)}
    return out


def speed_change(gear: SteeringGear, fl_opts: dict, t_switch: float = 2 * LEG_S,
                 n_legs: int = 6) -> dict:
    """Experiment 3: the stand-in slows from 15 to 10 kn at ``t_switch`` (s)."""
    fast, slow = standin(_U15, "standin-15kn"), standin(10 * KNOT, "standin-10kn")
    ship = ScheduledSwitch(fast, slow, t_switch)
    m15, m10 = identified_model(fast, gear), identified_model(slow, gear)
    sc = _scenario(gear, n_legs)
    fl_s = _settle(simulate(ship, make_fl_adaptive(ship, {"gear": gear, **fl_opts}), sc), n_legs)
    refs = [m15 if (i + 1) * LEG_S <= t_switch else m10 for i in range(n_legs)]
    rows = {"KB at 15 kn, identification on": _run(ship, gear, m15, sc, fl_s, n_legs, refs,
                                                   fl_opts),
            "KB at 15 kn, identification on, rebuild while FL steers (paper)": _run(
                ship, gear, m15, sc, fl_s, n_legs, refs, fl_opts, rebuild_at="fl"),
            "KB at 15 kn, full identifier (id_model=full)": _run(
                ship, gear, m15, sc, fl_s, n_legs, refs, fl_opts, id_model="full"),
            "KB at 15 kn, identification off": _run(ship, gear, m15, sc, fl_s, n_legs,
                                                    fl_opts=fl_opts, identify=False),
            "KB at 15 kn, tables follow the speed (schedule), identification off": _run(
                ship, gear, m15, sc, fl_s, n_legs, fl_opts=fl_opts, identify=False,
                schedule=True)}
    # the reference after the change: a KB built at 10 kn (on the 10 kn legs only)
    ref10 = _run(ship, gear, m10, sc, fl_s, n_legs, fl_opts=fl_opts, identify=False)
    rows["KB at 10 kn (reference for the 10 kn legs), identification off"] = ref10
    return {"t_switch_s": t_switch, "fl_settling_s": fl_s, "rows": rows,
            "b_15kn": m15.b, "b_10kn": m10.b}


def extend(out_dir: str | Path, res: dict, gear: SteeringGear, prior: RBFYaw, fl_opts: dict,
           progress: Callable[[str], Any] | None = None) -> dict:
    """Run the adaptation experiments; add ``res["adaptation"]``, rewrite ``results.json``
    and append the section to ``report.md`` in ``out_dir``."""
    from ..results import write_json
    if progress is not None:
        progress("adaptation experiments: 3 scenarios, 35 runs of 4-6 alterations, 6 trial "
                 "fits (two to five minutes)")
    out = Path(out_dir)
    sd = standin()
    mariner = get_ship("mariner")
    ad = {"mariner": wrong_model(mariner, gear, prior, fl_opts, dither_deg=0.5,
                                 closed_loop=True, probe=True, full=True, froude=True),
          "mariner_spiral": spiral(mariner),
          "trial_scatter": trial_scatter(mariner, gear),
          "best_in_class": model_spiral(best_in_class(mariner, prior)),
          "trial_shifted": model_spiral(shifted(prior, spiral(mariner)["neutral_deg"])),
          "standin": wrong_model(sd, gear, identified_model(sd, gear), fl_opts, full=True),
          # at 10 kn the stand-in turns at most 0.4 deg/s: a reference at 0.3 deg/s for both
          "speed_change": speed_change(gear, {"ref": default_reference(r_max=0.3 * DEG)}),
          "f_span_deg_s": F_SPAN / DEG}
    res["adaptation"] = ad
    write_json(out / "results.json", res)
    with open(out / "report.md", "a") as fh:
        fh.write(report(ad))
    return ad


# --- Study (not in the report): which fit of the closed-loop data gives the model the KB needs


if __name__ == "__main__":
    print(id_variants_table(id_variants()))
