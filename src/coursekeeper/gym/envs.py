"""Gymnasium environments: :class:`CourseEnv` (one ship) and :class:`CourseVectorEnv` (many
ships stepped at once on arrays, the batch engine's way).

Observation (``float64``, SI): ``[e, r, delta, U]`` - the measured heading error
``wrap_pi(psi_gyro - psi_set)`` (rad, in ``[-pi, pi)``; the gyro sees the first-order wave yaw),
the measured rate of turn (rad/s, within ``±1``), the rudder angle (rad, within the rudder limit)
and the speed through the water (m/s, ``0..2 U0``).

Action (``float64``, shape ``(1,)``): the rudder order as a fraction of the ship's rudder limit,
``[-1, 1]`` (``+1`` = full starboard rudder); held for the agent step ``dt`` and followed by the
ship's steering gear (rate limit, servo).

Episodes end ``terminated`` when the true heading error exceeds ``task.lost`` and
``truncated`` at ``task.duration``.  Seeds: ``reset(seed=s)`` seeds the environment's generator
(Gymnasium's ``np_random``), from which every episode draws its physics seed (the engine's
random streams: waves, wind, sensor noise), its initial heading and its alteration
(:func:`coursekeeper.gym.core.draw`).  The vector environment seeds member ``i`` with ``s + i``,
as Gymnasium's ``SyncVectorEnv`` does, so its first episodes equal the single environment's.
"""
from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv

from .core import CourseTask, Episodes, draw

#: rad/s, the bound of the observed rate of turn (no ship of the catalogue turns at 1/5 of it)
R_OBS_MAX = 1.0


def _spaces(ep: Episodes) -> tuple[spaces.Box, spaces.Box]:
    dm = ep.delta_max * 1.001
    lo = np.array([-np.pi, -R_OBS_MAX, -dm, 0.0])
    hi = np.array([np.pi, R_OBS_MAX, dm, 2.0 * ep.ship.U0])
    obs = spaces.Box(lo, hi, dtype=np.float64)
    act = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float64)
    return obs, act


class CourseEnv(gymnasium.Env):
    """Course keeping or course changing in a seaway on one ship: ``CourseEnv(config)`` with a
    :class:`CourseTask`, or ``CourseEnv(**fields)`` with its fields (``ship=``, ``task=``...).

    ``info`` holds ``t`` (s, episode time), ``psi_set`` (rad), ``seed`` (the episode's physics
    seed) and ``psi0`` (rad, the initial heading): :func:`coursekeeper.engine.simulate` with
    them, the task's seaway and sensors and the same orders gives the same trajectory.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, config: CourseTask | None = None, **fields: Any) -> None:
        self.task = config if config is not None else CourseTask(**fields)
        self.ep = Episodes(self.task)
        self.observation_space, self.action_space = _spaces(self.ep)
        self._seed = 0

    def _obs(self) -> np.ndarray:
        return np.array([float(v) for v in self.ep.obs])

    def _info(self) -> dict:
        return {"t": self.ep.k * self.task.dt, "psi_set": float(self.ep.psi_set),
                "seed": self._seed}

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._seed, psi0, alt = draw(self.np_random)
        self.ep.start(self._seed, psi0, alt)
        return self._obs(), dict(self._info(), psi0=psi0 * self.task.psi0_max)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0))
        reward, term, trunc = self.ep.step(a * self.ep.delta_max)
        return self._obs(), float(reward), bool(term), bool(trunc), self._info()


class CourseVectorEnv(VectorEnv):
    """``num_envs`` copies of :class:`CourseEnv` stepped together on numpy arrays (the
    batch engine's way: one RK4 step of the plant advances every ship).

    Autoreset: next step (``metadata["autoreset_mode"]``), as Gymnasium's vector
    environments: the step after an episode ends returns the new episode's first
    observation, reward 0, and ignores that member's action.  A member's later episodes start
    from a fresh initial state and set course in the continuation of its seaway and sensor
    streams (a stationary process); its first episode equals ``CourseEnv`` reset with the
    same seed.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, config: CourseTask | None = None, **fields: Any) -> None:
        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ValueError(f"num_envs = {num_envs!r}: must be an integer >= 1")
        self.num_envs = num_envs
        self.task = config if config is not None else CourseTask(**fields)
        self.ep = Episodes(self.task, num_envs)
        self.single_observation_space, self.single_action_space = _spaces(self.ep)
        self.observation_space = gymnasium.vector.utils.batch_space(
            self.single_observation_space, num_envs)
        self.action_space = gymnasium.vector.utils.batch_space(self.single_action_space,
                                                               num_envs)
        self._rngs: list[np.random.Generator] = []
        self._done = np.zeros(num_envs, dtype=bool)
        self.seeds = np.zeros(num_envs, dtype=np.int64)

    def _obs(self) -> np.ndarray:
        return np.stack([np.asarray(v, dtype=float) for v in self.ep.obs], axis=1)

    def _draws(self, which: np.ndarray) -> tuple[list, np.ndarray, np.ndarray]:
        d = [draw(self._rngs[i]) for i in np.flatnonzero(which)]
        return [x[0] for x in d], np.array([x[1] for x in d]), np.array([x[2] for x in d])

    def reset(self, *, seed: int | list[int] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        n = self.num_envs
        if seed is None:
            seeds: list = [None] * n if not self._rngs else [int(g.integers(2 ** 31 - 1))
                                                           for g in self._rngs]
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(n)]
        else:
            seeds = list(seed)
        self._rngs = [seeding.np_random(s)[0] for s in seeds]
        phys, psi0, alt = self._draws(np.ones(n, dtype=bool))
        self.seeds = np.array(phys, dtype=np.int64)
        self.ep.start(phys, psi0, alt)
        self._done[:] = False
        return self._obs(), self._info()

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        a = np.clip(np.asarray(actions, dtype=float).reshape(self.num_envs, -1)[:, 0], -1, 1)
        was = self._done
        restart = None
        if was.any():   # next-step autoreset of the members that ended last step
            _, psi0, alt = self._draws(was)
            restart = (was, psi0, alt)
        reward, term, trunc = self.ep.step(a * self.ep.delta_max, restart)
        reward = np.where(was, 0.0, reward)
        term, trunc = np.asarray(term, dtype=bool), np.asarray(trunc, dtype=bool)
        self._done = term | trunc
        return self._obs(), reward, term, trunc, self._info()

    def _info(self) -> dict:
        return {"t": self.ep.k * self.task.dt, "psi_set": np.array(self.ep.psi_set, dtype=float),
                "seed": self.seeds.copy()}
