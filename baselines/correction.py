"""Live correction (Fig. 3 of Saryazdi et al.): any agent, flown on the corrected belief.

``<base>+corr`` wraps the agent ``<base>``: at every control step it advances the error model's
prediction of (true minus believed) position by one trapezoid step (O(1):
:class:`baselines.error_model.IncrementalCorrection`, three 3-vectors of state whatever N is),
and hands the wrapped agent the corrected belief: position p_b + e, velocity v_b + de/dt (the
other observations unchanged). The agent's action is a position difference, and the firmware
flies to p_b + a: that is the corrected goal p_c + a carried into the firmware's own
(uncorrected) frame by subtracting the accumulated deviation e, so the controller, which only
knows p_b, flies where the corrected agent meant and never undoes the correction.

The error model comes from ``AgentContext.correction`` (an error-model JSON, checked against the
airframe), or, without one, from the calibration protocol (:mod:`baselines.error_model.protocol`)
flown first for the context's airframe with the default budget (M = 30 flights, N = 500,
alpha = 0.05; ``AgentContext.options`` keys ``flights``, ``basis`` (spherical | body3 | rich),
``N`` and ``alpha`` change it). On a drift-free task the drone's estimate is perfect and the
calibration finds (almost) nothing to correct. Calibrations are cached per process.

``+corr`` twins are registered with :func:`register_corrected` (the built-in ones in
:mod:`baselines`).
"""

from __future__ import annotations

import math

import numpy as np

from baselines.error_model import (
    Basis,
    ErrorModel,
    ErrorModelError,
    IncrementalCorrection,
    protocol,
)
from baselines.error_model import load as load_model
from baselines.registry import AGENTS, make_agent, register
from suite import crazyflie, drift
from suite.landing import LandingConfig

SUFFIX = "+corr"
#: the landing tasks' default control step (s)
DEFAULT_CONTROL_DT_S = LandingConfig().control_dt_s


def euler_matrix(euler_rad) -> np.ndarray:
    """Body-to-world rotation of roll, pitch, yaw (R = Rz Ry Rx), scalar maths (fast)."""
    r, p, y = float(euler_rad[0]), float(euler_rad[1]), float(euler_rad[2])
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


class _Corrector:
    """One episode's live correction: the O(1) integrator and the reset's position (until the
    first step, which the episode loop hands the reset's own observation again).
    """

    def __init__(self, model: ErrorModel):
        self.live = IncrementalCorrection(model.rate)
        self.first = None

    def start(self, observation, who: str) -> None:
        v = np.asarray(observation["velocity"], dtype=float)
        if v.shape != (3,):
            raise ValueError(
                f"{who} takes one world's observation at a reset, got velocity {v.shape}"
            )
        self.live.reset(v, euler_matrix(observation["euler"]))
        self.first = np.array(observation["position"], dtype=float)

    def advance(self, position, velocity, euler, dt_s: float) -> None:
        first, self.first = self.first, None
        if first is None or not np.array_equal(first, position):  # not the reset's sample
            self.live.update(np.asarray(velocity, dtype=float), euler_matrix(euler), dt_s)


def corrected_observation(observation, error_m, rate_m_s) -> dict:
    """The observation with the corrected belief: position + e, velocity + de/dt."""
    out = dict(observation)
    out["position"] = np.asarray(observation["position"]) + error_m
    out["velocity"] = np.asarray(observation["velocity"]) + rate_m_s
    return out


class CorrectedAgent:
    """Wraps ``base`` so that it acts on the error model's corrected belief (module docstring).

    Single observations (dicts of (k,) arrays), as the landing tasks give; and batched like
    its base (``reset(obs, world=i)``, ``act(obs, worlds=rows)``, :mod:`suite.batched.vector`) when
    the base is batched: one :class:`_Corrector` per world (key ``None``: the single path).
    """

    def __init__(
        self,
        base,
        model: ErrorModel,
        control_dt_s: float = DEFAULT_CONTROL_DT_S,
        name: str | None = None,
    ):
        if not (math.isfinite(control_dt_s) and control_dt_s > 0):
            raise ValueError(f"control_dt_s must be > 0, got {control_dt_s}")
        self.base = base
        self.model = model
        self.control_dt_s = float(control_dt_s)
        self.name = name or f"{getattr(base, 'name', 'agent')}{SUFFIX}"
        self._correctors: dict[int | None, _Corrector] = {None: _Corrector(model)}

    @property
    def live(self) -> IncrementalCorrection:
        """The single path's live correction (``error_m``: predicted true minus believed)."""
        return self._correctors[None].live

    @property
    def batched(self) -> bool:
        """Batched exactly when the wrapped agent is: the corrections run world by world (the
        same scalar maths as alone), the base acts once for all worlds.
        """
        return bool(getattr(self.base, "batched", False))

    def _corrector(self, world: int | None) -> _Corrector:
        if world not in self._correctors:
            self._correctors[world] = _Corrector(self.model)
        return self._correctors[world]

    def reset(self, observation, world: int | None = None) -> None:
        c = self._corrector(world)
        c.start(observation, self.name)
        one = corrected_observation(observation, c.live.error_m, c.live.rate_m_s)
        if world is None:
            self.base.reset(one)
        else:
            self.base.reset(one, world=world)

    def act(self, observation, worlds=None):
        """One control step. The episode loop hands the first ``act`` the reset's own
        observation (suite.episode.run_episode): that sample is not integrated twice.
        """
        if worlds is None:
            c = self._correctors[None]
            c.advance(
                observation["position"],
                observation["velocity"],
                observation["euler"],
                self.control_dt_s,
            )
            return self.base.act(
                corrected_observation(observation, c.live.error_m, c.live.rate_m_s)
            )
        worlds = np.asarray(worlds)
        pos = np.asarray(observation["position"])
        vel = np.asarray(observation["velocity"])
        eul = np.asarray(observation["euler"])
        err, rate = np.empty(pos.shape), np.empty(vel.shape)
        for k, i in enumerate(worlds):
            c = self._corrector(int(i))
            c.advance(pos[k], vel[k], eul[k], self.control_dt_s)
            err[k], rate[k] = c.live.error_m, c.live.rate_m_s
        return self.base.act(corrected_observation(observation, err, rate), worlds=worlds)

    def describe(self) -> dict:
        return {"error_model": self.model.describe()}


# ---------------------------------------------------------------- error model for a context
_CACHE: dict[tuple, ErrorModel] = {}


def _task_airframe(context):
    """(is the task drifting, its airframe id) for an AgentContext."""
    task = context.task
    if task is None:
        return None, context.airframe
    if task not in crazyflie.TASKS:
        return None, context.airframe
    if task in crazyflie.DRIFT_TASKS:
        return True, drift.DEFAULT_AIRFRAME if context.airframe is None else context.airframe
    return False, context.airframe


def _option(options: dict, key: str, default, kind):
    v = options.get(key, default)
    if kind is int and (isinstance(v, bool) or not isinstance(v, int)):
        raise ErrorModelError(f"correction option {key!r} must be a whole number, got {v!r}")
    if kind is float and (isinstance(v, bool) or not isinstance(v, (int, float))):
        raise ErrorModelError(f"correction option {key!r} must be a number, got {v!r}")
    return kind(v)


def model_for(context) -> ErrorModel:
    """The error model a ``+corr`` agent uses in this context (module docstring)."""
    drifting, airframe = _task_airframe(context)
    if context.correction:
        model = load_model(context.correction)
        if model.airframe is not None and airframe is not None and model.airframe != airframe:
            raise ErrorModelError(
                f"{context.correction}: the error model was calibrated for "
                f"airframe {model.airframe}, but the task flies airframe "
                f"{airframe}"
            )
        if model.airframe is not None and drifting is False:
            raise ErrorModelError(
                f"{context.correction}: the error model was calibrated for "
                f"airframe {model.airframe}, but task {context.task!r} has a "
                "perfect estimate (no drifting airframe)"
            )
        return model
    if context.task is None:
        raise ErrorModelError(
            "a +corr agent needs an error model (--correction MODEL.json) or "
            "a task and airframe to calibrate for"
        )
    opts = dict(context.options or {})
    unknown = sorted(set(opts) - {"flights", "basis", "N", "alpha"})
    if unknown:
        raise ErrorModelError(
            f"unknown correction option(s) {', '.join(unknown)}; valid: flights, basis, N, alpha"
        )
    kind = str(opts.get("basis", "spherical"))
    n = 3 if kind == "body3" else _option(opts, "N", protocol.DEFAULT_N, int)
    basis = Basis(kind, n, _option(opts, "alpha", protocol.DEFAULT_ALPHA, float))
    flights = _option(opts, "flights", protocol.DEFAULT_FLIGHTS, int)
    frame = airframe if drifting else drift.Airframe.ideal()
    key = (airframe if drifting else "ideal", flights, basis)
    if key not in _CACHE:
        _CACHE[key] = protocol.calibrate_airframe(frame, flights, basis)
    return _CACHE[key]


# ---------------------------------------------------------------- registration
def register_corrected(base_name: str) -> None:
    """Registers ``<base_name>+corr``: agent ``<base_name>`` on the corrected belief."""
    name = base_name + SUFFIX
    if name in AGENTS:
        return

    def factory(context):
        model = model_for(context)
        dt_s = context.landing_config().control_dt_s
        return CorrectedAgent(make_agent(base_name, context), model, dt_s, name=name)

    register(
        name,
        factory,
        f"{base_name} on the belief corrected live by the spherical error model "
        f"(Saryazdi et al. Eq. 2-4; --correction MODEL.json, else calibrated first with "
        f"M = 30 flights, N = 500)",
        info=lambda context: {"error_model": model_for(context).describe()},
        loads_checkpoint=AGENTS[base_name].loads_checkpoint,
    )
