"""Every registered task through the same checks, dm_control suite_test style."""

from __future__ import annotations

import numpy as np
import pytest
from dm_env import specs

import suite
from baselines import make_agent
from suite import crazyflie
from suite.episode import run_episode, seed_environment
from suite.rewards import landing_reward

TASKS = [t for _, t in suite.ALL_TASKS]


def test_registry():
    """Fails if a task is missing, untagged, unversioned, or unknown names do not list the
    valid ones.
    """
    base = ["land_calm", "land_light", "land_moderate", "land_strong", "land_extreme"]
    assert set(TASKS) == set(base) | {f"{t}_drift" for t in base}
    assert set(suite.BENCHMARKING) == set(suite.ALL_TASKS)
    assert [crazyflie.TASKS[t][0] for t in base] == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert all(crazyflie.TASKS[f"{t}_drift"] == crazyflie.TASKS[t] for t in base)
    assert all(crazyflie.task_version(t).startswith(t + "-v") for t in TASKS)
    with pytest.raises(suite.UnknownTaskError, match="land_calm, land_light"):
        suite.load("crazyflie", "land_windy")
    with pytest.raises(suite.UnknownTaskError, match="valid: crazyflie"):
        suite.load("quadrotor", "land_calm")


def _rollout(env, seed, steps=40, action_seed=0):
    seed_environment(env, seed)
    rng = np.random.default_rng(action_seed)
    ts = env.reset()
    obs = [np.concatenate([v.ravel() for v in ts.observation.values()])]
    rewards, discounts = [], []
    for _ in range(steps):
        a = 0.5 * (ts.observation["target"] - ts.observation["position"]) + rng.normal(0, 0.05, 3)
        ts = env.step(a)
        obs.append(np.concatenate([v.ravel() for v in ts.observation.values()]))
        rewards.append(ts.reward)
        discounts.append(ts.discount)
        if ts.last():
            break
    return np.array(obs), np.array(rewards), np.array(discounts)


@pytest.mark.parametrize("task", TASKS)
def test_task(task):
    """Fails on a bad spec, a non-finite observation, a reward that is not Eq. 8 of the true
    state, a non-deterministic trajectory, or seeds that do not change the episode.
    """
    env = suite.load("crazyflie", task)
    aspec = env.action_spec()
    assert isinstance(aspec, specs.BoundedArray) and aspec.shape == (3,)
    assert np.all(aspec.maximum == env.task.config.action_bound_m)
    ospec = env.observation_spec()
    assert list(ospec) == [
        "position",
        "velocity",
        "euler",
        "angular_velocity",
        "rotor_speeds",
        "target",
    ]
    seed_environment(env, 1)
    ts = env.reset()
    for k, v in ts.observation.items():
        assert v.shape == ospec[k].shape and np.all(np.isfinite(v))
    a = np.array([0.1, -0.1, -0.2])
    ts = env.step(a)
    phys = env.physics
    kin = phys.kinematics()
    expected = landing_reward(
        kin.position_m,
        [0, 0, 0],
        kin.euler_rad[0],
        kin.euler_rad[1],
        phys.rotor_speeds(),
        env.task.config.reward_c_m,
        phys.params.max_rotor_speed_rad_s,
    )
    assert ts.reward == pytest.approx(expected)
    o1, r1, _ = _rollout(env, 5)
    o2, r2, _ = _rollout(env, 5)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    o3, _, _ = _rollout(env, 6)
    assert not np.allclose(o1[0], o3[0])


def test_wind_differs_between_seeds_and_is_absent_in_calm_air():
    """Fails if the vortices are not drawn per episode, or calm air has wind."""
    env = suite.load("crazyflie", "land_extreme")
    seed_environment(env, 1)
    env.reset()
    w1 = env.physics.vortices()
    seed_environment(env, 2)
    env.reset()
    w2 = env.physics.vortices()
    assert w1.count > 0 and w2.count > 0
    assert not np.allclose(w1.centers0_m[:1], w2.centers0_m[:1])
    calm = suite.load("crazyflie", "land_calm")
    calm.reset()
    assert calm.physics.vortices().count == 0
    assert np.all(calm.physics.wind_velocity() == 0.0)


def test_landing_terminates_with_discount_zero_and_metrics():
    """Fails if a touchdown is not a termination (discount 0), the terminal reward does not
    complete the horizon, or the episode metrics are missing.
    """
    env = suite.load("crazyflie", "land_calm")
    agent = make_agent("dslpid")
    seed_environment(env, 0)
    ts = env.reset()
    last_reward = None
    while not ts.last():
        ts = env.step(agent.act(ts.observation))
        last_reward = ts.reward
    m = env.task.metrics
    assert m.outcome == "landed" and ts.discount == 0.0
    steps_left = env.task.config.max_steps - m.steps
    assert steps_left > 0
    kin = env.physics.kinematics()
    per_step = landing_reward(
        kin.position_m,
        [0, 0, 0],
        kin.euler_rad[0],
        kin.euler_rad[1],
        env.physics.rotor_speeds(),
        env.task.config.reward_c_m,
        env.physics.params.max_rotor_speed_rad_s,
    )
    assert last_reward == pytest.approx(per_step * (1 + steps_left))
    assert m.radial_error_m < 0.2 and m.touchdown_speed_m_s < 1.5 and m.energy_j > 0


def test_timeout_is_truncation():
    """Fails if running out of time terminates (discount 0) instead of truncating."""
    env = suite.load("crazyflie", "land_calm", {"time_limit_s": 0.5})
    seed_environment(env, 0)
    ts = env.reset()
    while not ts.last():
        ts = env.step(np.zeros(3))  # hover in place
    assert ts.discount == 1.0 and env.task.metrics.outcome == "timeout"


def test_episode_results_do_not_depend_on_history():
    """Fails if an episode's result depends on the episodes run before it in the same env."""
    agent = make_agent("dslpid")
    env = suite.load("crazyflie", "land_strong")
    run_episode(env, agent, 3)
    run_episode(env, agent, 4)
    after = run_episode(env, agent, 5)
    fresh = run_episode(suite.load("crazyflie", "land_strong"), agent, 5)
    assert after == fresh


def test_get_reward_is_pure():
    """Fails if calling get_reward or get_termination changes the metrics (a second call
    counting the return twice, say), or the return is not the sum of the step rewards.
    """
    env = suite.load("crazyflie", "land_calm")
    agent = make_agent("dslpid")
    seed_environment(env, 0)
    ts = env.reset()
    total = 0.0
    while not ts.last():
        ts = env.step(agent.act(ts.observation))
        total += ts.reward
        before = env.task.metrics.as_dict()
        for _ in range(2):
            assert env.task.get_reward(env.physics) == ts.reward
            env.task.get_termination(env.physics)
        assert env.task.metrics.as_dict() == before
    assert env.task.metrics.outcome == "landed"
    assert env.task.metrics.episode_return == total
