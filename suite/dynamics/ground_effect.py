"""Ground effect: extra rotor thrust near the floor, in one of two shapes.

Per rotor i, an extra thrust along the rotor axis (body z), at the rotor, ``F_i = T_i g(h_i)``,
with T_i = kf omega_i^2 the rotor's own thrust, r_p the propeller radius,
h_i = max(height of rotor i above the floor, h_clip) and q_i = r_p / (4 h_i):

``"shi"``        g = coeff q^2: the form of Shi et al. (Neural Lander, ICRA 2019) used by
                 gym-pybullet-drones (the default shape).
``"cheeseman"``  g = 1 / (1 - coeff q^2) - 1: Cheeseman & Bennett (1955), "The effect of the
                 ground on a helicopter rotor in forward flight", ARC R&M 3021, whose
                 in-ground-effect thrust ratio at equal power is T_IGE / T_OGE =
                 1 / (1 - (r_p / (4 h))^2) (coeff = 1 is the classic form).

It is applied only while |roll| and |pitch| are below ``max_tilt_rad`` (pi/2 in
gym-pybullet-drones). The clip bounds the gain at g(h_clip) (for the nominal parameters
coeff q^2 = 4/15 at the clip: 26.7 % with "shi", 36.4 % with "cheeseman").
"""

from __future__ import annotations

import numpy as np

#: the ground-effect shapes a parameter set can name (``ground_effect.shape``)
SHAPES = ("shi", "cheeseman")


def ground_effect_gain(
    rotor_height_m, coeff: float, prop_radius_m: float, h_clip_m: float, shape: str = "shi"
) -> np.ndarray:
    """Extra thrust as a fraction of the rotor's thrust, per rotor height (m above the floor).

    Args:
        rotor_height_m: rotor heights above the floor (m).
        coeff: the shape's coefficient (dimensionless).
        prop_radius_m: propeller radius (m).
        h_clip_m: the height below which the gain stays at its value at h_clip_m (m).
        shape: one of :data:`SHAPES`.
    """
    h = np.maximum(np.asarray(rotor_height_m, dtype=float), h_clip_m)
    g = coeff * (prop_radius_m / (4.0 * h)) ** 2
    if shape == "shi":
        return g
    if shape == "cheeseman":
        return g / (1.0 - g)
    raise ValueError(f"unknown ground-effect shape {shape!r}; known: {', '.join(SHAPES)}")


def ground_effect_thrust(
    thrust_n,
    rotor_height_m,
    coeff: float,
    prop_radius_m: float,
    h_clip_m: float,
    roll_rad: float = 0.0,
    pitch_rad: float = 0.0,
    max_tilt_rad: float = np.pi / 2,
    shape: str = "shi",
) -> np.ndarray:
    """Extra thrust per rotor (N, along body z); zero when tilted past max_tilt_rad."""
    thrust = np.asarray(thrust_n, dtype=float)
    if abs(roll_rad) >= max_tilt_rad or abs(pitch_rad) >= max_tilt_rad:
        return np.zeros_like(thrust)
    return thrust * ground_effect_gain(rotor_height_m, coeff, prop_radius_m, h_clip_m, shape)
