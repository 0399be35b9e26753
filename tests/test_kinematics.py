"""The C rigid-body snapshot against the numpy rotation helpers."""

from __future__ import annotations

import numpy as np

from suite import _quadrotor
from suite.dynamics.rotations import euler_to_quat, mat_to_euler, quat_to_mat, tilt_angle


def test_c_kinematics_matches_numpy(rng):
    """Fails if the C snapshot's rotation, Euler angles, tilt or centre-of-mass position and
    velocity (with a CoM offset) differ from the numpy equations, for a batch of states.
    """
    n = 50
    rpy = rng.uniform(-1, 1, (n, 3)) * [1.2, 1.2, 3.0]
    qpos = np.concatenate([rng.normal(size=(n, 3)), euler_to_quat(rpy)], axis=1)
    qvel = rng.normal(size=(n, 6))
    com = np.array([0.002, -0.001, 0.003])
    pos, vel, rot, eul, tilt = (
        np.empty((n, 3)),
        np.empty((n, 3)),
        np.empty((n, 3, 3)),
        np.empty((n, 3)),
        np.empty(n),
    )
    _quadrotor.kinematics(n, qpos, qvel, com, pos, vel, rot, eul, tilt)
    R = quat_to_mat(qpos[:, 3:])
    np.testing.assert_allclose(rot, R, atol=1e-14)
    np.testing.assert_allclose(eul, mat_to_euler(R), atol=1e-12)
    np.testing.assert_allclose(eul, rpy, atol=1e-12)
    np.testing.assert_allclose(tilt, tilt_angle(R), atol=1e-7)
    arm = np.einsum("nij,j->ni", R, com)
    np.testing.assert_allclose(pos, qpos[:, :3] + arm, atol=1e-15)
    w = np.einsum("nij,nj->ni", R, qvel[:, 3:])
    np.testing.assert_allclose(vel, qvel[:, :3] + np.cross(w, arm), atol=1e-15)
