"""Comparing an n-world estimator with one-world estimators on random tumbling states."""

from __future__ import annotations

import numpy as np

from suite.batched.vector import Truth


def tumbling_truth(n: int, rng: np.random.Generator) -> Truth:
    """n random true states: unit quaternions, any velocity and angular velocity."""
    q = rng.normal(size=(n, 7))
    q[:, 3:7] /= np.linalg.norm(q[:, 3:7], axis=1, keepdims=True)
    return Truth(q, rng.normal(size=(n, 6)), np.zeros(3))


def assert_same_beliefs(vec, ones: list, rng: np.random.Generator, updates: int) -> None:
    """Updates the n-world estimator ``vec`` and the one-world ``ones`` (already reset) with the
    same random states ``updates`` times, asserting after each that every belief component of
    every world is the same in every bit.
    """
    n = len(ones)
    rows = np.arange(n)
    for _ in range(updates):
        t = tumbling_truth(n, rng)
        vec.update(rows, t, 0.01)
        for i in range(n):
            ones[i].update(t.row(i), 0.01)
        got = vec.belief(rows)
        for i, o in enumerate(ones):
            want = (
                o.position_m,
                o.velocity_m_s,
                o.quaternion,
                o.euler_rad,
                o.angular_velocity_rad_s,
            )
            for g, w in zip(got, want, strict=True):
                assert np.array_equal(g[i], w)
