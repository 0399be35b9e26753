"""The fast RL env paths give the transitions of the plain ones, bit for bit."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")
pytest.importorskip("gymnasium")

TASK = "land_extreme"
N, STEPS = 6, 150


def _actions(bound: float) -> np.ndarray:
    """Random set-point steps that head down, so that episodes end and worlds restart."""
    a = np.random.default_rng(3).uniform(-bound, bound, (STEPS, N, 3))
    a[..., 2] = -0.5 * bound - 0.5 * np.abs(a[..., 2])
    return a


def _digest(arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()[:24]


def torchrl_rollout() -> list[np.ndarray]:
    """Every entry of every transition of a transformed batched torchrl env, in key order."""
    from baselines.torchrl_vector_env import make_vector_torchrl_env

    torch.set_num_threads(1)
    env = make_vector_torchrl_env(TASK, N, seed=11, nthread=1)
    acts = torch.from_numpy(_actions(float(env.base_env.vec.cfg.action_bound_m)))
    td = env.reset()
    out = []
    for k in range(STEPS):
        td["action"] = acts[k].to(torch.float32)
        full, td = env.step_and_maybe_reset(td)
        flat = full.flatten_keys(".")
        out.extend(flat[key].numpy() for key in sorted(flat.keys()))
    return out


def gymnasium_rollout() -> list[np.ndarray]:
    """Observations, rewards, ends and end infos of the Gymnasium vector env."""
    from baselines.gymnasium_env import VectorLandingEnv

    env = VectorLandingEnv(TASK, num_envs=N)
    acts = _actions(float(env.vec.cfg.action_bound_m))
    obs, _ = env.reset(seed=5)
    out = [obs[k] for k in sorted(obs)]
    for k in range(STEPS):
        obs, rew, term, trunc, info = env.step(acts[k])
        out.extend([*(obs[key] for key in sorted(obs)), rew, term, trunc, info["episode_seed"]])
        if "radial_error_m" in info:
            out.append(info["radial_error_m"])
    return out


# digests of the rollouts above, from the envs before their fast paths (commit c247205)
TORCHRL_DIGEST = "c5c6babf4bc163c9b844ffef"
GYMNASIUM_DIGEST = "0b9feae80f64e0d471856980"


def test_torchrl_env_transitions_unchanged():
    """Fails if any key, shape, dtype or value of the batched torchrl env's transitions
    (observations, features, rewards, done flags, step counts, infos, across resets)
    differs from the env before its fast path."""
    assert _digest(torchrl_rollout()) == TORCHRL_DIGEST


def test_gymnasium_vector_env_transitions_unchanged():
    """Fails if the Gymnasium vector env's observations, rewards, terminated/truncated flags
    or end infos differ from the env before its fast path."""
    assert _digest(gymnasium_rollout()) == GYMNASIUM_DIGEST


def test_torchrl_env_equals_vector_landing():
    """Fails if the batched torchrl env's raw observations or rewards differ from stepping
    :class:`suite.batched.vector.VectorLanding` directly with the same episode seeds."""
    from baselines.torchrl_vector_env import VectorLandingEnv
    from suite.batched.vector import VectorLanding

    env = VectorLandingEnv(TASK, N, seed=2)
    ref = VectorLanding(TASK, nworlds=N, nthread=1)
    acts = _actions(float(ref.cfg.action_bound_m))
    td = env.reset()
    rng = np.random.default_rng(2)
    for i in range(N):
        ref.start(i, int(rng.integers(2**31 - 1)))
    rows = np.arange(N)
    for k in range(STEPS):
        td["action"] = torch.from_numpy(acts[k])
        full, td = env.step_and_maybe_reset(td)
        ref.step(rows, acts[k])
        nxt = full["next"]
        np.testing.assert_array_equal(nxt["reward"].numpy()[:, 0], ref.last_reward)
        obs = ref.observation(rows)
        for key, v in obs.items():
            np.testing.assert_array_equal(nxt[key].numpy(), v)
        for i in np.flatnonzero(nxt["done"].numpy()[:, 0]):
            ref.start(int(i), int(rng.integers(2**31 - 1)))
            ref.metrics[i] = None


def test_fused_torchrl_env_equals_the_transformed_env():
    """Fails if the fused batched env (transforms computed inside, direct
    ``step_and_maybe_reset``) differs from ``TransformedEnv(VectorLandingEnv, make_transform)``
    in its specs, its feature normalisation or in any key, dtype or value of its transitions
    and next roots (extra input entries included), with a reward scale other than 1, across
    partial resets."""
    from torchrl.envs import TransformedEnv

    from baselines.torchrl_env import feature_norm, make_transform
    from baselines.torchrl_vector_env import VectorLandingEnv, make_vector_torchrl_env

    fused = make_vector_torchrl_env(TASK, N, seed=4, reward_scale=0.01)
    plain = VectorLandingEnv(TASK, N, seed=4)
    ref = TransformedEnv(plain, make_transform(plain.norm, 0.01))
    assert fused.output_spec == ref.output_spec and fused.input_spec == ref.input_spec
    assert feature_norm(fused) == feature_norm(ref) == plain.norm
    acts = torch.from_numpy(_actions(float(plain.vec.cfg.action_bound_m))).to(torch.float32)
    tds = [fused.reset(), ref.reset()]
    resets = 0
    for k in range(STEPS):
        outs = []
        for i, env in enumerate((fused, ref)):
            tds[i]["action"] = acts[k]
            tds[i]["extra"] = torch.ones(N)
            outs.append(env.step_and_maybe_reset(tds[i]))
        for a, b in zip(outs[0], outs[1], strict=True):
            fa, fb = a.flatten_keys("."), b.flatten_keys(".")
            assert sorted(fa.keys()) == sorted(fb.keys())
            for key in fa.keys():
                assert fa[key].dtype == fb[key].dtype, key
                torch.testing.assert_close(fa[key], fb[key], rtol=0, atol=0, equal_nan=True)
        resets += int(outs[1][0]["next", "done"].sum())
        tds = [outs[0][1], outs[1][1]]
    assert resets >= 2
