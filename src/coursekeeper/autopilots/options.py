"""The kinds of the autopilots' options, checked where options enter (``--option KEY=VALUE``,
a scenario file's ``[autopilot]`` table, a sweep): a value of the wrong kind is a one-line
:class:`~coursekeeper.errors.ConfigError` naming the option and the accepted form, before the
autopilot's factory sees it.  Ranges stay with the factories (they know the ship).

``--option`` hands a value over as JSON when it parses, else as text; so ``wn=0.08`` arrives as
a number, ``schedule=true`` as a bool, ``poles=[-0.5,-0.3]`` as a list and ``wn=fast`` or
``poles=[-0.3,`` as text, which is refused here.  Options not listed (objects handed over by
code, such as ``turn`` or ``gear``) pass unchanged.
"""
from __future__ import annotations

import math
import os
from typing import Any, Callable

from ..errors import ConfigError

_TRUE, _FALSE = ("true", "yes", "1"), ("false", "no", "0")


class _Refused(ValueError):
    pass


def _number(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        if isinstance(v, str):
            try:
                v = float(v)
            except ValueError:
                raise _Refused from None
        else:
            raise _Refused
    if not math.isfinite(v):
        raise _Refused
    return float(v)


def _integer(v: Any) -> int:
    if isinstance(v, str):
        try:
            v = int(v)
        except ValueError:
            raise _Refused from None
    if isinstance(v, bool) or not isinstance(v, int):
        if isinstance(v, float) and v.is_integer():
            return int(v)
        raise _Refused
    return v


def _bool(v: Any) -> bool:
    if isinstance(v, bool):
        return v
    if isinstance(v, str) and v.lower() in _TRUE + _FALSE:
        return v.lower() in _TRUE
    raise _Refused


def _numbers(v: Any) -> list[float]:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        v = [v]
    if not isinstance(v, (list, tuple)) or not v:
        raise _Refused
    return [_number(x) for x in v]


def _text(v: Any) -> str:
    if not isinstance(v, str):
        raise _Refused
    return v


def _bool_or_table(v: Any) -> Any:
    return v if isinstance(v, dict) else _bool(v)


#: kind -> (converter, accepted form as said in an error)
KINDS: dict[str, tuple[Callable[[Any], Any], str]] = {
    "number": (_number, "a finite number"),
    "integer": (_integer, "an integer"),
    "bool": (_bool, "true or false"),
    "numbers": (_numbers, "a list of numbers, e.g. [-0.5,-0.3]"),
    "text": (_text, "a word"),
    "bool-or-table": (_bool_or_table, "true, false or a table of its fields"),
}

_NUMBERS = ("dt rho q_int r_max ref_omega sigma_w_deg sigma_psi_deg wave_omega wave_lambda "
            "wave_sigma_deg sigma_b_deg schedule_tau schedule_tol wn zeta Tf rudder").split()
#: every option of the built-in autopilots whose value has one kind (by autopilot family)
COMMON: dict[str, str] = {**{k: "number" for k in _NUMBERS},
                          "integral": "bool", "schedule": "bool", "wave_filter": "bool",
                          "ref": "bool",
                          "order": "integer", "poles": "numbers", "W": "numbers",
                          "z0": "text", "trials": "text-or-list"}
ADAPTIVE: dict[str, str] = {
    **{k: "number" for k in ("L_m U_kn K_1_s T_s id_dt forget_s pe_window pe_rudder_deg "
                             "pe_rate_deg_s ci_rel redesign_rel redesign_min_s start_ci_rel "
                             "warmup_s bump_s id_window_s rho_start k_sigma").split()},
    "start": "text", "law": "text", "identify": "text", "learn_k_sigma": "bool"}
KB: dict[str, str] = {
    **{k: "number" for k in ("rebuild_tol id_forget id_pe_min dither_deg dither_hold_s "
                             "rebuild_gain id_cover_min id_sd_max lam tau fine_step").split()},
    **{k: "integer" for k in "seed dither_seed n_pr_lf n_lf_pr k_close near_k j_slack".split()},
    **{k: "bool" for k in "identify adapt_fl_in_kb observer accel".split()},
    **{k: "text" for k in "rule rebuild_at id_model j_mode kstar orders fl_progress".split()},
    "ref": "bool-or-table", "theta0": "numbers"}
_FAMILY = {"adaptive": ADAPTIVE, "kb": KB, "kb-hybrid": KB, "fl-adaptive": KB}


def _is_path(v: Any) -> bool:
    return isinstance(v, (str, os.PathLike))


def kind_of(autopilot: str, key: str) -> str | None:
    """The kind of option ``key`` of ``autopilot`` (None: not checked here)."""
    return _FAMILY.get(autopilot, {}).get(key) or COMMON.get(key)


def check_options(autopilot: str, opts: dict) -> dict:
    """``opts`` with each listed option's value converted to its kind (text ``"true"`` to a
    bool, an int to a float, ...); a value of the wrong kind is a :class:`ConfigError`:
    ``autopilot 'pid' option wn = 'fast': accepted a finite number``."""
    out = dict(opts)
    for key, value in opts.items():
        kind = kind_of(autopilot, key)
        if kind is None or kind == "text-or-list":
            if kind and not (_is_path(value) or (isinstance(value, (list, tuple)) and value
                                                 and all(map(_is_path, value)))):
                raise ConfigError(f"autopilot {autopilot!r} option {key} = {value!r}: "
                                  "accepted a file name or a list of file names")
            continue
        conv, form = KINDS[kind]
        try:
            out[key] = conv(value)
        except _Refused:
            raise ConfigError(f"autopilot {autopilot!r} option {key} = {value!r}: accepted "
                              f"{form}") from None
    return out
