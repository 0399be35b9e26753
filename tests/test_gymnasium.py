"""The Gymnasium interface: every task registered, check_env, the same episodes as dm_control."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import suite
from baselines import gymnasium_env
from baselines.dslpid import StraightToTarget
from suite.episode import run_episode


def _fly(env, agent, seed=None):
    obs, info = env.reset(seed=seed)
    rewards, steps = [], 0
    while True:
        obs, r, terminated, truncated, info = env.step(agent.act(obs))
        rewards.append(r)
        steps += 1
        if terminated or truncated:
            return info, rewards, terminated, truncated


@pytest.mark.parametrize("task", [t for _, t in suite.ALL_TASKS])
def test_every_task_is_registered_and_passes_check_env(task):
    """Fails if a task has no Gymnasium id, gym.make does not build it, or Gymnasium's own
    env checker finds a fault (spaces, seeding determinism, reset/step signatures, render).
    """
    env = gym.make(gymnasium_env.env_id(task), render_mode="rgb_array", width=64, height=48)
    check_env(env.unwrapped, skip_render_check=False)
    assert env.unwrapped.task_name == task
    env.close()


def test_module_prefix_makes_without_an_import():
    """Fails if 'module:id' (Gymnasium's way for third-party ids) does not build the env."""
    env = gym.make("baselines.gymnasium_env:crazyland/LandExtreme-v1")
    assert env.unwrapped.task_name == "land_extreme"


def test_gymnasium_episode_equals_the_dm_control_episode():
    """Fails if reset(seed=s) is not the episode of task seed s (other radial error, steps or
    return than run_episode), if the timeout/termination flags disagree with the outcome, or
    if an unseeded reset afterwards is not seed s + 1.
    """
    env = gymnasium_env.LandingEnv("land_strong")
    info, rewards, terminated, truncated = _fly(env, StraightToTarget(), seed=7)
    ref = run_episode(suite.load("crazyflie", "land_strong"), StraightToTarget(), 7)
    assert info["radial_error_m"] == ref["radial_error_m"]
    assert len(rewards) == ref["steps"]
    assert sum(rewards) == pytest.approx(ref["episode_return"], rel=1e-12)
    assert terminated == (ref["outcome"] != "timeout") and truncated == (
        ref["outcome"] == "timeout"
    )
    info2, *_ = _fly(env, StraightToTarget())
    ref2 = run_episode(suite.load("crazyflie", "land_strong"), StraightToTarget(), 8)
    assert info2["episode_seed"] == 8 and info2["radial_error_m"] == ref2["radial_error_m"]


def test_vector_env_equals_one_world_at_a_time_across_autoreset():
    """Fails if a world of the Gymnasium vector env (a drift task, next-step autoreset) flies
    another episode than the single env of the same seed, before or after its autoreset, or
    if the autoreset step does not return the new episode's start with reward 0.
    """
    n, seed = 3, 40
    venv = gymnasium_env.VectorLandingEnv("land_moderate_drift", num_envs=n)
    agent = StraightToTarget()
    obs, info = venv.reset(seed=seed)
    finished: dict[int, list] = {i: [] for i in range(n)}
    pending = np.zeros(n, dtype=bool)
    while min(len(v) for v in finished.values()) < 2:
        seeds_before = venv.episode_seed.copy()
        obs, reward, term, trunc, info = venv.step(agent.act(obs))
        assert np.all(reward[pending] == 0.0) and not np.any((term | trunc)[pending])
        for i in np.nonzero(term | trunc)[0]:
            finished[i].append((int(seeds_before[i]), info["radial_error_m"][i]))
        pending = term | trunc
    single = gymnasium_env.LandingEnv("land_moderate_drift")
    for i, eps in finished.items():
        assert [s for s, _ in eps[:2]] == [seed + i, seed + i + n]
        for s, err in eps[:2]:
            info1, *_ = _fly(single, agent, seed=s)
            assert info1["radial_error_m"] == err, (i, s)
