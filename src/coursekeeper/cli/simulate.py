"""``coursekeeper simulate``: one run of a ship with an autopilot (or an open-loop rudder).

Flags override the scenario file (``--config``).  ``--out DIR`` writes ``trajectory.csv``
(degrees, for people), ``trajectory.npz`` (SI), ``metrics.json`` and PNG figures; ``--json``
prints ``{"metrics": {...}, "final": {...}}``.
"""
from __future__ import annotations

import argparse
import math
from dataclasses import replace

from ..autopilots.base import OpenLoop
from ..autopilots.registry import AUTOPILOTS, DESCRIPTIONS, make_autopilot
from ..config import read_scenario, steering_for
from ..engine import Scenario, simulate
from ..errors import ConfigError
from ..guidance import one_course_change
from ..metrics import compute_metrics
from ..models import get_ship
from ..sensors import Sensor
from ..units import DEG, KNOT, wrap_2pi
from .common import emit_json, float_in, int_in, out_dir, write_json


def register(sub):
    p = sub.add_parser("simulate", help="simulate a ship with an autopilot",
                       description="Simulate one run.  Degrees and seconds on the flags; "
                                   "a scenario file (--config) sets everything else.")
    add_run_flags(p)
    p.add_argument("--out", help="folder for trajectory.csv/.npz, metrics.json, PNGs")
    p.add_argument("--json", action="store_true", help="print metrics and final state as JSON")
    p.set_defaults(func=run)


def add_run_flags(p):
    p.add_argument("--ship", help="built-in ship name (see 'coursekeeper ships') or ship .toml")
    p.add_argument("--autopilot", metavar="NAME",
                   help="one of: " + ", ".join(f"{k} ({v})" for k, v in DESCRIPTIONS.items()))
    p.add_argument("--integral", action="store_true",
                   help="integral action (lqr, lqr-observer, lqg: Lee eqs 25-29)")
    p.add_argument("--rho", type=float_in(0, 1e9, "--rho", lo_open=True), metavar="X",
                   help="rudder weight of the travel-time index (lqr family; default 2 k_sigma)")
    p.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="any other autopilot option, e.g. --option poles=[-0.5,-0.3] "
                        "(VALUE read as JSON if it parses, else as text); repeatable")
    p.add_argument("--course-change", type=float_in(-360, 360, "--course-change"), metavar="DEG",
                   help="change the set course by DEG (starboard positive)")
    p.add_argument("--course-change-at", type=float_in(0, 1e7, "--course-change-at"),
                   metavar="S", help="time of the course change (default 0 s)")
    p.add_argument("--rudder", type=float_in(-90, 90, "--rudder"), metavar="DEG",
                   help="open-loop constant rudder order (implies --autopilot none)")
    p.add_argument("--duration", type=float_in(0, 1e7, "--duration", lo_open=True), metavar="S")
    p.add_argument("--dt", type=float_in(0, 10, "--dt", lo_open=True), metavar="S",
                   help="plant integration step (default 0.1 s)")
    p.add_argument("--seed", type=int_in(0, 2**63 - 1, "--seed"), metavar="N")
    p.add_argument("--heading-noise", type=float_in(0, 90, "--heading-noise"), metavar="DEG",
                   help="gyro noise standard deviation")
    p.add_argument("--rate-noise", type=float_in(0, 90, "--rate-noise"), metavar="DEG_S",
                   help="rate-of-turn noise standard deviation")
    p.add_argument("--band", type=float_in(0, 90, "--band", lo_open=True), metavar="DEG",
                   default=1.0, help="settling band of the metrics (default 1 deg)")
    p.add_argument("--config", metavar="scenario.toml", help="scenario file (README: Scenario files)")
    # the seaway and course-change modes (docs/seaway.md)
    p.add_argument("--sea-state", type=int_in(0, 9, "--sea-state"), metavar="N",
                   help="waves of WMO sea state N (0..9): mean Hs and modal period")
    p.add_argument("--wave-dir", type=float_in(-360, 360, "--wave-dir"), metavar="DEG",
                   help="direction the waves come from (compass; default from ahead)")
    p.add_argument("--wave-spectrum", choices=("jonswap", "pm"), help="wave spectrum (default jonswap)")
    p.add_argument("--wave-method", choices=("sinusoids", "filter"),
                   help="wave yaw as a sum of sinusoids (default) or a shaping filter")
    p.add_argument("--wind", type=speed_dir("--wind"), metavar="KN,DEG",
                   help="mean wind speed and the direction it comes from (gusts 10 %%)")
    p.add_argument("--current", type=speed_dir("--current"), metavar="KN,DEG",
                   help="current speed and the direction it flows towards")
    p.add_argument("--wave-filter", action="store_true",
                   help="lqg: Kalman wave filter tuned to the sea (rudder ignores wave yaw)")
    p.add_argument("--turn-rate", type=float_in(0, 20, "--turn-rate", lo_open=True),
                   metavar="DEG_S", help="course changes at this preset rate of turn")
    p.add_argument("--turn-radius", type=float_in(0, 1e6, "--turn-radius", lo_open=True),
                   metavar="M", help="course changes on this turning radius (rate = U0/R)")


def speed_dir(name):
    """argparse type ``KN,DEG`` -> ``(speed [m/s], direction [rad])``."""
    def parse(text):
        try:
            a, b = (float(x) for x in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} {text!r}: accepted KN,DEG (two numbers)") from None
        if not (0 <= a <= 150 and -360 <= b <= 360 and math.isfinite(a) and math.isfinite(b)):
            raise argparse.ArgumentTypeError(f"{name} {text!r}: accepted 0 <= KN <= 150, "
                                             "-360 <= DEG <= 360")
        return a * KNOT, b * DEG
    return parse


def _seaway_spec(args, cfg) -> dict | None:
    """The seaway of the scenario file, overridden by the flags (SI), or None."""
    spec = dict(cfg.seaway) if cfg and getattr(cfg, "seaway", None) else {}
    if getattr(args, "sea_state", None) is not None:
        from ..environment.waves import sea_state
        spec["Hs"], spec["Tp"] = sea_state(args.sea_state)
    for flag, key in (("wave_dir", "wave_dir"), ("wave_spectrum", "spectrum"),
                      ("wave_method", "method")):
        v = getattr(args, flag, None)
        if v is not None:
            spec[key] = v * DEG if flag == "wave_dir" else v
    for flag in ("wind", "current"):
        v = getattr(args, flag, None)
        if v is not None:
            spec[flag], spec[flag + "_dir"] = v
    if not spec:
        return None
    if cfg and "env" in cfg.scenario_kw and getattr(args, "current", None) is None \
            and "current" not in spec:
        env = cfg.scenario_kw["env"]   # the file's constant current goes into the seaway
        c = math.hypot(env.cx, env.cy)
        if c > 0:
            spec["current"], spec["current_dir"] = c, math.atan2(env.cy, env.cx)
        if env.delta_w:
            spec.setdefault("delta_w", env.delta_w)
    return spec


def build(args):
    """Ship, autopilot, scenario and seed from flags and the scenario file."""
    cfg = read_scenario(args.config) if args.config else None
    ship = args.ship or (cfg.ship if cfg and cfg.ship is not None else None)
    if ship is None:
        raise ConfigError("--ship is required (or [ship] in the --config file)")
    ship = get_ship(ship) if isinstance(ship, str) else ship
    kw = dict(cfg.scenario_kw) if cfg else {}
    steering = steering_for(ship, kw.pop("steering", None))
    kw["steering"] = steering
    if args.duration is not None:
        kw["duration"] = args.duration
    kw.setdefault("duration", 600.0)
    if args.dt is not None:
        kw["dt"] = args.dt
    if args.course_change is not None:
        kw["course_changes"] = one_course_change(kw.get("psi0", 0.0), args.course_change * DEG,
                                                 args.course_change_at or 0.0)
    elif args.course_change_at is not None:
        raise ConfigError("--course-change-at needs --course-change")
    if args.heading_noise is not None:
        kw["heading_sensor"] = replace(kw.get("heading_sensor", Sensor()), sigma=args.heading_noise * DEG)
    if args.rate_noise is not None:
        kw["rate_sensor"] = replace(kw.get("rate_sensor", Sensor()), sigma=args.rate_noise * DEG)
    spec = _seaway_spec(args, cfg)
    seaway = None
    if spec is not None:
        from ..environment.seaway import Seaway
        seaway = Seaway.from_spec(ship, spec, kw.get("course_changes", ((0.0, kw.get("psi0", 0.0)),)))
        kw["disturbance"] = seaway
    scenario = Scenario(**kw)
    name = args.autopilot or (cfg.autopilot if cfg else None)
    opts = dict(cfg.autopilot_opts) if cfg else {}
    opts.update(_options(args))
    if getattr(args, "wave_filter", False):
        if name != "lqg":
            raise ConfigError(f"--wave-filter is an option of --autopilot lqg, not {name}")
        opts["wave_filter"] = True
    if seaway is not None and seaway.wave_filter is not None and name == "lqg" \
            and opts.get("wave_filter") in (True, "true", "yes", "1"):
        for k, v in seaway.wave_filter_options().items():  # tuned to this (known) sea
            opts.setdefault(k, v)
    table = cfg.rudder_table if cfg else None
    if args.rudder is not None:
        if name not in (None, "none"):
            raise ConfigError(f"--rudder is an open-loop order: it cannot be combined with "
                              f"--autopilot {name}")
        name, table = "none", [(0.0, args.rudder * DEG)]
    if name is None:
        name = "none" if table else "pid"
    if name == "none":
        dt = opts.pop("dt", 0.1)
        if opts:
            raise ConfigError(f"autopilot 'none' takes no option(s) {', '.join(opts)}")
        table = table or [(0.0, 0.0)]
        ap = OpenLoop([t for t, _ in table], [d for _, d in table], dt=dt)
    else:
        if table:
            raise ConfigError(f"a rudder table is open-loop: it cannot be combined with autopilot {name}")
        if name not in AUTOPILOTS:
            raise ConfigError(f"--autopilot {name!r}: accepted {', '.join(AUTOPILOTS)}")
        turn_rate = _turn_rate(ship, args, cfg)
        try:
            ap = make_autopilot(name, ship, opts, turn_rate=turn_rate)
        except ConfigError as e:
            if args.config:
                raise ConfigError(f"{args.config}: [autopilot] {e}") from None
            raise
    seed = args.seed if args.seed is not None else (cfg.seed if cfg and cfg.seed is not None else 0)
    return ship, ap, scenario, seed


def _turn_rate(ship, args, cfg):
    """The preset rate of turn (rad/s) of ``--turn-rate`` / ``--turn-radius`` (or the file's
    ``[autopilot]`` turn fields), None if none."""
    from ..autopilots.turning import turn_rate_of
    rate = getattr(args, "turn_rate", None)
    radius = getattr(args, "turn_radius", None)
    if rate is None and radius is None and cfg is not None:
        rate_rad, radius = getattr(cfg, "turn", (None, None))
    else:
        rate_rad = None if rate is None else rate * DEG
    return turn_rate_of(rate_rad, radius, ship.U0)


def _options(args) -> dict:
    """Autopilot options from --integral, --rho and --option KEY=VALUE."""
    import json

    out = {}
    if getattr(args, "integral", False):
        out["integral"] = True
    if getattr(args, "rho", None) is not None:
        out["rho"] = args.rho
    for item in getattr(args, "option", []) or []:
        key, sep, val = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--option {item!r}: accepted KEY=VALUE")
        try:
            out[key.strip()] = json.loads(val)
        except json.JSONDecodeError:
            out[key.strip()] = val
    return out


def final_state(res) -> dict:
    return {"t_s": float(res.t[-1]), "psi_deg": float(wrap_2pi(res["psi"][-1]) / DEG),
            "r_deg_s": float(res["r"][-1] / DEG), "delta_deg": float(res["delta"][-1] / DEG),
            "u_m_s": float(res["u"][-1]), "x_m": float(res["x"][-1]), "y_m": float(res["y"][-1])}


def run(args):
    ship, ap, scenario, seed = build(args)
    res = simulate(ship, ap, scenario, seed=seed)
    m = compute_metrics(res, band=args.band * DEG)
    if args.out:
        from ..plots import plot_runs, plot_tracks
        d = out_dir(args.out)
        res.to_csv(d / "trajectory.csv")
        res.to_npz(d / "trajectory.npz")
        write_json(d / "metrics.json", {"metrics": m, "final": final_state(res),
                                        "meta": res.meta})
        label = f"{ap.name} on {ship.name}"
        plot_runs({label: res}, d / "simulation.png", title=label)
        plot_tracks({label: res}, d / "track.png", title=label)
    if args.json:
        emit_json({"metrics": m, "final": final_state(res)})
    else:
        f = final_state(res)
        print(f"{ship.name} with {ap.name}: {scenario.duration:g} s, seed {seed}")
        print(f"  final heading {f['psi_deg']:.2f} deg, rate {f['r_deg_s']:.3f} deg/s, "
              f"rudder {f['delta_deg']:.2f} deg, speed {f['u_m_s']:.2f} m/s")
        for k in ("settling_s", "overshoot_deg", "heading_rms_deg", "rudder_rms_deg",
                  "rudder_travel_deg", "delta_T_s", "J"):
            print(f"  {k:<18} {m[k]:.4g}")
        if args.out:
            print(f"  wrote {args.out}/trajectory.csv, trajectory.npz, metrics.json, "
                  "simulation.png, track.png")
    return 0
