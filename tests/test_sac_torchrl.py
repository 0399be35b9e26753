"""The torchrl-wrapped tasks and every baseline as a torchrl policy on them."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torchrl")

import torch  # noqa: E402

import baselines  # noqa: E402
from baselines.features import features  # noqa: E402
from baselines.torchrl_env import feature_norm, make_torchrl_env, seed_episode  # noqa: E402
from baselines.torchrl_policies import AgentPolicy, dslpid_policy, make_torchrl_policy  # noqa: E402
from suite.episode import run_episode  # noqa: E402


def _rollout(env, policy):
    with torch.no_grad():
        return env.rollout(600, policy, break_when_any_done=True)


def test_dslpid_torchrl_policy_lands_like_the_numpy_agent():
    """Fails if the dslpid TensorDictModule on the torchrl env lands elsewhere than the numpy
    agent in the plain dm_control env for the same seed, or if the wrapper's per-episode
    entries (radial error, landed, w_max) disagree with the task's metrics."""
    import suite

    for task, seed in (("land_calm", 1), ("land_extreme", 4)):
        env = make_torchrl_env(task)
        seed_episode(env, seed)
        td = _rollout(env, dslpid_policy())
        ref = run_episode(suite.load("crazyflie", task), baselines.make_agent("dslpid"), seed)
        last = td[-1]["next"]
        assert bool(last["done"]) and bool(last["terminated"]) == (ref["outcome"] != "timeout")
        assert float(last["landed"]) == float(ref["outcome"] == "landed")
        # float32 observations in torchrl: the same landing to well under a millimetre
        assert float(last["radial_error_m"]) == pytest.approx(ref["radial_error_m"], abs=2e-4)
        assert td.shape[0] == ref["steps"]
        assert float(last["episode_w_max_per_s"]) == pytest.approx(suite.crazyflie.TASKS[task][0])


def test_any_agent_runs_as_a_torchrl_policy():
    """Fails if the generic AgentPolicy does not reset the agent at episode starts or gives
    other actions than the native dslpid module."""

    class Counting:
        def __init__(self):
            self.inner = baselines.make_agent("dslpid")
            self.resets = 0

        def reset(self, observation):
            self.resets += 1

        def act(self, observation):
            return self.inner.act(observation)

    agent = Counting()
    env = make_torchrl_env("land_light", seed=2)
    td = _rollout(env, AgentPolicy(agent))
    assert agent.resets == 1
    native = dslpid_policy()(td.exclude("action").clone())["action"]
    torch.testing.assert_close(td["action"], native)


def test_transform_features_and_reward_scale():
    """Fails if the transform's "observation" is not the numpy feature map of the raw keys, or
    if the reward is not the task's reward times reward_scale."""
    import suite

    env = make_torchrl_env("land_moderate", reward_scale=0.01)
    seed_episode(env, 5)
    td = _rollout(env, dslpid_policy())
    norm = feature_norm(env)
    obs = {
        k: td[k].numpy()
        for k in (
            "position",
            "velocity",
            "euler",
            "angular_velocity",
            "rotor_speeds",
            "target",
            "step_count",
        )
    }
    assert td["step_count"][:3].ravel().tolist() == [0, 1, 2]
    np.testing.assert_allclose(td["observation"].numpy(), features(obs, norm), atol=1e-6)
    ref_env = suite.load("crazyflie", "land_moderate")
    ref = run_episode(ref_env, baselines.make_agent("dslpid"), 5)
    total = float(td["next", "reward"].double().sum()) / 0.01
    assert total == pytest.approx(ref["episode_return"], rel=1e-3)


def test_batched_torchrl_env_episodes_are_eval_episodes():
    """Fails if an episode of the batched torchrl env (4 worlds, partial resets) is not the
    task episode of its recorded seed: its length, landing error and return must be what
    `crazyland eval` gives for that seed (to float32, the transform's dtype), for every episode
    that ends in a 400-step rollout; or if the specs do not match what the env outputs."""
    from torchrl.envs.utils import check_env_specs

    import suite
    from baselines import make_agent
    from baselines.torchrl_vector_env import make_vector_torchrl_env
    from suite.episode import run_episode

    env = make_vector_torchrl_env("land_strong", 4, seed=3)
    check_env_specs(env)
    env.set_seed(3)
    td = env.rollout(400, make_torchrl_policy("dslpid"), break_when_any_done=False)
    assert td.batch_size == (4, 400)
    nxt = td["next"]
    done, seeds = nxt["done"][..., 0], nxt["episode_seed"]
    dm, agent = suite.load("crazyflie", "land_strong"), make_agent("dslpid")
    checked = 0
    for w in range(4):
        prev = 0
        for e in torch.nonzero(done[w]).reshape(-1).tolist():
            rec = run_episode(dm, agent, int(seeds[w, e]))
            assert rec["steps"] == int(nxt["step_count"][w, e]) == e + 1 - prev
            assert float(nxt["radial_error_m"][w, e]) == pytest.approx(
                rec["radial_error_m"], rel=1e-6
            )
            ret = float(nxt["reward"][w, prev : e + 1].double().sum())
            assert ret == pytest.approx(rec["episode_return"], rel=1e-6)
            prev, checked = e + 1, checked + 1
    assert checked >= 8  # two episodes per world at least


def test_stateful_agent_policy_keeps_one_state_per_world_across_autoresets():
    """Fails if AgentPolicy on the batched torchrl env restarts every world's state when one
    world's episode ends (or none), or feeds a world another world's observation: each episode
    of `dslpid+corr` (the error model's live correction is per-world state) on a drift task, in
    3 worlds with staggered autoresets, must land where that seed's dm_control episode lands."""
    import suite
    from baselines import make_agent
    from baselines.torchrl_vector_env import make_vector_torchrl_env

    task = "land_calm_drift"
    env = make_vector_torchrl_env(task, 3, seed=11)
    env.set_seed(11)
    with torch.no_grad():
        policy = make_torchrl_policy("dslpid+corr", baselines.AgentContext(task=task))
        td = env.rollout(360, policy, break_when_any_done=False)
    nxt = td["next"]
    done, seeds = nxt["done"][..., 0], nxt["episode_seed"]
    dm = suite.load("crazyflie", task)
    agent = make_agent("dslpid+corr", baselines.AgentContext(task=task))
    checked, restarted = 0, 0
    for w in range(3):
        prev = 0
        for e in torch.nonzero(done[w]).reshape(-1).tolist():
            rec = run_episode(dm, agent, int(seeds[w, e]))
            assert rec["steps"] == e + 1 - prev
            assert float(nxt["radial_error_m"][w, e]) == pytest.approx(
                rec["radial_error_m"], abs=2e-4
            )
            restarted += prev > 0
            prev, checked = e + 1, checked + 1
    assert checked >= 4 and restarted >= 1


def test_training_env_threads_change_no_frame(tmp_path):
    """Fails if the SAC training env's MuJoCo thread count (``collector.threads``) changes a
    frame: 4 batched worlds on 1 and on 2 threads, the same random actions for 520 steps
    across episode ends (the 10 s limit at most) and autoresets, must give the same
    observations, rewards and dones bit for bit; and if a thread count that is not a positive
    integer is accepted."""
    from baselines.sac import utils

    rollouts = []
    for threads in (1, 2):
        cfg = utils.load_config(overrides={"collector": {"envs": 4, "threads": threads}})
        env = utils.make_parallel_environment(cfg, seed=3)
        assert env.base_env.vec.batch.nthread == threads
        gen = torch.Generator().manual_seed(0)
        actions = torch.rand((520, 4, 3), generator=gen) * 2 - 1
        td = env.reset()
        steps = []
        for k in range(520):
            td["action"] = actions[k] * 0.3
            out, td = env.step_and_maybe_reset(td)
            steps.append(out["next"].clone())
        rollouts.append(torch.stack(steps))
    a, b = rollouts
    assert bool(a["done"].any())  # the comparison covers episode ends
    for key in ("observation", "reward", "done"):
        assert torch.equal(a[key], b[key]), key
    path = tmp_path / "bad.toml"
    path.write_text("[collector]\nthreads = 0\n")
    with pytest.raises(utils.ConfigError, match="collector.threads"):
        utils.load_config(path)
