"""n-step transitions for the SAC replay buffer (baselines.sac.utils.n_step_transitions)."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")


def _batch(rewards, dones, terminated):
    from tensordict import TensorDict

    envs, steps = len(rewards), len(rewards[0])
    obs = torch.arange(envs * steps, dtype=torch.float32).reshape(envs, steps, 1)
    return TensorDict(
        {
            "observation": obs,
            "u": torch.zeros(envs, steps, 3),
            "next": {
                "observation": obs + 0.5,
                "reward": torch.tensor(rewards, dtype=torch.float32)[..., None],
                "done": torch.tensor(dones)[..., None],
                "terminated": torch.tensor(terminated)[..., None],
            },
        },
        batch_size=[envs, steps],
    )


def test_n_step_windows_stop_at_episode_and_batch_ends():
    """Fails if an n-step transition's reward is not the discounted sum over its window, if a
    window crosses a done step into the next episode or runs past the batch, if its next
    observation, done and terminated are not those of the window's last step, if its step count
    is not the window's length, or if n = 1 is not the one-step transition."""
    from baselines.sac.utils import STEPS_KEY, n_step_transitions

    g = 0.5
    r = [[1.0, 2.0, 4.0, 8.0, 16.0], [1.0, 1.0, 1.0, 1.0, 1.0]]
    done = [[False, True, False, False, False], [False, False, False, False, True]]
    term = [[False, True, False, False, False], [False, False, False, False, False]]
    out = n_step_transitions(_batch(r, done, term), 3, g).reshape(2, 5)
    want_r = [
        [1 + g * 2, 2.0, 4 + g * 8 + g * g * 16, 8 + g * 16, 16.0],
        [1.75, 1.75, 1.75, 1.5, 1.0],
    ]
    torch.testing.assert_close(out["next", "reward"][..., 0], torch.tensor(want_r))
    want_steps = [[2, 1, 3, 2, 1], [3, 3, 3, 2, 1]]
    torch.testing.assert_close(
        out[STEPS_KEY][..., 0], torch.tensor(want_steps, dtype=torch.float32)
    )
    last = [[1, 1, 4, 4, 4], [2, 3, 4, 4, 4]]
    for e in range(2):
        for t in range(5):
            assert float(out["next", "observation"][e, t]) == e * 5 + last[e][t] + 0.5
            assert bool(out["next", "done"][e, t]) == done[e][last[e][t]]
            assert bool(out["next", "terminated"][e, t]) == term[e][last[e][t]]
    assert torch.equal(out["observation"], _batch(r, done, term)["observation"])
    one = n_step_transitions(_batch(r, done, term), 1, g).reshape(2, 5)
    torch.testing.assert_close(one["next", "reward"][..., 0], torch.tensor(r))
    assert torch.all(one[STEPS_KEY] == 1)
    flat = n_step_transitions(_batch(r, done, term)[0], 3, g)
    torch.testing.assert_close(flat["next", "reward"], out["next", "reward"][0])
