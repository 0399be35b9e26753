"""The SAC feature map and action map (pure functions, numpy and torch alike)."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.features import (
    FEATURE_NAMES,
    OBSERVATION_SHAPES,
    STEP_KEY,
    ActionMap,
    FeatureNorm,
    action_scale,
    features,
    to_action,
)


def _obs(n, seed=0):
    rng = np.random.default_rng(seed)
    obs = {k: rng.normal(size=(n, *s)) for k, s in OBSERVATION_SHAPES.items()}
    obs["euler"][:, 2] = rng.uniform(-np.pi, np.pi, n)
    obs[STEP_KEY] = rng.integers(0, 500, size=(n, 1))
    return obs


def test_features_are_the_documented_affine_map():
    """Fails if a feature is not (raw - loc) / scale of the documented quantity, in order."""
    norm = FeatureNorm.for_landing(1500.0, max_steps=500)
    obs = _obs(4)
    f = features(obs, norm)
    assert f.shape == (4, len(FEATURE_NAMES))
    rel = obs["position"] - obs["target"]
    np.testing.assert_allclose(f[:, 0:3], rel / 1.0)
    np.testing.assert_allclose(f[:, 6:8], obs["euler"][:, :2] / 0.3)
    np.testing.assert_allclose(f[:, 8], np.sin(obs["euler"][:, 2]))
    np.testing.assert_allclose(f[:, 9], np.cos(obs["euler"][:, 2]))
    np.testing.assert_allclose(f[:, 13:17], (obs["rotor_speeds"] - 1500.0) / 300.0)
    np.testing.assert_allclose(f[:, 17], obs[STEP_KEY][:, 0] / 500)
    single = features({k: v[2] for k, v in obs.items()}, norm)
    np.testing.assert_allclose(single, f[2])


def test_near_target_rescaling():
    """Fails if the action box is not full beyond radius_m, proportional to the distance inside
    it, floored at min_scale, or if turning rescaling off changes the far-field action."""
    amap = ActionMap(action_bound_m=0.5, u_scale_m=0.5, radius_m=0.3, min_scale=0.1)
    d = np.array([[2.0, 0, 0], [0.3, 0, 0], [0.15, 0, 0], [0, 0.003, 0]])
    np.testing.assert_allclose(action_scale(d, amap)[:, 0], [1.0, 1.0, 0.5, 0.1])
    u = np.ones((4, 3))
    a = to_action(u, d, np.zeros((4, 3)), amap)
    np.testing.assert_allclose(a[:, 0], [0.5, 0.5, 0.25, 0.05])
    off = ActionMap(rescale=False)
    np.testing.assert_allclose(to_action(u, d, np.zeros((4, 3)), off), 0.5)


def test_rescaling_can_spare_the_height():
    """Fails if ``rescale_z = False`` shrinks the residual's z, stops shrinking its x and y, if
    torch and numpy differ there, or if the config takes a non-boolean ``rescale_z``."""
    torch = pytest.importorskip("torch")
    xy = ActionMap(action_bound_m=0.5, u_scale_m=0.1, radius_m=0.3, min_scale=0.1, rescale_z=False)
    d = np.array([[2.0, 0, 0], [0.15, 0, 0], [0, 0.003, 0]])
    u = np.ones((3, 3))
    a = to_action(u, d, np.zeros((3, 3)), xy)
    np.testing.assert_allclose(a[:, 0], [0.1, 0.05, 0.01])
    np.testing.assert_allclose(a[:, 1], [0.1, 0.05, 0.01])
    np.testing.assert_allclose(a[:, 2], [0.1, 0.1, 0.1])
    t = [torch.as_tensor(x) for x in (u, d, np.zeros((3, 3)))]
    np.testing.assert_allclose(to_action(t[0], t[1], t[2], xy, xp=torch).numpy(), a)
    from baselines.sac import utils

    cfg = utils.load_config(overrides={"action": {"rescale_z": False}})
    assert cfg["action"]["rescale_z"] is False
    with pytest.raises(utils.ConfigError, match="action.rescale_z"):
        utils.load_config(overrides={"action": {"rescale_z": 1}})


def test_descent_gate_in_the_linear_prior_torch_and_numpy():
    """Fails if the "linear" prior's descent gate is not kz * descent_gate_m on z alone, if
    it reads the height error, if torch and numpy differ (float64, and float32 with the dtype
    kept), or if a non-finite gate or a gate on another prior is accepted."""
    torch = pytest.importorskip("torch")
    from baselines.features import descent_gate_m, prior_action

    kw = {"prior": "linear", "kp": 2.0, "kv": 0.45, "kz": 2.0, "kvz": 0.2}
    gated = ActionMap(**kw, gate_height_m=0.05, gate_error_m=0.02, gate_width_m=0.04)
    pos = np.array([[0.01, 0.0, 0.3], [0.03, 0.03, 0.05], [0.5, -0.2, 1.0], [0.0, 0.0, 2.0]])
    vel = np.array([[0.1, 0.2, -0.3], [0.0, -0.5, 0.0], [0.05, 0.0, 0.0], [0.0, 0.0, -1.0]])
    tgt = np.zeros((4, 3))
    g = descent_gate_m(pos - tgt, gated)[:, 0]
    np.testing.assert_allclose(g, [0.0, 0.05 * (np.hypot(0.03, 0.03) - 0.02) / 0.04, 0.05, 0.0])
    a = prior_action(pos, tgt, vel, gated)
    b = prior_action(pos, tgt, vel, ActionMap(**kw))
    np.testing.assert_array_equal(a[:, 0:2], b[:, 0:2])
    np.testing.assert_allclose(a[:, 2] - b[:, 2], 2.0 * g, rtol=0, atol=1e-15)
    u = np.random.default_rng(4).uniform(-1, 1, (4, 3))
    t = [torch.as_tensor(x) for x in (u, pos, tgt, vel)]
    np.testing.assert_allclose(
        to_action(t[0], t[1], t[2], gated, xp=torch, velocity_m_s=t[3]).numpy(),
        to_action(u, pos, tgt, gated, velocity_m_s=vel),
    )
    f32 = [x.astype(np.float32) for x in (u, pos, tgt, vel)]
    a32 = to_action(*f32[:3], gated, velocity_m_s=f32[3])
    t32 = to_action(*[torch.as_tensor(x) for x in f32[:3]], gated, xp=torch,
                    velocity_m_s=torch.as_tensor(f32[3]))  # fmt: skip
    assert a32.dtype == np.float32 and t32.dtype == torch.float32
    np.testing.assert_allclose(t32.numpy(), a32, rtol=0, atol=1e-6)
    np.testing.assert_allclose(a32, to_action(u, pos, tgt, gated, velocity_m_s=vel), atol=1e-6)
    with pytest.raises(ValueError, match="gate_height_m"):
        ActionMap(gate_height_m=float("nan"))
    with pytest.raises(ValueError, match="linear"):
        ActionMap(prior="dslpid", gate_height_m=0.05)


def test_dslpid_prior_and_clip():
    """Fails if u = 0 with the dslpid prior is not the dslpid action, or if the result can
    leave the task's action box."""
    from baselines.dslpid import StraightToTarget

    amap = ActionMap(prior="dslpid")
    pos = np.array([[0.4, -0.2, 1.5], [0.01, 0.0, 0.05]])
    tgt = np.zeros((2, 3))
    np.testing.assert_allclose(  # the task clips to +-0.5 m; the map does it already
        to_action(np.zeros((2, 3)), pos, tgt, amap),
        np.clip(StraightToTarget().act({"position": pos, "target": tgt}), -0.5, 0.5),
    )
    a = to_action(np.ones((2, 3)), pos, tgt, amap)
    assert np.all(np.abs(a) <= 0.5)


def test_linear_prior_is_the_position_and_velocity_law():
    """Fails if u = 0 with the "linear" prior is not a_xy = kp (T - p)_xy - kv v_xy,
    a_z = kz (T - p)_z clipped to the action box, if the gains are not read, if torch and
    numpy differ, or if the prior runs without the velocity."""
    torch = pytest.importorskip("torch")
    amap = ActionMap(prior="linear", kp=2.0, kv=0.4, kz=1.0)
    pos = np.array([[0.05, -0.02, 0.3], [0.4, 0.1, 1.0], [0.0, 0.0, 0.01]])
    vel = np.array([[0.1, 0.2, -0.3], [0.0, -0.5, 0.0], [0.05, 0.0, 0.0]])
    tgt = np.zeros((3, 3))
    want = np.column_stack(
        [-2.0 * pos[:, 0] - 0.4 * vel[:, 0], -2.0 * pos[:, 1] - 0.4 * vel[:, 1], -pos[:, 2]]
    )
    a = to_action(np.zeros((3, 3)), pos, tgt, amap, velocity_m_s=vel)
    np.testing.assert_allclose(a, np.clip(want, -0.5, 0.5))
    soft = ActionMap(prior="linear", kp=1.0, kv=0.0, kz=0.5)
    np.testing.assert_allclose(
        to_action(np.zeros((3, 3)), pos, tgt, soft, velocity_m_s=vel),
        np.clip(np.column_stack([-pos[:, :2], -0.5 * pos[:, 2]]), -0.5, 0.5),
    )
    u = np.random.default_rng(2).uniform(-1, 1, (3, 3))
    t = [torch.as_tensor(x) for x in (u, pos, tgt, vel)]
    np.testing.assert_allclose(
        to_action(t[0], t[1], t[2], amap, xp=torch, velocity_m_s=t[3]).numpy(),
        to_action(u, pos, tgt, amap, velocity_m_s=vel),
    )
    with pytest.raises(ValueError, match="velocity"):
        to_action(u, pos, tgt, amap)
    with pytest.raises(ValueError, match="kp"):
        ActionMap(prior="linear", kv=-1.0)


def test_torch_and_numpy_agree():
    """Fails if the torch versions of the maps differ from numpy (the training and evaluation
    paths would then fly different policies)."""
    torch = pytest.importorskip("torch")
    norm = FeatureNorm.for_landing(1500.0, max_steps=500)
    amap = ActionMap(prior="dslpid")
    obs = _obs(16, seed=3)
    tobs = {k: torch.as_tensor(v) for k, v in obs.items()}
    np.testing.assert_allclose(features(tobs, norm, xp=torch).numpy(), features(obs, norm))
    u = np.random.default_rng(1).uniform(-1, 1, (16, 3))
    np.testing.assert_allclose(
        to_action(torch.as_tensor(u), tobs["position"], tobs["target"], amap, xp=torch).numpy(),
        to_action(u, obs["position"], obs["target"], amap),
    )


def test_bad_maps_are_refused():
    """Fails if impossible settings are accepted."""
    with pytest.raises(ValueError, match="prior"):
        ActionMap(prior="pid")
    with pytest.raises(ValueError, match="min_scale"):
        ActionMap(min_scale=0.0)
    with pytest.raises(ValueError, match="loc and scale"):
        FeatureNorm((0.0,), (1.0,))
