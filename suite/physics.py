"""The crazyflie domain's Physics: dm_control named-accessor Physics with the drone's state.

Every accessor returns the simulator's ground truth (what a motion-capture system would see);
what the drone itself believes is the task's estimator (:mod:`suite.estimation`). Units and
frames: positions in m and velocities in m/s in the world frame (z up), quaternions (w, x, y, z)
body to world, angular velocity in rad/s in the body frame, rotor speeds in rad/s.

Stepping: ``step(n)`` runs n MuJoCo substeps in one C call (``mj_step(m, d, n)``); the rotor
forces, drag, wind and ground effect are computed inside every substep by the C plugin. With
the landing task's firmware as the inner loop, the whole step (guards, firmware ticks, substeps,
state save) is one C call, :func:`suite._quadrotor.control_step` (see :meth:`Physics.step`).
A non-finite state or a MuJoCo instability (bad acceleration) never raises: the physics
restores the last finite state and sets :attr:`diverged`, which the task turns into the
episode outcome ``diverged``; the next reset clears it.
"""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco

from suite import _quadrotor, mjtimers, termination
from suite import model as model_lib
from suite import plugin as qs
from suite.dynamics import wind as wind_lib
from suite.dynamics.rotations import quat_to_mat
from suite.params import ParameterSet

_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
# the codes of _quadrotor.step_end and control_step
_DIVERGENCE_REASONS = {
    1: termination.reason(termination.UNSTABLE),
    2: termination.reason(termination.NON_FINITE),
}
_BAD_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
)


class Kinematics(NamedTuple):
    """True rigid-body state of the drone (world frame unless said)."""

    position_m: np.ndarray  # (3,) centre of mass
    velocity_m_s: np.ndarray  # (3,) centre of mass
    quaternion: np.ndarray  # (4,) w, x, y, z, body to world
    rotation: np.ndarray  # (3, 3) body to world
    euler_rad: np.ndarray  # (3,) roll, pitch, yaw
    angular_velocity_rad_s: np.ndarray  # (3,) body frame
    tilt_rad: float  # angle between body z and world z


#: length of a flat kinematics snapshot (:func:`kinematics_from_flat`)
FLAT_KINEMATICS_SIZE = _quadrotor.FW_TRUTH_SIZE


def kinematics_from_flat(flat: np.ndarray) -> Kinematics:
    """The :class:`Kinematics` whose arrays are views of one flat float64 array of
    :data:`FLAT_KINEMATICS_SIZE` values, the fields in order (position 3, velocity 3,
    quaternion 4, rotation 9 row-major, euler 3, angular velocity 3, tilt 1).
    """
    return Kinematics._make(
        (
            flat[0:3],
            flat[3:6],
            flat[6:10],
            flat[10:19].reshape(3, 3),
            flat[19:22],
            flat[22:25],
            flat.item(25),
        )
    )


class Physics(dm_mujoco.Physics):
    """Named accessors for the Crazyflie; see the module docstring for units and frames."""

    params: ParameterSet | None = None  # set by :func:`make_physics`
    variant: str = "full"
    model_version: int = model_lib.DEFAULT_MODEL_VERSION

    def _reload_from_data(self, data) -> None:
        super()._reload_from_data(data)
        self._bind()

    # ---- binding (indices and views, once per model) ----
    def _bind(self) -> None:
        m = self.model
        self.legacy_step = False
        self._body = m.name2id(model_lib.BODY, "body")
        self._m, self._d = m.ptr, self.data.ptr  # raw mujoco objects for the hot paths
        # views of the free joint's state in this MjData (rebound with it on a reload)
        self._qpos7, self._qvel6 = self._d.qpos[0:7], self._d.qvel[0:6]
        self._quat, self._omega = self._qpos7[3:7], self._qvel6[3:6]
        # their addresses, for the C guards of step() (suite._quadrotor: bad_warnings,
        # step_end, contacts_for, control_step; contact skipping is exact: collision
        # detection goes off only for substeps in which no drone geom can reach the floor)
        self._m_addr, self._d_addr = int(self._m._address), int(self._d._address)
        ids = [int(m.name2id(n, "actuator")) for n in model_lib.ROTORS]
        adr = [int(m.actuator_actadr[i]) for i in ids]
        if ids != list(range(ids[0], ids[0] + 4)):
            raise RuntimeError("the rotor actuators must be consecutive")
        self._ctrl = slice(ids[0], ids[0] + 4)
        self._ctrl_adr = ids[0]
        if adr[0] >= 0:  # motor lag: the rotor speeds are activations
            if adr != list(range(adr[0], adr[0] + 4)):
                raise RuntimeError("the rotor activations must be consecutive")
            self._act = slice(adr[0], adr[0] + 4)
        else:  # bare variant: no activations
            self._act = None
        self._has_plugin = m.nplugin > 0
        self._qs = int(m.plugin_stateadr[0]) if self._has_plugin else -1
        floor = m.name2id("floor", "geom")
        self._floor_geom = floor
        self._floor_z = float(m.geom_pos[floor, 2])
        self._drone_geoms = frozenset(
            int(g) for g in range(m.ngeom) if m.geom_bodyid[g] == self._body
        )
        feet = [m.name2id(n, "geom") for n in model_lib.FEET]
        self._foot_pos_body = np.array([m.geom_pos[g] for g in feet])  # (4, 3), body frame
        self._foot_radius = np.array([m.geom_size[g, 0] for g in feet])
        self._com_body = np.ascontiguousarray(m.body_ipos[self._body], dtype=np.float64)
        # contact skipping: radius of a sphere about the CoM that holds every collision geom
        mm = m.ptr
        coll = [
            g
            for g in range(mm.ngeom)
            if mm.geom_bodyid[g] == self._body and (mm.geom_contype[g] or mm.geom_conaffinity[g])
        ]
        self._collision_radius = max(
            float(np.linalg.norm(mm.geom_pos[g] - mm.body_ipos[self._body]) + mm.geom_rbound[g])
            for g in coll
        )
        p = self.params
        twr = p.thrust_to_weight if p is not None else 3.0
        self._max_accel = float(np.linalg.norm(mm.opt.gravity)) * (1.0 + twr)
        self.skip_contacts_in_air = True
        self._state_size = mujoco.mj_stateSize(m.ptr, _STATE_SPEC)
        self._saved = np.empty(self._state_size)
        self.diverged = False
        self.divergence_reason = ""
        self.inner_loop = None  # callable(physics, first: bool), see step()
        self.inner_period = 1
        self.fused_inner_loop = None  # (hook, c_args), see step()
        # the fused step runs MuJoCo's own substeps: not for subclasses with their own
        self._can_fuse = type(self)._advance is Physics._advance

    # ---- stepping ----
    def step(self, nstep: int = 1) -> None:
        """Advance n substeps; on divergence restore the last finite state and flag it.

        With an :attr:`inner_loop` set (the drone's firmware, installed by the task), it is
        called at the start of every :attr:`inner_period` substeps, ``first`` true for the
        first call of this step, and sets the rotor commands for the next period.

        :attr:`fused_inner_loop`, when set, is ``(hook, c_args)``: while :attr:`inner_loop` is
        ``hook`` (not replaced or wrapped) and ``c_args()`` returns a tuple (None: not now),
        the step is one call of :func:`suite._quadrotor.control_step` with those firmware
        buffers, which runs the same ticks in C (the landing task's firmware with the perfect
        estimator, :class:`suite.landing.Landing`); the result is the same bit for bit
        (``tests/test_physics_fused.py``).
        """
        if self.diverged:
            return
        fused = self.fused_inner_loop
        if fused is not None and fused[0] is self.inner_loop and self._can_fuse:
            args = fused[1]()
            if args is not None:
                # MuJoCo's profiler clock off inside, as in mjtimers.OFF
                bad = _quadrotor.control_step(
                    self._m_addr,
                    self._d_addr,
                    nstep,
                    self.inner_period,
                    self.skip_contacts_in_air,
                    self._floor_z,
                    self._collision_radius,
                    self._max_accel,
                    self._ctrl_adr,
                    self._com_body,
                    self._saved,
                    *args,
                )
                if bad:
                    self.mark_diverged(_DIVERGENCE_REASONS[bad])
                return
        with mjtimers.OFF:
            self._step(nstep)

    def _step(self, nstep: int) -> None:
        ma, da = self._m_addr, self._d_addr
        hook = self.inner_loop
        bad_before = _quadrotor.bad_warnings(da)
        if self.skip_contacts_in_air:
            _quadrotor.contacts_for(
                ma, da, nstep, self._floor_z, self._collision_radius, self._max_accel
            )
        if hook is None:
            self._advance(nstep)
        else:
            period = self.inner_period
            for i in range(0, nstep, period):
                hook(self, i == 0)
                self._advance(min(period, nstep - i))
        bad = _quadrotor.step_end(ma, da, bad_before, self._saved)
        if bad:
            self.mark_diverged(_DIVERGENCE_REASONS[bad])

    def _advance(self, nstep: int) -> None:
        mujoco.mj_step(self._m, self._d, nstep)

    def mark_diverged(self, reason: str, restore: bool = True) -> None:
        """Flag the episode as diverged; with ``restore``, first put back the state saved at the
        end of the last good step (or at the reset), the last finite one.
        """
        if restore:
            m, d = self._m, self._d
            mujoco.mj_setState(m, d, self._saved, _STATE_SPEC)
            mujoco.mj_forward(m, d)
        self.diverged = True
        self.divergence_reason = reason

    def reset(self, keyframe_id=None) -> None:
        """Reset the MuJoCo data (dm_control's reset) and clear the divergence flag."""
        self.diverged = False
        self.divergence_reason = ""
        super().reset(keyframe_id)

    def after_reset(self) -> None:
        self.diverged = False
        self.divergence_reason = ""
        super().after_reset()
        if hasattr(self, "_saved"):  # dm_control resets once before _bind, while loading
            mujoco.mj_getState(self._m, self._d, self._saved, _STATE_SPEC)

    # ---- state accessors (ground truth) ----
    def kinematics(self) -> Kinematics:
        """A snapshot of the true rigid-body state (fresh arrays, views of one new flat array,
        computed from qpos/qvel by the same C code as batched worlds use,
        :func:`suite._quadrotor.kinematics`).
        """
        flat = np.empty(FLAT_KINEMATICS_SIZE)
        _quadrotor.snapshot(self._d_addr, self._com_body, flat)
        return kinematics_from_flat(flat)

    def position(self) -> np.ndarray:
        """Centre-of-mass position, world frame, m."""
        return self.kinematics()[0]

    def velocity(self) -> np.ndarray:
        """Centre-of-mass velocity, world frame, m/s."""
        return self.kinematics()[1]

    def quaternion(self) -> np.ndarray:
        """Attitude quaternion (w, x, y, z), body to world."""
        return self.kinematics()[2]

    def rotation_matrix(self) -> np.ndarray:
        """Rotation matrix, body to world."""
        return self.kinematics()[3]

    def euler(self) -> np.ndarray:
        """Roll, pitch, yaw (rad), R = Rz(yaw) Ry(pitch) Rx(roll)."""
        return self.kinematics()[4]

    def tilt(self) -> float:
        """Angle between body z and world z, rad."""
        return self.kinematics().tilt_rad

    def angular_velocity(self) -> np.ndarray:
        """Angular velocity, body frame, rad/s."""
        return self._omega.copy()

    def rotor_speeds(self) -> np.ndarray:
        """Rotor speeds (rad/s): the motors' state, in mixer order."""
        if self._act is None:
            raise RuntimeError("this model variant has no rotor-speed state")
        return self._d.act[self._act].copy()

    def rotor_commands(self) -> np.ndarray:
        """Commanded rotor speeds (rad/s), the actuators' controls."""
        return self._d.ctrl[self._ctrl].copy()

    def set_rotor_commands(self, omega_rad_s) -> None:
        """Set the commanded rotor speeds (rad/s)."""
        self._d.ctrl[self._ctrl] = omega_rad_s

    def height_above_ground(self) -> float:
        """Height of the drone's lowest foot above the floor, m (0 when standing on it)."""
        pos_origin_z = self.data.qpos[2]
        R = quat_to_mat(self.data.qpos[3:7])
        z = pos_origin_z + self._foot_pos_body @ R[2] - self._foot_radius
        return float(z.min() - self._floor_z)

    def rest_height(self) -> float:
        """Centre-of-mass height above the floor when standing level on the feet, m."""
        return float(self._foot_radius[0] - self._foot_pos_body[0, 2] + self._com_body[2])

    def floor_contact(self) -> bool:
        """Whether any drone geom touches the floor (contacts of the last substep)."""
        d = self._d
        drone, floor = self._drone_geoms, self._floor_geom
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if (g1 == floor and g2 in drone) or (g2 == floor and g1 in drone):
                return True
        return False

    def time(self) -> float:
        return float(self._d.time)

    # ---- aerodynamics (plugin state) ----
    def _state(self) -> np.ndarray:
        if not self._has_plugin:
            raise RuntimeError("this model variant has no crazyland.quadrotor plugin")
        return self._d.plugin_state[self._qs :]

    def drag_force(self) -> np.ndarray:
        """Drag force applied in the last substep, world frame, N."""
        return self._state()[qs.QS_DRAG : qs.QS_DRAG + 3].copy()

    def ground_effect_force(self) -> np.ndarray:
        """Total ground-effect force applied in the last substep, world frame, N."""
        return self._state()[qs.QS_GROUND : qs.QS_GROUND + 3].copy()

    def energy(self) -> float:
        """Rotor shaft energy since the episode start, J (integral of sum_i km_i omega_i^3)."""
        return float(self._state()[qs.QS_ENERGY])

    def battery_voltage(self) -> float:
        """Battery voltage under load in the last substep, V (NaN without the battery effect)."""
        if not self.params.has("battery"):
            return float("nan")
        return float(self._state()[qs.QS_VBAT])

    def set_wind(self, vortices: wind_lib.Vortices, steady_m_s=None) -> None:
        """Write an episode's vortices (and optionally the steady wind) into the physics."""
        if vortices.count and not self.params.has("wind"):
            raise ValueError(
                f"parameter set {self.params.name!r} does not declare the 'wind' effect"
            )
        qs.write_wind(self._state(), vortices, qs.max_vortices(self.model.ptr), steady_m_s)

    def vortices(self) -> wind_lib.Vortices:
        """The episode's vortices, read back from the physics state."""
        s = self._state()
        k = int(s[qs.QS_NVORTEX])
        rows = s[qs.QS_VORTEX : qs.QS_VORTEX + qs.QS_VORTEX_SIZE * k].reshape(k, qs.QS_VORTEX_SIZE)
        amp = rows[:, 7]
        w_max = float(np.abs(amp).max()) if k else 0.0
        signs = np.where(amp < 0, -1.0, 1.0)
        return wind_lib.Vortices(
            rows[:, 0:3].copy(), rows[:, 3:6].copy(), rows[:, 6].copy(), signs, w_max
        )

    def steady_wind(self) -> np.ndarray:
        return self._state()[qs.QS_STEADY : qs.QS_STEADY + 3].copy()

    def wind_velocity(self, points=None) -> np.ndarray:
        """Wind (m/s, world) at the drone's centre of mass, or at (n, 3) world points, now."""
        if self.params is not None and not self.params.has("wind"):
            pts = self.position() if points is None else np.asarray(points, dtype=float)
            return np.zeros_like(pts)
        pts = self.position() if points is None else np.asarray(points, dtype=float)
        w = self.vortices().velocity(pts, self.time())
        return w + self.steady_wind()

    @property
    def effects(self) -> tuple[str, ...]:
        return tuple(sorted(self.params.effects)) if self.params else ()
