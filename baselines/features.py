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

    feature = (raw - loc) / scale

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
    prior_xy = kp (target - position)_xy - kv velocity_xy,  prior_z = kz (target - position)_z
                                                   ("linear" prior; 0 with prior "none")
    action = clip(prior + u_scale_m * s * u, +-action_bound_m)     (m, world frame)

Far from the pad (d >= radius_m) u spans +-u_scale_m; closer in, that box shrinks in proportion
to the distance (down to ``min_scale``), so the same network output resolution gives
proportionally finer set-points, and a full-scale output near the pad can no longer throw the
drone off it. With the "dslpid" prior the network learns a residual on the straight-to-target
baseline (residual policy learning, Silver et al. 2018, arXiv:1812.06298): u = 0 flies exactly
``dslpid``. The "linear" prior is a position-and-velocity law in the same action space (gains
``kp`` (m/m), ``kv`` (s: m of set-point per m/s of believed velocity) and ``kz`` (m/m)); u = 0
flies that law.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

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
class FeatureNorm:
    """Fixed affine normalisation of the features (not learned: the same at train and eval)."""

    loc: tuple[float, ...]
    scale: tuple[float, ...]
    max_steps: int = 500  # the task's time limit in control steps (time_frac's denominator)

    def __post_init__(self):
        if len(self.loc) != N_FEATURES or len(self.scale) != N_FEATURES:
            raise ValueError(f"FeatureNorm needs {N_FEATURES} loc and scale values")
        if not all(s > 0 for s in self.scale):
            raise ValueError("every feature scale must be positive")
        if self.max_steps < 1:
            raise ValueError("max_steps must be at least 1")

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
        return cls(tuple(loc), tuple(float(s) for s in scale), int(max_steps))

    def as_dict(self) -> dict:
        return {
            "names": list(FEATURE_NAMES),
            "loc": list(self.loc),
            "scale": list(self.scale),
            "max_steps": self.max_steps,
        }


@dataclass(frozen=True)
class ActionMap:
    """u in [-1, 1]^3 -> position difference (m): prior, near-target rescaling, clip."""

    action_bound_m: float = 0.5
    u_scale_m: float = 0.5
    rescale: bool = True
    radius_m: float = 0.3
    min_scale: float = 0.1
    prior: str = "none"
    prior_fraction: float = 0.5
    kp: float = 2.0
    kv: float = 0.4
    kz: float = 1.0

    def __post_init__(self):
        if self.action_bound_m <= 0 or self.u_scale_m <= 0:
            raise ValueError("action_bound_m and u_scale_m must be positive")
        if self.rescale and (self.radius_m <= 0 or not 0 < self.min_scale <= 1):
            raise ValueError("rescaling needs radius_m > 0 and 0 < min_scale <= 1")
        if self.prior not in PRIORS:
            raise ValueError(f"prior must be one of {', '.join(PRIORS)}, got {self.prior!r}")
        if not 0 < self.prior_fraction <= 1:
            raise ValueError("prior_fraction must be in (0, 1]")
        if self.kp < 0 or self.kv < 0 or self.kz < 0:
            raise ValueError("kp, kv and kz must be >= 0")

    def as_dict(self) -> dict:
        return asdict(self)


PRIORS = ("none", "dslpid", "linear")


def _cat(xp, parts):
    if xp is np:
        return np.concatenate(parts, axis=-1)
    return xp.cat(parts, dim=-1)


def features(obs, norm: FeatureNorm, xp=np):
    """The normalised feature vector(s) of an observation dict ((k,) or (n, k) arrays) with the
    agent's step counter under :data:`STEP_KEY` ((1,) or (n, 1)).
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


def prior_action(position_m, target_m, velocity_m_s, amap: ActionMap, xp=np):
    """The prior's position difference (m, world frame) before the clip; None for "none"."""
    rel = position_m - target_m
    if amap.prior == "dslpid":
        return -amap.prior_fraction * rel
    if amap.prior != "linear":
        return None
    if velocity_m_s is None:
        raise ValueError('the "linear" prior needs the believed velocity')
    xy = -amap.kp * rel[..., 0:2] - amap.kv * velocity_m_s[..., 0:2]
    return _cat(xp, [xy, -amap.kz * rel[..., 2:3]])


def to_action(u, position_m, target_m, amap: ActionMap, xp=np, velocity_m_s=None):
    """Position difference (m) from the network's u in [-1, 1]^3, the believed position and
    (for the "linear" prior) the believed velocity (m/s, world frame).
    """
    rel = position_m - target_m
    a = amap.u_scale_m * u
    if amap.rescale:
        a = a * action_scale(rel, amap, xp)
    prior = prior_action(position_m, target_m, velocity_m_s, amap, xp)
    if prior is not None:
        a = a + prior
    b = amap.action_bound_m
    return np.clip(a, -b, b) if xp is np else xp.clamp(a, -b, b)
