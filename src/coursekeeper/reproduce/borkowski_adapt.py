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

import math
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..autopilots.base import Value
from ..engine import Scenario, simulate
from ..kb.autopilots import KBHybrid, default_reference
from ..kb.factories import make_fl_adaptive, make_kb_hybrid
from ..kb.model import RBFYaw, ar1_widening, f_error, fit_froude, fit_rbf, fit_scale
from ..kb.region import KnowledgeBase
from ..kb.tables import Grid, build_tables
from ..kb.trial import identified_model, trial_log
from ..models import get_ship
from ..models.base import Env, ShipModel, SteeringLimits
from ..models.norrbin import Norrbin
from ..ops import Ops
from ..results import SimResult
from ..steering import SteeringGear
from ..units import DEG, KNOT
from .numbers import fmt

LEG_S = 800.0
F_SPAN = 0.5 * DEG          #: f errors over |r| <= 0.5 deg/s, the rates the alterations visit
TOL_PCT = 10.0              #: target on f and b (issue 9 item 3)
GAIN_PP = 3.0               #: target on the gain, percentage points

# 1-DOF stand-in with the Mariner's length, speed and gear; K, T, n3 ours (steady turn
# 0.6 deg/s at 35 deg rudder, like the Mariner; T = 25 s)
_K15, _T15, _N3_15 = 0.08, 25.0, 30000.0
_L, _U15 = 160.93, 15 * KNOT


def standin(U: float = _U15, name: str = "standin") -> Norrbin:
    """The 1-DOF stand-in at speed ``U`` (m/s), Froude-scaled from 15 kn."""
    q = U / _U15
    return Norrbin(name, K=_K15 * q, T=_T15 / q, n1=1.0, n3=_N3_15 / (q * q), L_m=_L, U0=U,
                   steering=SteeringLimits(35 * DEG, 2.5 * DEG, 1.0),
                   source="ours: Norrbin model, Mariner-like K, T; Froude scaling",
                   description=f"1-DOF stand-in at {U / KNOT:.0f} kn")


class ScheduledSwitch(ShipModel):
    """Ship ``a`` until ``t_switch`` (s), ship ``b`` after (same state layout): a scheduled
    model switch, e.g. a speed reduction.  A clock is the last state (``t' = 1``)."""

    def __init__(self, a: ShipModel, b: ShipModel, t_switch: float):
        super().__init__(f"{a.name}->{b.name}", a.L_m, a.U0, a.steering, a.source,
                         f"{a.description}, {b.description} from {t_switch:.0f} s")
        self.a, self.b, self.t_switch = a, b, float(t_switch)
        self.model = a.model + "-switched"
        self.state_names = tuple(a.state_names) + ("t",)
        self._i_t = len(a.state_names)
        self.i_psi, self.i_r, self.i_u, self.i_x, self.i_y = a.i_psi, a.i_r, a.i_u, a.i_x, a.i_y

    def rhs(self, x: Sequence[Value], delta: Value, env: Env, ops: Ops) -> list:
        i = self._i_t          # the engine appends the rudder angle after the ship's states
        ship = self.a if x[i] < self.t_switch else self.b
        return list(ship.rhs(x[:i], delta, env, ops)) + [1.0]

    def initial_state(self, psi: float = 0.0, r: float = 0.0, u: float | None = None,
                      x: float = 0.0, y: float = 0.0) -> list:
        return list(self.a.initial_state(psi, r, u, x, y)) + [0.0]

    def speed(self, x: Sequence[Value], ops: Ops) -> Value:
        return self.a.speed(x[:self._i_t], ops)

    def nomoto2(self) -> tuple[Any, Any, Any, Any]:
        return self.a.nomoto2()


def _scenario(gear, n_legs):
    cc = tuple((i * LEG_S, (90 * DEG if i % 2 == 0 else 0.0)) for i in range(n_legs))
    return Scenario(duration=n_legs * LEG_S, dt=0.2, course_changes=cc, steering=gear)


def _settle(res, n_legs):
    from ..metrics import compute_metrics
    return [lg["settling_s"] for lg in compute_metrics(res, 1.0 * DEG)["legs"]][:n_legs]


def _gains(fl_s, hy_s):
    return [100.0 * (f - h) / f if (np.isfinite(f) and np.isfinite(h) and f > 0) else math.nan
            for f, h in zip(fl_s, hy_s)]


def _kb(model, gear):
    return KnowledgeBase.build(build_tables(model, Grid(delta_max=gear.delta_max), gear), {})


def _scaled(model: RBFYaw, fac: float) -> RBFYaw:
    m = model.copy()
    m.theta *= fac
    m.b *= fac
    return m


def _errors(ap, refs, n_legs, k=1) -> list:
    """(b error %, f error %) of the identified model at the end of each alteration, against
    ``refs[i]`` (the reference model of leg i); ``k`` = 4: the model at the design speed
    (``id_model=froude``), else the tables' model."""
    out = []
    for i in range(n_legs):
        t_end = (i + 1) * LEG_S - 1.0
        p = min(ap.id_history, key=lambda h: abs(h[0] - t_end))[k]
        ref = refs[i]
        m = RBFYaw(ref.centres, ref.sigma, p[:-1], float(p[-1]))
        out.append((100.0 * (m.b / ref.b - 1.0), 100.0 * f_error(m, ref, F_SPAN)))
    return out


def _pe(ap, n_legs) -> list:
    """The excitation check's figures at the end of each alteration: (conditional information
    on b, b's relative standard error in %) of the identifier (``PEIdentifier``)."""
    out = []
    for i in range(n_legs):
        t_end = (i + 1) * LEG_S - 1.0
        h = min(ap.id_history, key=lambda h: abs(h[0] - t_end))
        out.append((float(h[2]), 100.0 * float(h[3])))
    return out


def _run(ship, gear, model, sc, fl_s, n_legs, refs=None, fl_opts=None, cl_ref=None,
         froude_ref=None, **opts):
    """One hybrid run: gains per alteration, rebuilds, identification errors against ``refs``
    (and against ``cl_ref``, a closed-loop fit, if given), the excitation check (windows that
    moved the model; b's information and relative standard error at the end of each
    alteration) and the swaps of tables made while the KB steered: the largest change of the
    order at a swap (deg)."""
    ap = make_kb_hybrid(ship, {"gear": gear, "kb": _kb(model, gear), "model": model,
                               **(fl_opts or {}), **opts})
    res = simulate(ship, ap, sc)
    row = {"gain_pct": _gains(fl_s, _settle(res, n_legs)), "rebuilds": ap.rebuilds,
           "rebuild_t_s": [float(t) for t in getattr(ap, "rebuild_t", [])],
           "legs": _legs(res, n_legs)}
    if ap.identify and ap.id_history and ap.id_model != "froude":
        row["model_after_2"] = p2 = _model_at(ap, 2 * LEG_S - 1.0)
        row["spiral_after_2"] = model_spiral(RBFYaw(model.centres, model.sigma,
                                                    np.array(p2["theta"]), p2["b"]))
        row["bias_after_2_deg"] = p2["bias_deg"]
    if ap.identify and ap.id_history and ap.id_model == "scale":
        row["target_a"] = target_a(ap, res, model, 2 * LEG_S)
        row["coverage_2"] = coverage(res, 2 * LEG_S)
        m = res.t < 2 * LEG_S - 1e-9
        row["full_batch_spiral_2"] = model_spiral(fit_rbf(res["r"][m], res["delta"][m],
                                                          float(res.t[1] - res.t[0])))
    if refs is not None and ap.identify:
        row["id_err_pct"] = _errors(ap, refs, n_legs)
        row["id_updates"] = ap.idf.n_updates
        row["pe"] = _pe(ap, n_legs)
        if cl_ref is not None:
            row["id_err_cl_pct"] = _errors(ap, [cl_ref] * n_legs, n_legs)
        if froude_ref is not None and ap.id_model == "froude":
            row["id_err_u0_pct"] = _errors(ap, [froude_ref] * n_legs, n_legs, k=4)
    if getattr(ap, "sched_log", None):
        row["sched"] = [(float(t), float(u)) for t, u in ap.sched_log]
    kb_swaps = [sw for sw in ap.swaps if sw[5]]
    if kb_swaps:
        row["swap_jump_deg"] = max(abs(sw[2] - sw[1]) for sw in kb_swaps) / DEG
        row["swap_jump_no_carry_deg"] = max(abs(sw[3] - sw[1]) for sw in kb_swaps) / DEG
        row["swap_step_deg"] = max(abs(sw[2] - sw[4]) for sw in kb_swaps) / DEG
    return row


def _legs(res, n_legs) -> list:
    """Per alteration: int |e| dt (deg s) over its 800 s and its overshoot (deg)."""
    from ..metrics import compute_metrics
    from ..units import wrap_pi
    e = np.abs(wrap_pi(res["psi"] - res["psi_set"]))
    legs = compute_metrics(res, 1.0 * DEG)["legs"]
    out = []
    for i in range(n_legs):
        m = (res.t >= i * LEG_S - 1e-9) & (res.t < (i + 1) * LEG_S - 1e-9)
        out.append({"iae_deg_s": float(np.trapezoid(e[m], res.t[m])) / DEG,
                    "overshoot_deg": float(legs[i]["overshoot_deg"])})
    return out


def _model_at(ap, t: float) -> dict:
    """The identifier's model at ship time ``t``: its parameters (on the tables' basis) and the
    KB's integral state then (the observer's rudder bias, deg)."""
    h = min(ap.id_history, key=lambda h: abs(h[0] - t))
    p = h[1]
    return {"theta": [float(x) for x in p[:-1]], "b": float(p[-1]),
            "bias_deg": float(h[5]) / DEG}


def target_a(ap: KBHybrid, res: SimResult, prior: RBFYaw, t_end: float) -> dict:
    """Target (a) for the time-scale identifier at ship time ``t_end`` (s): its scale ``c``
    (relative to ``prior``) with the 95 % intervals it carries (widened for the residuals'
    lag-1 autocorrelation, and plain), against the batch fit of the same closed-loop log up to
    ``t_end`` in the same class (:func:`~coursekeeper.kb.model.fit_scale`): with all windows
    alike, and with the identifier's forgetting (which the recursion must equal)."""
    h = min(ap.id_history, key=lambda h: abs(h[0] - (t_end - 1.0)))
    lo, hi, lo_p, hi_p, a = h[6]
    m = res.t < t_end - 1e-9
    r, d, dt = res["r"][m], res["delta"][m], float(res.t[1] - res.t[0])
    batch = fit_scale(r, d, dt, prior)
    return {"t_s": float(h[0]), "c": float(h[1][-1]) / prior.b, "ci95": [lo, hi],
            "ci95_plain": [lo_p, hi_p], "lag1": a, "batch": batch,
            "batch_forgotten": fit_scale(r, d, dt, prior, forget=ap.id_forget),
            "met": bool(lo <= batch <= hi), "met_plain": bool(lo_p <= batch <= hi_p)}


#: quasi-steady windows of :func:`coverage`: this long (s), the rate within RATE_BAND (rad/s) and
#: the rudder within RUDDER_BAND (rad) over it
STEADY_WIN_S, RATE_BAND, RUDDER_BAND = 20.0, 0.01 * DEG, 0.5 * DEG


def coverage(res: SimResult, t_end: float) -> dict:
    """What a closed-loop log up to ``t_end`` (s) shows of the steady turning characteristic:
    the share of time per band of rudder angle, the largest rate, and the quasi-steady windows
    (``STEADY_WIN_S`` with the rate within ``RATE_BAND`` and the rudder within
    ``RUDDER_BAND``), on course (|r| < 0.05 deg/s) and in turns, with their mean rate and
    rudder."""
    m = res.t < t_end - 1e-9
    r, d = np.asarray(res["r"])[m], np.asarray(res["delta"])[m]
    dt = float(res.t[1] - res.t[0])
    bands = ((0, 2), (2, 5), (5, 10), (10, 20), (20, 40))
    share = {f"{lo}-{hi}": float(np.mean((np.abs(d) >= lo * DEG) & (np.abs(d) < hi * DEG)))
             for lo, hi in bands}
    n = int(round(STEADY_WIN_S / dt))
    from numpy.lib.stride_tricks import sliding_window_view as win
    rw, dw = win(r, n + 1)[::5], win(d, n + 1)[::5]
    ok = (np.ptp(rw, axis=1) < RATE_BAND) & (np.ptp(dw, axis=1) < RUDDER_BAND)
    rm, dm = rw[ok].mean(axis=1), dw[ok].mean(axis=1)
    on = np.abs(rm) < 0.05 * DEG
    out = {"rudder_share": share, "r_max_deg_s": float(np.max(np.abs(r))) / DEG,
           "steady_on_course": int(on.sum()), "steady_in_turns": int((~on).sum()),
           "steady_rudder_on_course_deg": float(dm[on].mean()) / DEG if on.any() else math.nan}
    if (~on).any():
        out["steady_turn_rates_deg_s"] = [float(x) / DEG for x in rm[~on]]
    return out


def shifted(m: RBFYaw, neutral_deg: float) -> RBFYaw:
    """``m`` with its steady-turn map moved along the rudder axis so that its neutral rudder
    is ``neutral_deg`` (what a rudder bias, e.g. the KB's integral state, does to it):
    ``f -> f + b d`` with ``d`` the neutral rudder's change, exactly, through a constant base
    function (the Gaussians' least-squares fit of the constant would not be exact)."""
    d = (model_spiral(m)["neutral_deg"] - neutral_deg) * DEG
    return _Biased(m.centres, m.sigma, m.theta, m.b, d)


class _Biased(RBFYaw):
    """:class:`RBFYaw` plus ``b d``: the same model with the rudder ``delta + d``."""

    def __init__(self, centres, sigma, theta, b, d):
        super().__init__(centres, sigma, theta, b)
        self.d = float(d)

    def f(self, r):
        return super().f(r) + self.b * self.d


def best_in_class(ship: ShipModel, basis: RBFYaw, max_deg: float = 20.0) -> RBFYaw:
    """The model of the identifiers' class (``f`` on ``basis``' base functions, its ``b``)
    fitted directly to ``ship``'s exact spiral: on a steady turn ``f(r) = -b delta``, so ``f``
    is the least-squares fit of ``-b delta`` at the steady rates of 41 rudder angles within
    ``+-max_deg`` (deg)."""
    from ..kb.model import rbf_features
    ds = np.linspace(-max_deg, max_deg, 41) * DEG
    rs = np.array([ship.steady_turn_rate(x) for x in ds])
    X = rbf_features(rs, basis.centres, basis.sigma)
    th = np.linalg.lstsq(X, -basis.b * ds, rcond=None)[0]
    return RBFYaw(basis.centres, basis.sigma, th, basis.b)


#: rudder angles of target (b), deg: the spiral test from neutral, 5-20 deg
SPIRAL_DEG = (5.0, 10.0, 15.0, 20.0)
#: targets (issue 18): steady rate within this of the ship's (%), neutral rudder within (deg),
#: int |e| dt per alteration within this of the correct-model KB's (%), overshoot at most (deg)
TARGET_RATE_PCT, TARGET_NEUTRAL_DEG, TARGET_IAE_PCT, TARGET_OVERSHOOT_DEG = 10.0, 0.2, 5.0, 1.0


def neutral_rudder(rate_of: Callable[[float], float], lo: float = -5 * DEG, hi: float = 5 * DEG,
                   n: int = 30) -> float:
    """The rudder (rad) of zero steady turn rate, by bisection on ``rate_of(delta)``."""
    a, b = lo, hi
    fa = rate_of(a)
    for _ in range(n):
        m = 0.5 * (a + b)
        fm = rate_of(m)
        if (fm > 0) == (fa > 0):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


def spiral(ship: ShipModel) -> dict:
    """The ship's spiral test: steady turn rate (deg/s) at :data:`SPIRAL_DEG` to starboard and
    port, and its neutral rudder (deg)."""
    rates = {f"{sg * d:g}": ship.steady_turn_rate(sg * d * DEG) / DEG
             for d in SPIRAL_DEG for sg in (1, -1)}
    return {"rate_deg_s": rates, "neutral_deg": neutral_rudder(ship.steady_turn_rate) / DEG}


def model_spiral(m: RBFYaw) -> dict:
    """The same for a model ``r' = f(r) + b delta`` (its steady rates, its neutral rudder
    ``-f(0)/b``)."""
    rates = {f"{sg * d:g}": m.steady_rate(sg * d * DEG) / DEG for d in SPIRAL_DEG
             for sg in (1, -1)}
    return {"rate_deg_s": rates, "neutral_deg": -float(m.f(np.array([0.0]))[0]) / m.b / DEG}


def spiral_error(m: dict, ship_sp: dict) -> tuple[float, float]:
    """(largest |steady rate error| in % over the spiral's angles, neutral rudder error deg)."""
    errs = [100.0 * abs(m["rate_deg_s"][k] / v - 1.0) if np.isfinite(m["rate_deg_s"][k])
            else math.inf for k, v in ship_sp["rate_deg_s"].items()]
    return max(errs), m["neutral_deg"] - ship_sp["neutral_deg"]


def trial_scatter(ship: ShipModel, gear: SteeringGear,
                  seeds: Iterable[int] = range(6)) -> list:
    """The random-step trial fit (:func:`identified_model`) for each seed: b relative to seed
    0's, f's error against seed 0's, and its spiral against the ship's."""
    fits = [identified_model(ship, gear, seed=s) for s in seeds]
    ref = fits[0]
    sp = spiral(ship)
    out = []
    for s, m in zip(seeds, fits):
        ms = model_spiral(m)
        rate_err, neutral_err = spiral_error(ms, sp)
        out.append({"seed": int(s), "b_rel": m.b / ref.b,
                    "f_err_pct": 100.0 * f_error(m, ref, F_SPAN), "spiral": ms,
                    "rate_err_pct": rate_err, "neutral_err_deg": neutral_err})
    return out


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


# --- Study (not in the report): which fit of the closed-loop data gives the model the KB needs

def _lowpass(u, tau: float, h: float, n: int = 1):
    """``u`` (along axis 0) through ``n`` first-order lags ``1/(1 + tau s)`` (exact for an
    input held over each sample period ``h``)."""
    from scipy.signal import lfilter
    a = math.exp(-h / tau)
    for _ in range(n):
        u = lfilter([1.0 - a], [1.0, -a], u, axis=0)
    return u


def svf_fit(r: np.ndarray, d: np.ndarray, h: float, basis: RBFYaw, tau: float,
            n: int) -> RBFYaw:
    """Idea (a): the state-variable-filter fit, ``L r' = theta^T L xi(r) + b L delta`` with
    ``L = 1/(1 + tau s)^n`` on every signal (``L r' = (L_{n-1} r - L_n r)/tau``): the
    equation error weighted towards the frequencies below ``1/tau``."""
    from ..kb.model import rbf_features, ridge_ls
    y = ((_lowpass(r, tau, h, n - 1) if n > 1 else r) - _lowpass(r, tau, h, n)) / tau
    X = np.column_stack([_lowpass(rbf_features(r, basis.centres, basis.sigma), tau, h, n),
                         _lowpass(d, tau, h, n)])
    k = int(5 * n * tau / h)            # the filters' start-up
    w = ridge_ls(X[k:], y[k:])
    return RBFYaw(basis.centres, basis.sigma, w[:-1], float(w[-1]))


def _scale_fit(r, d, h, prior: RBFYaw) -> RBFYaw:
    """Idea (b), the static map kept: ``r' = c (f_prior(r) + b_prior delta)``, one time scale
    ``c`` fitted (the halved and doubled models differ from the trial fit by just that)."""
    from ..kb.model import window_regressors
    X, y = window_regressors(r, d, h, max(1, int(round(2.0 / h))), prior.centres, prior.sigma)
    x = X @ prior.params()
    return _scaled(prior, float(x @ y / (x @ x)))


def _lead_fit(r, d, h, Tn: float, Td: float) -> RBFYaw:
    """Idea (c): the rudder through the lead-lag ``(1 + Tn s)/(1 + Td s)`` before the fit, so
    that a Nomoto-2 ship (``Tn = T3, Td = T2``) looks first order from it."""
    return fit_rbf(r, Tn / Td * d + (1.0 - Tn / Td) * _lowpass(d, Td, h), h)


def _free_lead_fit(r, d, h, basis: RBFYaw, Td: float) -> RBFYaw:
    """Idea (b'), a second rudder regressor: ``r' = theta^T xi + b1 delta + b2 L delta`` with
    ``L = 1/(1 + Td s)``; the KB gets the low-frequency gain ``b1 + b2``."""
    from ..kb.model import ridge_ls, window_means, window_regressors
    n_win = max(1, int(round(2.0 / h)))
    X, y = window_regressors(r, d, h, n_win, basis.centres, basis.sigma)
    w = ridge_ls(np.column_stack([X, window_means(_lowpass(d, Td, h), n_win)]), y)
    return RBFYaw(basis.centres, basis.sigma, w[:-2], float(w[-2] + w[-1]))


def _oe_fit(r, d, h, prior: RBFYaw, horizon_s: float = 20.0, every_s: float = 10.0) -> RBFYaw:
    """Output error: ``theta, b`` that best simulate ``r`` over ``horizon_s`` from every
    ``every_s`` (Euler at ``h``, measured rudder), from the prior (scipy least_squares)."""
    from scipy.optimize import least_squares

    from ..kb.model import rbf_features
    N = int(horizon_s / h)
    starts = np.arange(0, r.size - N - 1, int(every_s / h))
    meas = r[starts[None, :] + np.arange(N)[:, None]]
    sc = 1e-3

    def resid(p):
        th, b = p[:-1] * sc, p[-1] * sc
        rh, out = r[starts].copy(), np.empty((N, starts.size))
        for k in range(N):
            out[k] = rh
            rh = rh + h * (rbf_features(rh, prior.centres, prior.sigma) @ th + b * d[starts + k])
        return ((out - meas) / DEG).ravel()

    w = least_squares(resid, prior.params() / sc, max_nfev=60).x * sc
    return RBFYaw(prior.centres, prior.sigma, w[:-1], float(w[-1]))


def id_variants(n_legs: int = 4) -> dict:
    """Fits of the Mariner's closed-loop data by several identification ideas (issue 9 item 3),
    each against the trial fit: b and f errors on the logs of the 90/90 experiment steered by
    KBs on the trial fit ×1 / ×0.5 / ×2 (identification off, no dither), and the gains of a KB
    built on the fit of the correct-model KB's log.  Batch fits: what an on-line identifier
    with the same regression converges to over its memory.  Measured once for
    docs/borkowski.md §8 (``python -m coursekeeper.reproduce.borkowski_adapt``)."""
    from ..steering import SteeringGear
    ship = get_ship("mariner")
    gear = SteeringGear(35 * DEG, 2.5 * DEG, 1.0)
    trial = identified_model(ship, gear, seed=0)
    fl_opts = {"ref": default_reference()}
    sc = _scenario(gear, n_legs)
    fl_s = _settle(simulate(ship, make_fl_adaptive(ship, {"gear": gear, **fl_opts}), sc), n_legs)

    def gains(model):
        return _run(ship, gear, model, sc, fl_s, n_legs, fl_opts=fl_opts,
                    identify=False)["gain_pct"]

    logs = {}
    for fac in (1.0, 0.5, 2.0):
        m = _scaled(trial, fac)
        ap = make_kb_hybrid(ship, {"gear": gear, "kb": _kb(m, gear), "model": m,
                                   "identify": False, **fl_opts})
        res = simulate(ship, ap, sc)
        logs[fac] = (np.asarray(res["r"]), np.asarray(res["delta"]), float(res.t[1] - res.t[0]))
    K, T1, T2, T3 = ship.nomoto2()
    ideas = {
        "window 2 s (the identifier's regression)": lambda r, d, h: fit_rbf(r, d, h),
        "window 20 s": lambda r, d, h: fit_rbf(r, d, h, window_s=20.0),
        "(a) low-pass 1/(1+20s)^2 on r, xi, delta": lambda r, d, h: svf_fit(r, d, h, trial,
                                                                              20.0, 2),
        "(a) low-pass 1/(1+40s)^3": lambda r, d, h: svf_fit(r, d, h, trial, 40.0, 3),
        "(b) static map kept, time scale fitted": lambda r, d, h: _scale_fit(r, d, h, trial),
        "(b') second rudder regressor, lag 4 s": lambda r, d, h: _free_lead_fit(r, d, h, trial,
                                                                                4.0),
        f"(c) lead-lag (1+T3 s)/(1+T2 s), published T3 {T3} s, T2 {T2} s":
            lambda r, d, h: _lead_fit(r, d, h, T3, T2),
        "(c) lead-lag with 0.8 T3": lambda r, d, h: _lead_fit(r, d, h, 0.8 * T3, T2),
        "output error, 20 s horizon": lambda r, d, h: _oe_fit(r, d, h, trial),
    }
    rows = {"trial fit (reference)": {"b_err_pct": [0.0] * 3, "f_err_pct": 0.0,
                                      "gain_pct": gains(trial)}}
    for name, fit in ideas.items():
        ms = {fac: fit(*logs[fac]) for fac in logs}
        rows[name] = {"b_err_pct": [100.0 * (ms[f].b / trial.b - 1.0) for f in logs],
                      "f_err_pct": 100.0 * f_error(ms[1.0], trial, F_SPAN),
                      "gain_pct": gains(ms[1.0])}
    return {"fl_settling_s": fl_s, "rows": rows}


def id_variants_table(V: dict) -> str:
    """Markdown table of :func:`id_variants`."""
    ref = V["rows"]["trial fit (reference)"]["gain_pct"]
    L = ["| fit of the closed-loop data | b error [%] on the logs of the KB ×1 / ×0.5 / ×2 "
         "| f error [%] (×1) | gain of its KB per alteration [%] (pp from the trial fit's) |",
         "|---|---|---|---|"]
    for name, row in V["rows"].items():
        g = " / ".join(f"{_f(x)}" for x in row["gain_pct"])
        dg = " / ".join(f"{_f(x - y)}" for x, y in zip(row["gain_pct"], ref))
        L.append(f"| {name} | " + " / ".join(f"{_f(b, 0)}" for b in row["b_err_pct"])
                 + f" | {_f(row['f_err_pct'], 0)} | {g} ({dg}) |")
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    print(id_variants_table(id_variants()))
