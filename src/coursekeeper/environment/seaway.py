"""The :class:`Seaway` disturbance: waves + wind + current for ``Scenario.disturbance``.

Per plant step it hands the engine an :class:`~coursekeeper.models.base.Env`:

* ``psi_w, r_w`` - first-order wave yaw (:class:`~.waves.WaveYaw`), added by the engine to the
  gyro and rate-sensor readings only (Fossen's LF + WF superposition);
* wind - body-frame ``X_w, Y_w, N_w`` for 3-DOF ships (those with a sway state ``v``), the
  equivalent rudder ``delta_w = N_w / N_delta`` for the 1-DOF models (:mod:`.wind`);
* ``cx, cy`` - the current (:mod:`.current`).

The engine hands the disturbance the plant state (``uses_state = True``: ``env(k, t, x)``), so
the wind is the apparent wind on the ship's actual heading and speed.  The waves' encounter
angle is taken for the ship on its *nominal* course at its nominal speed, the set course of the
schedule at time ``t`` (without a state, ``env(k, t)``, the wind is too).  At a set-course change
the waves are met at the new angle from that instant (:meth:`WaveYaw.set_heading`: the
sinusoids keep their phases, so the record stays continuous).

Every random source draws from its own stream of the run's seed, per run, so a batch member
equals its single run (``tests/test_seaway.py``).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..models.base import Env, ShipModel
from ..ops import ARRAY, SCALAR
from ..reference import course_at
from ..units import DEG
from .current import Current
from .waves import ShapingFilter, WaveField, WaveYaw
from .wind import Wind, WindAreas, apparent_wind, blendermann, rudder_moment_per_rad

_OPS = {False: SCALAR, True: ARRAY}


class Seaway:
    """Waves, wind and current acting on ``ship``.

    Parameters
    ----------
    ship : ShipModel
    waves : WaveField or None
    wind : Wind or None
    current : Current or None
    course : rad, or a course schedule ``((t, psi_set), ...)`` as ``Scenario.course_changes``
    wave_method : "sinusoids" | "filter"
    wind_areas : WindAreas or None (None: :meth:`WindAreas.for_ship`)
    wave_kw : dict, further :class:`WaveYaw` arguments (``n_components``, ``gain``, ``spreading``)
    delta_w : rad
        A constant equivalent-rudder disturbance added on top (the ``delta_w_deg`` of a
        scenario file's ``[environment]``).
    """

    def __init__(self, ship: ShipModel, waves: WaveField | None = None, wind: Wind | None = None,
                 current: Current | None = None, course: Any = 0.0,
                 wave_method: str = "sinusoids",
                 wind_areas: WindAreas | None = None, wave_kw: dict | None = None,
                 delta_w: float = 0.0):
        self.ship, self.waves, self.wind, self.current = ship, waves, wind, current
        self.delta_w = float(delta_w)
        self.schedule = (((0.0, float(course)),) if np.ndim(course) == 0
                         else tuple((float(t), float(p)) for t, p in course))
        self.three_dof = "v" in getattr(ship, "state_names", ())
        self.areas = wind_areas or WindAreas.for_ship(ship)
        self.N_delta = None if self.three_dof else rudder_moment_per_rad(ship)
        self.wave_yaw = None
        if waves is not None and waves.Hs > 0:
            _, T = ship.nomoto1()
            self.wave_yaw = WaveYaw(waves, ship.L_m, ship.U0, self.schedule[0][1],
                                    T_yaw=float(np.mean(T)), method=wave_method, **(wave_kw or {}))

    @property
    def wave_filter(self) -> ShapingFilter | None:
        """The shaping filter fitted to the wave-yaw spectrum on the first set course (None
        in calm water): what a wave-filter autopilot would be tuned to."""
        if self.wave_yaw is None:
            return None
        return self.wave_yaw._filter0

    def wave_filter_options(self) -> dict:
        """Options that tune ``lqg``'s wave filter to this sea (a known sea state): the
        shaping filter's peak frequency, damping and wave-yaw level; {} in calm water."""
        f = self.wave_filter
        if f is None:
            return {}
        return {"wave_omega": f.w0, "wave_lambda": f.lam,
                "wave_sigma_deg": math.sqrt(f.variance) / DEG}

    def course_at(self, t: float) -> float:
        return course_at(self.schedule, t)

    def reset(self, seeds: Any, dt: float, n_steps: int) -> None:
        self.batch = np.ndim(seeds) != 0
        self.n = len(seeds) if self.batch else 1   # runs
        for part in (self.wave_yaw, self.wind, self.current):
            if part is not None:
                part.start(seeds, dt)
        self._wave_course = self.schedule[0][1]

    def wind_loads(self, V: Any, psi: Any) -> Any:
        """``(X, Y, N)`` (N, N m) of wind speed ``V`` on a ship on course ``psi`` at ``U0``."""
        assert self.wind is not None        # called only with a wind
        gamma, Vr = apparent_wind(V, self.wind.dir_from, psi, self.ship.U0)
        return blendermann(gamma, Vr, self.areas)

    #: the engine passes the plant state to env() (see Scenario.disturbance)
    uses_state = True

    def env(self, k: int, t: float, x: Any = None) -> Env:
        """The environment at plant step ``k``; with the plant state ``x`` the wind is taken
        on the ship's actual heading and speed (in a turn the apparent wind turns with the
        ship), else on the set course at the nominal speed."""
        psi_w = r_w = 0.0
        if self.wave_yaw is not None:
            c = self.course_at(t)
            if c != self._wave_course:   # a new set course: new encounter angle
                self.wave_yaw.set_heading(c, k)
                self._wave_course = c
            psi_w, r_w = self.wave_yaw.at(k)
        cx: float | np.ndarray = 0.0
        cy: float | np.ndarray = 0.0
        if self.current is not None:
            cx, cy = self.current.velocity(k)
            if self.batch and np.ndim(cx) == 0:
                cx, cy = np.full(self.n, cx), np.full(self.n, cy)
        dw = X = Y = N = 0.0
        if self.wind is not None:
            if x is None:
                X, Y, N = self.wind_loads(self.wind.speed(k), self.course_at(t))
            else:
                gamma, Vr = apparent_wind(self.wind.speed(k), self.wind.dir_from,
                                          x[self.ship.i_psi], self.ship.speed(x, _OPS[self.batch]))
                X, Y, N = blendermann(gamma, Vr, self.areas)
            if self.three_dof:
                dw = 0.0
            else:
                dw, X, Y, N = N / self.N_delta, 0.0, 0.0, 0.0
        if self.delta_w != 0.0:
            dw = dw + self.delta_w
        return Env(dw, cx, cy, X, Y, N, psi_w, r_w)

    @classmethod
    def from_spec(cls, ship: ShipModel, spec: dict, course: Any = 0.0) -> "Seaway":
        """A seaway from the SI description of :func:`coursekeeper.config.seaway_spec` (the
        scenario file's ``[environment]`` and the ``simulate`` flags).  Waves from
        ``wave_dir`` (default: from ahead on the initial course), wind from ``wind_dir``
        (default: from ahead), current towards ``current_dir`` (default north)."""
        psi0 = course if np.ndim(course) == 0 else course[0][1]
        waves = None
        if spec.get("Hs", 0.0) > 0:
            waves = WaveField(spec["Hs"], spec["Tp"], spec.get("spectrum", "jonswap"),
                              spec.get("gamma", 3.3), spec.get("wave_dir", psi0))
        wind = None
        if spec.get("wind", 0.0) > 0:
            wind = Wind(spec["wind"], spec.get("wind_dir", psi0), spec.get("I_u", 0.1),
                        spec.get("T_g", 20.0))
        current = None
        if spec.get("current", 0.0) > 0 or spec.get("current_sigma", 0.0) > 0:
            current = Current(spec.get("current", 0.0), spec.get("current_dir", 0.0),
                              spec.get("current_sigma", 0.0))
        kw = {k: spec[k] for k in ("n_components", "gain") if k in spec}
        return cls(ship, waves, wind, current, course, spec.get("method", "sinusoids"),
                   wave_kw=kw, delta_w=spec.get("delta_w", 0.0))
