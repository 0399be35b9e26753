"""The vectorized landing task against the dm_control one, episode by episode, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import suite
from baselines import make_agent
from suite.batched.vector import VectorLanding
from suite.episode import run_episode


@pytest.mark.parametrize("task,nworlds", [("land_extreme", 5), ("land_calm", 3)])
def test_vector_records_equal_single_records(task, nworlds):
    """Fails if any per-episode record (outcome, landing error, time, touchdown speed, tilt,
    energy, return, steps) of the batched path differs from the single-environment path, for
    more seeds than worlds (so worlds are reused mid-run).
    """
    agent = make_agent("dslpid")
    seeds = list(range(100, 100 + 3 * nworlds + 1))
    env = suite.load("crazyflie", task)
    single = [run_episode(env, agent, s) for s in seeds]
    batch = VectorLanding(task, nworlds=nworlds, nthread=2).run(agent, seeds)
    assert batch == single


class _Unbatched:
    """A per-world agent (not batched) with episode state: the runner must copy it per world."""

    def __init__(self):
        self.k = 0

    def reset(self, observation):
        self.k = 0

    def act(self, observation):
        self.k += 1
        a = 0.5 * (observation["target"] - observation["position"])
        return a if self.k != 7 else a * 0.5


def test_unbatched_agents_and_bad_actions():
    """Fails if per-world agent copies share state, or a non-finite action is not a
    `diverged` episode as in the single path.
    """
    seeds = [3, 4, 5, 6]
    env = suite.load("crazyflie", "land_moderate")
    single = [run_episode(env, _Unbatched(), s) for s in seeds]
    assert VectorLanding("land_moderate", nworlds=2).run(_Unbatched(), seeds) == single

    class Nan(_Unbatched):
        def act(self, observation):
            a = super().act(observation)
            return a if self.k < 4 else np.full(3, np.nan)

    single = [run_episode(env, Nan(), s) for s in seeds]
    batch = VectorLanding("land_moderate", nworlds=3).run(Nan(), seeds)
    assert batch == single and {r["outcome"] for r in batch} == {"diverged"}


def test_batched_sac_equals_single_episodes():
    """Fails if the shipped SAC policy, acting for all running worlds in one forward pass with a
    step count per world, gives any record that differs from flying each seed alone (e.g. a
    BLAS product that rounds a row differently in a batch, or step counters shared between
    worlds).
    """
    agent = make_agent("sac")
    assert agent.batched
    seeds = list(range(200, 211))
    env = suite.load("crazyflie", "land_strong")
    single = [run_episode(env, agent, s) for s in seeds]
    batch = VectorLanding("land_strong", nworlds=4, nthread=2).run(make_agent("sac"), seeds)
    assert batch == single


def test_sac_forward_rows_equal_single_rows():
    """Fails if row i of a batched forward pass of any member of the SAC network, or of the
    members' mean u, is not bit-equal to the same observation passed alone, for batch sizes
    that BLAS would block differently.
    """
    policy = make_agent("sac").policy
    inputs = int(policy.manifest["network"]["inputs"])
    rng = np.random.default_rng(0)
    for n in (1, 2, 7, 64, 513):
        feats = rng.normal(size=(n, inputs)).astype(np.float32)
        outs = policy.network_outputs(feats)
        u = policy.u_of_features(feats)
        for i in (0, n // 2, n - 1):
            assert np.array_equal(outs[:, i], policy.network_outputs(feats[i]))
            assert np.array_equal(u[i], policy.u_of_features(feats[i]))


def test_records_round_np_float64_like_float():
    """Fails if a record field that is a np.float64 (the single path's return) is rounded by
    numpy's scale-round-unscale instead of Python's correctly rounded round: the two differ in
    the last kept digit for this return of a protocol episode, and the batched path (Python
    floats) then disagrees with the single path.
    """
    from suite.metrics import EpisodeMetrics

    x = -3087.4799699415
    a, b = EpisodeMetrics(), EpisodeMetrics()
    a.episode_return, b.episode_return = np.float64(x), float(x)
    assert round(np.float64(x), 9) != round(x, 9)  # the trap itself
    assert a.as_dict()["episode_return"] == b.as_dict()["episode_return"] == round(x, 9)


@pytest.mark.parametrize("base", ["dslpid", "sac"])
def test_batched_corrected_agents_equal_single_episodes(base):
    """Fails if a +corr agent over a batched base (one corrector per world, one call of the
    base for all worlds) gives any record that differs from flying each seed alone on a
    drifting airframe: correctors shared between worlds, or the corrected belief computed
    differently in a batch.
    """
    from baselines import AgentContext

    ctx = AgentContext(task="land_moderate_drift", airframe=104, options={"flights": 6})
    agent = make_agent(base + "+corr", ctx)
    assert agent.batched
    seeds = list(range(300, 309))
    env = suite.load("crazyflie", "land_moderate_drift", task_kwargs={"airframe": 104})
    single = [run_episode(env, agent, s) for s in seeds]
    batch = VectorLanding(
        "land_moderate_drift", nworlds=4, nthread=2, task_kwargs={"airframe": 104}
    ).run(make_agent(base + "+corr", ctx), seeds)
    assert batch == single


def test_drift_tasks_use_the_vectorized_estimator_and_match_single_episodes():
    """Fails if a drifting airframe's belief in the batched path is not the one-world
    estimator's bit for bit over whole episodes (velocity error, random walk, yaw drift and
    its wrap), or if the batched path falls back to one estimator object per world.
    """
    from suite.drift import VectorDriftingEstimator

    vec = VectorLanding("land_strong_drift", nworlds=3, nthread=2, task_kwargs={"airframe": 7})
    assert isinstance(vec.estimators, VectorDriftingEstimator)
    agent = make_agent("dslpid")
    seeds = list(range(500, 508))
    env = suite.load("crazyflie", "land_strong_drift", task_kwargs={"airframe": 7})
    assert vec.run(agent, seeds) == [run_episode(env, agent, s) for s in seeds]


def test_vectorized_drift_estimator_equals_one_world_bit_for_bit():
    """Fails if any belief component of the n-world drifting estimator differs in any bit from
    the one-world estimator's, over 200 updates of random tumbling states (all yaw errors,
    random walk on).
    """
    from beliefs import assert_same_beliefs, tumbling_truth

    from suite import drift

    frame = drift.airframe(5)
    n, rng = 4, np.random.default_rng(1)
    vec = drift.VectorDriftingEstimator(frame, n)
    ones = [drift.DriftingEstimator(frame) for _ in range(n)]
    t = tumbling_truth(n, rng)
    for i in range(n):
        vec.reset(i, t.row(i), np.random.RandomState(i))
        ones[i].reset(t.row(i), np.random.RandomState(i))
    assert_same_beliefs(vec, ones, rng, 200)
