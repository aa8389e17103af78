"""The registry factories of Borkowski's autopilots: ``fl-adaptive``, ``kb-hybrid`` and ``kb``
(:mod:`coursekeeper.autopilots.registry` builds them by name).

Each turns the registry's options (degrees and seconds at the edge) into the laws of
:mod:`.autopilots`.  A KB without a given prior takes the ship's model from
:func:`.trial.ship_model`, which for a 3-DOF ship runs a simulated trial: this module is
assembly (docs/architecture.md, "Layers"), above the engine, as the registry is.
"""
from __future__ import annotations

from typing import Any

from ..autopilots.scheduling import pop_schedule
from ..errors import ConfigError
from ..models.base import ShipModel
from ..reference import ReferenceModel3
from ..steering import SteeringGear
from ..units import DEG
from .autopilots import FLAutopilot, HybridConfig, KBHybrid, default_reference
from .fl import Authority, FLAdaptive, FLGains, fit_to_ship
from .model import RBFYaw
from .region import KnowledgeBase
from .switching import Switch
from .tables import Grid, build_tables
from .trial import ship_model


def _pop_gear(ship: ShipModel, opts: dict[str, Any]) -> SteeringGear:
    g = opts.pop("gear", None)
    if g is None:
        return SteeringGear.of(ship)
    if not isinstance(g, SteeringGear):
        raise ConfigError("option gear: expected a SteeringGear")
    return g


def _pop_law(ship: ShipModel, opts: dict[str, Any], gear: SteeringGear,
             dt: float) -> FLAdaptive:
    fl = opts.pop("fl", None)
    if fl is None:
        gains = FLGains()
    elif isinstance(fl, FLGains):
        gains = fl
    elif isinstance(fl, dict):
        gains = FLGains(**fl)
    else:
        raise ConfigError("option fl: expected FLGains or a dict of its fields")
    ref, default_ref = opts.pop("ref", True), None
    if ref is True:
        ref = default_ref = default_reference()
    elif isinstance(ref, dict):
        ref = ReferenceModel3(**ref)
    elif ref is False or ref is None:
        ref = None
    elif not isinstance(ref, ReferenceModel3):
        raise ConfigError("option ref: expected True/False, a dict or a ReferenceModel3")
    theta0 = opts.pop("theta0", None)
    if fl is None or ref is default_ref:     # defaults the ship cannot follow: its own (fl.py)
        g, r = fit_to_ship(gains, ref, Authority.of(ship, gear.delta_max))
        gains, ref = (g if fl is None else gains), (r if ref is default_ref else ref)
    return FLAdaptive(gear.delta_max, dt, gains, ref, theta0)


def _check_empty(name: str, opts: dict[str, Any]) -> None:
    if opts:
        raise ConfigError(f"autopilot {name!r} does not take option(s) {', '.join(sorted(opts))}")


def make_fl_adaptive(ship: ShipModel, opts: dict[str, Any]) -> FLAutopilot:
    """Factory of ``fl-adaptive``.  Options: ``dt`` (s, 0.2), ``gear``, ``fl`` (FLGains fields),
    ``ref`` (True, False = step mode, dict of ReferenceModel3 fields), ``theta0``."""
    opts = dict(opts)
    dt = float(opts.pop("dt", 0.2))
    gear = _pop_gear(ship, opts)
    law = _pop_law(ship, opts, gear, dt)
    _check_empty("fl-adaptive", opts)
    return FLAutopilot(law, dt)


def _pop_kb(ship: ShipModel, opts: dict[str, Any], gear: SteeringGear,
            law: FLAdaptive) -> tuple[KnowledgeBase, RBFYaw]:
    kb = opts.pop("kb", None)
    grid = opts.pop("grid", None)
    prior = opts.pop("model", None)
    seed = int(opts.pop("seed", 0))
    if isinstance(kb, str):
        kb = KnowledgeBase.load(kb)
    if grid is None:
        grid = kb.grid if kb is not None else Grid(delta_max=gear.delta_max)
    elif isinstance(grid, str):
        grid = Grid.parse(grid, delta_max=gear.delta_max)
    if prior is None:
        prior = ship_model(ship, gear, law.g.r_span, law.g.m, seed)
    if kb is None:
        kb = KnowledgeBase.build(build_tables(prior, grid, gear, source=f"model of {ship.name}"),
                                 {"ship": ship.name})
    return kb, prior


def _pop_ctl(opts: dict[str, Any]) -> dict[str, Any]:
    keys = ("j_mode", "lam", "tau", "near_k", "j_slack", "kstar", "orders", "fine_step",
            "accel")
    return {k: opts.pop(k) for k in keys if k in opts}


def make_kb_hybrid(ship: ShipModel, opts: dict[str, Any]) -> KBHybrid:
    """Factory of ``kb-hybrid``.  Options: those of ``fl-adaptive``, plus ``kb`` (a
    KnowledgeBase or .npz path), ``grid`` (Grid or ``"key=value,..."``), ``model`` (the prior
    RBFYaw), ``seed`` (trial seed), controller options ``j_mode`` (change/lookahead/literal),
    ``lam`` (per j_mode), ``tau, near_k, j_slack, kstar``, ``orders`` (fine/relative),
    ``fine_step`` (rad), ``accel`` (True: the change J's heading ahead includes the predicted
    yaw acceleration), ``integral`` (True: the KB decides on the rudder plus an estimated
    bias), switch options ``rule`` (paper/simple), ``n_pr_lf``, ``n_lf_pr``, ``k_close``,
    ``identify`` (True), ``rebuild_tol`` (0.1), identification ``id_forget`` (0.995),
    ``id_pe_min`` (2), ``id_model`` (scale / full / froude), ``id_sd_max`` (0.03 full and
    froude, 0.15 scale), ``schedule`` (False), ``schedule_tau`` (30 s), ``schedule_tol`` (0.02),
    ``id_cover_min`` (0.1), ``rebuild_at`` (steady / fl / fl-start / always),
    ``rebuild_gain`` (0.8), dither ``dither_deg`` (0: off), ``dither_hold_s`` (4),
    ``dither_seed`` (0)."""
    return _make_hybrid(ship, dict(opts), "kb-hybrid", rule="paper", identify=True)


def make_kb(ship: ShipModel, opts: dict[str, Any]) -> KBHybrid:
    """Factory of ``kb``: the knowledge base steering whenever it has a finite decision, the FL
    as fallback off the grid; no identification."""
    return _make_hybrid(ship, dict(opts), "kb", rule="simple", identify=False)


def _pop_ident(opts: dict[str, Any]) -> dict[str, Any]:
    """Identification and dither options (degrees and seconds at the edge, SI inside)."""
    kw = {}
    for k, key, conv in (("id_forget", "id_forget", float), ("id_pe_min", "id_pe_min", float),
                         ("dither_deg", "dither", lambda v: float(v) * DEG),
                         ("dither_hold_s", "dither_hold", float),
                         ("dither_seed", "dither_seed", int),
                         ("rebuild_at", "rebuild_at", str),
                         ("rebuild_gain", "rebuild_gain", float),
                         ("id_cover_min", "id_cover_min", float),
                         ("id_sd_max", "id_sd_max", float),
                         ("id_model", "id_model", str)):
        if k in opts:
            try:
                kw[key] = conv(opts.pop(k))
            except (TypeError, ValueError):
                raise ConfigError(f"option {k}: expected a number") from None
    return kw


def _make_hybrid(ship: ShipModel, opts: dict[str, Any], name: str, rule: str,
                 identify: bool) -> KBHybrid:
    dt = float(opts.pop("dt", 0.2))
    gear = _pop_gear(ship, opts)
    law = _pop_law(ship, opts, gear, dt)
    kb_opts: dict[str, Any] = {k: opts.pop(k) for k in ("kb", "grid", "model", "seed")
                               if k in opts}
    ctl = _pop_ctl(opts)
    # the switch's own defaults (the paper's counters) unless an option is given
    sw_kw: dict[str, Any] = {k: int(opts.pop(k)) for k in ("n_pr_lf", "n_lf_pr", "k_close")
                             if k in opts}
    if "fl_progress" in opts:
        sw_kw["fl_progress"] = opts.pop("fl_progress")
    sw = Switch(rule=opts.pop("rule", rule), **sw_kw)
    idk = _pop_ident(opts)
    for k, default in (("identify", identify), ("adapt_fl_in_kb", False), ("observer", True),
                       ("integral", True)):
        idk[k] = bool(opts.pop(k, default))
    idk["rebuild_tol"] = float(opts.pop("rebuild_tol", 0.1))
    idk["schedule"], idk["schedule_tau"] = pop_schedule(opts)
    if "schedule_tol" in opts:
        try:
            idk["schedule_tol"] = float(opts.pop("schedule_tol"))
        except (TypeError, ValueError):
            raise ConfigError("option schedule_tol: expected a number") from None
    _check_empty(name, opts)
    cfg = HybridConfig(U0=ship.U0, **idk)   # checked before the (costly) knowledge base is built
    kb, prior = _pop_kb(ship, kb_opts, gear, law)
    ap = KBHybrid(kb, law, gear, cfg, ctl, sw, prior, dt=dt)
    ap.name = name
    return ap
