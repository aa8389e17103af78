"""Train a small policy on coursekeeper's Gymnasium environment and compare it with the PID.

    python examples/gym_train.py [--ship mariner] [--iterations 12] [--out out/gym_train]

The policy is linear in the observation: ``a = clip(-(k_e e + k_r r L/U0), -1, 1)`` (rudder
order as a fraction of the rudder limit; ``e`` the measured heading error, rad, ``r`` the
measured rate of turn).  It is trained by the cross-entropy method (Rubinstein 1999) over the
two gains: each iteration draws ``population`` gain pairs, runs every pair on ``train_seeds``
episodes at once - one :class:`CourseVectorEnv` member per (gains, seed) - and refits the
Gaussian to the best tenth by return (reward ``-J``, Lee's index, default task: course keeping in
sea state 4 with 20 kn of wind, noisy gyro).

The baseline is the package's PID, tuned to its best on the same training episodes (its natural
frequency ``wn`` over a grid; Fossen's pole placement gives the gains), then both are judged on
the same held-out seeds: J, the travel-time increase Delta T (Lee eq 13) and the rudder travel.
No learning library is used: numpy, the vector environment and the engine's PID.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.gym import CourseTask, CourseVectorEnv
from coursekeeper.gym.policies import AutopilotPolicy, linear_action
from coursekeeper.sensors import heading_sensor, rate_sensor
from coursekeeper.units import DEG


def episodes(task: CourseTask, seeds: list[int], policy, n_per_seed: int = 1) -> dict:
    """Run one episode per member (``len(seeds) * n_per_seed`` members, member ``i`` on seed
    ``seeds[i // n_per_seed]``); returns the return (sum of rewards), rudder travel and
    whether the episode ended early, per member.  ``policy(obs, psi_set) -> actions``."""
    seed_list = [s for s in seeds for _ in range(n_per_seed)]
    env = CourseVectorEnv(len(seed_list), task)
    obs, info = env.reset(seed=seed_list)
    policy_reset = getattr(policy, "reset", None)
    if policy_reset is not None:
        policy_reset(obs, info["psi_set"])
    ret = np.zeros(len(seed_list))
    travel = np.zeros(len(seed_list))
    alive = np.ones(len(seed_list), dtype=bool)
    last_delta = obs[:, 2].copy()
    while alive.any():
        a = policy(obs, info["psi_set"])
        obs, r, term, trunc, info = env.step(a)
        ret += np.where(alive, r, 0.0)
        travel += np.where(alive, np.abs(obs[:, 2] - last_delta), 0.0)
        last_delta = obs[:, 2].copy()
        early = alive & term
        alive &= ~(term | trunc)
        ret[early] -= 1e3  # a lost course is the worst outcome
    return {"return": ret, "travel_deg": travel / DEG}


def linear_policy(W: np.ndarray, scale: np.ndarray):
    return lambda obs, psi_set: linear_action(W, obs, scale)


def cem(task: CourseTask, seeds: list[int], scale: np.ndarray, iterations: int,
        population: int, rng: np.random.Generator) -> tuple[np.ndarray, list]:
    mean, std = np.array([2.0, 2.0]), np.array([2.0, 2.0])
    history = []
    for it in range(iterations):
        gains = np.abs(mean + std * rng.standard_normal((population, 2)))
        W = np.zeros((population * len(seeds), 4))
        W[:, :2] = np.tile(gains, (len(seeds), 1))  # member i: seeds[i // population],
        #                                              gains[i % population]
        res = episodes(task, seeds, linear_policy(W, scale), n_per_seed=population)
        score = res["return"].reshape(len(seeds), population).mean(axis=0)
        elite = gains[np.argsort(score)[-max(2, population // 10):]]
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.05
        history.append({"iteration": it, "best_J": float(-score.max()),
                        "mean_gains": mean.tolist()})
        print(f"  CEM {it:2d}: best mean J {-score.max():.5f}, gains k_e {mean[0]:.3f}, "
              f"k_r {mean[1]:.3f}")
    return mean, history


def pid_policy(task: CourseTask, n: int, wn: float | None):
    ship = task.model()
    opts = {"dt": task.dt} if wn is None else {"dt": task.dt, "wn": wn}
    return AutopilotPolicy(make_autopilot("pid", ship, opts), ship.steering.delta_max, n)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--ship", default="mariner")
    p.add_argument("--iterations", type=int, default=12)
    p.add_argument("--population", type=int, default=40)
    p.add_argument("--duration", type=float, default=300.0, help="episode length, s")
    p.add_argument("--train-seeds", type=int, default=4)
    p.add_argument("--test-seeds", type=int, default=20)
    p.add_argument("--out", default="out/gym_train")
    a = p.parse_args()
    task = CourseTask(ship=a.ship, duration=a.duration, heading_sensor=heading_sensor(0.2),
                      rate_sensor=rate_sensor(0.01))
    ship = task.model()
    scale = np.array([1.0, ship.U0 / ship.L_m, 1.0, 1.0])
    train = list(range(1000, 1000 + a.train_seeds))
    test = list(range(2000, 2000 + a.test_seeds))
    rng = np.random.default_rng(0)
    print(f"cross-entropy search of a linear policy on {ship.name}, {a.iterations} iterations "
          f"x {a.population} gain pairs x {len(train)} episodes of {a.duration:g} s")
    gains, history = cem(task, train, scale, a.iterations, a.population, rng)

    # the baseline at its best on the training episodes: PID with wn over a grid (its best
    # must lie inside the grid, not at a bound: the script says which)
    grid = [None, 0.005, 0.0075, 0.01, 0.015, 0.02, 0.03, 0.05, 0.1]
    pid_scores = {}
    for wn in grid:
        res = episodes(task, train, pid_policy(task, len(train), wn))
        pid_scores[wn] = float(res["return"].mean())
    wn_best = max(pid_scores, key=lambda k: pid_scores[k])
    if wn_best in (grid[1], grid[-1]):
        print(f"note: the PID's best wn {wn_best} is at a bound of the grid")
    print("PID on the training episodes, mean J by wn: " + ", ".join(
        f"{'Fossen' if k is None else f'{k:g}'}: {-v:.5f}" for k, v in pid_scores.items()))

    W = np.zeros((len(test), 4))
    W[:, :2] = gains
    lin = episodes(task, test, linear_policy(W, scale))
    pid = episodes(task, test, pid_policy(task, len(test), wn_best))
    rows = {}
    for name, r in (("linear (CEM)", lin), (f"PID (wn {wn_best})", pid)):
        J = -r["return"]
        rows[name] = {"J_mean": float(J.mean()), "J_std": float(J.std(ddof=1)),
                      "rudder_travel_deg_mean": float(r["travel_deg"].mean())}
    wins = int(np.sum(-lin["return"] < -pid["return"]))
    print(f"\nheld-out seeds {test[0]}..{test[-1]} ({len(test)} episodes of {a.duration:g} s):")
    print(f"{'policy':<22} {'J mean':>10} {'J std':>10} {'rudder travel deg':>18}")
    for name, v in rows.items():
        print(f"{name:<22} {v['J_mean']:10.5f} {v['J_std']:10.5f} "
              f"{v['rudder_travel_deg_mean']:18.1f}")
    print(f"the linear policy has the lower J on {wins} of {len(test)} seeds")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps({
        "ship": ship.name, "task": "keep", "gains": {"k_e": gains[0], "k_r_LU": gains[1]},
        "cem": history, "pid_wn_grid": {str(k): -v for k, v in pid_scores.items()},
        "pid_wn_best": wn_best, "held_out": rows, "linear_wins": wins,
        "test_seeds": test}, indent=2))
    print(f"wrote {out / 'results.json'}")


if __name__ == "__main__":
    main()
