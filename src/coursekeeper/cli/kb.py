"""``coursekeeper kb build``: build and save a knowledge base (Borkowski §2.1-2.2).

``coursekeeper kb build --ship NAME [--grid KEY=V,...] [--from-log FILE] --out FILE.npz [--json]``

The tables come from the ship's exact yaw model (1-DOF ships), from an RBF model fitted to an
open-loop trial of the ship (3-DOF ships such as the Mariner), or, with ``--from-log``, from a
recorded trajectory (CSV or NPZ written by ``coursekeeper simulate --out``: ``psi, r, delta,
delta_c``), binned where the log has data and filled from a fit to the same log elsewhere.
"""
from __future__ import annotations

import argparse
from typing import Any

from ..errors import ConfigError, DataError
from .common import emit_json, out_file


def register(sub: Any) -> None:
    p = sub.add_parser("kb", help="knowledge base of the Borkowski autopilot: build (--check: cube "
                                "invariants)",
                       description="Knowledge base (tables R, Psi, Delta and the Region cube) of "
                                   "Borkowski's adaptive course-keeping system.")
    ks = p.add_subparsers(dest="kb_command", metavar="ACTION")
    b = ks.add_parser("build", help="build tables and Region cube, save to .npz")
    b.add_argument("--ship", required=True, help="built-in ship name or ship .toml")
    b.add_argument("--grid", default="", metavar="KEY=V,...",
                   help="grid overrides in degrees/seconds, e.g. 'dr_deg_s=0.05,de_deg=0.5,dt=2' "
                        "(keys: dt, r_max_deg_s, dr_deg_s, e_max_deg, de_deg, delta_max_deg, "
                        "ddelta_deg, ddelta_dec_deg, r0_deg_s, e0_deg, delta0_deg, h, k_max)")
    b.add_argument("--from-log", metavar="FILE", help="recorded trajectory (.csv or .npz)")
    b.add_argument("--out", required=True, metavar="FILE.npz")
    b.add_argument("--check", action="store_true", help="also run the cube invariant checks")
    b.add_argument("--json", action="store_true",
                   help="print nodes, k_max, finite_fraction, build_s")
    b.set_defaults(func=run_build)
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])


def _finite_grid(spec: str) -> None:
    """Every number of ``--grid`` finite (the grid's own checks give the ranges)."""
    import math

    for item in filter(None, (x.strip() for x in spec.split(","))):
        key, _, v = item.partition("=")
        try:
            f = float(v)
        except ValueError:
            continue  # Grid.parse names it
        if not math.isfinite(f):
            raise ConfigError(f"--grid {key.strip()}={v.strip()}: must be a finite number")


def run_build(args: argparse.Namespace) -> int:
    import numpy as np

    from ..config import get_ship
    from ..kb.model import fit_rbf
    from ..kb.region import KnowledgeBase, check_region
    from ..kb.tables import Grid, build_tables, tables_from_log
    from ..kb.trial import ship_model
    from ..results import SimResult
    from ..steering import SteeringGear

    if not str(args.out).endswith(".npz"):
        raise ConfigError(f"--out {args.out}: must end in .npz")
    out_file(args.out, "--out")
    ship = get_ship(args.ship)
    gear = SteeringGear.of(ship)
    _finite_grid(args.grid)
    grid = Grid.parse(args.grid, delta_max=gear.delta_max)
    if grid.delta_max > gear.delta_max + 1e-12:
        raise ConfigError(f"--grid delta_max_deg: wider than the ship's rudder limit "
                          f"{gear.delta_max * 57.29577951308232:g} deg")
    meta = {"ship": ship.name, "grid_spec": args.grid}
    if args.from_log:
        res = SimResult.load(args.from_log)
        for k in ("psi", "r", "delta", "delta_c"):
            if k not in res:
                raise DataError(f"{args.from_log}: needs signal {k!r} (a 'simulate --out' log)")
        h = float(res.t[1] - res.t[0])
        fill = fit_rbf(res["r"], res["delta"], h)
        tables = tables_from_log(res.t, res["psi"], res["r"], res["delta"], res["delta_c"], grid,
                                 gear, fill_model=fill, source=f"log {args.from_log}")
        meta["from_log"] = str(args.from_log)
        assert tables.log_count is not None   # tables_from_log counts the samples per bin
        meta["log_bins"] = int(np.sum(tables.log_count > 0))
    else:
        tables = build_tables(ship_model(ship, gear), grid, gear, source=f"model of {ship.name}")
    kb = KnowledgeBase.build(tables, meta)
    try:
        kb.save(args.out)
    except OSError as e:
        raise ConfigError(f"--out {args.out}: cannot write: {e.strerror}") from None
    out = kb.summary()
    if args.from_log:
        out["log_bins"] = meta["log_bins"]
    warn = grid.check_sizing(gear)
    if warn:
        out["warnings"] = warn
    if args.check:
        out["check"] = check_region(kb)
    if args.json:
        emit_json(out)
    else:
        print(f"wrote {args.out}: {out['nodes']} nodes, k_max {out['k_max']}, "
              f"finite {100 * out['finite_fraction']:.1f} %, "
              f"cube built in {1000 * out['build_s']:.0f} ms")
        for w in warn:
            print(f"warning: {w}")
    return 0
