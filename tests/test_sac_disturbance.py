"""The onboard disturbance estimate (baselines.features.disturbance_step): what it measures, and
that the numpy agent, the fused batched env and the torchrl transform compute the same bits."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.features import (
    DISTURBANCE_KEY,
    Disturbance,
    FeatureNorm,
    disturbance_start,
    disturbance_step,
    features,
    thrust_acceleration_xy,
)

DIST = Disturbance(tau_s=0.1, control_dt_s=0.02, gravity_m_s2=9.81, hover_rotor_speed_rad_s=1500.0)
TASK = "land_strong"


def _obs(velocity, euler, rotor=1500.0):
    return {
        "velocity": np.asarray(velocity, dtype=np.float32),
        "euler": np.asarray(euler, dtype=np.float32),
        "rotor_speeds": np.full(4, rotor, dtype=np.float32),
    }


def test_estimate_is_believed_minus_thrust_acceleration():
    """Fails if the estimate does not converge to (believed acceleration - thrust acceleration)
    in x and y: a drone held still while tilted (the wind pushes it back: the estimate is
    minus the tilt's acceleration), a level drone at hover thrust speeding up (the estimate
    is that acceleration), if the thrust does not scale with the rotor speeds squared, or if the
    first observation does not start it at zero."""
    pitch = 0.1
    tilted = _obs([0.0, 0.0, 0.0], [0.0, pitch, 0.0])
    s = disturbance_start(tilted, DIST)
    assert s.dtype == np.float32 and s.shape == (6,) and np.all(s[0:2] == 0)
    for _ in range(200):
        s = disturbance_step(s, tilted, DIST)
    np.testing.assert_allclose(s[0:2], [-9.81 * np.sin(pitch), 0.0], atol=1e-5)
    # yaw turns the thrust's direction: roll at yaw pi/2 tilts the thrust along +x
    np.testing.assert_allclose(
        thrust_acceleration_xy(np.array([0.2, 0.0, np.pi / 2]), np.full(4, 1500.0), DIST),
        [9.81 * np.sin(0.2), 0.0],
        atol=1e-9,
    )
    np.testing.assert_allclose(
        thrust_acceleration_xy(np.array([0.0, pitch, 0.0]), np.full(4, 3000.0), DIST),
        [4 * 9.81 * np.sin(pitch), 0.0],
    )
    s = disturbance_start(_obs([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]), DIST)
    for k in range(1, 300):
        s = disturbance_step(s, _obs([0.5 * 0.02 * k, -0.2 * 0.02 * k, 0.0], [0, 0, 0]), DIST)
    np.testing.assert_allclose(s[0:2], [0.5, -0.2], atol=1e-4)
    batch = disturbance_step(
        np.stack([s, s]), {k: np.stack([v, v]) for k, v in tilted.items()}, DIST
    )
    np.testing.assert_array_equal(batch[1], disturbance_step(s, tilted, DIST))


def test_norm_with_a_disturbance_appends_two_features():
    """Fails if a norm with a disturbance estimate does not end its features with the
    estimate over its scale, if its names or manifest table do not say so, or if the table does
    not round-trip."""
    norm = FeatureNorm.for_landing(1500.0, 500, disturbance=DIST, disturbance_scale_m_s2=0.3)
    assert norm.n_features == 20 and norm.names[-2:] == ("dist_x_m_s2", "dist_y_m_s2")
    assert FeatureNorm.from_dict(norm.as_dict()) == norm
    plain = FeatureNorm.for_landing(1500.0, 500)
    assert plain.n_features == 18 and "disturbance" not in plain.as_dict()
    rng = np.random.default_rng(0)
    obs = {
        "position": rng.normal(size=3),
        "target": np.zeros(3),
        "velocity": rng.normal(size=3),
        "euler": rng.normal(size=3),
        "angular_velocity": rng.normal(size=3),
        "rotor_speeds": np.full(4, 1500.0),
        "step_count": np.array([3]),
        DISTURBANCE_KEY: np.array([0.6, -0.3]),
    }
    f = features(obs, norm)
    np.testing.assert_array_equal(f[:18], features(obs, plain))
    np.testing.assert_allclose(f[18:], [2.0, -1.0])


@pytest.fixture(scope="module")
def disturbance_policy():
    """A SAC policy that reads the estimate (random actor, not trained), its norm and parts."""
    torch = pytest.importorskip("torch")
    from torchrl.envs.utils import ExplorationType

    from baselines.sac import sac, utils
    from baselines.sac.policy import NumpyPolicy

    cfg = utils.load_config(
        overrides={
            "features": {"disturbance_tau_s": 0.1, "disturbance_scale_m_s2": 0.3},
            "network": {"zero_last": False, "hidden": [16], "actor_hidden": [16]},
            "action": {"kp": 2.0, "kv": 0.45, "kz": 2.0, "kvz": 0.2, "kd_s2": 0.05},
        }
    )
    norm = utils.make_feature_norm(cfg, TASK)
    amap = utils.action_map(cfg, 0.5)
    torch.manual_seed(0)
    actor = utils.make_actor(cfg, interaction=ExplorationType.DETERMINISTIC)
    manifest = sac.policy_manifest(cfg, norm, amap, {})
    manifest["_folder"] = "in-memory"
    policy = NumpyPolicy(manifest, utils.actor_tensors(actor))
    return policy, norm, utils.make_policy(actor, amap, norm)


def test_agent_batched_env_and_transform_compute_the_same_estimate(disturbance_policy):
    """Fails if, over a rollout with partial resets, the fused batched env's disturbance
    features differ in any bit from the plain env with the torchrl transform, or from the pure
    functions applied to each world's float32 observations, or if the numpy agent (batched,
    keeping the estimate itself) acts differently from the torch policy that reads the env's
    features."""
    import torch
    from torchrl.envs import TransformedEnv

    from baselines.sac.policy import SACAgent
    from baselines.torchrl_env import make_transform
    from baselines.torchrl_vector_env import VectorLandingEnv, make_vector_torchrl_env

    policy, norm, torch_policy = disturbance_policy
    n = 3
    fused = make_vector_torchrl_env(TASK, n, seed=5, norm=norm)
    ref = TransformedEnv(VectorLandingEnv(TASK, n, seed=5), make_transform(norm))
    agent = SACAgent(policy)
    keys = ("position", "velocity", "euler", "angular_velocity", "rotor_speeds", "target")
    tds = [fused.reset(), ref.reset()]
    state = [None] * n
    resets, after = 0, 0
    scale = np.float32(0.3)
    with torch.no_grad():
        while after < 5:  # until 5 steps after the second episode end
            td = tds[0]
            obs = {k: td[k].numpy() for k in keys}
            for i in range(n):
                one = {k: v[i] for k, v in obs.items()}
                if int(td["step_count"][i]) == 0:
                    agent.reset(one, world=i)
                    state[i] = disturbance_start(one, norm.disturbance)
                else:
                    state[i] = disturbance_step(state[i], one, norm.disturbance)
            want = np.stack([s[0:2] for s in state]) / scale
            np.testing.assert_array_equal(td["observation"][:, 18:20].numpy(), want)
            torch.testing.assert_close(td["observation"], tds[1]["observation"], rtol=0, atol=0)
            a = agent.act({k: v.astype(np.float64) for k, v in obs.items()}, worlds=range(n))
            action = torch_policy(td.clone())["action"]
            np.testing.assert_allclose(a, action.numpy(), atol=2e-6)
            outs = []
            for j, env in enumerate((fused, ref)):
                tds[j]["action"] = action.clone()
                outs.append(env.step_and_maybe_reset(tds[j]))
            resets += int(outs[0][0]["next", "done"].sum())
            after += resets >= 2
            tds = [outs[0][1], outs[1][1]]
            assert int(td["step_count"].max()) < 500


def test_single_world_env_and_agent_agree(disturbance_policy):
    """Fails if, along an episode of the one-world torchrl env, the numpy agent (one world,
    keeping the estimate itself) acts differently from the torch policy that flew it on the
    transform's features."""
    import torch

    from baselines.sac.policy import SACAgent
    from baselines.torchrl_env import make_torchrl_env, seed_episode

    policy, norm, torch_policy = disturbance_policy
    env = make_torchrl_env(TASK, norm=norm)
    seed_episode(env, 2)
    with torch.no_grad():
        td = env.rollout(120, torch_policy, break_when_any_done=True)
    agent = SACAgent(policy)
    keys = ("position", "velocity", "euler", "angular_velocity", "rotor_speeds", "target")
    agent.reset({k: td[0][k].numpy() for k in keys})
    assert float(td[-1]["observation"][18:20].abs().sum()) > 0
    for i in range(td.shape[0]):
        a = agent.act({k: td[i][k].numpy() for k in keys})
        np.testing.assert_allclose(a, td[i]["action"].numpy(), atol=2e-6)


def test_feed_forward_prior_moves_the_set_point_against_the_estimate():
    """Fails if the "linear" prior with kd_s2 > 0 is not the pd law minus kd_s2 times the
    estimate in x and y (z unchanged), if torch and numpy differ, if it runs without an
    estimate, if the estimate read back from the features is not the one put in, or if a config
    asks for the feed-forward without the estimate."""
    torch = pytest.importorskip("torch")
    from baselines.features import ActionMap, disturbance_of, to_action
    from baselines.pd import LinearLanding
    from baselines.sac import utils

    amap = ActionMap(prior="linear", kp=2.0, kv=0.45, kz=2.0, kvz=0.2, kd_s2=0.05)
    pos = np.array([[0.05, -0.02, 0.1], [0.1, 0.1, 0.2]])  # inside the action box
    vel = np.array([[0.1, 0.2, -0.3], [0.0, -0.5, 0.1]])
    tgt = np.zeros((2, 3))
    est = np.array([[0.4, -0.2], [-1.0, 0.3]])
    law = LinearLanding().act({"position": pos, "velocity": vel, "target": tgt})
    want = law - 0.05 * np.column_stack([est, np.zeros(2)])
    a = to_action(np.zeros((2, 3)), pos, tgt, amap, velocity_m_s=vel, disturbance_m_s2=est)
    np.testing.assert_allclose(a, want, rtol=0, atol=1e-15)
    t = [torch.as_tensor(x) for x in (pos, tgt, vel, est)]
    a_t = to_action(
        torch.zeros(2, 3), t[0], t[1], amap, xp=torch, velocity_m_s=t[2], disturbance_m_s2=t[3]
    )
    np.testing.assert_allclose(a_t.numpy(), a, rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="disturbance"):
        to_action(np.zeros((2, 3)), pos, tgt, amap, velocity_m_s=vel)
    norm = FeatureNorm.for_landing(1500.0, 500, disturbance=DIST, disturbance_scale_m_s2=0.3)
    feats = np.zeros((2, 20))
    feats[:, 18:20] = est / 0.3
    np.testing.assert_allclose(disturbance_of(feats, norm), est)
    assert disturbance_of(feats[:, :18], FeatureNorm.for_landing(1500.0, 500)) is None
    with pytest.raises(utils.ConfigError, match="kd_s2"):
        utils.load_config(
            overrides={"action": {"kd_s2": 0.05}, "features": {"disturbance_tau_s": 0.0}}
        )
