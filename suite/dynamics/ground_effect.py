"""Ground effect, the form of Shi et al. (Neural Lander, ICRA 2019) used by gym-pybullet-drones.

Per rotor i, an extra thrust along the rotor axis (body z), at the rotor:

    F_i = T_i * coeff * (r_p / (4 h_i))^2,     h_i = max(height of rotor i above the floor, h_clip)

with T_i = kf omega_i^2 the rotor's own thrust and r_p the propeller radius. It is applied only
while |roll| and |pitch| are below ``max_tilt_rad`` (pi/2 in gym-pybullet-drones). The clip
bounds the gain at coeff * (r_p / (4 h_clip))^2 (4/15 = 26.7 % for the nominal parameters).
"""

from __future__ import annotations

import numpy as np


def ground_effect_gain(
    rotor_height_m, coeff: float, prop_radius_m: float, h_clip_m: float
) -> np.ndarray:
    """Extra thrust as a fraction of the rotor's thrust, per rotor height (m above the floor)."""
    h = np.maximum(np.asarray(rotor_height_m, dtype=float), h_clip_m)
    return coeff * (prop_radius_m / (4.0 * h)) ** 2


def ground_effect_thrust(
    thrust_n,
    rotor_height_m,
    coeff: float,
    prop_radius_m: float,
    h_clip_m: float,
    roll_rad: float = 0.0,
    pitch_rad: float = 0.0,
    max_tilt_rad: float = np.pi / 2,
) -> np.ndarray:
    """Extra thrust per rotor (N, along body z); zero when tilted past max_tilt_rad."""
    thrust = np.asarray(thrust_n, dtype=float)
    if abs(roll_rad) >= max_tilt_rad or abs(pitch_rad) >= max_tilt_rad:
        return np.zeros_like(thrust)
    return thrust * ground_effect_gain(rotor_height_m, coeff, prop_radius_m, h_clip_m)
