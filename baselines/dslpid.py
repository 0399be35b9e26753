"""The paper's deterministic baseline ``dslpid``: straight to the target, halving the distance.

At every control step the agent asks the inner loop (the cascaded PID of gym-pybullet-drones,
:class:`suite.dslpid.DSLPIDControl`, re-exported here) to fly half of the remaining believed
distance to the target: a = (T - p_believed) / 2 (the task clips it to its action bound).
Works on single observations ((3,) arrays) and on batches ((n, 3) arrays) alike.
"""

from __future__ import annotations

import numpy as np

from suite.dslpid import DSLPIDControl, DSLPIDGains

__all__ = ["DSLPIDControl", "DSLPIDGains", "StraightToTarget"]


class StraightToTarget:
    """a = fraction * (target - position), from the believed position in the observation."""

    name = "dslpid"
    batched = True  # row i of a batch is exactly the single-world action (elementwise maths)
    description = (
        "Straight to the target through the DSLPID inner loop, halving the remaining "
        "believed distance at every control step (the paper's deterministic baseline)"
    )

    def __init__(self, fraction: float = 0.5):
        if not 0.0 < fraction <= 1.0:
            raise ValueError(f"fraction must be in (0, 1], got {fraction}")
        self.fraction = float(fraction)

    def reset(self, observation=None, world: int | None = None) -> None:  # noqa: ARG002
        return None  # stateless

    def act(self, observation, worlds=None) -> np.ndarray:  # noqa: ARG002 - stateless
        return self.fraction * (
            np.asarray(observation["target"]) - np.asarray(observation["position"])
        )


def make(context) -> StraightToTarget:  # noqa: ARG001 - needs nothing from the context
    """The ``dslpid`` agent (the context changes nothing)."""
    return StraightToTarget()
