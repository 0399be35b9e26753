"""The landing reward, the paper's Eq. 8, as a pure function.

    d  = ||x - T||                                            (m, world frame, true position)
    R1 = -d^2 / c^2 - 1
    R2 = 1 - 0.5 * ( max(|pitch|, |roll|) / pi  +  max_i P_i / P_max )
    R  = R1            if d >= c
         R1 + R2       otherwise

c (m) is the radius inside which the attitude-and-effort bonus R2 is paid; P_i are the rotor
speeds and P_max their limit (rad/s). The tasks use c = :data:`DEFAULT_C_M` and P_max = the
parameter set's maximum rotor speed.

R1 <= -1 at every step, so ending an episode early would escape the penalty. The tasks
therefore treat a termination as an absorbing state: its step also carries the reward of the
state it ended in for every control step left to the time limit (:func:`terminal_reward`),
which is the return the episode would have had if the drone stayed where it came to rest.
"""

from __future__ import annotations

import math

import numpy as np

DEFAULT_C_M = 0.2


def landing_reward(
    position_m,
    target_m,
    roll_rad: float,
    pitch_rad: float,
    rotor_speeds_rad_s,
    c_m: float = DEFAULT_C_M,
    p_max_rad_s: float = 1.0,
) -> float:
    """Eq. 8 for one state.

    Args:
      position_m: (3,) position of the drone, world frame, m.
      target_m: (3,) landing target T, world frame, m.
      roll_rad: roll angle, rad.
      pitch_rad: pitch angle, rad.
      rotor_speeds_rad_s: (4,) rotor speeds P_i, rad/s.
      c_m: precision radius c, m (> 0).
      p_max_rad_s: rotor speed limit P_max, rad/s (> 0).
    """
    if c_m <= 0 or p_max_rad_s <= 0:
        raise ValueError("c_m and p_max_rad_s must be positive")
    dx = float(position_m[0]) - float(target_m[0])
    dy = float(position_m[1]) - float(target_m[1])
    dz = float(position_m[2]) - float(target_m[2])
    d2 = dx * dx + dy * dy + dz * dz
    r1 = -d2 / (c_m * c_m) - 1.0
    if d2 >= c_m * c_m:
        return r1
    tilt = max(abs(pitch_rad), abs(roll_rad))
    r2 = 1.0 - 0.5 * (tilt / math.pi + float(np.max(rotor_speeds_rad_s)) / p_max_rad_s)
    return r1 + r2


def landing_reward_batch(
    position_m,
    target_m,
    roll_rad,
    pitch_rad,
    rotor_speeds_rad_s,
    c_m: float = DEFAULT_C_M,
    p_max_rad_s: float = 1.0,
) -> np.ndarray:
    """Eq. 8 for n states at once ((n, 3) positions, (n,) angles, (n, 4) rotor speeds); the
    same operations in the same order as :func:`landing_reward`, so row i equals it exactly.
    """
    if c_m <= 0 or p_max_rad_s <= 0:
        raise ValueError("c_m and p_max_rad_s must be positive")
    pos = np.asarray(position_m, dtype=float)
    t = np.asarray(target_m, dtype=float)
    dx, dy, dz = pos[:, 0] - t[0], pos[:, 1] - t[1], pos[:, 2] - t[2]
    d2 = dx * dx + dy * dy + dz * dz
    r1 = -d2 / (c_m * c_m) - 1.0
    tilt = np.maximum(np.abs(np.asarray(pitch_rad)), np.abs(np.asarray(roll_rad)))
    r2 = 1.0 - 0.5 * (tilt / math.pi + np.max(np.asarray(rotor_speeds_rad_s), axis=1) / p_max_rad_s)
    return np.where(d2 >= c_m * c_m, r1, r1 + r2)


def terminal_reward(step_reward: float, steps_left: int) -> float:
    """Reward of a terminating step: its own plus the same for each of ``steps_left`` steps."""
    return step_reward * (1 + max(0, int(steps_left)))


def terminal_reward_batch(step_reward, steps_left, terminates) -> np.ndarray:
    """:func:`terminal_reward` for n worlds where ``terminates``, the reward as it is elsewhere.

    (n,) arrays in and out; the same arithmetic as the one-world form, element by element.
    """
    return np.where(terminates, step_reward * (1 + np.maximum(0, steps_left)), step_reward)
