"""The asymmetric critic (``[critic] privileged``): what the privileged input holds, that both
training envs compute it alike, and that it never reaches the actor, a checkpoint's policy or an
evaluation."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torchrl")

import torch  # noqa: E402
from test_sac import TINY  # noqa: E402

from baselines.features import OBSERVATION_SHAPES  # noqa: E402
from baselines.sac import checkpoint as ckpt  # noqa: E402
from baselines.sac import utils  # noqa: E402
from baselines.sac.policy import NumpyPolicy, SACAgent  # noqa: E402
from baselines.torchrl_env import (  # noqa: E402
    N_PRIVILEGED,
    PRIVILEGED_KEY,
    PRIVILEGED_NAMES,
    PRIVILEGED_SCALE,
    make_torchrl_env,
    seed_episode,
)
from baselines.torchrl_policies import dslpid_policy  # noqa: E402
from baselines.torchrl_vector_env import make_vector_torchrl_env  # noqa: E402
from leaderboard.cli import main  # noqa: E402

PRIV = {"critic": {"privileged": True}}


def _raw(td) -> np.ndarray:
    """The privileged input of a rollout's next steps, back in physical units."""
    return td["next", PRIVILEGED_KEY].numpy().astype(np.float64) * np.asarray(PRIVILEGED_SCALE)


def test_privileged_input_is_the_same_on_the_one_world_and_the_batched_env():
    """Fails if the one-world env (wind through the physics' plugin state) and the batched env
    (wind from the episode's vortices) give another privileged input over the same land_extreme
    episode flown with the same policy, if the inner loop's integrators or the wind stay zero,
    if the motor cut-off never shows, or if w_max is not the episode's."""
    vec = make_vector_torchrl_env("land_extreme", 1, seed=3, privileged=True)
    td0 = vec.reset()
    seed = int(td0["episode_seed"][0])
    one = make_torchrl_env("land_extreme", privileged=True)
    seed_episode(one, seed)
    a = one.rollout(500, dslpid_policy())
    b = vec.rollout(len(a), dslpid_policy(), tensordict=td0, auto_reset=False)[0]
    assert bool(a["next", "done"][-1]) and bool(b["next", "done"][-1])
    ra, rb = _raw(a), _raw(b)
    np.testing.assert_allclose(ra, rb, rtol=1e-6, atol=1e-6)
    names = list(PRIVILEGED_NAMES)
    wind = ra[:, names.index("wind_x_m_s") : names.index("wind_z_m_s") + 1]
    assert np.abs(wind[:, 0:2]).max() > 0.1
    for key in ("dslpid_integral_pos_x_m_s", "dslpid_integral_att_x_s"):
        assert np.abs(ra[:, names.index(key)]).max() > 1e-3
    cut = ra[:, names.index("motors_cut")]
    assert cut[0] == 0 and cut[-1] == 1 and set(np.unique(cut)) == {0.0, 1.0}
    w_max = ra[:, names.index("w_max_per_s")]
    np.testing.assert_allclose(w_max, float(a["next", "episode_w_max_per_s"][-1]), rtol=1e-6)
    errors = ra[:, names.index("belief_error_x_m") : names.index("belief_error_vz_m_s") + 1]
    assert not errors.any()  # land_extreme's estimator is perfect: the belief is the truth


def test_privileged_input_reaches_the_critic_only():
    """Fails if the actor or the acting policy reads the privileged input, if the critics and
    the loss do not, if the replay buffer drops it, or if an env that gives it changes what the
    policy does (the same seed with and without it must give the same actions, rewards and
    landings, bit for bit)."""
    over = {"collector": {"envs": 2}, "network": {"zero_last": False}}  # u depends on the input
    cfg = utils.load_config(overrides={**PRIV, **over})
    torch.manual_seed(0)
    actor, critic = utils.make_sac_agent(cfg)
    loss, _ = utils.make_loss_module(cfg, actor, critic)
    assert PRIVILEGED_KEY in critic.in_keys and PRIVILEGED_KEY in loss.in_keys
    env = utils.make_parallel_environment(cfg, seed=4)
    norm, amap = utils.make_norm_and_action_map(cfg, env)
    policy = utils.make_policy(actor, amap, norm)
    assert actor.in_keys == ["observation"] and PRIVILEGED_KEY not in policy.in_keys
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    plain_env = utils.make_parallel_environment(utils.load_config(overrides=over), seed=4)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        det = [e.rollout(120, policy, break_when_any_done=False) for e in (env, plain_env)]
    with_priv = det[0]
    assert with_priv["next", PRIVILEGED_KEY].shape == (2, 120, N_PRIVILEGED)
    plain = det[1]
    assert PRIVILEGED_KEY not in plain.keys() and PRIVILEGED_KEY not in plain["next"].keys()
    assert bool(plain["next", "done"].any())  # the comparison covers landings and resets
    for key in ("action", ("next", "reward"), ("next", "done"), ("next", "radial_error_m")):
        assert torch.equal(det[0][key].nan_to_num(-1), det[1][key].nan_to_num(-1)), key
    buffer = utils.make_replay_buffer(cfg)
    buffer.extend(with_priv.select(*utils.buffer_keys(cfg)).reshape(-1))
    sample = buffer.sample()
    assert sample[PRIVILEGED_KEY].shape[-1] == N_PRIVILEGED
    assert sample["next", PRIVILEGED_KEY].shape[-1] == N_PRIVILEGED
    out = loss(sample)
    assert torch.isfinite(out["loss_qvalue"]) and torch.isfinite(out["loss_actor"])
    with pytest.raises(KeyError):  # the target critics read the next step's privileged input
        loss(sample.exclude(("next", PRIVILEGED_KEY)))
    one = utils.n_step_transitions(with_priv, 1, 0.95)  # 1-step: the transitions themselves
    assert torch.equal(
        one["next", PRIVILEGED_KEY], with_priv["next", PRIVILEGED_KEY].reshape(240, -1)
    )
    assert torch.equal(one[PRIVILEGED_KEY], with_priv[PRIVILEGED_KEY].reshape(240, -1))


TINY_PRIVILEGED = TINY + "[critic]\nprivileged = true\n"


def test_a_privileged_run_records_it_and_evaluates_on_the_task_alone(tmp_path):
    """Fails if a run with the privileged critic does not record it in its manifest, if the
    checkpoint's policy would read more than the task's observation keys, or if evaluating it
    through the leaderboard's runner depends on whether the task also shows the truth (a task
    loaded with ``privileged=True`` must give the same records)."""
    from leaderboard.runner.evaluate import evaluate

    (tmp_path / "tiny.toml").write_text(TINY_PRIVILEGED)
    run = tmp_path / "run"
    args = ["train", "sac", "--config", str(tmp_path / "tiny.toml"), "--frames", "200"]
    assert main([*args, "--seed", "2", "--threads", "1", "--envs", "2", "-o", str(run)]) == 0
    man = ckpt.read_manifest(run / "final")
    assert man["critic"]["privileged"] is True
    assert man["critic"]["used_in_evaluation"] is False
    assert man["critic"]["privileged_names"] == list(PRIVILEGED_NAMES)
    assert PRIVILEGED_KEY in man["critic"]["in_keys"]
    assert set(man["observation"]["keys"]) == set(OBSERVATION_SHAPES)
    assert man["network"]["inputs"] == len(man["observation"]["features"]["names"])
    agent = SACAgent(NumpyPolicy(man, ckpt.read_tensors(man, ckpt.POLICY_FILE)))
    recs = [
        evaluate(agent, "sac", "land_extreme", 2, seed=11, task_kwargs=kw, progress=False)[
            "episodes"
        ]
        for kw in (None, {"privileged": True})
    ]
    assert recs[0] == recs[1]


def test_privileged_must_be_a_boolean(tmp_path, capsys):
    """Fails if a non-boolean ``critic.privileged`` is accepted or reported without its key."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[critic]\nprivileged = 1\n")
    capsys.readouterr()
    code = main(["train", "sac", "--config", str(bad), "--frames", "10", "-o", str(tmp_path / "r")])
    assert code == 2 and "critic.privileged" in capsys.readouterr().err


def test_critic_fit_rebuilds_streams_and_returns():
    """Fails if the critic-fit study mixes the environments of a batch (each batch is written
    environment by environment), or if its Monte-Carlo return is not the discounted sum up to
    the episode's end, with steps of an unfinished or truncated episode left out."""
    from baselines.sac.critic_fit import mc_returns, streams

    s = streams(np.zeros(12, dtype=bool), envs=2, per_batch=6)  # 2 batches of 2 envs x 3
    assert [list(x) for x in s] == [[0, 1, 2, 6, 7, 8], [3, 4, 5, 9, 10, 11]]
    r = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    done = np.array([False, True, False, True, False, False])
    trunc = np.array([False, False, False, True, False, False])
    g, left = mc_returns(r, done, trunc, 0.5)
    np.testing.assert_allclose(g[:2], [1.0 + 0.5 * 2.0, 2.0])
    assert list(left[:2]) == [1, 0]
    assert np.isnan(g[2:]).all() and (left[2:] == -1).all()  # truncated, then unfinished


def test_privileged_belief_error_is_truth_minus_belief_on_a_drift_task():
    """Fails if, on a drifting airframe (land_calm_drift), the privileged belief error is zero,
    has the other sign or another value than truth minus belief read from the env's physics and
    estimator at the same step, or differs between the one-world and the batched env."""
    task = "land_calm_drift"
    vec = make_vector_torchrl_env(task, 1, seed=5, privileged=True)
    td0 = vec.reset()
    seed = int(td0["episode_seed"][0])
    one = make_torchrl_env(task, privileged=True)
    seed_episode(one, seed)
    a = one.rollout(60, dslpid_policy(), break_when_any_done=True)
    names = list(PRIVILEGED_NAMES)
    sl = slice(names.index("belief_error_x_m"), names.index("belief_error_z_m") + 1)
    ra = _raw(a)
    assert np.abs(ra[:, sl]).max() > 1e-3  # the drift shows
    dm_env = one.base_env._env  # noqa: SLF001 - the wrapped dm_control env
    truth = dm_env.physics.kinematics().position_m
    want = truth - dm_env.task.estimator.position_m  # the last step's, where the rollout ends
    np.testing.assert_allclose(ra[-1, sl], want, rtol=1e-5, atol=1e-6)
    b = vec.rollout(len(a), dslpid_policy(), tensordict=td0, auto_reset=False)[0]
    np.testing.assert_allclose(ra, _raw(b), rtol=1e-6, atol=1e-6)
