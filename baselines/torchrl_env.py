"""The landing tasks as torchrl environments: dm_control's wrapper around our instance, plus the
one transform that training and evaluation share.

    env = make_torchrl_env("land_extreme", seed=0)
    td = env.rollout(500, policy)          # any torchrl policy (baselines.torchrl_policies)

The base environment is torchrl's :class:`~torchrl.envs.DMControlWrapper` around the
``suite.load`` instance (torchrl takes dm_control environment instances; its seeding replaces
``task._random``, the generator the landing task draws from). The wrapper here adds, on the last
step of an episode, the task's per-episode metrics as entries of the tensordict
(``radial_error_m``, ``landed``, ``episode_w_max_per_s``; NaN/False on other steps), so that
collectors can report landing errors.

The transform (:func:`make_transform`), in order:

- ``DoubleToFloat``: observations float64 -> float32, the action float32 -> float64 on its way
  into the task;
- ``StepCounter``: ``step_count``, the control steps taken in the episode (what an agent can
  count itself; the features' time input);
- :class:`LandingFeatures`: the normalised feature vector of :mod:`baselines.features`
  under ``"observation"`` (the raw keys stay, so every policy can read what it needs);
- ``InitTracker``: ``is_init`` marks the first step of each episode (stateful policies reset);
- ``RewardScaling``: reward * ``reward_scale`` (recorded in checkpoints; 1 leaves it as the task
  defines it, Eq. 8 with its terminal completion).

The action stays the task's: a position difference (m), bounded by the task's action bound.

Privileged critic input (``privileged=True``, training only): the env also writes
:data:`PRIVILEGED_KEY`, a float32 vector of what the simulator knows and the drone does not
(:data:`PRIVILEGED_NAMES`, each over its :data:`PRIVILEGED_SCALE`): the wind at the true centre
of mass, the belief's position and velocity errors, the DSLPID inner loop's integrators, whether
the firmware has stopped the motors, and the episode's w_max. It is read from the physics and
the firmware, never from the task's observation; an asymmetric critic (Pinto et al. 2018) reads
it beside the features, and no actor, agent or evaluation does.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import (
    Compose,
    DoubleToFloat,
    InitTracker,
    RewardScaling,
    StepCounter,
    Transform,
    TransformedEnv,
    default_info_dict_reader,
)
from torchrl.envs.libs.dm_control import DMControlWrapper

import suite
from baselines.features import (
    DISTURBANCE_KEY,
    OBSERVATION_SHAPES,
    STEP_KEY,
    Disturbance,
    FeatureNorm,
    disturbance_start,
    disturbance_step,
    features,
)

INFO_KEYS = ("radial_error_m", "landed", "episode_w_max_per_s")

#: the privileged critic input's key (training envs made with ``privileged=True`` only)
PRIVILEGED_KEY = "privileged"
#: what it holds, in order (world frame; the belief error is truth minus belief)
PRIVILEGED_NAMES: tuple[str, ...] = (
    "wind_x_m_s",
    "wind_y_m_s",
    "wind_z_m_s",
    "belief_error_x_m",
    "belief_error_y_m",
    "belief_error_z_m",
    "belief_error_vx_m_s",
    "belief_error_vy_m_s",
    "belief_error_vz_m_s",
    "dslpid_integral_pos_x_m_s",
    "dslpid_integral_pos_y_m_s",
    "dslpid_integral_pos_z_m_s",
    "dslpid_integral_att_x_s",
    "dslpid_integral_att_y_s",
    "dslpid_integral_att_z_s",
    "motors_cut",
    "w_max_per_s",
)
#: each entry's scale (the vector is raw / scale): about each entry's spread over training
#: landings (wind, integrators), the DSLPID integral limit (z position), the training w_max
#: range's top, or a few centimetres for the belief errors
PRIVILEGED_SCALE: tuple[float, ...] = (
    1.0,
    1.0,
    1.0,
    0.05,
    0.05,
    0.05,
    0.05,
    0.05,
    0.05,
    0.2,
    0.2,
    0.15,
    0.2,
    0.2,
    0.1,
    1.0,
    2.0,
)
N_PRIVILEGED = len(PRIVILEGED_NAMES)


def privileged_vector(
    wind_m_s,
    true_position_m,
    true_velocity_m_s,
    belief_position_m,
    belief_velocity_m_s,
    integral_pos_m_s,
    integral_att_s,
    motors_cut,
    w_max_per_s,
) -> np.ndarray:
    """The privileged critic input (:data:`PRIVILEGED_NAMES` over :data:`PRIVILEGED_SCALE`).

    Arguments are (n, 3) arrays (world frame) and (n,) arrays for the motor flag and w_max;
    returns an (n, :data:`N_PRIVILEGED`) float32 array.
    """
    n = len(np.asarray(w_max_per_s).reshape(-1))
    raw = np.concatenate(
        [
            np.asarray(wind_m_s, dtype=np.float64).reshape(n, 3),
            (np.asarray(true_position_m) - np.asarray(belief_position_m)).reshape(n, 3),
            (np.asarray(true_velocity_m_s) - np.asarray(belief_velocity_m_s)).reshape(n, 3),
            np.asarray(integral_pos_m_s, dtype=np.float64).reshape(n, 3),
            np.asarray(integral_att_s, dtype=np.float64).reshape(n, 3),
            np.asarray(motors_cut, dtype=np.float64).reshape(n, 1),
            np.asarray(w_max_per_s, dtype=np.float64).reshape(n, 1),
        ],
        axis=1,
    )
    return (raw / np.asarray(PRIVILEGED_SCALE)).astype(np.float32)


class LandingDMControlWrapper(DMControlWrapper):
    """DMControlWrapper that reports the task's per-episode metrics on the last step."""

    def __init__(self, env, **kwargs):
        super().__init__(env, **kwargs)
        spec = {k: Unbounded((), dtype=torch.float32) for k in INFO_KEYS}
        self.set_info_dict_reader(default_info_dict_reader(list(INFO_KEYS), spec=spec))

    def _info(self, last: bool) -> dict:
        task = self._env.task
        if not last:
            values = (math.nan, 0.0, math.nan)
        else:
            m = task.metrics
            values = (m.radial_error_m, float(m.outcome == "landed"), task.episode_w_max_per_s)
        return {k: np.float32(v) for k, v in zip(INFO_KEYS, values, strict=True)}

    def _output_transform(self, timestep_tuple):
        obs, reward, terminated, truncated, done, _ = super()._output_transform(timestep_tuple)
        return obs, reward, terminated, truncated, done, self._info(bool(done))

    def _reset_output_transform(self, reset_data):
        obs, _ = super()._reset_output_transform(reset_data)
        return obs, self._info(False)


class LandingFeatures(Transform):
    """Writes the normalised feature vector (:func:`baselines.features.features`).

    With a norm that has a disturbance estimate, the transform keeps its state (one row per
    world of a batched env): started at each (partial) reset's first observation, stepped at
    every step, with the numpy functions the agent uses, on the float32 observations.
    """

    def __init__(self, norm: FeatureNorm, out_key: str = "observation"):
        super().__init__(in_keys=[*OBSERVATION_SHAPES, STEP_KEY], out_keys=[out_key])
        self.norm = norm
        self._state: np.ndarray | None = None

    def _obs_numpy(self, td: TensorDictBase) -> dict:
        return {k: td.get(k).detach().cpu().numpy() for k in ("velocity", "euler", "rotor_speeds")}

    def _features(self, td: TensorDictBase) -> TensorDictBase:
        obs = {k: td.get(k) for k in self.in_keys}
        if self.norm.disturbance is not None:
            ref = obs["position"]
            obs[DISTURBANCE_KEY] = torch.as_tensor(self._state[..., 0:2], device=ref.device)
        td.set(self.out_keys[0], features(obs, self.norm, xp=torch))
        return td

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        dist = self.norm.disturbance
        if dist is not None:
            self._state = disturbance_step(self._state, self._obs_numpy(next_tensordict), dist)
        return self._features(next_tensordict)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase):
        dist = self.norm.disturbance
        if dist is not None:
            start = disturbance_start(self._obs_numpy(tensordict_reset), dist)
            mask = None if tensordict is None else tensordict.get("_reset", None)
            if mask is None or self._state is None or self._state.shape != start.shape:
                self._state = start
            else:
                rows = mask.reshape(start.shape[:-1]).cpu().numpy()
                self._state = np.where(rows[..., None], start, self._state)
        return self._features(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        ref = observation_spec[self.in_keys[0]]
        observation_spec[self.out_keys[0]] = Unbounded(
            (*ref.shape[:-1], self.norm.n_features), dtype=torch.float32, device=ref.device
        )
        return observation_spec


class PrivilegedState(Transform):
    """Writes the privileged critic input (:data:`PRIVILEGED_KEY`) of a one-world env, read from
    the wrapped task's physics, firmware and estimator (never from its observation).
    """

    def __init__(self):
        super().__init__(in_keys=[], out_keys=[PRIVILEGED_KEY])

    def _write(self, td: TensorDictBase) -> TensorDictBase:
        dm_env = self.parent.base_env._env  # noqa: SLF001 - the wrapped dm_control env
        task, physics = dm_env.task, dm_env.physics
        truth = physics.kinematics()
        est, ctl = task.estimator, task.controller
        vec = privileged_vector(
            physics.wind_velocity(truth.position_m.reshape(1, 3)),
            truth.position_m,
            truth.velocity_m_s,
            est.position_m,
            est.velocity_m_s,
            ctl.integral_pos,
            ctl.integral_att,
            np.array([task.motors_cut]),
            np.array([task.episode_w_max_per_s]),
        )
        td.set(self.out_keys[0], torch.from_numpy(vec[0]))
        return td

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self._write(next_tensordict)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase):
        return self._write(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.out_keys[0]] = Unbounded((N_PRIVILEGED,), dtype=torch.float32)
        return observation_spec


def default_norm(
    dm_env, disturbance_tau_s: float = 0.0, disturbance_scale_m_s2: float = 1.0
) -> FeatureNorm:
    """The feature normalisation for a task (rotor speeds about its airframe's hover speed,
    time over its time limit; with ``disturbance_tau_s`` > 0 the disturbance estimate with
    that time constant, the task's control step and the airframe's gravity).
    """
    params = dm_env.physics.params
    dist = None
    if disturbance_tau_s > 0:
        dist = Disturbance.for_airframe(disturbance_tau_s, dm_env.task.config.control_dt_s, params)
    return FeatureNorm.for_landing(
        params.hover_rotor_speed_rad_s,
        dm_env.task.config.max_steps,
        disturbance=dist,
        disturbance_scale_m_s2=disturbance_scale_m_s2,
    )


def make_transform(norm: FeatureNorm, reward_scale: float = 1.0) -> Compose:
    """The one transform that training and evaluation share (see the module docstring)."""
    return Compose(
        DoubleToFloat(in_keys=[*OBSERVATION_SHAPES, "reward"], in_keys_inv=["action"]),
        StepCounter(step_count_key=STEP_KEY),
        LandingFeatures(norm),
        InitTracker(),
        RewardScaling(loc=0.0, scale=float(reward_scale)),
    )


def feature_norm(env) -> FeatureNorm:
    """The feature normalisation of a env made by :func:`make_torchrl_env` (or by
    ``make_vector_torchrl_env``, whose base env computes the features itself).
    """
    for t in env.transform:
        if isinstance(t, LandingFeatures):
            return t.norm
    norm = getattr(getattr(env, "base_env", None), "feature_norm", None)
    if isinstance(norm, FeatureNorm):
        return norm
    raise ValueError("this environment has no LandingFeatures transform")


def seed_episode(env, seed: int) -> None:
    """Make the next reset start the episode of ``seed``, exactly as ``crazyland eval`` does
    (``suite.episode.seed_environment``: a fresh ``RandomState(seed)`` for the task).
    torchrl's ``env.set_seed(seed)`` also seeds the task's generator but then resets once, so
    the episode after it is the second of that stream.
    """
    from suite.episode import seed_environment

    seed_environment(env.base_env._env, seed)  # noqa: SLF001 - the wrapped dm_control env


def make_torchrl_env(
    task: str,
    task_kwargs: dict | None = None,
    seed: int | None = None,
    norm: FeatureNorm | None = None,
    reward_scale: float = 1.0,
    privileged: bool = False,
) -> TransformedEnv:
    """A landing task as a transformed torchrl env (norm: the task airframe's by default;
    ``privileged``: steps also carry the privileged critic input, :class:`PrivilegedState`).
    """
    dm_env = suite.load("crazyflie", task, task_kwargs=dict(task_kwargs or {}))
    if norm is None:
        norm = default_norm(dm_env)
    base = LandingDMControlWrapper(dm_env)
    env = TransformedEnv(base, make_transform(norm, reward_scale))
    if privileged:
        env.append_transform(PrivilegedState())
    if seed is not None:
        env.set_seed(int(seed))
    return env
