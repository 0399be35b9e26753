"""Rotor drag, the paper's Eq. 5 (after Förster 2015), as a pure vectorized function.

    D_world = R ( -K_aero * Omega_sum * R^T (v_world - W(x, t)) ),   K_aero = diag(k_xy, k_xy, k_z)

R is the body-to-world rotation, Omega_sum the sum of the four rotor speeds (rad/s), v the
velocity of the centre of mass and W the wind there (both world frame, m/s). The drag acts at
the centre of mass. Note that gym-pybullet-drones multiplies K with the world-frame velocity
before rotating, which equals Eq. 5 only when the drone is level or k_xy == k_z, and has no
wind term; this is Eq. 5 itself.

The C plugin (suite/csrc/quadrotor.c) computes the same force in every physics substep.
"""

from __future__ import annotations

import numpy as np


def rotor_drag_world(
    velocity_world_m_s,
    wind_world_m_s,
    rot_body_to_world,
    rotor_speeds_rad_s,
    k_xy: float,
    k_z: float,
) -> np.ndarray:
    """Drag force (N, world frame) on the air-relative velocity.

    Args:
      velocity_world_m_s: (..., 3) velocity of the centre of mass.
      wind_world_m_s: (..., 3) wind velocity at the centre of mass.
      rot_body_to_world: (..., 3, 3) rotation matrices R (body to world).
      rotor_speeds_rad_s: (..., 4) rotor speeds; their absolute values are summed.
      k_xy: in-plane drag coefficient, N per (m/s) per (rad/s).
      k_z: vertical drag coefficient, N per (m/s) per (rad/s).
    """
    v = np.asarray(velocity_world_m_s, dtype=float)
    w = np.asarray(wind_world_m_s, dtype=float)
    R = np.asarray(rot_body_to_world, dtype=float)
    osum = np.abs(np.asarray(rotor_speeds_rad_s, dtype=float)).sum(axis=-1)
    rel_body = np.einsum("...ji,...j->...i", R, v - w)  # R^T (v - W)
    k = np.array([k_xy, k_xy, k_z])
    f_body = -k * osum[..., None] * rel_body
    return np.einsum("...ij,...j->...i", R, f_body)
