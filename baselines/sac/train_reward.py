"""The reward the trainer optimises, when it is not the task's: a torchrl transform.

The tasks' reward stays crazyland-v1's (Eq. 8 with its terminal completion); evaluation
(``crazyland eval``, the periodic evaluation, the leaderboard) flies the numpy policy on the
task and reads the task's reward and radial error only. The trainer may add a term to what it
learns from, chosen by the config's ``[train_reward]`` table and recorded in every
checkpoint's manifest (``reward.training``):

- ``kind = "task"``: the task's reward alone (no transform);
- ``kind = "precision"``: on the last step of every episode, a landing-precision term in task
  reward units (before ``env.reward_scale``)::

      extra = -weight * min(radial_error_m, cap_m) / scale_m     (landed)
      extra = -weight * cap_m / scale_m                          (any other end)

  so that each ``scale_m`` of radial error at touchdown costs ``weight`` reward units, a term
  that Eq. 8 (c = 0.2 m) makes about 0.4 % of a return; an episode that does not land pays
  the cap, so a timeout never escapes it.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs import Transform

KINDS = ("task", "precision")


class PrecisionTerminalReward(Transform):
    """Adds the landing-precision term to ``reward`` on done steps (already reward-scaled)."""

    def __init__(self, weight: float, scale_m: float, cap_m: float, reward_scale: float = 1.0):
        super().__init__(in_keys=["reward"], out_keys=["reward"])
        self.weight = float(weight)
        self.scale_m = float(scale_m)
        self.cap_m = float(cap_m)
        self.reward_scale = float(reward_scale)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        reward = next_tensordict.get("reward")
        done = next_tensordict.get("done").reshape(reward.shape).to(reward.dtype)
        landed = next_tensordict.get("landed").reshape(reward.shape) > 0.5
        err = next_tensordict.get("radial_error_m").reshape(reward.shape).to(reward.dtype)
        ok = landed & torch.isfinite(err)
        cap = torch.full_like(reward, self.cap_m)
        counted = torch.where(
            ok, torch.clamp(torch.nan_to_num(err, nan=self.cap_m), max=self.cap_m), cap
        )
        extra = -self.weight * self.reward_scale * counted / self.scale_m
        next_tensordict.set("reward", reward + done * extra)
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase):
        return tensordict_reset


def describe(cfg: dict) -> dict:
    """The manifest's record of the training reward (``reward.training``)."""
    tr = cfg["train_reward"]
    if tr["kind"] == "task":
        return {"kind": "task", "definition": "the task's reward (no training term)"}
    return {
        "kind": "precision",
        "definition": "task reward + on the last step -weight * min(radial_error_m, cap_m) / "
        "scale_m (landed) or -weight * cap_m / scale_m (not landed), task reward units",
        "weight": float(tr["weight"]),
        "scale_m": float(tr["scale_m"]),
        "cap_m": float(tr["cap_m"]),
        "used_in_evaluation": False,
    }


def make_train_reward(cfg: dict) -> PrecisionTerminalReward | None:
    """The transform of the config's training reward (None: the task's reward)."""
    tr = cfg["train_reward"]
    if tr["kind"] == "task":
        return None
    return PrecisionTerminalReward(
        tr["weight"], tr["scale_m"], tr["cap_m"], reward_scale=cfg["env"]["reward_scale"]
    )
