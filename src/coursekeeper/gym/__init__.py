"""Gymnasium environments for course keeping and course changing in a seaway, on any built-in
ship (docs/gym.md).

* :class:`CourseEnv` - one ship (``gymnasium.Env``), registered as
  ``coursekeeper/CourseKeeping-v0`` and ``coursekeeper/CourseChanging-v0``;
* :class:`CourseVectorEnv` - ``num_envs`` ships stepped together on arrays
  (``gymnasium.vector.VectorEnv``);
* :class:`CourseTask` - what an episode is (ship, task, reward, steps, seaway, sensors).

>>> from coursekeeper.gym import CourseEnv
>>> env = CourseEnv(ship="fuji", duration=60.0)
>>> obs, info = env.reset(seed=1)
>>> obs.shape, env.action_space.shape
((4,), (1,))
"""
from __future__ import annotations

import gymnasium

from .core import DEFAULT_SEAWAY, OBSERVATION, REWARDS, TASKS, CourseTask, Episodes
from .envs import CourseEnv, CourseVectorEnv

for _id, _task in (("coursekeeper/CourseKeeping-v0", "keep"),
                   ("coursekeeper/CourseChanging-v0", "change")):
    if _id not in gymnasium.registry:
        gymnasium.register(_id, entry_point="coursekeeper.gym.envs:CourseEnv",
                           kwargs={"config": CourseTask(task=_task)})

__all__ = ["CourseEnv", "CourseVectorEnv", "CourseTask", "Episodes", "DEFAULT_SEAWAY",
           "OBSERVATION", "REWARDS", "TASKS"]
