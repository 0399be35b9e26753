"""The landing task: land the Crazyflie on the pad, in Gaussian-vortex wind.

Episode
  The drone starts at rest and level, 1-2 m above the floor, up to 1 m (uniform over the disc)
  off the target horizontally, with a uniform random yaw; the target T is the pad's centre on
  the floor, (0, 0, 0). The task's wind intensity ``w_max`` (1/s) sets the vortices, drawn anew
  every episode (:mod:`suite.dynamics.wind`). Physics at 500 Hz; the agent acts at 50 Hz (10
  substeps); the inner loop (the firmware: estimator and DSLPID) runs at 100 Hz, because the
  DSLPID attitude loop at 50 Hz falls into a limit cycle (docs/design.md).

Action (3,), metres, world frame
  A position difference (dx, dy, dz), clipped to +-``action_bound_m`` (0.5 m) per axis. The
  inner loop (:class:`suite.dslpid.DSLPIDControl`, the firmware) flies to the set-point
  p_believed + action (p_believed at the start of the control step) at the initial yaw. When
  the believed height of the feet above the floor is below ``cutoff_height_m`` (0.04 m) and the
  believed speed below ``cutoff_speed_m_s`` (0.1 m/s), the firmware stops the motors for good,
  as a Crazyflie does at the end of a landing, and the drone drops onto the floor (ground
  effect holds a DSLPID-flown Crazyflie a few centimetres up, so a pure set-point approach
  would hover). A non-finite action ends the episode as ``diverged`` (nothing is flown).

Observation (what the drone believes; see :mod:`suite.estimation`)
  ============================  =====  ==========================================
  position                      (3,)   centre of mass, world frame, m
  velocity                      (3,)   world frame, m/s
  euler                         (3,)   roll, pitch, yaw, rad
  angular_velocity              (3,)   body frame, rad/s
  rotor_speeds                  (4,)   rad/s, mixer order
  target                        (3,)   landing target T, world frame, m
  ============================  =====  ==========================================

  With ``privileged=True`` (a task argument, off by default: what an oracle agent may see, no
  onboard sensor does) the observation also holds the truth:

  ============================  =====  ==========================================
  true_position                 (3,)   true centre of mass, world frame, m
  true_velocity                 (3,)   true velocity, world frame, m/s
  wind_velocity                 (3,)   wind at the true centre of mass, world, m/s
  ============================  =====  ==========================================

Reward
  The paper's Eq. 8 on the true state (:func:`suite.rewards.landing_reward`, c = 0.2 m, P_max
  the parameter set's rotor-speed limit); a terminating step also carries its reward for every
  control step left (:func:`suite.rewards.terminal_reward`).

Termination (discount 0) and truncation (the rules: :mod:`suite.termination`)
  ``landed``   first floor contact at no more than ``touchdown_speed_max_m_s`` (1.5 m/s) and
               tilt no more than ``touchdown_tilt_max_rad`` (0.5 rad);
  ``crashed``  floor contact faster or more tilted than that, a tilt past ``tilt_max_rad``
               (1.2 rad) in flight, or leaving the flight domain (|x|, |y| > 2.5 m, z > 3.5 m);
  ``diverged`` the physics state blew up or the action was not finite;
  ``timeout``  the time limit (10 s) is reached: truncation, discount 1.
  Per-episode metrics are in ``task.metrics`` (:class:`suite.metrics.EpisodeMetrics`).
"""

from __future__ import annotations

import collections
import functools
import math
from dataclasses import dataclass, replace

import numpy as np
from dm_control.suite import base

from suite import _quadrotor, rewards, termination
from suite.dslpid import DSLPIDControl
from suite.dynamics import wind
from suite.dynamics.rotations import euler_to_quat
from suite.estimation import PerfectEstimator
from suite.metrics import EpisodeMetrics
from suite.physics import FLAT_KINEMATICS_SIZE, kinematics_from_flat

TARGET_M = np.zeros(3)
_TARGET = tuple(TARGET_M.tolist())  # as floats, for the scalar reward

# the firmware state's layout (suite/csrc/quadrotor.h, FW_*)
_FW_SETPOINT, _FW_YAW, _FW_CUT = _quadrotor.FW_SETPOINT, _quadrotor.FW_YAW, _quadrotor.FW_CUT
_FW_REST, _FW_CUTOFF_H = _quadrotor.FW_REST, _quadrotor.FW_CUTOFF_H
_FW_CUTOFF_V2, _FW_TICKS, _FW_TRUTH = (
    _quadrotor.FW_CUTOFF_V2,
    _quadrotor.FW_TICKS,
    _quadrotor.FW_TRUTH,
)


@dataclass(frozen=True)
class LandingConfig:
    """Everything that defines a landing task (a change here is a new task version)."""

    w_max_per_s: float = 0.0
    #: when set, each episode draws its own w_max (1/s) uniformly from this range instead of
    #: using ``w_max_per_s`` (training across wind intensities); None (the tasks) draws nothing
    w_max_range_per_s: tuple[float, float] | None = None
    params: str = "cf2x_pybullet"
    physics_rate_hz: float = 500.0
    control_rate_hz: float = 50.0
    inner_rate_hz: float = 100.0
    time_limit_s: float = 10.0
    start_height_m: tuple[float, float] = (1.0, 2.0)
    start_radius_max_m: float = 1.0
    action_bound_m: float = 0.5
    cutoff_height_m: float = 0.04
    cutoff_speed_m_s: float = 0.1
    touchdown_speed_max_m_s: float = 1.5
    touchdown_tilt_max_rad: float = 0.5
    tilt_max_rad: float = 1.2
    domain_half_width_m: float = 2.5
    domain_height_m: float = 3.5
    reward_c_m: float = rewards.DEFAULT_C_M
    vortices: wind.VortexSampling = wind.VortexSampling()
    #: observations also hold the true state and the wind at the drone (oracle agents only;
    #: nothing else about the task changes)
    privileged: bool = False

    @property
    def control_dt_s(self) -> float:
        return 1.0 / self.control_rate_hz

    @property
    def physics_dt_s(self) -> float:
        return 1.0 / self.physics_rate_hz

    @property
    def n_sub_steps(self) -> int:
        return int(round(self.physics_rate_hz / self.control_rate_hz))

    @property
    def inner_period(self) -> int:
        """Physics substeps per inner-loop (firmware) update."""
        return int(round(self.physics_rate_hz / self.inner_rate_hz))

    @functools.cached_property
    def inner_dt_s(self) -> float:
        return 1.0 / self.inner_rate_hz

    def __post_init__(self):
        for name in ("control_rate_hz", "inner_rate_hz"):
            ratio = self.physics_rate_hz / getattr(self, name)
            if abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
                raise ValueError(f"physics_rate_hz must be a whole multiple of {name}")
        if self.n_sub_steps % self.inner_period:
            raise ValueError("the inner loop must divide the control step")
        if self.w_max_range_per_s is not None:
            lo, hi = self.w_max_range_per_s
            if not 0.0 <= lo <= hi:
                raise ValueError(
                    "w_max_range_per_s must be (lo, hi) with 0 <= lo <= hi (1/s), "
                    f"got {self.w_max_range_per_s}"
                )

    @functools.cached_property
    def max_steps(self) -> int:
        return int(round(self.time_limit_s * self.control_rate_hz))

    def with_overrides(self, **kwargs) -> LandingConfig:
        return replace(self, **kwargs)


@dataclass(frozen=True)
class EpisodeStart:
    """An episode's initial conditions, drawn by :func:`sample_start` (world frame)."""

    position_m: np.ndarray  # (3,) centre of mass
    yaw_rad: float
    w_max_per_s: float
    vortices: wind.Vortices


def sample_start(rng, cfg: LandingConfig) -> EpisodeStart:
    """Draw an episode's start from the task's generator, always in this order: distance and
    bearing from the target (uniform over the disc), height, yaw, (w_max when the config draws
    it), then the vortices. Shared by the dm_control task and the vectorized one.
    """
    rho = cfg.start_radius_max_m * math.sqrt(rng.uniform())
    phi = rng.uniform(-math.pi, math.pi)
    z0 = rng.uniform(*cfg.start_height_m)
    yaw = rng.uniform(-math.pi, math.pi)
    w_max = cfg.w_max_per_s
    if cfg.w_max_range_per_s is not None:
        w_max = float(rng.uniform(*cfg.w_max_range_per_s))
    vortices = wind.sample(rng, w_max, cfg.vortices)
    return EpisodeStart(
        np.array([rho * math.cos(phi), rho * math.sin(phi), z0]), float(yaw), w_max, vortices
    )


def wind_at(vortices: wind.Vortices, position_m, t_s: float) -> np.ndarray:
    """The vortex wind (m/s, world) at a world position at time t (s): the privileged
    observation ``wind_velocity``, the same maths on the dm_control and the batched path.
    """
    if not vortices.count:
        return np.zeros(3)
    return vortices.velocity(np.asarray(position_m, dtype=float), float(t_s))


class Landing(base.Task):
    """Land on the pad in wind; see the module docstring for spaces, reward and termination."""

    def __init__(self, config: LandingConfig, random=None, estimator=None):
        super().__init__(random=random)
        self.config = config
        self.estimator = estimator if estimator is not None else PerfectEstimator()
        self.metrics = EpisodeMetrics()
        self._controller: DSLPIDControl | None = None
        self._p_max = 1.0
        self._step = 0
        # the firmware's state (set-point, yaw, cut-off flag and limits, the last fused
        # step's truth), shared by the Python inner loop and the fused C step
        self._fw = np.zeros(_quadrotor.FW_SIZE)
        self._setpoint = self._fw[_FW_SETPOINT : _FW_SETPOINT + 3]
        self._hook = self._inner_loop
        self._fused = (self._hook, self._fused_args)
        self._outcome: str | None = None
        self._terminal = False  # the episode ended with discount 0
        self._reward = 0.0  # the last control step's reward
        self.episode_w_max_per_s = config.w_max_per_s  # this episode's w_max (1/s)

    # ---- episode ----
    @property
    def controller(self) -> DSLPIDControl | None:
        """The firmware's DSLPID controller (built at the first episode)."""
        return self._controller

    @property
    def motors_cut(self) -> bool:
        """Whether the firmware has cut the motors in this episode (the belief came within
        ``cutoff_height_m`` of the rest height).
        """
        return bool(self._fw[_FW_CUT])

    def initialize_episode(self, physics) -> None:
        cfg = self.config
        rng = self.random
        if self._controller is None:
            self._controller = DSLPIDControl(physics.params, cfg.inner_dt_s)
            self._p_max = physics.params.max_rotor_speed_rad_s
            self._rest_height = physics.rest_height()
            # no drone point is lower than the centre of mass minus this: skip contact checks
            # above it (the drone's half-diagonal plus the rest height, with margin)
            self._contact_check_height = 2.0 * (physics.params.arm_m + self._rest_height)
        start = sample_start(rng, cfg)
        d = physics.data
        d.qpos[0:3] = start.position_m
        d.qpos[3:7] = euler_to_quat(np.array([0.0, 0.0, start.yaw_rad]))
        d.qvel[:] = 0.0
        hover = self._controller.hover_rotor_speed_rad_s()
        d.act[:] = hover
        d.ctrl[:] = hover
        self.episode_w_max_per_s = start.w_max_per_s
        self._vortices = start.vortices
        physics.set_wind(start.vortices)
        self._controller.reset()
        fw = self._fw
        fw[:] = 0.0
        fw[_FW_YAW] = start.yaw_rad
        fw[_FW_REST] = self._rest_height
        fw[_FW_CUTOFF_H] = cfg.cutoff_height_m
        fw[_FW_CUTOFF_V2] = cfg.cutoff_speed_m_s**2
        physics.inner_loop = self._hook
        physics.fused_inner_loop = self._fused
        physics.inner_period = cfg.inner_period
        self._step = 0
        self._outcome = None
        self._terminal = False
        self._reward = 0.0
        self._touchdown_speed = None
        self.metrics = EpisodeMetrics()
        # the snapshot reads qpos/qvel directly, so the belief can start before mj_forward
        self._truth = physics.kinematics()
        self.estimator.reset(self._truth, rng)
        # (base.Task.initialize_episode would call after_step, counting a step that never ran)

    def before_step(self, action, physics) -> None:
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (3,) or not termination.finite_actions(a):
            physics.mark_diverged(termination.reason(termination.BAD_ACTION), restore=False)
            physics.set_rotor_commands(0.0)
            self._fw[_FW_TICKS] = 0.0  # no tick flies
            return
        b = self.config.action_bound_m
        x, y, z = a.tolist()
        p = self.estimator.position_m
        sp = self._setpoint
        sp[0] = p[0] + min(max(x, -b), b)
        sp[1] = p[1] + min(max(y, -b), b)
        sp[2] = p[2] + min(max(z, -b), b)

    def _inner_loop(self, physics, first: bool) -> None:
        """The firmware, every inner period: belief update, motor cut-off, DSLPID (the rule
        that the fused step, :func:`suite._quadrotor.control_step`, runs in C), reading its
        set-points and limits from the firmware state the C step reads.
        """
        cfg = self.config
        est = self.estimator
        fw = self._fw
        if first:
            fw[_FW_TICKS] = 0.0  # the fused step's truth is not this step's
        else:
            est.update(physics.kinematics(), cfg.inner_dt_s)
        if not fw[_FW_CUT] and est.position_m[2] - fw[_FW_REST] < fw[_FW_CUTOFF_H]:
            v = est.velocity_m_s
            if v[0] * v[0] + v[1] * v[1] + v[2] * v[2] < fw[_FW_CUTOFF_V2]:
                fw[_FW_CUT] = 1.0
        if fw[_FW_CUT]:
            physics.set_rotor_commands(0.0)
            return
        cmd = self._controller.compute(
            est.position_m, est.quaternion, est.velocity_m_s, self._setpoint, fw[_FW_YAW]
        )
        physics.set_rotor_commands(cmd[0])

    def _fused_args(self) -> tuple | None:
        """The firmware buffers of the fused step (:attr:`suite.physics.Physics.fused_inner_loop`)
        while the inner loop is what it runs in C: the perfect estimator (the belief of every
        later tick is the truth) and the C controller (:meth:`DSLPIDControl.compute`), neither
        replaced on the instance; None otherwise (the Python inner loop runs).
        """
        est, ctrl = self.estimator, self._controller
        if type(est) is not PerfectEstimator or type(ctrl) is not DSLPIDControl:
            return None
        if "compute" in vars(ctrl) or "update" in vars(est):
            return None
        return (
            self._fw,
            *ctrl.c_state(),
            est.position_m,
            est.quaternion,
            est.velocity_m_s,
        )

    def after_step(self, physics) -> None:
        """Reads the step's true state, applies the end rules (:mod:`suite.termination`) and
        books the step's reward and metrics.
        """
        cfg = self.config
        self._step += 1
        m = self.metrics
        m.steps = self._step
        if physics.diverged:
            fw = self._fw
            if fw[_FW_TICKS]:  # the fused step's ticks read the truth: the belief they left
                flat = fw[_FW_TRUTH : _FW_TRUTH + FLAT_KINEMATICS_SIZE].copy()
                self.estimator.update(kinematics_from_flat(flat), cfg.inner_dt_s)
                fw[_FW_TICKS] = 0.0
            self._finish(physics, termination.DIVERGED, physics.divergence_reason)
        else:
            truth = self._truth = physics.kinematics()
            self.estimator.update(truth, cfg.inner_dt_s)
            tilt = truth.tilt_rad
            if tilt > m.max_tilt_rad:
                m.max_tilt_rad = tilt
            pos = truth.position_m
            touching = pos[2] < self._contact_check_height and physics.floor_contact()
            speed = math.nan
            if touching:
                speed = self._touchdown_speed = termination.speed_m_s(truth.velocity_m_s)
            cause = termination.end_cause(touching, speed, tilt, pos, self._step, cfg)
            if cause != termination.RUNNING:
                outcome = termination.CAUSE_OUTCOME[cause]
                self._finish(physics, outcome, termination.reason(cause, speed, tilt))
        self._reward = self._step_reward(physics)
        self.metrics.episode_return += self._reward

    def _finish(self, physics, outcome: int, reason: str) -> None:
        self._outcome = termination.OUTCOME_NAMES[outcome]
        self._terminal = bool(termination.terminates(outcome))
        self.metrics = termination.at_end(
            self.metrics,
            outcome,
            reason,
            physics.position(),
            TARGET_M,
            physics.time(),
            self._touchdown_speed,
            physics.energy(),
        )

    def _step_reward(self, physics) -> float:
        """Eq. 8 on the true state after the step, with the terminal completion."""
        truth = self._truth
        euler = truth.euler_rad
        r = rewards.landing_reward(
            truth.position_m.tolist(),
            _TARGET,
            euler[0],
            euler[1],
            physics.rotor_speeds(),
            self.config.reward_c_m,
            self._p_max,
        )
        if self._terminal:
            r = rewards.terminal_reward(r, self.config.max_steps - self._step)
        return r

    # ---- dm_control interface ----
    def get_observation(self, physics):
        est = self.estimator
        obs = collections.OrderedDict()
        obs["position"] = est.position_m
        obs["velocity"] = est.velocity_m_s
        obs["euler"] = est.euler_rad
        obs["angular_velocity"] = est.angular_velocity_rad_s
        obs["rotor_speeds"] = physics.rotor_speeds()
        obs["target"] = TARGET_M.copy()
        if self.config.privileged:
            truth = self._truth
            obs["true_position"] = truth.position_m.copy()
            obs["true_velocity"] = truth.velocity_m_s.copy()
            obs["wind_velocity"] = wind_at(self._vortices, truth.position_m, physics.time())
        return obs

    def get_reward(self, physics) -> float:  # noqa: ARG002 - booked in after_step
        """Returns the last control step's reward (computed and booked by :meth:`after_step`;
        calling this changes nothing).
        """
        return self._reward

    def get_termination(self, physics):  # noqa: ARG002 - decided in after_step
        return 0.0 if self._terminal else None

    def action_spec(self, physics):
        from dm_env import specs

        b = self.config.action_bound_m
        return specs.BoundedArray((3,), np.float64, -b, b, name="position_difference_m")

    @property
    def outcome(self) -> str | None:
        return self._outcome
