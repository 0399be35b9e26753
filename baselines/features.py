"""What the SAC networks see and what their output means: pure functions, numpy or torch.

The policy network reads a fixed affine normalisation of the task's observation (the belief),
and writes a vector u in [-1, 1]^3 that becomes the task's action, a position difference in
metres. Both maps are written once here, for numpy (evaluation) and torch (training) alike: the
functions take the array namespace ``xp`` (``numpy`` or ``torch``) and work on single
observations ((k,) arrays) and on batches ((n, k) arrays).

Features (18, in this order; loc and scale per feature are in :class:`FeatureNorm` and in every
checkpoint's manifest)::

    rel_x, rel_y, rel_z          position - target, world frame, m
    vel_x, vel_y, vel_z          velocity, world frame, m/s
    roll, pitch                  rad
    sin_yaw, cos_yaw             of the yaw angle (no jump at +-pi)
    rate_x, rate_y, rate_z       angular velocity, body frame, rad/s
    rotor_0 .. rotor_3           rotor speeds, rad/s (loc: the hover speed)
    time_frac                    control steps taken / the task's max_steps (0 at the first
                                 decision): the agent's own step counter, not an observation
    dist_x, dist_y               (only with a :class:`Disturbance` in the norm) the onboard
                                 disturbance estimate, world frame, m/s^2 (below)

    feature = (raw - loc) / scale

The disturbance estimate is what pushes the drone besides its own thrust, from what the agent
observes only: the change of the believed velocity over a control step minus the thrust's
acceleration (believed attitude, rotor speeds), low-passed (:func:`disturbance_step`, a pure
function of the last state and the new observation). The agent, the batched torchrl env and
the torchrl transform keep its state per episode and call the same numpy functions on the
same float32 observations.

Why time: a landing's terminal reward is its final reward times the control steps left, so
the value of a state depends on the time remaining (Pardo et al. 2018, "Time Limits in
Reinforcement Learning", arXiv:1712.00378); without it the critic sees that dependence as
noise of the same size as the reward's precision term. The counter is ``step_count`` in the
torchrl env (``StepCounter``) and the agent's own count in the numpy path.

Action map with the near-target rescaling (the paper's trick, Saryazdi et al. 2024: "a rescaling
of the action near the target forces precision"; this form is ours) and an optional prior::

    d = ||position - target||                      (m, believed)
    s = clip(d / radius_m, min_scale, 1)           (1 when rescaling is off)
    prior = prior_fraction * (target - position)   ("dslpid" prior)
    prior_xy = kp (target - position)_xy - kv velocity_xy,
    prior_z = kz (target - position)_z - kvz velocity_z
                                                   ("linear" prior, the law of
                                                   baselines.pd.law; 0 with prior "none")
    prior_xy -= kd_s2 * disturbance_xy             ("linear" with kd_s2 > 0: a feed-forward
                                                   of the disturbance estimate)
    prior_z += kz * gate_height_m * clip((||(position - target)_xy|| - gate_error_m)
                                         / gate_width_m, 0, 1)
                                                   ("linear" with gate_height_m > 0: the
                                                   descent gate)
    action = clip(prior + u_scale_m * s * u, +-action_bound_m)     (m, world frame)

Far from the pad (d >= radius_m) u spans +-u_scale_m; closer in, that box shrinks in proportion
to the distance (down to ``min_scale``), so the same network output resolution gives
proportionally finer set-points, and a full-scale output near the pad can no longer throw the
drone off it. With the "dslpid" prior the network learns a residual on the straight-to-target
baseline (residual policy learning, Silver et al. 2018, arXiv:1812.06298): u = 0 flies exactly
``dslpid``. The "linear" prior is a position-and-velocity law in the same action space (gains
``kp`` (m/m), ``kv`` (s: m of set-point per m/s of believed velocity), ``kz`` (m/m) and ``kvz``
(s)); it is :func:`baselines.pd.law`, so with the ``pd`` agent's gains u = 0 flies ``pd``.
The descent gate raises the law's height target by up to ``gate_height_m`` while the believed
horizontal error exceeds ``gate_error_m`` (fully from ``gate_error_m + gate_width_m`` on): the
drone finishes its horizontal approach a few centimetres up instead of touching down while
still moving sideways.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from functools import cached_property

import numpy as np

from baselines.pd import law

#: the task's observation keys and shapes that the features read
OBSERVATION_SHAPES: dict[str, tuple[int, ...]] = {
    "position": (3,),
    "velocity": (3,),
    "euler": (3,),
    "angular_velocity": (3,),
    "rotor_speeds": (4,),
    "target": (3,),
}

FEATURE_NAMES: tuple[str, ...] = (
    "rel_x_m",
    "rel_y_m",
    "rel_z_m",
    "vel_x_m_s",
    "vel_y_m_s",
    "vel_z_m_s",
    "roll_rad",
    "pitch_rad",
    "sin_yaw",
    "cos_yaw",
    "rate_x_rad_s",
    "rate_y_rad_s",
    "rate_z_rad_s",
    "rotor_0_rad_s",
    "rotor_1_rad_s",
    "rotor_2_rad_s",
    "rotor_3_rad_s",
    "time_frac",
)
#: the agent-side step counter the features read besides the observation
STEP_KEY = "step_count"
N_FEATURES = len(FEATURE_NAMES)
ACTION_DIM = 3


@dataclass(frozen=True)
class Disturbance:
    """Settings of the onboard disturbance estimate (:func:`disturbance_step`).

    The estimate is the believed acceleration (the change of the belief's velocity over a
    control step) minus the acceleration the rotors' thrust gives along the body z axis (from
    the believed attitude and the rotor speeds: thrust / mass = g * mean(w^2) / w_hover^2,
    since hover thrust is the weight), low-passed with time constant ``tau_s``: what pushes the
    drone besides its own thrust (the wind's drag, mostly), world frame, x and y, m/s^2.
    """

    tau_s: float  # low-pass time constant (s)
    control_dt_s: float  # the agent's control step (s)
    gravity_m_s2: float  # the airframe's parameter set
    hover_rotor_speed_rad_s: float  # rotor speed whose thrust is the weight (rad/s)

    def __post_init__(self):
        for key in ("tau_s", "control_dt_s", "gravity_m_s2", "hover_rotor_speed_rad_s"):
            v = getattr(self, key)
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"disturbance {key} must be a positive number, got {v}")

    @classmethod
    def for_airframe(cls, tau_s: float, control_dt_s: float, params) -> Disturbance:
        """The estimate with time constant ``tau_s`` (s) at the control step ``control_dt_s``
        (s), with the gravity and hover rotor speed of the parameter set ``params``.
        """
        return cls(
            tau_s=float(tau_s),
            control_dt_s=float(control_dt_s),
            gravity_m_s2=float(params.gravity_m_s2),
            hover_rotor_speed_rad_s=float(params.hover_rotor_speed_rad_s),
        )

    @property
    def alpha(self) -> float:
        """The low-pass filter's gain per control step, dt / (tau + dt)."""
        return self.control_dt_s / (self.tau_s + self.control_dt_s)


#: the disturbance estimate's features (appended after time_frac when a norm has one)
DISTURBANCE_NAMES: tuple[str, ...] = ("dist_x_m_s2", "dist_y_m_s2")
#: the observation-dict key the features read the estimate from ((2,) or (n, 2))
DISTURBANCE_KEY = "disturbance"
#: the estimate's state per world: estimate (2), last velocity_xy (2), last thrust accel_xy (2)
DISTURBANCE_STATE_SIZE = 6


@dataclass(frozen=True)
class FeatureNorm:
    """Fixed affine normalisation of the features (not learned: the same at train and eval).

    With ``disturbance`` set, the features end with the disturbance estimate
    (:data:`DISTURBANCE_NAMES`), which the caller keeps per episode (:func:`disturbance_start`,
    :func:`disturbance_step`) and passes under :data:`DISTURBANCE_KEY`.
    """

    loc: tuple[float, ...]
    scale: tuple[float, ...]
    max_steps: int = 500  # the task's time limit in control steps (time_frac's denominator)
    disturbance: Disturbance | None = None

    def __post_init__(self):
        n = self.n_features
        if len(self.loc) != n or len(self.scale) != n:
            raise ValueError(f"FeatureNorm needs {n} loc and scale values")
        if not all(s > 0 for s in self.scale):
            raise ValueError("every feature scale must be positive")
        if self.max_steps < 1:
            raise ValueError("max_steps must be at least 1")

    @property
    def names(self) -> tuple[str, ...]:
        """The feature names, in order."""
        return FEATURE_NAMES + (DISTURBANCE_NAMES if self.disturbance else ())

    @property
    def n_features(self) -> int:
        """How many features (the networks' input size)."""
        return len(self.names)

    @classmethod
    def for_landing(
        cls,
        hover_rotor_speed_rad_s: float,
        max_steps: int,
        position_scale_m: float = 1.0,
        velocity_scale_m_s: float = 1.0,
        angle_scale_rad: float = 0.3,
        rate_scale_rad_s: float = 3.0,
        rotor_scale_rad_s: float = 300.0,
        disturbance: Disturbance | None = None,
        disturbance_scale_m_s2: float = 1.0,
    ):
        loc = [0.0] * 13 + [float(hover_rotor_speed_rad_s)] * 4 + [0.0]
        scale = (
            [position_scale_m] * 3
            + [velocity_scale_m_s] * 3
            + [angle_scale_rad] * 2
            + [1.0, 1.0]
            + [rate_scale_rad_s] * 3
            + [rotor_scale_rad_s] * 4
            + [1.0]
        )
        if disturbance is not None:
            loc += [0.0, 0.0]
            scale += [disturbance_scale_m_s2] * 2
        return cls(tuple(loc), tuple(float(s) for s in scale), int(max_steps), disturbance)

    @classmethod
    def from_dict(cls, d: dict) -> FeatureNorm:
        """The norm of a manifest's ``observation.features`` table (:meth:`as_dict`)."""
        dist = d.get("disturbance")
        return cls(
            tuple(d["loc"]),
            tuple(d["scale"]),
            int(d["max_steps"]),
            None if dist is None else Disturbance(**dist),
        )

    def as_dict(self) -> dict:
        out = {
            "names": list(self.names),
            "loc": list(self.loc),
            "scale": list(self.scale),
            "max_steps": self.max_steps,
        }
        if self.disturbance is not None:
            out["disturbance"] = asdict(self.disturbance)
        return out


@dataclass(frozen=True)
class ActionMap:
    """u in [-1, 1]^3 -> position difference (m): prior, near-target rescaling, clip."""

    action_bound_m: float = 0.5
    u_scale_m: float = 0.5
    rescale: bool = True
    rescale_z: bool = True  # False: the rescaling shrinks only the residual's x and y
    radius_m: float = 0.3
    min_scale: float = 0.1
    prior: str = "none"
    prior_fraction: float = 0.5
    kp: float = 2.0
    kv: float = 0.4
    kz: float = 1.0
    kvz: float = 0.0
    kd_s2: float = 0.0  # "linear": set-point_xy -= kd_s2 * disturbance estimate_xy (m per m/s^2)
    gate_height_m: float = 0.0  # "linear": the descent gate's height (0: no gate)
    gate_error_m: float = 0.02  # horizontal error (m, belief) below which the gate is open
    gate_width_m: float = 0.04  # horizontal error (m) over which the gate rises to full height

    def __post_init__(self):
        if self.action_bound_m <= 0 or self.u_scale_m <= 0:
            raise ValueError("action_bound_m and u_scale_m must be positive")
        if self.rescale and (self.radius_m <= 0 or not 0 < self.min_scale <= 1):
            raise ValueError("rescaling needs radius_m > 0 and 0 < min_scale <= 1")
        if self.prior not in PRIORS:
            raise ValueError(f"prior must be one of {', '.join(PRIORS)}, got {self.prior!r}")
        if not 0 < self.prior_fraction <= 1:
            raise ValueError("prior_fraction must be in (0, 1]")
        if min(self.kp, self.kv, self.kz, self.kvz, self.kd_s2) < 0:
            raise ValueError("kp, kv, kz, kvz and kd_s2 must be >= 0")
        for key, low, strict in (
            ("gate_height_m", 0.0, False),
            ("gate_error_m", 0.0, False),
            ("gate_width_m", 0.0, True),
        ):
            v = getattr(self, key)
            if not math.isfinite(v) or v < low or (strict and v == low):
                bound = "> 0" if strict else ">= 0"
                raise ValueError(f"{key} must be a finite number {bound}, got {v}")
        if self.gate_height_m > 0 and self.prior != "linear":
            raise ValueError(f'gate_height_m > 0 needs the "linear" prior, not {self.prior!r}')

    def as_dict(self) -> dict:
        return asdict(self)

    @cached_property
    def gains_per_s(self) -> np.ndarray:
        """The "linear" prior's position gains (kp, kp, kz), float64, read-only."""
        g = np.array((self.kp, self.kp, self.kz), dtype=np.float64)
        g.flags.writeable = False
        return g

    @cached_property
    def damping_s(self) -> np.ndarray:
        """The "linear" prior's velocity gains (kv, kv, kvz), s, float64, read-only."""
        h = np.array((self.kv, self.kv, self.kvz), dtype=np.float64)
        h.flags.writeable = False
        return h


PRIORS = ("none", "dslpid", "linear")


def _cat(xp, parts):
    if xp is np:
        return np.concatenate(parts, axis=-1)
    return xp.cat(parts, dim=-1)


def features(obs, norm: FeatureNorm, xp=np):
    """The normalised feature vector(s) of an observation dict ((k,) or (n, k) arrays) with the
    agent's step counter under :data:`STEP_KEY` ((1,) or (n, 1)) and, when the norm has a
    disturbance estimate, the estimate under :data:`DISTURBANCE_KEY` ((2,) or (n, 2)).
    """
    rel = obs["position"] - obs["target"]
    euler = obs["euler"]
    yaw = euler[..., 2:3]
    steps = obs[STEP_KEY]
    t = (steps.astype(rel.dtype) if xp is np else steps.to(rel.dtype)) / norm.max_steps
    raw = _cat(
        xp,
        [
            rel,
            obs["velocity"],
            euler[..., 0:2],
            xp.sin(yaw),
            xp.cos(yaw),
            obs["angular_velocity"],
            obs["rotor_speeds"],
            t,
            *([obs[DISTURBANCE_KEY]] if norm.disturbance else []),
        ],
    )
    if xp is np:
        loc = np.asarray(norm.loc, dtype=raw.dtype)
        scale = np.asarray(norm.scale, dtype=raw.dtype)
    else:
        loc = xp.as_tensor(norm.loc, dtype=raw.dtype, device=raw.device)
        scale = xp.as_tensor(norm.scale, dtype=raw.dtype, device=raw.device)
    return (raw - loc) / scale


def action_scale(rel_position_m, amap: ActionMap, xp=np):
    """The near-target factor s ((...,1) array) from position - target (m)."""
    if xp is np:
        d = np.sqrt(np.sum(rel_position_m * rel_position_m, axis=-1, keepdims=True))
        s = np.clip(d / amap.radius_m, amap.min_scale, 1.0)
    else:
        d = xp.sqrt(xp.sum(rel_position_m * rel_position_m, dim=-1, keepdim=True))
        s = xp.clamp(d / amap.radius_m, amap.min_scale, 1.0)
    return s


def prior_action(position_m, target_m, velocity_m_s, amap: ActionMap, xp=np, disturbance_m_s2=None):
    """The prior's position difference (m, world frame) before the clip; None for "none".

    With ``kd_s2`` > 0 the "linear" prior adds the feed-forward -kd_s2 * estimate_xy of the
    disturbance estimate ``disturbance_m_s2`` ((..., 2), :func:`disturbance_of`).
    """
    rel = position_m - target_m
    if amap.prior == "dslpid":
        return -amap.prior_fraction * rel
    if amap.prior != "linear":
        return None
    if velocity_m_s is None:
        raise ValueError('the "linear" prior needs the believed velocity')
    if xp is np:
        g, h = amap.gains_per_s, amap.damping_s
        if rel.dtype != g.dtype:
            g, h = g.astype(rel.dtype), h.astype(rel.dtype)
    else:
        g = xp.as_tensor((amap.kp, amap.kp, amap.kz), dtype=rel.dtype, device=rel.device)
        h = xp.as_tensor((amap.kv, amap.kv, amap.kvz), dtype=rel.dtype, device=rel.device)
    a = with_descent_gate(law(target_m, position_m, velocity_m_s, g, h), rel, amap, xp)
    if amap.kd_s2 == 0:
        return a
    if disturbance_m_s2 is None:
        raise ValueError("a prior with kd_s2 > 0 needs the disturbance estimate")
    ff = -amap.kd_s2 * disturbance_m_s2[..., 0:2]
    return a + _cat(xp, [ff, xp.zeros_like(ff[..., 0:1])])


def with_descent_gate(action_m, rel_position_m, amap: ActionMap, xp=np):
    """``action_m`` ((..., 3), m) with its z raised by kz * :func:`descent_gate_m` of position -
    target (m); ``action_m`` itself when the map has no gate.
    """
    if amap.gate_height_m == 0:
        return action_m
    raise_m = amap.kz * descent_gate_m(rel_position_m, amap, xp)
    return _cat(xp, [action_m[..., 0:2], action_m[..., 2:3] + raise_m])


def descent_gate_m(rel_position_m, amap: ActionMap, xp=np):
    """The descent gate's raise of the height target ((..., 1), m) from position - target (m):
    gate_height_m * clip((||rel_xy|| - gate_error_m) / gate_width_m, 0, 1).
    """
    xy = rel_position_m[..., 0:2]
    if xp is np:
        e = np.sqrt(np.sum(xy * xy, axis=-1, keepdims=True))
        return amap.gate_height_m * np.clip((e - amap.gate_error_m) / amap.gate_width_m, 0.0, 1.0)
    e = xp.sqrt(xp.sum(xy * xy, dim=-1, keepdim=True))
    return amap.gate_height_m * xp.clamp((e - amap.gate_error_m) / amap.gate_width_m, 0.0, 1.0)


def disturbance_of(feats, norm: FeatureNorm, xp=np):
    """The disturbance estimate (m/s^2, (..., 2)) back from a feature vector (None when the
    norm has none): the action map's input, taken from the features in every path alike.
    """
    if norm.disturbance is None:
        return None
    n = len(FEATURE_NAMES)
    x = feats[..., n : n + 2]
    if xp is np:
        scale = np.asarray(norm.scale[n : n + 2], dtype=x.dtype)
        loc = np.asarray(norm.loc[n : n + 2], dtype=x.dtype)
    else:
        scale = xp.as_tensor(norm.scale[n : n + 2], dtype=x.dtype, device=x.device)
        loc = xp.as_tensor(norm.loc[n : n + 2], dtype=x.dtype, device=x.device)
    return x * scale + loc


def to_action(
    u, position_m, target_m, amap: ActionMap, xp=np, velocity_m_s=None, disturbance_m_s2=None
):
    """Position difference (m) from the network's u in [-1, 1]^3, the believed position,
    (for the "linear" prior) the believed velocity (m/s, world frame) and (with ``kd_s2`` > 0)
    the disturbance estimate (m/s^2, world x and y).
    """
    rel = position_m - target_m
    a = amap.u_scale_m * u
    if amap.rescale:
        s = action_scale(rel, amap, xp)
        a = a * s if amap.rescale_z else _cat(xp, [a[..., 0:2] * s, a[..., 2:3]])
    prior = prior_action(position_m, target_m, velocity_m_s, amap, xp, disturbance_m_s2)
    if prior is not None:
        a = a + prior
    b = amap.action_bound_m
    return np.clip(a, -b, b) if xp is np else xp.clamp(a, -b, b)


def thrust_acceleration_xy(euler_rad, rotor_speeds_rad_s, dist: Disturbance) -> np.ndarray:
    """The x and y (world) of the thrust's acceleration, g * mean(w^2) / w_hover^2 * R e_z
    (m/s^2), from the believed roll, pitch, yaw (R = Rz Ry Rx) and the rotor speeds; numpy,
    in the inputs' dtype.
    """
    roll, pitch, yaw = euler_rad[..., 0], euler_rad[..., 1], euler_rad[..., 2]
    cr, sr, sp = np.cos(roll), np.sin(roll), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    bx = cy * sp * cr + sy * sr
    by = sy * sp * cr - cy * sr
    w = rotor_speeds_rad_s / dist.hover_rotor_speed_rad_s
    f = dist.gravity_m_s2 * np.mean(w * w, axis=-1)
    return np.stack([f * bx, f * by], axis=-1)


def disturbance_start(obs, dist: Disturbance) -> np.ndarray:
    """The estimate's state at an episode's first observation: estimate 0, this velocity and
    thrust acceleration as the last ones ((6,) or (n, 6), the observation's dtype).
    """
    v = np.asarray(obs["velocity"])[..., 0:2]
    f = thrust_acceleration_xy(np.asarray(obs["euler"]), np.asarray(obs["rotor_speeds"]), dist)
    return np.concatenate([np.zeros_like(v), v, f.astype(v.dtype)], axis=-1)


def disturbance_step(state, obs, dist: Disturbance) -> np.ndarray:
    """The estimate's state after the next control step's observation (a pure function).

    measured = (v - v_last) / dt - (f + f_last) / 2     (believed minus thrust acceleration,
                                                         the thrust averaged over the step)
    estimate <- estimate + alpha (measured - estimate)   (alpha = dt / (tau + dt))

    ``state`` is :func:`disturbance_start`'s or this function's ((6,) or (n, 6)); numpy, in
    the observation's dtype, so the agent, the batched env and the torchrl transform, which
    all call it on float32 observations, compute the same bits.
    """
    state = np.asarray(state)
    v = np.asarray(obs["velocity"])[..., 0:2]
    f = thrust_acceleration_xy(
        np.asarray(obs["euler"]), np.asarray(obs["rotor_speeds"]), dist
    ).astype(v.dtype)
    est, v_last, f_last = state[..., 0:2], state[..., 2:4], state[..., 4:6]
    dt = v.dtype.type(dist.control_dt_s)
    measured = (v - v_last) / dt - (f + f_last) * v.dtype.type(0.5)
    est = est + v.dtype.type(dist.alpha) * (measured - est)
    return np.concatenate([est, v, f], axis=-1)


def disturbance_update(state, obs, dist: Disturbance, first=None) -> np.ndarray:
    """The estimate's state after an observation: :func:`disturbance_start` when ``state`` is
    None (an episode's first observation), else :func:`disturbance_step`, restarted in the rows
    where the boolean ``first`` ((n,), batches only) is set.
    """
    if state is None:
        return disturbance_start(obs, dist)
    stepped = disturbance_step(state, obs, dist)
    if first is not None and first.any():
        rows = np.flatnonzero(first)
        stepped[rows] = disturbance_start(disturbance_rows(obs, rows), dist)
    return stepped


def disturbance_rows(obs, rows) -> dict[str, np.ndarray]:
    """The rows ``rows`` of the observations the disturbance estimate reads (a batch's)."""
    return {k: np.asarray(obs[k])[rows] for k in ("velocity", "euler", "rotor_speeds")}
