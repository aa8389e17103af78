"""The FL baseline tuned to its best (issue 18): a pattern search over the FL's reference model
``(omega_d, r_max, a_max, zeta)`` that stops only where its best is interior, and the
continuous measures every row of the comparison carries.

The search walks a lattice (:data:`AXES`).  From a start point it runs the FL at every point of
the 3 x 3 x 3 x 3 neighbourhood, moves to the best and repeats until the best is the centre of
its own neighbourhood (interior on every axis), or lies on an end of an axis: that end is then
the bound, and :data:`BOUNDS` says why it is physical.  "Best" is the smallest mean time to the
1 deg band over both alterations among the settings whose overshoot is at most
``overshoot_max`` (ties: the 0.5 deg band).

Measures of a run (:func:`measures`), per alteration ``[t0, t0 + 800 s)``:

* settling in the 1 deg and 0.5 deg bands (last exit from the band), overshoot;
* ``int |e| dt`` (deg s);
* Lee's travel-time increase in made-good form, ``Delta T = T_leg - d / U0`` (s), ``d`` the
  distance made good along the new course over the leg (from the track: surge, sway and the
  turn's speed loss all count): the time lost on the new course against sailing it at the
  approach speed from the start.  Lee eq 13 (``int ((1 + I_c)/(1 - sigma) - 1) dt``) has
  ``1/cos e``, infinite at the 90 deg start of an alteration; to first order in ``I_c`` and
  ``sigma`` the two agree when the ship does not drift;
* over the run: rudder travel ``int |delta_dot| dt`` and reversals (changes of direction by more
  than a threshold) at 0.05 deg and 0.5 deg.
"""
from __future__ import annotations

import itertools
import math
from typing import Any, Callable

import numpy as np

from ..metrics import _reversals, compute_metrics
from ..ops import SCALAR
from ..units import DEG, wrap_pi

#: the lattice of the search: omega_d (rad/s), r_max (deg/s), a_max (deg/s^2), zeta (-)
AXES: dict[str, tuple[float, ...]] = {
    "omega_d": (0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10, 0.12, 0.14, 0.17, 0.20, 0.25,
                0.30),
    "r_max_deg_s": (0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.4),
    "a_max_deg_s2": (0.02, 0.03, 0.05, 0.075, 0.10, 0.15, 0.20, 0.30),
    "zeta": (0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.4),
}
#: why each end of an axis is a physical bound (the report quotes these when the best is there)
BOUNDS = {
    ("omega_d", "hi"): "0.3 rad/s: a reference period of 21 s, shorter than the Mariner's yaw "
                       "time constant (T1 = 118 s): the reference is a step for this ship",
    ("omega_d", "lo"): "0.03 rad/s: a reference period of 210 s, slower than the ship's own "
                       "response: no faster setting lies below it",
    ("r_max_deg_s", "hi"): "1.4 deg/s: 2.3 x the Mariner's steady turn rate at full rudder "
                           "(0.62 deg/s): a preset rate the ship cannot hold",
    ("r_max_deg_s", "lo"): "0.4 deg/s: slower than the paper-like FL's 0.5 deg/s",
    ("a_max_deg_s2", "hi"): "0.3 deg/s^2: 5 x the yaw acceleration of full rudder (b 35 deg, "
                            "about 0.06 deg/s^2): the reference leaves the ship behind",
    ("a_max_deg_s2", "lo"): "0.02 deg/s^2: a third of the full-rudder yaw acceleration",
    ("zeta", "hi"): "1.4: an overdamped reference, slower to the band",
    ("zeta", "lo"): "0.6: an underdamped reference overshoots by design",
}
#: where the search starts: the previous best (the edge of the earlier 12-point sweep)
START = {"omega_d": 0.10, "r_max_deg_s": 0.6, "a_max_deg_s2": 0.05, "zeta": 1.0}
#: reversal thresholds of the tables, deg
REV_THRESHOLDS_DEG = (0.05, 0.5)
#: alteration length, s
LEG_S = 800.0


def reversals(delta: np.ndarray, th_deg: float) -> int:
    """Changes of direction of the rudder by more than ``th_deg`` (metrics' rule)."""
    x0 = float(delta[0])
    return int(_reversals((0, x0, x0, x0, 0), (float(x) for x in delta[1:]), th_deg * DEG,
                          SCALAR)[4])


def measures(res: Any, U0: float, t_changes: tuple[float, ...] = (0.0, LEG_S)) -> dict:
    """The continuous measures of one run (module docstring); SI inside, degrees in names."""
    t = res.t
    e = wrap_pi(res["psi"] - res["psi_set"])
    legs = []
    by_band = {k: compute_metrics(res, b * DEG)["legs"] for k, b in (("1deg", 1.0),
                                                                     ("0.5deg", 0.5))}
    for i, t0 in enumerate(t_changes):
        m = (t >= t0 - 1e-9) & (t < t0 + LEG_S - 1e-9)
        tt = t[m]
        k0, k1 = np.nonzero(m)[0][[0, -1]]
        c = float(res["psi_set"][k1])
        made_good = (res["x"][k1] - res["x"][k0]) * math.cos(c) + \
            (res["y"][k1] - res["y"][k0]) * math.sin(c)
        legs.append({
            "settling_s": {k: v[i]["settling_s"] for k, v in by_band.items()},
            "overshoot_deg": by_band["1deg"][i]["overshoot_deg"],
            "iae_deg_s": float(np.trapezoid(np.abs(e[m]), tt)) / DEG,
            "dT_s": float(tt[-1] - tt[0] - made_good / U0),
        })
    d = res["delta"]
    return {"legs": legs, "settling_s": [lg["settling_s"] for lg in legs],
            "overshoot_deg": max(lg["overshoot_deg"] for lg in legs),
            "rudder_travel_deg": float(np.sum(np.abs(np.diff(d)))) / DEG,
            "reversals": {f"{th:g}": reversals(d, th) for th in REV_THRESHOLDS_DEG}}


def score(m: dict, overshoot_max: float = 1.0) -> tuple:
    """Sort key of a row with ``settling_s`` (per alteration, per band) and ``overshoot_deg``:
    feasible first, then the mean 1 deg time, then the mean 0.5 deg time."""
    s1 = [s["1deg"] for s in m["settling_s"]]
    s05 = [s["0.5deg"] for s in m["settling_s"]]
    bad = any(x is None or not math.isfinite(x) for x in s1 + s05)
    ok = (not bad) and m["overshoot_deg"] <= overshoot_max
    return (0 if ok else 1, float(np.mean(s1)) if not bad else math.inf,
            float(np.mean(s05)) if not bad else math.inf)


def search(run_fl: Callable[[dict], dict], overshoot_max: float = 1.0,
           start: dict | None = None, max_iter: int = 12) -> dict:
    """Pattern search of the FL's reference model (module docstring).

    ``run_fl(setting) -> row`` runs one FL (a row has at least the keys ``settling_s`` and
    ``overshoot_deg`` of :func:`measures`); ``setting`` has the keys of :data:`AXES`.
    Returns ``{"rows": [setting + measures, ...] (every point run, in order), "best": row,
    "path": [best after each step], "edges": [(axis, "lo"|"hi"), ...] the best lies on,
    "interior": bool}``."""
    names = list(AXES)
    start = dict(START if start is None else start)
    idx = [AXES[n].index(start[n]) for n in names]
    seen: dict[tuple, dict] = {}

    def point(ix):
        key = tuple(ix)
        if key not in seen:
            s = {n: AXES[n][i] for n, i in zip(names, ix)}
            seen[key] = {**s, **run_fl(s)}
        return seen[key]

    path = []
    for _ in range(max_iter):
        cands = []
        for step in itertools.product((-1, 0, 1), repeat=len(names)):
            ix = [i + s for i, s in zip(idx, step)]
            if all(0 <= i < len(AXES[n]) for i, n in zip(ix, names)):
                cands.append(ix)
        best = min(cands, key=lambda ix: score(point(ix), overshoot_max))
        path.append(point(best))
        if best == idx:
            break
        idx = best
    b = point(idx)
    edges = [(n, "lo" if i == 0 else "hi") for n, i in zip(names, idx)
             if i in (0, len(AXES[n]) - 1)]
    neighbours = []
    for k, n in enumerate(names):      # the one-axis neighbours that show the best is interior
        for s in (-1, 1):
            ix = list(idx)
            ix[k] += s
            if 0 <= ix[k] < len(AXES[n]):
                neighbours.append(point(ix))
    return {"rows": list(seen.values()), "best": b, "path": path, "edges": edges,
            "interior": not edges, "neighbours": neighbours,
            "feasible": score(b, overshoot_max)[0] == 0}
