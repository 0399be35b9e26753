"""``oracle``: a reference told the true state and the true wind, not eligible for ranking.

The tuned linear law of :mod:`baselines.pd` on the true position and velocity instead of the
belief, plus a wind feed-forward that moves the set-point against the wind at the drone:

    a = g (T - p_true) - h v_true - kw w_xy,    a_z += kz h_gate(e_xy)

with ``pd_dob``'s descent gate h_gate (:func:`baselines.features.with_descent_gate`, its constants
from :mod:`baselines.pd_dob`) on the true horizontal error.

It reads the privileged observations (``true_position``, ``true_velocity``, ``wind_velocity``)
that a task gives only with ``privileged=True`` (:mod:`suite.landing`); its registry entry asks
for them, and the leaderboard runner passes that task argument for it. No onboard sensor
measures these: on the drift tasks the oracle shows how much of the drift's effect is left to
remove (on the drift-free tasks onboard agents land closer: docs/benchmark.md), and it takes no
rank. Its gains come from ``leaderboard/studies/tune_reference.py``
(training seeds only, without the gate; docs/benchmark.md).
"""

from __future__ import annotations

import numpy as np

from baselines.features import ActionMap, with_descent_gate
from baselines.pd import LinearLanding, law
from baselines.pd_dob import GATE_ERROR_M, GATE_HEIGHT_M, GATE_WIDTH_M

#: gains chosen by leaderboard/studies/tune_reference.py (docs/benchmark.md)
KP_PER_S = 2.0
KV_S = 0.45
KZ = 2.0
KVZ_S = 0.2
KW_S = 0.01  # wind feed-forward (action m per m/s of wind)

#: the observations the oracle reads beyond the task's own
PRIVILEGED_KEYS = ("true_position", "true_velocity", "wind_velocity")

DESCRIPTION = (
    "Oracle reference, not ranked: the tuned linear law on the true state with a feed-forward "
    "of the true wind at the drone and pd_dob's descent gate (privileged observations no "
    "onboard sensor has)"
)


class Oracle(LinearLanding):
    """The linear law on the true state with wind feed-forward (module docstring)."""

    name = "oracle"
    description = DESCRIPTION

    def __init__(
        self,
        kp: float = KP_PER_S,
        kv: float = KV_S,
        kz: float = KZ,
        kvz: float = KVZ_S,
        kw: float = KW_S,
        gate_height_m: float = GATE_HEIGHT_M,
        gate_error_m: float = GATE_ERROR_M,
        gate_width_m: float = GATE_WIDTH_M,
    ):
        super().__init__(kp, kv, kz, kvz)
        if not np.isfinite(kw):
            raise ValueError(f"kw must be finite, got {kw}")
        self.feed_forward = np.array([kw, kw, 0.0], dtype=float)
        self.gate = ActionMap(
            prior="linear",
            kz=kz,
            gate_height_m=float(gate_height_m),
            gate_error_m=float(gate_error_m),
            gate_width_m=float(gate_width_m),
        )

    def reset(self, observation=None, world: int | None = None) -> None:  # noqa: ARG002
        if observation is not None:
            _check(observation)

    def act(self, observation, worlds=None) -> np.ndarray:  # noqa: ARG002 - stateless
        try:
            true_position = observation["true_position"]
            true_velocity = observation["true_velocity"]
            wind = observation["wind_velocity"]
        except KeyError:
            _check(observation)
            raise
        a = law(
            observation["target"], true_position, true_velocity, self.gains, self.damping
        ) - self.feed_forward * np.asarray(wind)
        rel = np.asarray(true_position) - np.asarray(observation["target"])
        return with_descent_gate(a, rel, self.gate)


def _check(observation) -> None:
    missing = [k for k in PRIVILEGED_KEYS if k not in observation]
    if missing:
        raise ValueError(
            f"the oracle needs the privileged observations {', '.join(missing)}: load the task "
            "with task_kwargs={'privileged': True}"
        )


def make(context) -> Oracle:  # noqa: ARG001 - needs nothing from the context
    """The ``oracle`` agent with the tuned gains and ``pd_dob``'s descent gate."""
    return Oracle()
