"""The runs of Borkowski's adaptation experiments (§2.4): the 1-DOF stand-in ship and the ship
that changes mid-run, the 90 deg alterations, one run of the hybrid against FL alone and its
identified ``f, b`` per alteration, and target A (the identified model against the trial fit).
:mod:`coursekeeper.reproduce.borkowski_adapt` runs the experiments and re-exports these names.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..autopilots.base import Value
from ..engine import Scenario, simulate
from ..kb.autopilots import KBHybrid
from ..kb.factories import make_kb_hybrid
from ..kb.model import RBFYaw, f_error, fit_rbf, fit_scale
from ..kb.region import KnowledgeBase
from ..kb.tables import Grid, build_tables
from ..models.base import Env, ShipModel, SteeringLimits
from ..models.norrbin import Norrbin
from ..ops import Ops
from ..results import SimResult
from ..units import DEG, KNOT
from .borkowski_adapt_spiral import F_SPAN, coverage, model_spiral

LEG_S = 800.0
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
