"""The per-episode drifting belief that SAC training can use (env.drift_scale_range,
suite.drift.EpisodeAirframeEstimator): seeded, exact at scale 0, batched = one-world, and
never part of an evaluation.
"""

from __future__ import annotations

import numpy as np
import pytest
from beliefs import assert_same_beliefs, tumbling_truth

import suite
from baselines import make_agent
from suite import drift
from suite.batched.vector import VectorLanding
from suite.episode import run_episode
from suite.estimation import PerfectEstimator


def test_episode_airframe_is_drawn_from_the_episode_generator_only():
    """Fails if the same episode seed does not give the same scale and airframe, if different
    seeds give the same airframe, if a scale falls outside the range, or if the draw touches
    numpy's global random state.
    """
    est = drift.EpisodeAirframeEstimator((0.0, 1.5))
    state = np.random.get_state()[1].copy()  # noqa: NPY002 - the global state, untouched
    draws = [est.draw(np.random.RandomState(s)) for s in range(6)]
    assert np.array_equal(np.random.get_state()[1], state)  # noqa: NPY002
    assert all(0.0 <= k <= 1.5 and f is not None for k, f in draws)
    assert len({f.drift_per_m_body for _, f in draws}) == len(draws)
    again = est.draw(np.random.RandomState(4))
    assert again == draws[4]
    k, frame = draws[0]
    assert frame.random_walk_m_sqrt_s == pytest.approx(
        k * drift.AirframeSampling().random_walk_m_sqrt_s
    )


def test_scale_zero_is_the_perfect_estimate_bit_for_bit():
    """Fails if a zero drift scale changes any episode record, one-world or batched, against
    the task's own perfect estimator (the belief must be the truth itself, not a drift of zero
    size with its rounding).
    """
    agent = make_agent("dslpid")
    seeds = [0, 1, 2]
    plain = suite.load("crazyflie", "land_extreme")
    zero = suite.load(
        "crazyflie",
        "land_extreme",
        task_kwargs={"estimator": drift.EpisodeAirframeEstimator((0.0, 0.0))},
    )
    want = [run_episode(plain, agent, s) for s in seeds]
    assert [run_episode(zero, agent, s) for s in seeds] == want
    vec = VectorLanding(
        "land_extreme",
        nworlds=2,
        task_kwargs={"estimator": drift.EpisodeAirframeEstimator((0.0, 0.0))},
    )
    assert vec.run(agent, seeds) == want


def test_batched_episodes_equal_one_world_episodes():
    """Fails if a batched world's episode under the per-episode drift differs from the
    one-world episode of its seed in any record, or if the belief does not drift at all.
    """
    agent = make_agent("dslpid")
    seeds = [5, 6, 7, 8]
    est = drift.EpisodeAirframeEstimator((0.0, 1.5))
    vec = VectorLanding("land_extreme", nworlds=3, task_kwargs={"estimator": est})
    assert isinstance(vec.estimators, drift.VectorEpisodeAirframeEstimator)
    env = suite.load(
        "crazyflie",
        "land_extreme",
        task_kwargs={"estimator": drift.EpisodeAirframeEstimator((0.0, 1.5))},
    )
    single = []
    for s in seeds:
        single.append(run_episode(env, agent, s))
        gap = env.physics.position() - env.task.estimator.position_m
        assert np.linalg.norm(gap[:2]) > 1e-4
    assert vec.run(agent, seeds) == single


def test_mixed_worlds_equal_one_world_estimators_bit_for_bit():
    """Fails if, in one batch holding exact (scale 0) and drifting worlds, any belief
    component differs in any bit from the one-world estimator of its world over 100 updates
    of random tumbling states.
    """
    n, rng = 4, np.random.default_rng(2)
    vec = drift.VectorEpisodeAirframeEstimator((0.0, 1.5), drift.AirframeSampling(), n)
    ones = [drift.EpisodeAirframeEstimator((0.0, 1.5)) for _ in range(n)]
    ones[1] = drift.EpisodeAirframeEstimator((0.0, 0.0))
    t = tumbling_truth(n, rng)
    for i in range(n):
        vec._one.scale_range = ones[i].scale_range  # noqa: SLF001 - world 1 at scale 0
        vec.reset(i, t.row(i), np.random.RandomState(10 + i))
        ones[i].reset(t.row(i), np.random.RandomState(10 + i))
    assert list(vec.exact) == [False, True, False, False]
    assert_same_beliefs(vec, ones, rng, 100)


def _estimator(env):
    return env.base_env._env.task.estimator  # noqa: SLF001 - the wrapped dm_control task


def test_only_training_environments_see_the_option():
    """Fails if the option is on by default, if a training environment (one-world or batched)
    does not fly the per-episode drift when it is set, or if an evaluation environment (the
    trainer's periodic evaluation, ``train=False``) sees it.
    """
    from baselines.sac import sac, utils

    default = utils.load_config()
    assert default["env"]["drift_scale_range"] == [0.0, 0.0]
    assert utils.train_task_kwargs(default) == utils.task_kwargs(default)
    cfg = utils.load_config(overrides={"env": {"drift_scale_range": [0.0, 1.5]}})
    assert isinstance(_estimator(utils.make_environment(cfg)), drift.EpisodeAirframeEstimator)
    assert type(_estimator(utils.make_environment(cfg, train=False))) is PerfectEstimator
    batched = utils.make_parallel_environment({**cfg, "collector": {**cfg["collector"], "envs": 2}})
    assert isinstance(batched.base_env.vec.estimators, drift.VectorEpisodeAirframeEstimator)
    for env in sac.PeriodicEval(cfg).envs.values():
        assert type(env.task.estimator) is PerfectEstimator


def test_bad_range_is_refused_with_its_name():
    """Fails if an inverted, negative, one-number, three-number or boolean range is accepted
    silently (a bool is an int in Python: [true, true] would read as [1, 1])."""
    from baselines.sac import utils

    for bad in ([1.0, 0.5], [-0.5, 1.0], [1.0], [0.0, 0.5, 1.0], [True, True], [False, True]):
        with pytest.raises(utils.ConfigError, match="env.drift_scale_range"):
            utils.load_config(overrides={"env": {"drift_scale_range": bad}})
