"""``pd_dob``: the classical reference with a disturbance observer, from onboard data only.

The law of :mod:`baselines.pd` on the belief, with the set-point moved against the onboard
disturbance estimate d (:func:`baselines.features.disturbance_step`: the change of the believed
velocity over a control step minus the rotors' thrust acceleration, low-passed with
``tau_s``; world frame, x and y, m/s^2):

    a_xy = kp (T - p)_xy - kv v_xy - kd d_xy,     a_z = kz (T_z + h(e_xy) - p_z) - kvz v_z

with the descent gate h(e_xy) = gate_height_m * clip((e_xy - gate_error_m) / gate_width_m, 0,
1) of the believed horizontal error e_xy = ||(p - T)_xy|| (m): the drone finishes its
horizontal approach a few centimetres up instead of touching down while still moving sideways
(the task clips a to its action bound). This is the SAC action map's "linear" prior with
``kd_s2`` = kd and the gate (:func:`baselines.features.prior_action`), flown with u = 0; kd = 0
without the gate flies ``pd``. The estimate reads only the belief and the rotor speeds, so the
agent is ranked. kd and then the gate are tuned on training seeds and airframes only by
``leaderboard/studies/tune_reference.py --dob`` and ``--gate``; their grids are in
docs/benchmark.md. The estimate's state is kept per episode (one row per world when batched),
started at the episode's first observation and stepped at every later one.
"""

from __future__ import annotations

import numpy as np

from baselines import pd
from baselines.features import (
    DISTURBANCE_STATE_SIZE,
    ActionMap,
    Disturbance,
    disturbance_update,
    prior_action,
)
from suite import params as params_lib
from suite.landing import LandingConfig

#: the feed-forward gain chosen by leaderboard/studies/tune_reference.py --dob (docs/benchmark.md)
KD_S2 = 0.05  # set-point m per m/s^2 of the disturbance estimate
#: the estimate's low-pass time constant (s), the SAC feature's (docs/sac.md)
TAU_S = 0.1
#: the descent gate chosen by leaderboard/studies/tune_reference.py --gate (docs/benchmark.md):
#: the height target rises by up to GATE_HEIGHT_M while the believed horizontal error exceeds
#: GATE_ERROR_M, fully from GATE_ERROR_M + GATE_WIDTH_M on (baselines.features.descent_gate_m)
GATE_HEIGHT_M = 0.07
GATE_ERROR_M = 0.03
GATE_WIDTH_M = 0.04

DESCRIPTION = (
    "The classical reference with a disturbance observer: pd's law on the belief minus kd times "
    "an onboard disturbance estimate (believed minus thrust acceleration, low-passed; belief "
    "and rotor speeds only), with a descent gate that holds the drone a few centimetres up "
    "while its believed horizontal error is large; kd and the gate tuned on training seeds and "
    "airframes by leaderboard/studies/tune_reference.py"
)


def onboard_disturbance(tau_s: float = TAU_S, config: LandingConfig | None = None) -> Disturbance:
    """The estimate's settings for a landing task of configuration ``config`` (default: the
    benchmark tasks' :class:`suite.landing.LandingConfig`): its control step (s), and the
    gravity (m/s^2) and hover rotor speed (rad/s) of its parameter set.
    """
    cfg = config if config is not None else LandingConfig()
    return Disturbance.for_airframe(tau_s, cfg.control_dt_s, params_lib.load(cfg.params))


class DisturbanceObserverLanding:
    """``pd``'s law plus the feed-forward of the onboard disturbance estimate and the descent
    gate (module docstring).

    Batched (:mod:`suite.batched.vector`): ``reset(obs, world=i)`` starts world i's episode and
    ``act(obs, worlds=rows)`` acts for the stacked observations of those worlds, each with its
    own estimate; row k equals what world ``rows[k]`` alone would get (elementwise maths).
    """

    name = "pd_dob"
    batched = True
    description = DESCRIPTION

    def __init__(
        self,
        dist: Disturbance,
        kp: float = pd.KP_PER_S,
        kv: float = pd.KV_S,
        kz: float = pd.KZ,
        kvz: float = pd.KVZ_S,
        kd: float = KD_S2,
        gate_height_m: float = GATE_HEIGHT_M,
        gate_error_m: float = GATE_ERROR_M,
        gate_width_m: float = GATE_WIDTH_M,
    ):
        pd.LinearLanding(kp, kv, kz, kvz)  # validates the gains as pd does
        if not np.isfinite(kd) or kd < 0:
            raise ValueError(f"kd must be a finite number >= 0, got {kd}")
        self.dist = dist
        self.action_map = ActionMap(
            prior="linear",
            kp=kp,
            kv=kv,
            kz=kz,
            kvz=kvz,
            kd_s2=float(kd),
            gate_height_m=float(gate_height_m),
            gate_error_m=float(gate_error_m),
            gate_width_m=float(gate_width_m),
        )
        self._state: np.ndarray | None = None  # None: the episode's first step
        self._world_state = np.zeros((0, DISTURBANCE_STATE_SIZE))
        self._world_first = np.zeros(0, dtype=bool)

    def reset(self, observation=None, world: int | None = None) -> None:  # noqa: ARG002
        if world is None:
            self._state = None
            return
        if world >= len(self._world_first):
            n = world + 1
            state = np.zeros((n, DISTURBANCE_STATE_SIZE))
            state[: len(self._world_state)] = self._world_state
            first = np.zeros(n, dtype=bool)
            first[: len(self._world_first)] = self._world_first
            self._world_state, self._world_first = state, first
        self._world_first[world] = True

    def act(self, observation, worlds=None) -> np.ndarray:
        obs = {k: np.asarray(observation[k]) for k in ("velocity", "euler", "rotor_speeds")}
        if worlds is None:
            self._state = disturbance_update(self._state, obs, self.dist)
            state = self._state
        else:
            worlds = np.asarray(worlds, dtype=np.int64)
            first = self._world_first[worlds]
            last = self._world_state[worlds].astype(obs["velocity"].dtype)
            state = disturbance_update(last, obs, self.dist, first)
            self._world_state[worlds] = state
            self._world_first[worlds] = False
        return prior_action(
            np.asarray(observation["position"]),
            np.asarray(observation["target"]),
            obs["velocity"],
            self.action_map,
            disturbance_m_s2=state[..., 0:2],
        )


def make(context=None) -> DisturbanceObserverLanding:
    """The ``pd_dob`` agent with ``pd``'s gains, the tuned kd and the tuned descent gate; its
    disturbance estimate takes the control step and parameter set of the context's task (no
    context: the landing tasks' defaults).
    """
    config = context.landing_config() if context is not None else None
    return DisturbanceObserverLanding(onboard_disturbance(config=config))
