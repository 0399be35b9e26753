"""Random SAC policy inputs shared by the SAC tests."""

from __future__ import annotations

import numpy as np

from baselines.features import OBSERVATION_SHAPES


def random_observations(n, seed=0):
    """n seeded observations (float64, (n, k) arrays) over the flight region, the first five
    right at the pad (inside the near-target rescaling radius)."""
    rng = np.random.default_rng(seed)
    obs = {k: rng.normal(size=(n, *s)) for k, s in OBSERVATION_SHAPES.items()}
    obs["position"] = rng.uniform([-1, -1, 0], [1, 1, 2], size=(n, 3))
    obs["position"][:5] *= 0.01
    obs["rotor_speeds"] = rng.uniform(1200, 1800, size=(n, 4))
    obs["target"] = np.zeros((n, 3))
    return obs
