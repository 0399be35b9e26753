"""Rotor thrust, reaction torque and motor lag, as pure functions (SI units, rad/s).

Thrust of rotor i along body z: T_i = kf_i omega_i^2 (N). Reaction torque about body z:
Q_i = s_i km_i omega_i^2 (N m), s_i = yaw_torque_sign (rotors 0 and 2: -1, rotors 1 and 3:
+1, after gym-pybullet-drones). Motor lag: d omega / dt = (omega_cmd - omega) / tau, integrated
exactly over a substep h: omega(t + h) = omega_cmd + (omega(t) - omega_cmd) exp(-h / tau);
tau = 0 is an instant motor. MuJoCo integrates the lag itself (dyntype filterexact) and the C
plugin evaluates thrust with the speed at the end of the substep (actearly), as
:func:`motor_lag_step` does.
"""

from __future__ import annotations

import numpy as np

MIN_TAU_S = 1e-15  # MuJoCo's mjMINVAL, below which a time constant counts as instant


def thrust_n(rotor_speeds_rad_s, kf_n_s2) -> np.ndarray:
    """Rotor thrusts (N, along body z): kf omega^2 per rotor."""
    w = np.asarray(rotor_speeds_rad_s, dtype=float)
    return np.asarray(kf_n_s2, dtype=float) * w * w


def yaw_torque_nm(rotor_speeds_rad_s, km_nm_s2, yaw_torque_sign) -> np.ndarray:
    """Rotor reaction torques (N m, about body z): sign km omega^2 per rotor."""
    w = np.asarray(rotor_speeds_rad_s, dtype=float)
    return np.asarray(yaw_torque_sign, dtype=float) * np.asarray(km_nm_s2, dtype=float) * w * w


def shaft_power_w(rotor_speeds_rad_s, km_nm_s2) -> float:
    """Aerodynamic shaft power sum_i km_i |omega_i|^3 (W), the energy metric's integrand."""
    w = np.abs(np.asarray(rotor_speeds_rad_s, dtype=float))
    return float(np.sum(np.asarray(km_nm_s2, dtype=float) * w**3))


def motor_lag_step(omega_rad_s, omega_cmd_rad_s, tau_s: float, dt_s: float) -> np.ndarray:
    """Exact first-order lag update of the rotor speeds (rad/s) over ``dt_s``.

    A time constant at or below MIN_TAU_S is an instant motor: the result is the command.
    """
    if float(tau_s) <= MIN_TAU_S:
        return np.asarray(omega_cmd_rad_s, dtype=float).copy()
    tau = float(tau_s)
    w = np.asarray(omega_rad_s, dtype=float)
    return w + (np.asarray(omega_cmd_rad_s, dtype=float) - w) * (1.0 - np.exp(-dt_s / tau))
