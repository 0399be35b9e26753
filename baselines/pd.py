"""``pd``: the classical reference, a tuned position-and-velocity landing law.

The same action space as ``dslpid`` (a position difference for the DSLPID inner loop, from the
belief), with the believed velocity as damping:

    a_xy = kp (T - p)_xy - kv v_xy,        a_z = kz (T_z - p_z) - kvz v_z

(the task clips a to its action bound). The gains are constants here, tuned on training seeds
only (seeds 0..49 of the five wind tasks, never the protocol's) by
``leaderboard/studies/tune_reference.py``; its grid and results are in docs/benchmark.md.
Works on single observations ((3,) arrays) and on batches ((n, 3) arrays) alike: the maths is
elementwise, so row k of a batch is exactly the single-world action.
"""

from __future__ import annotations

import numpy as np

#: gains chosen by leaderboard/studies/tune_reference.py (docs/benchmark.md)
KP_PER_S = 2.0  # horizontal position gain (action m per m of distance)
KV_S = 0.45  # horizontal velocity damping (action m per m/s)
KZ = 2.0  # vertical position gain
KVZ_S = 0.2  # vertical velocity damping

DESCRIPTION = (
    "The classical reference: a tuned linear law on the belief, a_xy = kp (T - p)_xy - kv v_xy, "
    "a_z = kz (T_z - p_z) - kvz v_z, through the DSLPID inner loop (gains tuned on training "
    "seeds by leaderboard/studies/tune_reference.py)"
)


def law(target, position, velocity, gains, damping):
    """The law a = gains * (target - position) - damping * velocity, elementwise (m).

    Works on numpy arrays and torch tensors alike (elementwise operators only); the SAC
    action map's "linear" prior (:mod:`baselines.features`) is this function.
    """
    return gains * (target - position) - damping * velocity


class LinearLanding:
    """The linear landing law on the believed position and velocity (module docstring)."""

    name = "pd"
    batched = True  # row i of a batch is exactly the single-world action (elementwise maths)
    description = DESCRIPTION

    def __init__(
        self,
        kp: float = KP_PER_S,
        kv: float = KV_S,
        kz: float = KZ,
        kvz: float = KVZ_S,
    ):
        for key, v in (("kp", kp), ("kv", kv), ("kz", kz), ("kvz", kvz)):
            if not np.isfinite(v) or v < 0:
                raise ValueError(f"{key} must be a finite number >= 0, got {v}")
        self.kp, self.kv, self.kz, self.kvz = float(kp), float(kv), float(kz), float(kvz)
        self.gains = np.array([self.kp, self.kp, self.kz])
        self.damping = np.array([self.kv, self.kv, self.kvz])

    def reset(self, observation=None, world: int | None = None) -> None:  # noqa: ARG002
        return None  # stateless

    def act(self, observation, worlds=None) -> np.ndarray:  # noqa: ARG002 - stateless
        return law(
            np.asarray(observation["target"]),
            np.asarray(observation["position"]),
            np.asarray(observation["velocity"]),
            self.gains,
            self.damping,
        )


def make(context) -> LinearLanding:  # noqa: ARG001 - needs nothing from the context
    """The ``pd`` agent with the tuned gains (the context changes nothing)."""
    return LinearLanding()
