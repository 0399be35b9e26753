"""DSLPID: hover accuracy (not timed), the hover thrust, and a short landing."""

from __future__ import annotations

import numpy as np
import pytest

import suite
from baselines import StraightToTarget
from leaderboard import perf
from suite.episode import run_episode


def test_hover_holds_one_metre(nominal):
    """Fails if DSLPID, started 17 cm off, does not hold 1 m within 1 cm RMS after 3 s, or the
    simulated thrust at hover is not m g within 1 %."""
    r = perf.hover_check(nominal)
    assert r["hover_rms_error_m"] < 0.01
    assert r["hover_thrust_to_weight"] == pytest.approx(1.0, abs=0.01)


def test_inner_loop_does_not_chatter(nominal):
    """Fails if the inner loop falls into a body-rate limit cycle in hover (as DSLPID does at
    50 Hz): body rates must settle below 0.01 rad/s."""
    from suite.crazyflie import make_physics
    from suite.dslpid import DSLPIDControl

    physics = make_physics(nominal)
    ctrl = DSLPIDControl(nominal, 0.01)
    h = ctrl.hover_rotor_speed_rad_s()
    with physics.reset_context():
        physics.data.qpos[0:3] = (0.05, 0.0, 1.0)
        physics.data.act[:4] = h
    rates = []
    for k in range(500):
        kin = physics.kinematics()
        physics.set_rotor_commands(
            ctrl.compute(
                kin.position_m, kin.quaternion, kin.velocity_m_s, np.array([0, 0, 1.0]), 0.0
            )[0]
        )
        physics.step(5)
        if k > 300:
            rates.append(np.abs(physics.angular_velocity()).max())
    assert max(rates) < 0.01


def test_straight_to_target_halves_the_distance():
    """Fails if the dslpid agent does not command half of the believed remaining distance."""
    a = StraightToTarget().act({"position": np.array([0.4, -0.2, 1.0]), "target": np.zeros(3)})
    np.testing.assert_allclose(a, [-0.2, 0.1, -0.5])
    batch = StraightToTarget().act({"position": np.ones((5, 3)), "target": np.zeros((5, 3))})
    assert batch.shape == (5, 3)


def test_short_landing():
    """Fails if dslpid does not land on the pad in calm air from a start of the task."""
    rec = run_episode(suite.load("crazyflie", "land_calm"), StraightToTarget(), 0)
    assert rec["outcome"] == "landed"
    assert rec["radial_error_m"] < 0.15 and rec["touchdown_speed_m_s"] < 1.0
