"""Autopilots by name, for the CLI, scenario files and the demo.

Each entry maps a name to ``"module:function"``; the function has the signature
``factory(ship, opts: dict) -> Autopilot`` and reads what it needs from ``opts`` (the CLI and
scenario files fill it: ``dt``, ``rho``, ``integral``, ``W``, ...), rejecting what it does not
accept with a :class:`~coursekeeper.errors.ConfigError`.  Modules are imported lazily.

This module is the assembly point of the autopilots (docs/architecture.md, "Layers"): it
names laws of every package (:mod:`coursekeeper.kb` too), turns trial files into Lee's weight
``rho`` for the LQR family, and builds the preset-rate-of-turn mode.
"""
from __future__ import annotations

import importlib
from typing import Any, Callable

import numpy as np

from ..errors import ConfigError, CourseKeeperError
from .base import Autopilot

AUTOPILOTS: dict[str, str] = {
    "none": "coursekeeper.autopilots.registry:_none",
    "pid": "coursekeeper.autopilots.registry:_pid",
    "state-feedback": "coursekeeper.autopilots.registry:_state_feedback",
    # Lee (optimal steering for minimum travel time)
    "lqr": "coursekeeper.autopilots.lqr:make_lqr",
    "lqr-observer": "coursekeeper.autopilots.lqr:make_lqr_observer",
    "lqg": "coursekeeper.autopilots.lqr:make_lqg",
    # Borkowski (adaptive knowledge-base course keeping)
    "kb": "coursekeeper.kb.factories:make_kb",
    "fl-adaptive": "coursekeeper.kb.factories:make_fl_adaptive",
    "kb-hybrid": "coursekeeper.kb.factories:make_kb_hybrid",
    # no design model: identifies the ship on line (docs/helm.md, "The adaptive autopilot")
    "adaptive": "coursekeeper.autopilots.adaptive:make_adaptive",
}

#: autopilots whose design weighs rudder against travel time with Lee's rho (option ``trials``)
RHO_FAMILY = ("lqr", "lqr-observer", "lqg")
#: autopilots that take a turn mode as a constructor argument (feed-forward of the turn);
#: the others are steered to the turn's heading reference (set-point shaping)
TURN_FEED_FORWARD = ("pid", "lqr", "lqr-observer", "lqg")

DESCRIPTIONS = {
    "none": "open loop: constant rudder order (--rudder), 0 by default",
    "pid": "PID with yaw-rate damping, anti-windup, 3rd-order reference model (Fossen); "
           "kalman=true: on a Kalman filter's heading and rate",
    "state-feedback": "delta = -W X with given gains (default: FUJI W = 0.5, 0.586, 12.35)",
    "lqr": "travel-time LQR, full state (Lee eqs 14-19)",
    "lqr-observer": "travel-time LQR through the functional observer from heading only "
                    "(Lee eqs 20-24)",
    "lqg": "LQR with a steady-state Kalman filter",
    "kb": "knowledge-base controller (Borkowski §2.3), FL fallback off-grid",
    "fl-adaptive": "feedback-linearising adaptive autopilot with RBF approximator",
    "kb-hybrid": "knowledge base + FL adaptive with the paper's switching rule",
    "adaptive": "LQG (law=pid: PID) redesigned on a Nomoto-1 model identified on line (RLS), "
                "no design model",
}


def available() -> list[str]:
    """Names whose implementation can be imported."""
    out = []
    for name in AUTOPILOTS:
        try:
            _resolve(name)
            out.append(name)
        except ConfigError:
            pass
    return out


def _resolve(name: str) -> Callable[[Any, dict], Autopilot]:
    try:
        spec = AUTOPILOTS[name]
    except KeyError:
        raise ConfigError(f"unknown autopilot {name!r}; accepted: "
                          f"{', '.join(AUTOPILOTS)}") from None
    mod, fn = spec.split(":")
    try:
        return getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError):
        raise ConfigError(f"autopilot {name!r} is not available in this version") from None


def make_autopilot(name: str, ship: Any, opts: dict | None = None, *,
                   turn_rate: float | None = None, turn_a_max: float | None = None,
                   turn_ref: Any = None) -> Autopilot:
    """Build autopilot ``name`` for ``ship`` with options ``opts``.

    Parameters
    ----------
    name : str
        A key of :data:`AUTOPILOTS` (``pid``, ``lqr``, ``kb-hybrid``, ...).
    ship : ShipModel
        The ship the autopilot is designed for.
    opts : dict, optional
        The autopilot's options in SI (``dt`` s, ``rho``, ``integral``, ...; see each
        factory).  The LQR family also takes ``trials``: trial file(s) whose speed-loss fit
        gives ``rho`` (Lee eqs 7-10).  Not modified.
    turn_rate : rad/s, optional
        Course changes at this preset rate of turn (MSC.64(67) Annex 3, 3.2):
        :data:`TURN_FEED_FORWARD` autopilots feed the turn forward, the others follow its
        heading reference (:class:`~coursekeeper.autopilots.turning.TurnShaped`).
    turn_a_max : rad/s^2, optional
        Yaw acceleration of the turn's reference (default
        :func:`~coursekeeper.autopilots.turning.default_a_max`).
    turn_ref : object, optional
        A heading reference in place of the turn's :class:`~coursekeeper.autopilots.
        turning.RateTurn` (the same interface: ``reset``, ``step(psi_set, dt) -> (psi_d,
        r_d, a_d)``), e.g. the track guidance's (:class:`coursekeeper.track.steer.
        TrackReference`); ``turn_rate`` then sets the feed-forward's steady-turn gain.

    Returns
    -------
    Autopilot
        Ready for :func:`coursekeeper.engine.simulate` or the helm.

    Raises
    ------
    ConfigError
        Unknown name, an option the autopilot does not take, or a value out of range.

    Examples
    --------
    >>> from coursekeeper.models import get_ship
    >>> ap = make_autopilot("pid", get_ship("fuji"), {"dt": 0.2})
    >>> ap.name, ap.dt, ap.vectorized, ap.needs_true_state
    ('pid', 0.2, True, False)
    >>> make_autopilot("lqr", get_ship("fuji")).needs_true_state
    True
    >>> make_autopilot("pid", get_ship("fuji"), {"gain": 1})
    Traceback (most recent call last):
    ...
    coursekeeper.errors.ConfigError: autopilot 'pid' does not take option(s) gain
    """
    from .options import check_options
    factory = _checked(name, _resolve(name))
    o = check_options(name, dict(opts or {}))
    if "trials" in o and name in RHO_FAMILY:
        trials = o.pop("trials")
        if o.get("rho") is not None:
            raise ConfigError(f"{name}: give rho or trials, not both")
        from ..trials import fit_files
        files = [trials] if isinstance(trials, (str, bytes)) or hasattr(trials, "__fspath__") \
            else list(trials)
        o["rho"] = fit_files(files).rho
    if turn_rate is None:
        if turn_a_max is not None or turn_ref is not None:
            raise ConfigError("a turn acceleration or reference needs a preset rate of turn")
        return factory(ship, o)
    from .turning import RateTurn, TurnShaped, default_a_max, turn_mode
    if name in TURN_FEED_FORWARD:
        o["turn"] = turn_mode(ship, turn_rate, turn_a_max, ref=turn_ref)
        return factory(ship, o)
    if turn_ref is None:
        a_max = default_a_max(ship, turn_rate) if turn_a_max is None else turn_a_max
        turn_ref = RateTurn(turn_rate, a_max)
    return TurnShaped(factory(ship, o), turn_ref)


def _checked(name: str, factory: Callable[[Any, dict], Autopilot]
             ) -> Callable[[Any, dict], Autopilot]:
    """``factory`` whose numerical failures on the user's option values (a singular design, a
    list of the wrong length, ...) are a :class:`ConfigError` naming the options, never an
    internal error: :func:`~coursekeeper.autopilots.options.check_options` has checked each
    value's kind, this catches what only the design itself finds."""
    def build(ship: Any, o: dict) -> Autopilot:
        given = {k: v for k, v in o.items() if k not in ("dt", "turn")}
        try:
            return factory(ship, o)
        except CourseKeeperError:
            raise
        except (ValueError, TypeError, ArithmeticError, np.linalg.LinAlgError) as e:
            said = ", ".join(f"{k} = {v!r}" for k, v in given.items()) or "its defaults"
            raise ConfigError(f"autopilot {name!r} with {said} on ship "
                              f"{getattr(ship, 'name', ship)!r}: {e}") from None
    return build


def _take(opts: dict, key: str, default: Any) -> Any:
    return opts.pop(key, default)


def _check_empty(name: str, opts: dict) -> None:
    opts.pop("dt", None)
    if opts:
        raise ConfigError(f"autopilot {name!r} does not take option(s) {', '.join(sorted(opts))}")


def _none(ship: Any, opts: dict) -> Autopilot:
    from .base import OpenLoop
    d = _take(opts, "rudder", 0.0)
    dt = _take(opts, "dt", 0.1)
    _check_empty("none", opts)
    return OpenLoop.constant(d, dt)


def _pid(ship: Any, opts: dict) -> Autopilot:
    from .pid import PID
    dt = _take(opts, "dt", 0.1)
    from ..units import DEG
    from .lqr import _bool
    from .scheduling import pop_schedule
    kw = {k: opts.pop(k) for k in ("wn", "zeta", "r_max", "Tf", "turn") if k in opts}
    ref = _take(opts, "ref", True)
    kw["schedule"], kw["schedule_tau"] = pop_schedule(opts)
    kw["kalman"] = _bool("kalman", opts.pop("kalman", False))
    kw["gains"] = str(_take(opts, "gains", "fossen"))
    if "rho" in opts:
        if kw["gains"] != "lqr":
            raise ConfigError("pid option rho needs gains = lqr")
        kw["rho"] = float(opts.pop("rho"))
    for k, name in (("sigma_w_deg", "sigma_w"), ("sigma_psi_deg", "sigma_psi")):
        if k in opts:
            if not kw["kalman"]:
                raise ConfigError(f"pid option {k} needs kalman = true")
            kw[name] = float(opts.pop(k)) * DEG
    _check_empty("pid", opts)
    return PID.for_ship(ship, ref=ref, dt=dt, **kw)


def _state_feedback(ship: Any, opts: dict) -> Autopilot:
    from .statefeedback import StateFeedback
    dt = _take(opts, "dt", 0.1)
    W = _take(opts, "W", None)
    if W is None:
        if ship.model == "nomoto2":
            W = (0.5, 0.586, 12.35)
        else:
            raise ConfigError(f"state-feedback on ship {ship.name!r} ({ship.model}) needs gains W")
    _check_empty("state-feedback", opts)
    return StateFeedback(W, dt=dt)
