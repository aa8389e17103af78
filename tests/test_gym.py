"""coursekeeper.gym: Gymnasium's checker, the environment equals the engine (trajectory and the
metrics' J / Delta T as the return), the vector environment equals the single one, seeds,
autoreset, termination and truncation."""
import math

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from coursekeeper.autopilots.base import OpenLoop
from coursekeeper.autopilots.registry import make_autopilot
from coursekeeper.engine import Scenario, simulate
from coursekeeper.environment.seaway import Seaway
from coursekeeper.errors import ConfigError
from coursekeeper.gym import CourseEnv, CourseTask, CourseVectorEnv
from coursekeeper.gym.policies import AutopilotPolicy
from coursekeeper.metrics import compute_metrics
from coursekeeper.sensors import heading_sensor, rate_sensor
from coursekeeper.units import DEG, wrap_pi

SENSORS = dict(heading_sensor=heading_sensor(0.2), rate_sensor=rate_sensor(0.01))


@pytest.mark.parametrize("ship,task", [("fuji", "keep"), ("kvlcc2", "change")])
def test_gymnasium_env_checker_passes(ship, task):
    check_env(CourseEnv(ship=ship, task=task, duration=60.0, **SENSORS), skip_render_check=True)


def test_registered_ids_make_and_check():
    import coursekeeper.gym  # noqa: F401  (registers the ids)
    env = gymnasium.make("coursekeeper/CourseChanging-v0",
                         config=CourseTask(ship="frigate", task="change", duration=60.0))
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


def run_env(env, policy, seed):
    obs, info = env.reset(seed=seed)
    policy.reset(obs, info["psi_set"])
    rewards, actions = [], []
    while True:
        a = policy(obs, info["psi_set"])
        actions.append(float(a[0]))
        obs, r, term, trunc, info2 = env.step(a)
        rewards.append(r)
        info = info2
        if term or trunc:
            return np.array(rewards), np.array(actions), info, term


@pytest.mark.parametrize("ship,task,reward", [("mariner", "keep", "J"),
                                              ("fuji", "change", "travel_time")])
def test_return_is_minus_the_metrics_of_the_same_run_in_the_engine(ship, task, reward):
    """The PID steering the environment, and the same PID in engine.simulate with the
    episode's seed, initial heading, seaway and sensors: the return is -J (-Delta T) that
    compute_metrics gives the engine's log, and the trajectories agree."""
    cfg = CourseTask(ship=ship, task=task, reward=reward, duration=200.0, change_at=30.0,
                     **SENSORS)
    env = CourseEnv(cfg)
    first = env.reset(seed=5)[1]
    pid = make_autopilot("pid", env.ep.ship, {"dt": cfg.dt})
    rewards, _, info, term = run_env(env, AutopilotPolicy(pid, env.ep.delta_max), 5)
    assert not term and info["t"] == cfg.duration
    changes = ((0.0, 0.0),) if task == "keep" else ((0.0, 0.0), (cfg.change_at, info["psi_set"]))
    ship_m = cfg.model()
    sc = Scenario(duration=cfg.duration, dt=cfg.h, psi0=first["psi0"], course_changes=changes,
                  disturbance=Seaway.from_spec(ship_m, cfg.seaway), **SENSORS)
    res = simulate(ship_m, make_autopilot("pid", ship_m, {"dt": cfg.dt}), sc, seed=first["seed"])
    m = compute_metrics(res)
    want = m["J"] if reward == "J" else m["delta_T_s"]
    assert rewards.sum() == pytest.approx(-want, rel=1e-9)
    assert env.ep.plant.s[ship_m.i_psi] == pytest.approx(res["psi"][-1], abs=1e-9)
    assert env.ep.plant.s[ship_m.i_x] == pytest.approx(res["x"][-1], abs=1e-6)


def test_abs_reward_is_the_integral_of_the_absolute_error():
    cfg = CourseTask(ship="fuji", reward="abs", duration=120.0, **SENSORS)
    env = CourseEnv(cfg)
    _, info = env.reset(seed=2)
    orders = np.sin(np.arange(120) / 7.0) * 0.5
    total = sum(env.step(np.array([a], dtype=np.float64))[1] for a in orders)
    # the same orders through the engine; the trapezoid of |e| on its log, written out
    dm = env.ep.delta_max
    ap = OpenLoop(np.arange(120) * cfg.dt, orders * dm, dt=cfg.dt)
    ship = cfg.model()
    res = simulate(ship, ap, Scenario(duration=120.0, dt=cfg.h, psi0=info["psi0"],
                                      disturbance=Seaway.from_spec(ship, cfg.seaway), **SENSORS),
                   seed=info["seed"])
    e = np.abs(wrap_pi(res["psi"] - res["psi_set"]))
    assert total == pytest.approx(-np.sum(0.5 * (e[1:] + e[:-1]) * cfg.h), rel=1e-12)


def test_seeds_reproduce_and_differ():
    a, b = CourseEnv(ship="mariner", **SENSORS), CourseEnv(ship="mariner", **SENSORS)
    oa, ia = a.reset(seed=11)
    ob, ib = b.reset(seed=11)
    assert np.array_equal(oa, ob) and ia == ib
    for k in range(20):
        act = np.array([0.3 * math.sin(k)], dtype=np.float64)
        ra, rb = a.step(act), b.step(act)
        assert np.array_equal(ra[0], rb[0]) and ra[1] == rb[1]
    oc, ic = b.reset(seed=12)
    assert ic["seed"] != ia["seed"] and not np.array_equal(oc, oa)


def test_lost_course_terminates_and_duration_truncates():
    env = CourseEnv(ship="fuji", duration=300.0, lost=30 * DEG, alteration=(10 * DEG, 20 * DEG),
                    seaway=None)
    env.reset(seed=0)
    for _k in range(300):
        _, _, term, trunc, info = env.step(np.array([1.0], dtype=np.float64))
        e = abs(wrap_pi(env.ep.plant.s[env.ep.ship.i_psi] - info["psi_set"]))
        assert term == (e > 30 * DEG) and not trunc
        if term:
            break
    assert term and 0 < info["t"] < 300.0
    env.reset(seed=0)
    for _k in range(300):
        _, _, term, trunc, info = env.step(np.array([0.0], dtype=np.float64))
    assert trunc and not term and info["t"] == 300.0


def test_vector_env_equals_single_envs_and_autoresets():
    """Every member's first episode equals CourseEnv reset with seed s + i, bit for bit;
    the step after an episode ends is the new episode's first (reward 0, t = 0)."""
    n, cfg = 3, CourseTask(ship="kvlcc2", task="change", duration=30.0, change_at=10.0,
                           lost=70 * DEG, alteration=(20 * DEG, 40 * DEG), **SENSORS)
    venv = CourseVectorEnv(n, cfg)
    O, _ = venv.reset(seed=20)
    singles = [CourseEnv(cfg) for _ in range(n)]
    assert np.array_equal(O, np.stack([e.reset(seed=20 + i)[0] for i, e in enumerate(singles)]))
    rng = np.random.default_rng(1)
    alive, done_at = np.ones(n, bool), np.full(n, -1)
    for k in range(45):
        a = rng.uniform(-1, 1, (n, 1)).astype(np.float64)
        O, R, T, Tr, info = venv.step(a)
        for i, e in enumerate(singles):
            if k == done_at[i] + 1 and done_at[i] >= 0:   # the autoreset step
                assert R[i] == 0.0 and not T[i] and not Tr[i] and info["t"][i] == 0.0
                assert info["psi_set"][i] == 0.0
            if alive[i]:
                o, r, t, tr, _ = e.step(a[i])
                assert np.array_equal(o, O[i]) and r == R[i] and (t, tr) == (T[i], Tr[i])
                if t or tr:
                    alive[i], done_at[i] = False, k
    assert (done_at >= 0).all() and venv.observation_space.contains(O)


def test_bad_tasks_are_refused():
    for kw in (dict(task="zigzag"), dict(reward="fuel"), dict(dt=0.15), dict(duration=10.5),
               dict(alteration=(10 * DEG, 95 * DEG)), dict(task="change", change_at=700.0)):
        with pytest.raises(ConfigError, match="gym task"):
            CourseTask(**kw)
    with pytest.raises(ValueError, match="num_envs"):
        CourseVectorEnv(0)


def test_drawn_initial_headings_and_alterations_stay_in_their_ranges():
    cfg = CourseTask(ship="fuji", task="change", duration=30.0, change_at=10.0, seaway=None,
                     psi0_max=4 * DEG, alteration=(25 * DEG, 35 * DEG))
    venv = CourseVectorEnv(64, cfg)
    _, info = venv.reset(seed=3)
    psi0 = np.array([venv.ep.plant.s[0][i] for i in range(64)])
    assert np.all(np.abs(psi0) <= 4 * DEG) and np.ptp(psi0) > 4 * DEG
    for _ in range(10):
        _, _, _, _, info = venv.step(np.zeros((64, 1)))
    alt = info["psi_set"]
    assert np.all((np.abs(alt) >= 25 * DEG) & (np.abs(alt) <= 35 * DEG))
    assert np.ptp(np.abs(alt)) > 5 * DEG and (alt > 0).any() and (alt < 0).any()
