"""The cascaded PID of gym-pybullet-drones' DSLPIDControl, written from its equations.

It is the drone's inner loop (its firmware): the landing tasks' action, a position difference,
becomes a position set-point that this controller turns into four rotor-speed commands. It is
vectorized over a leading batch axis (one row per episode) and keeps its own integrators.

Position loop (force, N; world frame)::

    e_p = p_d - p,  e_v = v_d - v,  I_p = clip(I_p + e_p dt, +-2 (z: +-0.15))
    F_d = Kp_f e_p + Ki_f I_p + Kd_f e_v + (0, 0, m g)
    thrust_pwm = (sqrt(max(0, F_d . R e_z) / (4 kf)) - PWM2RPM_CONST) / PWM2RPM_SCALE

Desired attitude: z_d = F_d / |F_d|, x_c = (cos yaw_d, sin yaw_d, 0), y_d = z_d x x_c / |.|,
x_d = y_d x z_d, R_d = [x_d y_d z_d].

Attitude loop (PWM units)::

    e_R = vee(R_d^T R - R^T R_d),  e_w = w_d - (rpy - rpy_prev) / dt
    I_R = clip(I_R - e_R dt, +-1500 (roll, pitch: +-1))
    tau = clip(-Kp_t e_R + Kd_t e_w + Ki_t I_R, +-3200)
    pwm = clip(thrust_pwm + MIXER tau, PWM_MIN, PWM_MAX),  rpm = PWM2RPM_SCALE pwm + PWM2RPM_CONST

gym-pybullet-drones goes from R_d to Euler angles and back through scipy and swaps the
quaternion order on the way; here R_d is used directly, which is what those lines intend.
The rate term differentiates the Euler angles (yaw difference wrapped), as the original does;
the first step after a reset has no rate term.

Two implementations of the same equations: :meth:`DSLPIDControl.compute` runs them in C
(``suite._quadrotor.dslpid_step``, one call per control step for the whole batch) and
:meth:`DSLPIDControl.compute_reference` in numpy, the readable reference that tests hold the C
path to.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from suite import _quadrotor
from suite.dynamics.rotations import mat_to_euler, quat_to_mat, wrap_angle
from suite.params import (
    DEFAULT_PWM_MAX,
    DEFAULT_PWM_MIN,
    DEFAULT_RPM_CONST,
    DEFAULT_RPM_PER_PWM,
    RPM_TO_RAD_S,
    ParameterSet,
)


@dataclass(frozen=True)
class DSLPIDGains:
    """Gains and maps of gym-pybullet-drones control/DSLPIDControl.py (utiasDSL), unchanged."""

    p_force: tuple[float, float, float] = (0.4, 0.4, 1.25)  # N/m
    i_force: tuple[float, float, float] = (0.05, 0.05, 0.05)  # N/(m s)
    d_force: tuple[float, float, float] = (0.2, 0.2, 0.5)  # N/(m/s)
    p_torque: tuple[float, float, float] = (70000.0, 70000.0, 60000.0)  # PWM per unit e_R
    i_torque: tuple[float, float, float] = (0.0, 0.0, 500.0)
    d_torque: tuple[float, float, float] = (20000.0, 20000.0, 12000.0)  # PWM per rad/s
    pos_integral_limit_m_s: tuple[float, float, float] = (2.0, 2.0, 0.15)
    att_integral_limit: tuple[float, float, float] = (1.0, 1.0, 1500.0)
    torque_limit_pwm: float = 3200.0
    pwm2rpm_scale: float = DEFAULT_RPM_PER_PWM
    pwm2rpm_const: float = DEFAULT_RPM_CONST
    pwm_min: float = DEFAULT_PWM_MIN
    pwm_max: float = DEFAULT_PWM_MAX
    # rows: rotors 0..3, columns: roll, pitch, yaw torque commands
    mixer: tuple[tuple[float, float, float], ...] = (
        (-0.5, -0.5, -1.0),
        (-0.5, 0.5, 1.0),
        (0.5, 0.5, -1.0),
        (0.5, -0.5, 1.0),
    )


def gains_for(params: ParameterSet) -> DSLPIDGains:
    """gym-pybullet-drones' gains with the parameter set's motor map (``params.motor``): its
    PWM-to-rpm line (``rpm_const``, ``rpm_per_pwm``, at the battery's reference voltage) and
    PWM limits, which are gym-pybullet-drones' own when the set declares no ``[motor_map]``.
    """
    mm = params.motor
    return dataclasses.replace(
        DSLPIDGains(),
        pwm2rpm_scale=float(mm.rpm_per_pwm),
        pwm2rpm_const=float(mm.rpm_const),
        pwm_min=float(mm.pwm_min),
        pwm_max=float(mm.pwm_max),
    )


class DSLPIDControl:
    """Batched cascaded PID: position set-points -> rotor-speed commands (rad/s).

    Args:
      params: the airframe's parameter set (mass, gravity, kf; nominal rotors assumed). When it
        declares a ``[motor_map]``, the controller's PWM-to-rpm line and PWM limits are the
        set's (:func:`gains_for`); otherwise gym-pybullet-drones' line.
      control_dt_s: control period (s), used by the integrators and the rate term.
      batch: number of independent controllers (episodes).
      gains: the gains (:func:`gains_for` the parameter set by default).
    """

    def __init__(
        self,
        params: ParameterSet,
        control_dt_s: float,
        batch: int = 1,
        gains: DSLPIDGains | None = None,
    ):
        self.gains = gains or gains_for(params)
        self.dt = float(control_dt_s)
        self.batch = int(batch)
        g = self.gains
        self.weight_n = params.mass_kg * params.gravity_m_s2
        self.kf_rpm = params.kf_n_per_rpm2
        self._kp_f = np.asarray(g.p_force)
        self._ki_f = np.asarray(g.i_force)
        self._kd_f = np.asarray(g.d_force)
        self._kp_t = np.asarray(g.p_torque)
        self._ki_t = np.asarray(g.i_torque)
        self._kd_t = np.asarray(g.d_torque)
        self._ilim_p = np.asarray(g.pos_integral_limit_m_s)
        self._ilim_a = np.asarray(g.att_integral_limit)
        self._mixer = np.asarray(g.mixer)
        self._constants = self._packed_constants()
        self._yaw = np.zeros(self.batch)
        self._out = np.zeros((self.batch, 4))
        self.reset()

    def _packed_constants(self) -> np.ndarray:
        """Constants in the order the C implementation reads them (DC_* in quadrotor.c)."""
        g = self.gains
        c = np.concatenate(
            [
                g.p_force,
                g.i_force,
                g.d_force,
                g.p_torque,
                g.i_torque,
                g.d_torque,
                g.pos_integral_limit_m_s,
                g.att_integral_limit,
                [g.torque_limit_pwm, g.pwm2rpm_scale, g.pwm2rpm_const, g.pwm_min, g.pwm_max],
                np.asarray(g.mixer).reshape(-1),
                [self.weight_n, self.kf_rpm, self.dt],
            ]
        ).astype(np.float64)
        if c.size != _quadrotor.DSLPID_CONSTANTS:
            raise RuntimeError("DSLPID constant layout differs from the compiled C code")
        return c

    def reset(self, rows=None) -> None:
        """Zero the integrators (all rows, or the given rows)."""
        if rows is None:
            self.integral_pos = np.zeros((self.batch, 3))
            self.integral_att = np.zeros((self.batch, 3))
            self.last_rpy = np.zeros((self.batch, 3))
            self._has_last = np.zeros(self.batch)
        else:
            self.integral_pos[rows] = 0.0
            self.integral_att[rows] = 0.0
            self.last_rpy[rows] = 0.0
            self._has_last[rows] = False

    def compute(self, pos_m, quat_wxyz, vel_m_s, target_pos_m, target_yaw_rad=0.0) -> np.ndarray:
        """Rotor-speed commands (batch, 4) in rad/s, computed in C (same as the reference).

        Inputs as for :meth:`compute_reference` (velocity set-point zero). The returned array is
        reused by the next call: copy it to keep it.
        """
        n = self.batch
        self._yaw[:] = target_yaw_rad
        _quadrotor.dslpid_step(
            n,
            self._constants,
            np.ascontiguousarray(pos_m, dtype=np.float64),
            np.ascontiguousarray(quat_wxyz, dtype=np.float64),
            np.ascontiguousarray(vel_m_s, dtype=np.float64),
            np.ascontiguousarray(target_pos_m, dtype=np.float64),
            self._yaw,
            self.integral_pos,
            self.integral_att,
            self.last_rpy,
            self._has_last,
            self._out,
        )
        return self._out

    def c_state(self) -> tuple:
        """The buffers of the C controller in the order :func:`suite._quadrotor.control_step`
        takes them: constants, integral_pos, integral_att, last_rpy, has_last and the output
        (a batch of one; the state arrays are updated in place by the call).
        """
        return (
            self._constants,
            self.integral_pos,
            self.integral_att,
            self.last_rpy,
            self._has_last,
            self._out,
        )

    def compute_rows(
        self, rows, pos_m, quat_wxyz, vel_m_s, target_pos_m, target_yaw_rad
    ) -> np.ndarray:
        """:meth:`compute` for the controllers ``rows`` only (their states advance, the others'
        do not); inputs are (len(rows), ...) arrays. Returns (len(rows), 4) rad/s.
        """
        rows = np.asarray(rows)
        n = len(rows)
        ip, ia = self.integral_pos[rows], self.integral_att[rows]
        last, has = self.last_rpy[rows], self._has_last[rows]
        out = np.empty((n, 4))
        _quadrotor.dslpid_step(
            n,
            self._constants,
            np.ascontiguousarray(pos_m, dtype=np.float64),
            np.ascontiguousarray(quat_wxyz, dtype=np.float64),
            np.ascontiguousarray(vel_m_s, dtype=np.float64),
            np.ascontiguousarray(target_pos_m, dtype=np.float64),
            np.ascontiguousarray(target_yaw_rad, dtype=np.float64),
            ip,
            ia,
            last,
            has,
            out,
        )
        self.integral_pos[rows], self.integral_att[rows] = ip, ia
        self.last_rpy[rows], self._has_last[rows] = last, has
        return out

    def compute_reference(
        self, pos_m, quat_wxyz, vel_m_s, target_pos_m, target_yaw_rad=None, target_vel_m_s=None
    ) -> np.ndarray:
        """Rotor-speed commands (batch, 4) in rad/s from the (believed) state, world frame.

        All inputs are (batch, ...) arrays: positions (m), unit quaternions (w, x, y, z) body to
        world, velocities (m/s), set-points (m), optional yaw set-points (rad) and velocity
        set-points (m/s, default 0).
        """
        g = self.gains
        dt = self.dt
        pos = np.asarray(pos_m, dtype=float).reshape(self.batch, 3)
        vel = np.asarray(vel_m_s, dtype=float).reshape(self.batch, 3)
        R = quat_to_mat(np.asarray(quat_wxyz, dtype=float).reshape(self.batch, 4))
        e_p = np.asarray(target_pos_m, dtype=float).reshape(self.batch, 3) - pos
        e_v = -vel if target_vel_m_s is None else np.asarray(target_vel_m_s) - vel

        # position loop
        ip = np.clip(self.integral_pos + e_p * dt, -self._ilim_p, self._ilim_p)
        self.integral_pos[:] = ip
        f_d = self._kp_f * e_p + self._ki_f * ip + self._kd_f * e_v
        f_d[:, 2] += self.weight_n
        scalar = np.maximum(0.0, np.einsum("ni,ni->n", f_d, R[:, :, 2]))
        thrust_pwm = (np.sqrt(scalar / (4.0 * self.kf_rpm)) - g.pwm2rpm_const) / g.pwm2rpm_scale

        # desired attitude from the force direction and the yaw set-point
        norm = np.linalg.norm(f_d, axis=1, keepdims=True)
        z_d = f_d / np.where(norm > 0, norm, 1.0)
        z_d[norm[:, 0] == 0] = (0.0, 0.0, 1.0)
        if target_yaw_rad is None:
            x_c = np.zeros((self.batch, 3))
            x_c[:, 0] = 1.0
        else:
            yaw = np.asarray(target_yaw_rad, dtype=float).reshape(self.batch)
            x_c = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=1)
        y_d = np.cross(z_d, x_c)
        y_d /= np.linalg.norm(y_d, axis=1, keepdims=True)
        x_d = np.cross(y_d, z_d)
        R_d = np.stack([x_d, y_d, z_d], axis=2)  # columns

        # attitude loop
        Rt_Rd = np.einsum("nji,njk->nik", R, R_d)  # R^T R_d
        m_e = np.swapaxes(Rt_Rd, 1, 2) - Rt_Rd  # R_d^T R - R^T R_d
        e_R = np.stack([m_e[:, 2, 1], m_e[:, 0, 2], m_e[:, 1, 0]], axis=1)
        rpy = mat_to_euler(R)
        d_rpy = np.where(self._has_last[:, None] != 0, wrap_angle(rpy - self.last_rpy), 0.0)
        self.last_rpy[:] = rpy
        self._has_last[:] = 1.0
        e_w = -d_rpy / dt
        ia = np.clip(self.integral_att - e_R * dt, -self._ilim_a, self._ilim_a)
        self.integral_att[:] = ia
        torque = np.clip(
            -self._kp_t * e_R + self._kd_t * e_w + self._ki_t * ia,
            -g.torque_limit_pwm,
            g.torque_limit_pwm,
        )
        pwm = np.clip(thrust_pwm[:, None] + torque @ self._mixer.T, g.pwm_min, g.pwm_max)
        rpm = g.pwm2rpm_scale * pwm + g.pwm2rpm_const
        return rpm * RPM_TO_RAD_S

    def hover_rotor_speed_rad_s(self) -> float:
        """The rotor speed the controller commands to carry the weight when level."""
        return math.sqrt(self.weight_n / (4.0 * self.kf_rpm)) * RPM_TO_RAD_S
