"""What the drone believes about its own state: the onboard estimate.

Observations, agents and the inner-loop controller see only the belief; rewards and metrics
use the simulator's truth (:class:`suite.physics.Physics`). The two are kept apart by this
interface, so that an estimator that drifts away from the truth can be dropped in.

An estimator is reset at the start of an episode and updated at the end of every inner-loop
period (100 Hz, the firmware's rate) from a snapshot of the truth
(:class:`suite.physics.Kinematics`) and the period ``dt_s``. It exposes the believed state:
``position_m`` and ``velocity_m_s`` (world frame), ``quaternion`` (w, x, y, z, body to world),
``euler_rad`` (roll, pitch, yaw) and ``angular_velocity_rad_s`` (body frame).

With the :class:`PerfectEstimator`, the landing task runs its firmware's ticks inside one C
call per control step (:func:`suite._quadrotor.control_step`): there the ticks within a step
read the truth directly and the estimator is updated once, after the step (and, if the step
diverged, from the truth of its last tick), which leaves every belief the agent and the
firmware see as with an update per tick.
"""

from __future__ import annotations

import numpy as np


class PerfectEstimator:
    """The belief equals the truth (an ideal motion-capture estimate)."""

    name = "perfect"

    def __init__(self) -> None:
        self.position_m = np.zeros(3)
        self.velocity_m_s = np.zeros(3)
        self.quaternion = np.array([1.0, 0.0, 0.0, 0.0])
        self.euler_rad = np.zeros(3)
        self.angular_velocity_rad_s = np.zeros(3)

    def reset(self, truth, random) -> None:  # noqa: ARG002 - drifting estimators draw from it
        self._read(truth)

    def update(self, truth, dt_s: float) -> None:  # noqa: ARG002
        self._read(truth)

    def _read(self, truth) -> None:
        self.position_m = truth.position_m
        self.velocity_m_s = truth.velocity_m_s
        self.quaternion = truth.quaternion
        self.euler_rad = truth.euler_rad
        self.angular_velocity_rad_s = truth.angular_velocity_rad_s

    def describe(self) -> dict:
        return {"estimator": self.name}
