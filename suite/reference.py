"""The plain reference implementation of the per-substep forces, in Python.

It applies, every physics substep, exactly the forces the C plugin applies (rotor thrust and
yaw torque, Eq. 5 drag on the air-relative velocity, Eq. 6-7 wind, ground effect), but from
the pure functions of :mod:`suite.dynamics.rotors`, :mod:`suite.dynamics.drag`,
:mod:`suite.dynamics.wind` and :mod:`suite.dynamics.ground_effect`, as one world-frame wrench
on the centre of mass
(``xfrc_applied``), between ``mj_step1`` and ``mj_step2``. The model is the ``reference``
variant, whose plugin applies nothing. It is slow (Python per substep) and exists to check the
fast path: tests fly whole episodes on both and compare.
"""

from __future__ import annotations

import mujoco
import numpy as np

from suite.dynamics import drag as drag_lib
from suite.dynamics import ground_effect as ge_lib
from suite.dynamics import rotors as rotors_lib
from suite.dynamics.rotations import mat_to_euler
from suite.physics import Physics


class ReferencePhysics(Physics):
    """Physics whose per-substep forces come from Python (see the module docstring)."""

    def _bind(self) -> None:
        super()._bind()
        m = self.model.ptr
        self._site = np.array(
            [
                m.actuator_trnid[m.actuator(n).id, 0]
                for n in ("cf2_rotor_0", "cf2_rotor_1", "cf2_rotor_2", "cf2_rotor_3")
            ]
        )
        self._act_ids = np.array(
            [m.actuator(n).id for n in ("cf2_rotor_0", "cf2_rotor_1", "cf2_rotor_2", "cf2_rotor_3")]
        )
        self._ref_drag = np.zeros(3)
        self._ref_ground = np.zeros(3)
        self._ref_energy = 0.0

    def after_reset(self) -> None:
        self._ref_drag = np.zeros(3)
        self._ref_ground = np.zeros(3)
        self._ref_energy = 0.0
        super().after_reset()

    def _rotor_speeds_applied(self) -> np.ndarray:
        """Rotor speeds acting during this substep (actearly: after the exact lag update)."""
        m, d = self.model.ptr, self.data.ptr
        ids = self._act_ids
        lo, hi = m.actuator_ctrlrange[ids, 0], m.actuator_ctrlrange[ids, 1]
        cmd = np.clip(d.ctrl[ids], lo, hi)
        tau = m.actuator_dynprm[ids, 0]
        omega = d.act[m.actuator_actadr[ids]]
        early = np.array(
            [rotors_lib.motor_lag_step(omega[k], cmd[k], tau[k], m.opt.timestep) for k in range(4)]
        )
        return np.where(m.actuator_actearly[ids].astype(bool), early, omega)

    def _advance(self, nstep: int) -> None:
        m, d = self.model.ptr, self.data.ptr
        p = self.params
        kf = np.asarray(p.kf_n_s2_per_rad2)
        km = np.asarray(p.km_nm_s2_per_rad2)
        b = self._body
        for _ in range(nstep):
            mujoco.mj_step1(m, d)  # kinematics and velocities of the current state
            R = d.xmat[b].reshape(3, 3)
            com = d.xipos[b].copy()
            omega = self._rotor_speeds_applied()
            # rotors: thrust along body z at each rotor, reaction torque about body z
            thrust = rotors_lib.thrust_n(omega, kf) if p.has("rotor_thrust") else np.zeros(4)
            yaw_q = (
                rotors_lib.yaw_torque_nm(omega, km, p.yaw_torque_sign)
                if p.has("rotor_torque")
                else np.zeros(4)
            )
            sites = d.site_xpos[self._site]
            z_body = R[:, 2]
            force = np.zeros(3)
            torque = np.zeros(3)
            for k in range(4):
                f = thrust[k] * z_body
                force += f
                torque += np.cross(sites[k] - com, f) + yaw_q[k] * z_body
            # centre-of-mass velocity (free joint: origin velocity + w x arm)
            w_world = R @ d.qvel[3:6]
            v_com = d.qvel[0:3] + np.cross(w_world, com - d.xpos[b])
            wind = (
                self.vortices().velocity(com, d.time) + self.steady_wind()
                if p.has("wind")
                else np.zeros(3)
            )
            drag = (
                drag_lib.rotor_drag_world(v_com, wind, R, omega, p.drag_k_xy, p.drag_k_z)
                if p.has("drag")
                else np.zeros(3)
            )
            force += drag
            ground = np.zeros(3)
            if p.has("ground_effect"):
                roll, pitch, _ = mat_to_euler(R)
                extra = ge_lib.ground_effect_thrust(
                    rotors_lib.thrust_n(omega, kf),
                    sites[:, 2] - p.floor_height_m,
                    p.ge_coeff,
                    p.prop_radius_m,
                    p.ge_h_clip_m,
                    roll,
                    pitch,
                    p.ge_max_tilt_rad,
                    p.ge_shape,
                )
                for k in range(4):
                    f = extra[k] * z_body
                    ground += f
                    torque += np.cross(sites[k] - com, f)
            force += ground
            d.xfrc_applied[b, 0:3] = force
            d.xfrc_applied[b, 3:6] = torque
            self._ref_drag = drag
            self._ref_ground = ground
            power = rotors_lib.shaft_power_w(omega, km)
            mujoco.mj_step2(m, d)
            self._ref_energy += m.opt.timestep * power
        d.xfrc_applied[b] = 0.0

    # the diagnostics come from Python here, not from the plugin
    def drag_force(self) -> np.ndarray:
        return self._ref_drag.copy()

    def ground_effect_force(self) -> np.ndarray:
        return self._ref_ground.copy()

    def energy(self) -> float:
        return float(self._ref_energy)
