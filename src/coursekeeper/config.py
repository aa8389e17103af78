"""Scenario and ship files (TOML, read with the standard library's ``tomllib``).

Every field is checked: an unknown key, a wrong type or a value out of range raises
:class:`~coursekeeper.errors.ConfigError` naming the file, the ``[section] field``, the value
and what is accepted.  Degrees and knots at this edge (``_deg``, ``_kn`` names); SI inside.
The formats are documented in the README ("Scenario files").
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from .errors import ConfigError
from .models.base import Env, ShipModel, SpeedLoss, SteeringLimits
from .reference import one_course_change
from .sensors import Sensor
from .steering import SteeringGear
from .units import DEG, KNOT


@dataclass(frozen=True)
class F:
    """A field of a TOML table: type, range and unit (for the message)."""

    kind: type | tuple
    lo: float | None = None
    hi: float | None = None
    unit: str = ""
    lo_open: bool = False


def _range_text(f: F) -> str:
    if f.kind is str:
        return "a string"
    if f.kind is bool:
        return "true or false"
    if f.kind is list:
        return "a list"
    lo = "" if f.lo is None else (f"> {f.lo:g}" if f.lo_open else f">= {f.lo:g}")
    hi = "" if f.hi is None else f"<= {f.hi:g}"
    r = " and ".join(x for x in (lo, hi) if x) or "any number"
    return f"a number {r}{(' ' + f.unit) if f.unit else ''}"


def check_table(src: str, section: str, table: Any, schema: dict[str, F],
                required: Sequence[str] = ()) -> dict:
    """Validate ``table`` against ``schema``; return it with numbers as floats."""
    where = f"{src}: [{section}]" if section else f"{src}:"
    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table")
    unknown = sorted(set(table) - set(schema))
    if unknown:
        raise ConfigError(f"{where} unknown field(s) {', '.join(unknown)}; accepted: "
                          f"{', '.join(sorted(schema))}")
    for k in required:
        if k not in table:
            raise ConfigError(f"{where} missing field '{k}' ({_range_text(schema[k])})")
    out: dict = {}
    for k, v in table.items():
        f = schema[k]
        if f.kind in (float, int):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"{where} {k} = {v!r}: accepted {_range_text(f)}")
            if f.kind is int and not float(v).is_integer():
                raise ConfigError(f"{where} {k} = {v!r}: accepted an integer")
            if (f.lo is not None and (v < f.lo or (f.lo_open and v == f.lo))) or \
                    (f.hi is not None and v > f.hi):
                raise ConfigError(f"{where} {k} = {v!r}: accepted {_range_text(f)}")
            out[k] = int(v) if f.kind is int else float(v)
        elif f.kind is str:
            if not isinstance(v, str):
                raise ConfigError(f"{where} {k} = {v!r}: accepted a string")
            out[k] = v
        elif f.kind is bool:
            if not isinstance(v, bool):
                raise ConfigError(f"{where} {k} = {v!r}: accepted true or false")
            out[k] = v
        elif f.kind is list:
            if not isinstance(v, list):
                raise ConfigError(f"{where} {k} = {v!r}: accepted a list")
            out[k] = v
        else:
            out[k] = v
    return out


def read_toml(path: str | Path) -> dict:
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except OSError as e:
        raise ConfigError(f"{path}: cannot read: {e.strerror}") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML: {e}") from None


# ---- ships ---------------------------------------------------------------------------------
SHIP_SCHEMA = {
    "name": F(str), "model": F(str), "source": F(str), "description": F(str),
    "L_m": F(float, 0, 1000, "m", lo_open=True),
    "U_kn": F(float, 0, 60, "kn", lo_open=True),
    "K_1_s": F(float, -10, 10, "1/s"),
    "T_s": F(float, -10000, 10000, "s"), "T1_s": F(float, -10000, 10000, "s"),
    "T2_s": F(float, -10000, 10000, "s"), "T3_s": F(float, -10000, 10000, "s"),
    "n1": F(float, -1, 1), "n3": F(float, 0, 1e6),
    "delta_max_deg": F(float, 0, 90, "deg", lo_open=True),
    "delta_rate_max_deg_s": F(float, 0, 90, "deg/s", lo_open=True),
    "T_delta_s": F(float, 0, 100, "s", lo_open=True),
    "speed_loss": F(dict),
}
SPEED_LOSS_SCHEMA = {"T0_s": F(float, 0, 1e5, "s", lo_open=True), "K1_s2": F(float, 0, 1e6),
                     "K2": F(float, 0, 1e3, "1/rad^2")}
_MODEL_FIELDS = {"nomoto1": ("K_1_s", "T_s"), "nomoto2": ("K_1_s", "T1_s", "T2_s", "T3_s"),
                 "norrbin": ("K_1_s", "T_s", "n1", "n3")}


def ship_from_dict(d: dict, src: str = "ship") -> ShipModel:
    """A user ship from a table (see README, "Ship files")."""
    from .models import Nomoto1, Nomoto2, Norrbin

    d = check_table(src, "", d, SHIP_SCHEMA, required=("name", "model", "L_m", "U_kn"))
    model = d["model"]
    if model not in _MODEL_FIELDS:
        raise ConfigError(f"{src}: model = {model!r}: accepted {', '.join(_MODEL_FIELDS)}")
    need = _MODEL_FIELDS[model]
    missing = [k for k in need if k not in d]
    if missing:
        raise ConfigError(f"{src}: model {model!r} needs field(s) {', '.join(missing)}")
    extra = [k for k in ("K_1_s", "T_s", "T1_s", "T2_s", "T3_s", "n1", "n3")
             if k in d and k not in need]
    if extra:
        raise ConfigError(f"{src}: field(s) {', '.join(extra)} do not belong to model {model!r} "
                          f"(it takes {', '.join(need)})")
    st = SteeringLimits(d.get("delta_max_deg", 35.0) * DEG,
                        d.get("delta_rate_max_deg_s", 2.5) * DEG, d.get("T_delta_s", 1.0))
    sl = check_table(src, "speed_loss", d.get("speed_loss", {}), SPEED_LOSS_SCHEMA)
    speed_loss = SpeedLoss(sl.get("T0_s", 100.0), sl.get("K1_s2", 0.0), sl.get("K2", 0.0))
    common = dict(L_m=d["L_m"], U0=d["U_kn"] * KNOT, steering=st, speed_loss=speed_loss,
                  source=d.get("source", f"user file {src}"), description=d.get("description", ""))
    try:
        if model == "nomoto1":
            return Nomoto1(d["name"], d["K_1_s"], d["T_s"], **common)
        if model == "nomoto2":
            return Nomoto2(d["name"], d["K_1_s"], d["T1_s"], d["T2_s"], d["T3_s"], **common)
        return Norrbin(d["name"], d["K_1_s"], d["T_s"], d["n1"], d["n3"], **common)
    except ConfigError as e:
        raise ConfigError(f"{src}: {e}") from None


#: fields of a ship file that takes a built-in ship (``model = "mariner"``, any built-in name)
BUILTIN_FILE_FIELDS = ("name", "model", "source", "description", "delta_max_deg",
                       "delta_rate_max_deg_s", "T_delta_s")


def load_ship(path: str | Path) -> ShipModel:
    """A user ship from a TOML file (``coursekeeper.models.get_ship`` takes its path too).

    ``model`` is a parametric model (``nomoto1``, ``nomoto2``, ``norrbin``, with its
    coefficients: :func:`ship_from_dict`), or the name of a built-in ship (``mariner``,
    ``tanker``, ``fuji``, ...; see ``coursekeeper ships``) whose equations and coefficients are
    taken as they are; such a file may set ``name``, ``source``, ``description`` and the
    steering gear ``delta_max_deg``, ``delta_rate_max_deg_s``, ``T_delta_s`` (default: the
    built-in ship's).

    Returns
    -------
    ShipModel
        A fresh model; a bad file raises :class:`~coursekeeper.errors.ConfigError` naming the
        file and the field.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "myship.toml"
    >>> _ = f.write_text('name = "slow"\\nmodel = "nomoto1"\\nL_m = 100.0\\nU_kn = 12.0\\n'
    ...                  'K_1_s = 0.05\\nT_s = 20.0\\n')
    >>> s = load_ship(f)
    >>> s.name, s.nomoto1()
    ('slow', (0.05, 20.0))
    """
    from .models import PARAMETRIC_MODELS, builtin_names

    d = read_toml(path)
    src = str(path)
    model = d.get("model")
    if isinstance(model, str) and model not in PARAMETRIC_MODELS:
        names = builtin_names()
        if model not in names:
            raise ConfigError(f"{src}: model = {model!r}: accepted {', '.join(PARAMETRIC_MODELS)} "
                              f"(with coefficients) or a built-in ship {', '.join(names)}")
        return _builtin_from_dict(d, src)
    return ship_from_dict(d, src)


def get_ship(name: str | Path) -> ShipModel:
    """A fresh ship: a built-in by name (:func:`coursekeeper.models.get_ship`), or a user ship
    from a ``.toml`` path (:func:`load_ship`).  What every ``--ship`` flag, scenario file and
    sweep grid takes (``coursekeeper.get_ship``).

    Returns
    -------
    ShipModel
        A fresh model (changing it changes no other caller's ship).

    Examples
    --------
    >>> get_ship("fuji").nomoto2()
    (0.16, 10.0, 4.0, 6.0)
    """
    from .models import get_ship as builtin

    return load_ship(name) if str(name).endswith(".toml") else builtin(str(name))


def _builtin_from_dict(d: dict, src: str) -> ShipModel:
    """A built-in ship (``d["model"]``) with the file's name and steering gear."""
    from .models import get_ship as builtin

    extra = sorted(k for k in d if k not in BUILTIN_FILE_FIELDS)
    if extra:
        raise ConfigError(f"{src}: field(s) {', '.join(extra)} do not apply to the built-in ship "
                          f"{d['model']!r} (it takes {', '.join(BUILTIN_FILE_FIELDS)})")
    d = check_table(src, "", d, {k: SHIP_SCHEMA[k] for k in BUILTIN_FILE_FIELDS})
    ship = builtin(d["model"])
    st = ship.steering
    steering = SteeringLimits(d.get("delta_max_deg", st.delta_max / DEG) * DEG,
                              d.get("delta_rate_max_deg_s", st.delta_rate_max / DEG) * DEG,
                              d.get("T_delta_s", st.T_delta))
    name = d.get("name", ship.name)
    steering.check(f"{src}: ship {name!r}")
    ship.name = name
    ship.steering = steering
    ship.source = d.get("source", f"{ship.source}; steering gear from {src}")
    ship.description = d.get("description", ship.description)
    return ship


# ---- scenarios -----------------------------------------------------------------------------
SCENARIO_SCHEMA = {
    "duration_s": F(float, 0, 1e7, "s", lo_open=True),
    "dt_s": F(float, 0, 10, "s", lo_open=True),
    "psi0_deg": F(float, -360, 360, "deg"), "r0_deg_s": F(float, -20, 20, "deg/s"),
    "u0_kn": F(float, 0, 60, "kn", lo_open=True), "delta0_deg": F(float, -90, 90, "deg"),
    "course_changes": F(list), "course_change_deg": F(float, -360, 360, "deg"),
    "course_change_t_s": F(float, 0, 1e7, "s"),
    "rudder_deg": F(float, -90, 90, "deg"), "rudder_table": F(list),
    "seed": F(int, 0, 2**63 - 1), "log_every": F(int, 1, 10**6), "log_states": F(bool),
}
SENSOR_H = {"sigma_deg": F(float, 0, 90, "deg"), "bias_deg": F(float, -180, 180, "deg"),
            "quantum_deg": F(float, 0, 90, "deg"), "period_s": F(float, 0, 100, "s")}
SENSOR_R = {"sigma_deg_s": F(float, 0, 90, "deg/s"), "bias_deg_s": F(float, -90, 90, "deg/s"),
            "quantum_deg_s": F(float, 0, 90, "deg/s"), "period_s": F(float, 0, 100, "s")}
STEERING = {"delta_max_deg": F(float, 0, 90, "deg", lo_open=True),
            "delta_rate_max_deg_s": F(float, 0, 90, "deg/s", lo_open=True),
            "T_delta_s": F(float, 0, 100, "s", lo_open=True),
            "dead_band_deg": F(float, 0, 10, "deg")}
ENVIRONMENT = {"delta_w_deg": F(float, -90, 90, "deg"), "current_kn": F(float, 0, 20, "kn"),
               "current_dir_deg": F(float, -360, 360, "deg"),
               # the seaway (coursekeeper.environment, docs/seaway.md)
               "sea_state": F(int, 0, 9), "Hs_m": F(float, 0, 30, "m"),
               "Tp_s": F(float, 0, 40, "s", lo_open=True),
               "wave_dir_deg": F(float, -360, 360, "deg"), "wave_spectrum": F(str),
               "jonswap_gamma": F(float, 1, 10), "wave_method": F(str),
               "wave_components": F(int, 1, 10000), "wave_gain": F(float, 0, 100),
               "wind_kn": F(float, 0, 150, "kn"), "wind_dir_deg": F(float, -360, 360, "deg"),
               "gust_intensity": F(float, 0, 1), "gust_T_s": F(float, 0, 1e4, "s", lo_open=True),
               "current_sigma_kn": F(float, 0, 10, "kn")}
#: [environment] fields that call for a Seaway disturbance
SEAWAY_FIELDS = ("sea_state", "Hs_m", "Tp_s", "wave_dir_deg", "wave_spectrum", "jonswap_gamma",
                 "wave_method", "wave_components", "wave_gain", "wind_kn", "wind_dir_deg",
                 "gust_intensity", "gust_T_s", "current_sigma_kn")
AUTOPILOT = {"name": F(str), "dt_s": F(float, 0, 100, "s", lo_open=True),
             "wn_rad_s": F(float, 0, 10, "rad/s", lo_open=True),
             "zeta": F(float, 0, 10, lo_open=True),
             "W": F(list), "rho": F(float, 0, 1e9, lo_open=True), "integral": F(bool),
             "ref": F(bool),
             # course changes at a preset rate of turn / turning radius (not autopilot options)
             "turn_rate_deg_s": F(float, 0, 20, "deg/s", lo_open=True),
             "turn_radius_m": F(float, 0, 1e6, "m", lo_open=True)}
TOP = {"ship": F(dict), "autopilot": F(dict), "scenario": F(dict), "sensors": F(dict),
       "steering": F(dict), "environment": F(dict)}


@dataclass
class ScenarioFile:
    """What a scenario file says: ship name (or table), autopilot spec, scenario, seed.

    ``[autopilot]`` fields beyond the common ones (``name, dt_s, wn_rad_s, zeta, W, rho,
    integral, ref``) are passed to the autopilot as options, e.g. ``poles = [-0.5, -0.3]``,
    ``order = 2``, ``q_int = 0.01``, ``trials = "trials.csv"`` (relative to the file) for the
    Lee family; the autopilot rejects options it does not take.
    """

    ship: object
    autopilot: str | None
    autopilot_opts: dict
    scenario_kw: dict
    seed: int | None
    rudder_table: list | None
    #: seaway fields of ``[environment]`` in SI (see :func:`seaway_spec`), or None
    seaway: dict | None = None
    #: ``(turn_rate [rad/s] or None, turn_radius [m] or None)`` from ``[autopilot]``
    turn: tuple = (None, None)


def _pairs(src, section, key, v, lo_t=0.0):
    where = f"{src}: [{section}] {key}"
    if not isinstance(v, list) or not v:
        raise ConfigError(f"{where}: accepted a non-empty list of [t_s, value_deg] pairs")
    out = []
    for i, p in enumerate(v):
        if (not isinstance(p, list) or len(p) != 2 or
                not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                        and math.isfinite(x) for x in p)):
            raise ConfigError(f"{where}[{i}] = {p!r}: accepted a pair [t_s, value_deg] of numbers")
        out.append((float(p[0]), float(p[1])))
    ts = [t for t, _ in out]
    if ts[0] < lo_t or any(b <= a for a, b in zip(ts, ts[1:])):
        raise ConfigError(f"{where}: times {ts} must start at >= {lo_t:g} s and increase")
    return out


def read_scenario(path: str | Path) -> ScenarioFile:
    """Parse and check a scenario TOML file (see README, "Scenario files")."""
    src = str(path)
    d = check_table(src, "", read_toml(path), TOP)
    ship = _ship_field(src, path, d["ship"]) if "ship" in d else None
    ap_name, ap_opts, turn = _autopilot_section(src, path, d.get("autopilot"))
    s = check_table(src, "scenario", d.get("scenario", {}), SCENARIO_SCHEMA)
    kw = _scenario_section(src, s)
    kw.update(_sensors_section(src, d.get("sensors", {})))
    if "steering" in d:
        # completed with the ship's gear by steering_for
        kw["steering"] = dict(check_table(src, "steering", d["steering"], STEERING))
    seaway = None
    if "environment" in d:
        e = check_table(src, "environment", d["environment"], ENVIRONMENT)
        c, cd = e.get("current_kn", 0.0) * KNOT, e.get("current_dir_deg", 0.0) * DEG
        kw["env"] = Env(e.get("delta_w_deg", 0.0) * DEG, c * math.cos(cd), c * math.sin(cd))
        if any(k in e for k in SEAWAY_FIELDS):
            seaway = seaway_spec(e, src)
    return ScenarioFile(ship, ap_name, ap_opts, kw, s.get("seed"), _rudder_table(src, s),
                        seaway, turn)


def _relative(path, name: str) -> str:
    """A file named in a scenario file: relative to that file."""
    p = Path(name)
    return str(p if p.is_absolute() else Path(path).parent / p)


def _ship_field(src: str, path, sd: dict):
    """``[ship]``: a built-in name, a ship file, or a whole ship table."""
    if set(sd) == {"name"} and isinstance(sd["name"], str):
        return sd["name"]
    if set(sd) == {"file"} and isinstance(sd["file"], str):
        return _relative(path, sd["file"])
    return ship_from_dict(sd, f"{src} [ship]")


#: [autopilot] fields with another name in the autopilot's options
_AP_RENAME = {"dt_s": "dt", "wn_rad_s": "wn"}


def _autopilot_section(src: str, path, raw) -> tuple[str | None, dict, tuple]:
    """``[autopilot]``: name, options (typed fields checked here; any other option goes to
    the autopilot's factory, which rejects what it does not take) and the turn mode."""
    if raw is None:
        return None, {}, (None, None)
    if not isinstance(raw, dict):
        raise ConfigError(f"{src}: [autopilot] must be a table")
    a = check_table(src, "autopilot", {k: v for k, v in raw.items() if k in AUTOPILOT}, AUTOPILOT)
    opts = {k: v for k, v in raw.items() if k not in AUTOPILOT}
    if isinstance(opts.get("trials"), str):
        opts["trials"] = _relative(path, opts["trials"])
    name = a.pop("name", None)
    tr = a.pop("turn_rate_deg_s", None)
    turn = (None if tr is None else tr * DEG, a.pop("turn_radius_m", None))
    if turn[0] is not None and turn[1] is not None:
        raise ConfigError(f"{src}: [autopilot] give turn_rate_deg_s or turn_radius_m, not both")
    if "W" in a:
        W = a.pop("W")
        if not all(isinstance(w, (int, float)) and not isinstance(w, bool) for w in W):
            raise ConfigError(f"{src}: [autopilot] W = {W!r}: accepted a list of numbers")
        opts["W"] = [float(w) for w in W]
    opts.update({_AP_RENAME.get(k, k): v for k, v in a.items()})
    return name, opts, turn


#: [scenario] fields -> (Scenario field, factor to SI)
_SCENARIO_SI = {"duration_s": ("duration", 1.0), "dt_s": ("dt", 1.0), "psi0_deg": ("psi0", DEG),
                "r0_deg_s": ("r0", DEG), "delta0_deg": ("delta0", DEG), "u0_kn": ("u0", KNOT),
                "log_every": ("log_every", None), "log_states": ("log_states", None)}


def _scenario_section(src: str, s: dict) -> dict:
    """``[scenario]`` (checked) -> :class:`~coursekeeper.engine.Scenario` keywords."""
    kw = {}
    for k, (name, f) in _SCENARIO_SI.items():
        if k in s:
            kw[name] = s[k] if f is None else s[k] * f
    if "course_changes" in s and "course_change_deg" in s:
        raise ConfigError(f"{src}: [scenario] give course_changes or course_change_deg, not both")
    psi0 = kw.get("psi0", 0.0)
    if "course_changes" in s:
        pairs = _pairs(src, "scenario", "course_changes", s["course_changes"])
        if pairs[0][0] != 0.0:
            pairs.insert(0, (0.0, psi0 / DEG))
        kw["course_changes"] = tuple((t, v * DEG) for t, v in pairs)
    elif "course_change_deg" in s:
        kw["course_changes"] = one_course_change(psi0, s["course_change_deg"] * DEG,
                                                 s.get("course_change_t_s", 0.0))
    else:
        kw["course_changes"] = ((0.0, psi0),)
    return kw


def _rudder_table(src: str, s: dict) -> list | None:
    """``[scenario] rudder_deg`` or ``rudder_table`` -> ``[(t_s, rad), ...]`` or None."""
    if "rudder_deg" in s and "rudder_table" in s:
        raise ConfigError(f"{src}: [scenario] give rudder_deg or rudder_table, not both")
    if "rudder_table" in s:
        return [(t, v * DEG) for t, v in _pairs(src, "scenario", "rudder_table", s["rudder_table"])]
    if "rudder_deg" in s:
        return [(0.0, s["rudder_deg"] * DEG)]
    return None


def _sensors_section(src: str, sens) -> dict:
    """``[sensors.heading]``, ``[sensors.rate]`` -> ``heading_sensor``, ``rate_sensor``."""
    sens = check_table(src, "sensors", sens, {"heading": F(dict), "rate": F(dict)})
    out = {}
    for name, schema, u in (("heading", SENSOR_H, "_deg"), ("rate", SENSOR_R, "_deg_s")):
        if name in sens:
            v = check_table(src, f"sensors.{name}", sens[name], schema)
            out[f"{name}_sensor"] = Sensor(v.get("sigma" + u, 0) * DEG, v.get("bias" + u, 0) * DEG,
                                           v.get("quantum" + u, 0) * DEG, v.get("period_s", 0))
    return out


def seaway_spec(e: dict, src: str = "environment") -> dict:
    """SI description of a seaway from checked ``[environment]`` fields (degrees, knots):
    keys ``Hs, Tp, wave_dir, spectrum, gamma, method, n_components, gain, wind, wind_dir,
    I_u, T_g, current, current_dir, current_sigma, delta_w`` (absent = not given)."""
    from .environment.waves import sea_state

    out = {}
    if "sea_state" in e and ("Hs_m" in e or "Tp_s" in e):
        raise ConfigError(f"{src}: [environment] give sea_state or Hs_m/Tp_s, not both")
    if "sea_state" in e:
        out["Hs"], out["Tp"] = sea_state(e["sea_state"])
    elif "Hs_m" in e:
        if "Tp_s" not in e:
            raise ConfigError(f"{src}: [environment] Hs_m needs Tp_s (peak period)")
        out["Hs"], out["Tp"] = e["Hs_m"], e["Tp_s"]
    for key, name, f in (("wave_dir_deg", "wave_dir", DEG), ("wind_kn", "wind", KNOT),
                         ("wind_dir_deg", "wind_dir", DEG), ("current_kn", "current", KNOT),
                         ("current_dir_deg", "current_dir", DEG), ("delta_w_deg", "delta_w", DEG),
                         ("current_sigma_kn", "current_sigma", KNOT),
                         ("jonswap_gamma", "gamma", 1.0),
                         ("wave_gain", "gain", 1.0), ("gust_intensity", "I_u", 1.0),
                         ("gust_T_s", "T_g", 1.0)):
        if key in e:
            out[name] = e[key] * f
    for key, name, ok in (("wave_spectrum", "spectrum", ("pm", "jonswap")),
                          ("wave_method", "method", ("sinusoids", "filter"))):
        if key in e:
            if e[key] not in ok:
                raise ConfigError(f"{src}: [environment] {key} = {e[key]!r}: accepted "
                                  f"{', '.join(ok)}")
            out[name] = e[key]
    if "wave_components" in e:
        out["n_components"] = e["wave_components"]
    return out


def steering_for(ship: ShipModel, overrides: dict | None) -> SteeringGear:
    """The ship's steering gear with the scenario file's ``[steering]`` overrides (degrees)."""
    kw = {}
    o = overrides or {}
    if "delta_max_deg" in o:
        kw["delta_max"] = o["delta_max_deg"] * DEG
    if "delta_rate_max_deg_s" in o:
        kw["delta_rate_max"] = o["delta_rate_max_deg_s"] * DEG
    if "T_delta_s" in o:
        kw["T_delta"] = o["T_delta_s"]
    if "dead_band_deg" in o:
        kw["dead_band"] = o["dead_band_deg"] * DEG
    return SteeringGear.of(ship, **kw)
