"""The knowledge base's internal model of a ship, from a simulated sea trial (Borkowski §2.1).

* :func:`trial_log` — an open-loop random-step rudder trial, run by :func:`~coursekeeper.
  engine.simulate` (what a sea trial would record);
* :func:`identified_model` — the RBF yaw model fitted to that trial;
* :func:`ship_model` — the KB's model: exact for 1-DOF ships, else identified.

These run a simulation, so they live in the studies' layer (docs/architecture.md, "Layers"),
above the engine, and not beside the laws in :mod:`.autopilots`, which the engine runs.
"""
from __future__ import annotations

import numpy as np

from ..autopilots.base import OpenLoop
from ..engine import Scenario, simulate
from ..errors import ConfigError
from ..models.base import ShipModel
from ..results import SimResult
from ..steering import SteeringGear
from ..units import DEG
from .model import RBFYaw, fit_rbf, rbf_features, yaw_model_of


def trial_log(ship: ShipModel, gear: SteeringGear, duration: float = 1200.0, h: float = 0.2,
              seed: int = 0, amp: float = 35 * DEG,
              hold: tuple[float, float] = (10.0, 60.0)) -> SimResult:
    """An open-loop random-step rudder trial on ``ship`` (what a sea trial would record).

    Orders are uniform in ``[-amp, amp]`` (rad), each held for a random time in ``hold`` (s),
    both drawn from ``numpy.random.default_rng(seed)``; the run takes the same ``seed``.

    Returns
    -------
    SimResult
        The trial's log (time step ``h``), ``duration`` seconds long.

    Examples
    --------
    >>> from coursekeeper.models import get_ship
    >>> ship = get_ship("fuji")
    >>> a = trial_log(ship, SteeringGear.of(ship), duration=60.0, seed=1)
    >>> b = trial_log(ship, SteeringGear.of(ship), duration=60.0, seed=1)
    >>> bool((a["delta"] == b["delta"]).all()), float(abs(a["delta"]).max()) <= 35 * DEG
    (True, True)
    """
    rng = np.random.default_rng(seed)
    times, orders, t = [], [], 0.0
    while t < duration:
        times.append(t)
        orders.append(float(rng.uniform(-amp, amp)))
        t += float(rng.uniform(*hold))
    ap = OpenLoop(times, orders, dt=h)
    return simulate(ship, ap, Scenario(duration=duration, dt=h, steering=gear), seed=seed)


def identified_model(ship: ShipModel, gear: SteeringGear, r_span: float = 1.0 * DEG,
                     m: int = 11, seed: int = 0, duration: float = 1200.0) -> RBFYaw:
    """RBF yaw model fitted to a trial of ``ship`` (:func:`trial_log` + :func:`~.model.fit_rbf`).

    Returns
    -------
    RBFYaw
        ``r' = f(r) + b delta`` with ``m`` basis functions over ``[-r_span, r_span]`` (rad/s).
    """
    res = trial_log(ship, gear, duration=duration, seed=seed)
    h = float(res.t[1] - res.t[0])
    return fit_rbf(res["r"], res["delta"], h, r_span=r_span, m=m)


def ship_model(ship: ShipModel, gear: SteeringGear, r_span: float = 1.0 * DEG, m: int = 11,
               seed: int = 0) -> RBFYaw:
    """The KB's internal model: exact for 1-DOF ships, else identified from a trial, as an RBF
    model in the FL's basis (so that the on-line identifier can continue from it).

    Returns
    -------
    RBFYaw
        For a ship with an exact yaw model (:func:`~.model.yaw_model_of`): its ``b`` and its
        ``f`` projected on the basis (least squares on 201 rates); else
        :func:`identified_model` with ``seed``.

    Examples
    --------
    >>> from coursekeeper.models import get_ship
    >>> from coursekeeper.kb.model import yaw_model_of
    >>> import numpy as np
    >>> ship = get_ship("frigate")                  # Norrbin: r' = f(r) + b delta exactly
    >>> mdl, exact = ship_model(ship, SteeringGear.of(ship)), yaw_model_of(ship)
    >>> r = np.linspace(-DEG, DEG, 9)              # f within 5 % of its range on +-1 deg/s
    >>> err = np.abs(mdl.f(r) - exact.f(r)).max() / np.abs(exact.f(r)).max()
    >>> bool(mdl.b == exact.b), round(float(err), 3)
    (True, 0.046)
    """
    try:
        exact = yaw_model_of(ship)
    except ConfigError:
        return identified_model(ship, gear, r_span, m, seed)
    # project the exact f onto the basis (least squares on a dense grid)
    base = RBFYaw.zeros(exact.b, r_span, m)
    rr = np.linspace(-r_span, r_span, 201)
    X = rbf_features(rr, base.centres, base.sigma)
    base.theta[:] = np.linalg.lstsq(X, exact.f(rr), rcond=None)[0]
    return base
