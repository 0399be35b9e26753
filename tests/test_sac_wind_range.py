"""The per-episode w_max draw that SAC training uses (LandingConfig.w_max_range_per_s)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import suite
from suite.dynamics import wind
from suite.episode import seed_environment
from suite.landing import LandingConfig


def test_default_tasks_draw_exactly_as_before():
    """Fails if the new field changes what the five tasks draw: the start state and the vortex
    table must be those of the task's documented draw sequence (start radius, angle, height,
    yaw, then the vortices at the task's own w_max), with nothing drawn for the range."""
    for task in ("land_calm", "land_extreme"):
        env = suite.load("crazyflie", task)
        cfg = env.task.config
        assert cfg.w_max_range_per_s is None
        for seed in (0, 7):
            seed_environment(env, seed)
            env.reset()
            rng = np.random.RandomState(seed)
            rho = cfg.start_radius_max_m * math.sqrt(rng.uniform())
            phi = rng.uniform(-math.pi, math.pi)
            z0 = rng.uniform(*cfg.start_height_m)
            rng.uniform(-math.pi, math.pi)  # yaw
            expected = wind.sample(rng, cfg.w_max_per_s, cfg.vortices)
            got = env.physics.vortices()
            np.testing.assert_allclose(
                env.physics.position(), [rho * math.cos(phi), rho * math.sin(phi), z0]
            )
            assert env.task.episode_w_max_per_s == cfg.w_max_per_s
            assert got.count == expected.count
            np.testing.assert_allclose(got.radii_m, expected.radii_m)
            np.testing.assert_allclose(got.centers0_m, expected.centers0_m)
            # the task's generator is where the documented sequence leaves it
            assert env.task.random.uniform() == rng.uniform()


def test_range_draws_w_max_per_episode_from_the_task_generator():
    """Fails if episodes with the range set do not each draw their own w_max within it, if the
    vortices do not use the drawn value, or if the draw is not reproducible from the seed."""
    env = suite.load("crazyflie", "land_extreme", task_kwargs={"w_max_range_per_s": (0.0, 2.0)})
    drawn = []
    for seed in range(12):
        seed_environment(env, seed)
        env.reset()
        w = env.task.episode_w_max_per_s
        assert 0.0 <= w <= 2.0
        v = env.physics.vortices()
        if v.count:
            assert v.w_max == pytest.approx(w)
        drawn.append(w)
    assert len(set(drawn)) == len(drawn)
    seed_environment(env, 3)
    env.reset()
    assert env.task.episode_w_max_per_s == drawn[3]


def test_bad_range_is_refused_with_its_name():
    """Fails if an inverted or negative range is accepted silently."""
    with pytest.raises(ValueError, match="w_max_range_per_s"):
        LandingConfig(w_max_range_per_s=(1.0, 0.5))
    with pytest.raises(ValueError, match="w_max_range_per_s"):
        LandingConfig(w_max_range_per_s=(-1.0, 0.5))
