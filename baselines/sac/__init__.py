"""The paper's learned agent: Soft Actor-Critic on torchrl, landing through the DSLPID loop.

The agent ``sac`` flies a trained policy with the numpy inference path
(:mod:`baselines.sac.policy`; no torch needed), from the policy shipped in
``baselines/sac/pretrained`` (an ensemble of four seeds, :mod:`baselines.sac.ensemble`) or
from ``AgentContext.checkpoint`` (``crazyland eval --checkpoint DIR``: a checkpoint folder,
its manifest.json, or a training run folder).
Training: ``crazyland train sac`` (:mod:`baselines.sac.sac`, :mod:`baselines.sac.utils`,
``config.toml``); checkpoints: :mod:`baselines.sac.checkpoint`. See docs/sac.md.
"""

from __future__ import annotations

from pathlib import Path

PRETRAINED = Path(__file__).with_name("pretrained")

DESCRIPTION = (
    "Soft Actor-Critic (torchrl) setting position differences for the DSLPID inner "
    "loop, trained over w_max 0-2 1/s; the shipped policy acts on the mean of four training "
    "seeds; numpy inference (the paper's learned agent)"
)


def make(context) -> object:
    """The ``sac`` agent: the shipped policy, or the checkpoint the context names."""
    from baselines.sac.policy import NumpyPolicy, SACAgent

    return SACAgent(NumpyPolicy.load(context.checkpoint or PRETRAINED))
