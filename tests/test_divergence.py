"""Bad actions and blown-up states end the episode as `diverged`, never raise, never leak."""

from __future__ import annotations

import numpy as np
import pytest

import suite
from baselines import make_agent
from suite.episode import run_episode, seed_environment


@pytest.mark.parametrize(
    "bad", [np.array([np.nan, 0, 0]), np.array([0, np.inf, 0]), np.array([1.0, 2.0]), "left"]
)
def test_bad_action_ends_as_diverged(bad):
    """Fails if a non-finite or malformed action raises out of step() or is flown."""
    env = suite.load("crazyflie", "land_calm")
    seed_environment(env, 0)
    ts = env.reset()
    ts = env.step(np.zeros(3))
    before = env.physics.position()
    if isinstance(bad, str):
        with pytest.raises(ValueError):  # not a number at all: numpy refuses the conversion
            env.step(bad)
        return
    ts = env.step(bad)
    assert ts.last() and ts.discount == 0.0
    assert env.task.metrics.outcome == "diverged"
    assert all(np.all(np.isfinite(v)) for v in ts.observation.values())
    np.testing.assert_allclose(env.physics.position(), before)  # nothing was flown


def test_state_pushed_to_nan_ends_as_diverged_and_does_not_poison_the_next_episode():
    """Fails if a NaN state raises, is reported as another outcome, leaves non-finite
    observations, or changes the next episode's result.
    """
    agent = make_agent("dslpid")
    env = suite.load("crazyflie", "land_strong")
    seed_environment(env, 2)
    ts = env.reset()
    for _ in range(5):
        ts = env.step(agent.act(ts.observation))
    env.physics.data.qvel[0] = np.nan
    ts = env.step(agent.act(ts.observation))
    assert ts.last() and ts.discount == 0.0
    assert env.task.metrics.outcome == "diverged"
    assert "unstable" in env.task.metrics.reason or "non-finite" in env.task.metrics.reason
    assert all(np.all(np.isfinite(v)) for v in ts.observation.values())
    assert np.isfinite(ts.reward)
    after = run_episode(env, agent, 3)
    fresh = run_episode(suite.load("crazyflie", "land_strong"), agent, 3)
    assert after == fresh and after["outcome"] == "landed"


def test_huge_velocity_is_caught():
    """Fails if a state that MuJoCo rejects (|qvel| beyond its limit) slips through."""
    env = suite.load("crazyflie", "land_calm")
    seed_environment(env, 0)
    env.reset()
    env.physics.data.qvel[3] = 1e12
    ts = env.step(np.zeros(3))
    assert env.task.metrics.outcome == "diverged" and ts.last()
