"""Rotor drag (Eq. 5): frames and signs by hand, and the C plugin against the pure function."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from suite.crazyflie import make_physics
from suite.dynamics import drag, wind
from suite.dynamics.rotations import euler_to_quat, quat_to_mat

KXY, KZ = 9.1785e-7, 10.311e-7


def ry(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_pitched_30_degrees_against_hand_computation():
    """Fails if drag is computed in the wrong frame (e.g. K applied to world velocity, as
    gym-pybullet-drones does) or with the wrong sign.

    Pitch 30 deg about y, fly 1 m/s along world x, no wind, Omega_sum = 6000 rad/s.
    R^T v = (cos30, 0, sin30); f_body = -6000 (kxy cos30, 0, kz sin30);
    f_world = R f_body = -6000 (kxy cos^2 30 + kz sin^2 30, 0, (kz - kxy) sin30 cos30).
    """
    th = math.radians(30)
    f = drag.rotor_drag_world([1.0, 0, 0], [0, 0, 0], ry(th), [1500.0] * 4, KXY, KZ)
    c, s = math.cos(th), math.sin(th)
    expected = -6000 * np.array([KXY * c * c + KZ * s * s, 0.0, (KZ - KXY) * s * c])
    np.testing.assert_allclose(f, expected, rtol=1e-12)
    assert f[0] == pytest.approx(-5.676975e-3, rel=1e-6)  # hand: -6000 * 9.461625e-7
    # the world-frame shortcut gives a different force when kxy != kz
    assert not np.allclose(f, -6000 * KXY * np.array([1.0, 0, 0]), rtol=1e-3)


def test_drag_acts_on_airspeed_not_ground_speed():
    """Fails if the wind term is missing or has the wrong sign."""
    R = quat_to_mat(euler_to_quat([0.2, -0.1, 1.0]))
    w = [0.7, -0.3, 0.1]
    assert np.allclose(drag.rotor_drag_world(w, w, R, [1500.0] * 4, KXY, KZ), 0.0)
    hovering_in_wind = drag.rotor_drag_world(
        [0, 0, 0], [1.0, 0, 0], np.eye(3), [1500.0] * 4, KXY, KZ
    )
    assert hovering_in_wind[0] == pytest.approx(6000 * KXY)  # pushed downwind


def test_plugin_drag_matches_pure_function(nominal):
    """Fails if the C plugin's per-substep drag differs from Eq. 5 on a pitched, moving drone
    in vortex wind (frames, wind at the centre of mass, rotor speeds).
    """
    physics = make_physics(nominal)
    vort = wind.sample(np.random.RandomState(3), 2.0)
    with physics.reset_context():
        d = physics.data
        d.qpos[0:3] = (0.3, -0.2, 1.2)
        d.qpos[3:7] = euler_to_quat([0.1, math.radians(30), 0.4])
        d.qvel[0:3] = (1.0, 0.5, -0.2)
        d.qvel[3:6] = (0.3, -0.1, 0.2)
        d.act[:4] = (1400.0, 1500.0, 1600.0, 1550.0)
        physics.set_rotor_commands(d.act[:4])
        physics.set_wind(vort)
    kin = physics.kinematics()
    w = vort.velocity(kin.position_m, physics.time())
    assert np.linalg.norm(w) > 0.05  # the wind is really there
    expected = drag.rotor_drag_world(
        kin.velocity_m_s, w, kin.rotation, physics.rotor_speeds(), KXY, KZ
    )
    np.testing.assert_allclose(physics.drag_force(), expected, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(physics.wind_velocity(), w, rtol=1e-12)


def test_plugin_drag_is_applied_at_the_centre_of_mass(nominal):
    """Fails if the plugin's drag is not the generalized force of a pure force at the CoM."""
    physics = make_physics(nominal)
    physics.params = nominal
    with physics.reset_context():
        physics.data.qpos[2] = 1.0
        physics.data.qpos[3:7] = euler_to_quat([0.0, math.radians(30), 0.0])
        physics.data.qvel[0] = 2.0
        physics.data.act[:4] = 0.0  # rotors stopped: no thrust, no ground effect, no drag ...
    assert np.allclose(physics.drag_force(), 0.0)
    with physics.reset_context():
        physics.data.qpos[2] = 1.0
        physics.data.qvel[0] = 2.0
        physics.data.act[:4] = 1500.0
        physics.set_rotor_commands(1500.0)
    m, d = physics.model.ptr, physics.data.ptr
    expected = np.zeros(6)
    mujoco.mj_applyFT(m, d, physics.drag_force(), np.zeros(3), d.xipos[1], 1, expected)
    ge = physics.ground_effect_force()  # tiny at 1 m, along body z at the rotors (level: at z)
    expected[2] += ge[2]
    np.testing.assert_allclose(d.qfrc_passive, expected, rtol=1e-9, atol=1e-15)
