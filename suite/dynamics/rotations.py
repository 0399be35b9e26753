"""Rotation helpers, pure and vectorized over leading axes.

Quaternions are MuJoCo's (w, x, y, z), body to world. Euler angles are roll, pitch, yaw (rad)
with R = Rz(yaw) Ry(pitch) Rx(roll), the convention of pybullet's getEulerFromQuaternion and of
the observation ``euler``.
"""

from __future__ import annotations

import numpy as np


def quat_to_mat(q) -> np.ndarray:
    """(…, 4) unit quaternions (w, x, y, z) -> (…, 3, 3) rotation matrices (body to world)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def mat_to_euler(R) -> np.ndarray:
    """(…, 3, 3) rotation matrices -> (…, 3) roll, pitch, yaw (rad), R = Rz Ry Rx."""
    R = np.asarray(R, dtype=float)
    out = np.empty(R.shape[:-2] + (3,))
    out[..., 0] = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    out[..., 1] = np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0))
    out[..., 2] = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return out


def quat_to_euler(q) -> np.ndarray:
    """Roll, pitch, yaw (rad) of body-to-world quaternions (w, x, y, z)."""
    return mat_to_euler(quat_to_mat(q))


def euler_to_quat(rpy) -> np.ndarray:
    """(…, 3) roll, pitch, yaw (rad) -> (…, 4) quaternions (w, x, y, z)."""
    rpy = np.asarray(rpy, dtype=float)
    cr, sr = np.cos(rpy[..., 0] / 2), np.sin(rpy[..., 0] / 2)
    cp, sp = np.cos(rpy[..., 1] / 2), np.sin(rpy[..., 1] / 2)
    cy, sy = np.cos(rpy[..., 2] / 2), np.sin(rpy[..., 2] / 2)
    out = np.empty(rpy.shape[:-1] + (4,))
    out[..., 0] = cr * cp * cy + sr * sp * sy
    out[..., 1] = sr * cp * cy - cr * sp * sy
    out[..., 2] = cr * sp * cy + sr * cp * sy
    out[..., 3] = cr * cp * sy - sr * sp * cy
    return out


def tilt_angle(R) -> np.ndarray:
    """Angle (rad) between body z and world z."""
    R = np.asarray(R, dtype=float)
    return np.arccos(np.clip(R[..., 2, 2], -1.0, 1.0))


def wrap_angle(a) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi
