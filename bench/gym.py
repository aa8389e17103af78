"""Figures of the Gymnasium environments (docs/gym.md): many ships stepped at once.

Run: ``python bench/gym.py``.

The same environment two ways, in the same run, CPU time (``time.process_time``):

* the reference: Gymnasium's own ``SyncVectorEnv`` of ``N`` :class:`CourseEnv` (one ship per
  environment, floats; each step calls every environment in turn);
* :class:`CourseVectorEnv` of ``N`` members (numpy arrays over ships: one RK4 step of the plant
  advances every ship, as the batch engine does).

Both take the same random rudder orders for ``STEPS`` agent steps (1 s each, 10 plant steps of
0.1 s) of course keeping on the Mariner in a seaway (sea state 4, 20 kn of wind, noisy gyro),
and must give the same observations and rewards (checked: their first episodes are the same
runs, bit for bit).  Figures: microseconds per ship and agent step, and the ratio.
"""
from __future__ import annotations

import time

import gymnasium
import numpy as np

from coursekeeper.gym import CourseEnv, CourseTask, CourseVectorEnv
from coursekeeper.sensors import heading_sensor, rate_sensor

STEPS = 30
TASK = CourseTask(ship="mariner", duration=600.0, heading_sensor=heading_sensor(0.2),
                  rate_sensor=rate_sensor(0.01))


def run(envs, n: int, seed: int = 0) -> tuple[float, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    obs, _ = envs.reset(seed=100)
    rewards = []
    t0 = time.process_time()
    for _ in range(STEPS):
        a = rng.uniform(-0.3, 0.3, (n, 1))
        obs, r, term, trunc, _ = envs.step(a)
        rewards.append(r)
    return time.process_time() - t0, obs, np.array(rewards)


def main() -> None:
    print(f"course keeping, Mariner, sea state 4: {STEPS} agent steps of 1 s (10 RK4 steps "
          "each), CPU time per ship and agent step")
    print(f"{'ships':>7} {'SyncVectorEnv us':>17} {'CourseVectorEnv us':>19} {'ratio':>6}")
    for n in (10, 100, 1000):
        ref = gymnasium.vector.SyncVectorEnv([lambda: CourseEnv(TASK) for _ in range(n)],
                                             autoreset_mode=gymnasium.vector.AutoresetMode
                                             .NEXT_STEP)
        t_ref, o_ref, r_ref = run(ref, n)
        ours = CourseVectorEnv(n, TASK)
        t_ours, o_ours, r_ours = run(ours, n)
        assert np.array_equal(o_ref, o_ours) and np.array_equal(r_ref, r_ours), \
            "the vector environment must give the single environments' numbers"
        per = 1e6 / (n * STEPS)
        print(f"{n:7d} {t_ref * per:17.1f} {t_ours * per:19.1f} {t_ref / t_ours:6.1f}x")


if __name__ == "__main__":
    main()
