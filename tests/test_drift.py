"""Drifting airframes (suite/drift.py) and the *_drift tasks."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import suite
from baselines import make_agent
from suite import drift
from suite.dynamics.rotations import quat_to_euler, quat_to_mat
from suite.episode import run_episode, seed_environment


def test_airframe_draw_is_deterministic_and_has_the_documented_sizes():
    """Fails if an airframe id does not always give the same airframe, two ids give the same
    one, or the spread of the draw differs from AirframeSampling's documented sizes.
    """
    assert drift.airframe(3) == drift.airframe(3)
    assert drift.airframe(3) != drift.airframe(4)
    frames = [drift.airframe(i) for i in range(400)]
    d = np.array([f.drift_per_m_body for f in frames])
    a = np.array([f.velocity_gain_body for f in frames])
    s = drift.AirframeSampling()
    assert np.std(d[:, :2]) == pytest.approx(s.drift_sigma_xy_m_per_m, rel=0.1)
    assert np.std(d[:, 2]) == pytest.approx(s.drift_sigma_z_m_per_m, rel=0.15)
    assert np.std(np.diagonal(a, axis1=1, axis2=2) - 1) == pytest.approx(s.scale_sigma, rel=0.1)
    assert np.std(a[:, 0, 1]) == pytest.approx(s.misalignment_sigma_rad, rel=0.15)
    assert np.std([f.yaw_drift_rad_s for f in frames]) == pytest.approx(
        s.yaw_drift_sigma_rad_s, rel=0.15
    )


def test_error_free_airframe_flies_exactly_like_the_perfect_estimator():
    """Fails if a drift task with an error-free airframe differs in any way from its drift-free
    twin (the estimator would perturb the task's random draws or the belief).
    """
    agent = make_agent("dslpid")
    ideal = drift.Airframe.ideal()
    for seed in (0, 3):
        a = run_episode(
            suite.load("crazyflie", "land_strong_drift", {"airframe": ideal}), agent, seed
        )
        b = run_episode(suite.load("crazyflie", "land_strong"), agent, seed)
        assert a == b


def test_velocity_error_of_the_sensor_model():
    """Fails if the pure sensor model does not give -|v| R d for a pure body drift, A u - u
    rotated into the world for a gain, or the yaw-rotated velocity for a yaw error.
    """
    rng = np.random.default_rng(0)
    q = rng.normal(size=4)
    R = quat_to_mat(q / np.linalg.norm(q))
    v = np.array([0.3, -0.2, -0.5])
    d = np.array([0.02, -0.01, 0.03])
    np.testing.assert_allclose(
        drift.believed_velocity_error(R, v, np.eye(3), d, 0.0),
        -np.linalg.norm(v) * R @ d,
        atol=1e-15,
    )
    A = np.eye(3) + 0.01 * rng.normal(size=(3, 3))
    np.testing.assert_allclose(
        drift.believed_velocity_error(R, v, A, np.zeros(3), 0.0),
        R @ (A - np.eye(3)) @ R.T @ v,
        atol=1e-15,
    )
    psi = 0.1
    Rz = np.array(
        [[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]]
    )
    np.testing.assert_allclose(
        drift.believed_velocity_error(R, v, np.eye(3), np.zeros(3), psi), Rz @ v - v, atol=1e-15
    )


def _fly(task_kwargs, seed=1, steps=None):
    env = suite.load("crazyflie", "land_calm_drift", task_kwargs)
    agent = make_agent("dslpid")
    seed_environment(env, seed)
    ts = env.reset()
    k = 0
    while not ts.last() and (steps is None or k < steps):
        ts = env.step(agent.act(ts.observation))
        k += 1
    return env


def test_pure_body_drift_accumulates_per_metre_flown():
    """Fails if the error of a pure body-drift airframe (no ranger) is not the integral of
    |v| R d along the true path (sampled at the 100 Hz inner rate: to 2 mm), i.e. not of the
    form the paper's basis represents.
    """
    d = (0.04, -0.03, 0.02)
    env = suite.load("crazyflie", "land_calm_drift", {"airframe": drift.Airframe.only_drift(d)})
    agent = make_agent("dslpid")
    seed_environment(env, 2)
    ts = env.reset()
    integral = np.zeros(3)
    while not ts.last():
        ts = env.step(agent.act(ts.observation))
        kin = env.physics.kinematics()
        integral += 0.02 * np.linalg.norm(kin.velocity_m_s) * kin.rotation @ np.asarray(d)
    err_true_minus_believed = -env.task.estimator.error_m
    assert np.linalg.norm(integral) > 0.05
    np.testing.assert_allclose(err_true_minus_believed, integral, atol=2e-3)


def test_believed_attitude_is_the_true_one_turned_by_the_yaw_error():
    """Fails if the believed quaternion, Euler angles and body rates are not those of
    Rz(psi_e) R with psi_e = yaw drift rate x time.
    """
    frame = dataclasses.replace(drift.Airframe.ideal(), yaw_drift_rad_s=0.05)
    env = _fly({"airframe": frame}, steps=60)
    est = env.task.estimator
    kin = env.physics.kinematics()
    psi = est.yaw_error_rad
    assert psi == pytest.approx(0.05 * est.time_s)
    Rz = np.array(
        [[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]]
    )
    np.testing.assert_allclose(quat_to_mat(est.quaternion), Rz @ kin.rotation, atol=1e-12)
    np.testing.assert_allclose(quat_to_euler(est.quaternion), est.euler_rad, atol=1e-12)
    np.testing.assert_allclose(
        est.angular_velocity_rad_s,
        kin.angular_velocity_rad_s + 0.05 * kin.rotation.T @ [0, 0, 1],
        atol=1e-12,
    )


def test_ranger_keeps_the_height_error_small():
    """Fails if the vertical belief error accumulates like the horizontal one despite the
    ranger (tau_z), or if without it it does not.
    """
    d = (0.05, 0.0, 0.05)
    with_ranger = _fly({"airframe": drift.Airframe.only_drift(d, height_time_constant_s=0.25)})
    without = _fly({"airframe": drift.Airframe.only_drift(d)})
    assert abs(with_ranger.task.estimator.error_m[2]) < 0.01
    assert abs(without.task.estimator.error_m[2]) > 0.03


def test_random_walk_depends_only_on_the_episode_seed():
    """Fails if the random-walk noise is not reproducible from the episode seed, or does not
    change with it.
    """
    frame = dataclasses.replace(drift.Airframe.ideal(), random_walk_m_sqrt_s=0.01)
    e1 = _fly({"airframe": frame}, seed=4, steps=30).task.estimator.error_m
    e2 = _fly({"airframe": frame}, seed=4, steps=30).task.estimator.error_m
    e3 = _fly({"airframe": frame}, seed=5, steps=30).task.estimator.error_m
    np.testing.assert_array_equal(e1, e2)
    assert np.linalg.norm(e1) > 0 and not np.allclose(e1, e3)


def test_default_airframes_miss_the_pad_by_several_centimetres():
    """Fails if the default airframes' drift is too small to matter: dslpid's landing on the
    drift tasks must miss by several centimetres more than with a perfect estimate.
    """
    agent = make_agent("dslpid")
    drifting, perfect = [], []
    calm = suite.load("crazyflie", "land_calm")
    for af in range(4):
        env = suite.load("crazyflie", "land_calm_drift", {"airframe": af})
        for seed in range(3):
            drifting.append(run_episode(env, agent, seed)["radial_error_m"])
            perfect.append(run_episode(calm, agent, seed)["radial_error_m"])
    assert np.mean(drifting) > np.mean(perfect) + 0.03


def test_bad_airframe_arguments_are_clear_errors():
    """Fails if a bad airframe, an airframe on a drift-free task, or an estimator on a drift
    task is accepted or reported without naming the argument.
    """
    with pytest.raises(suite.TaskArgumentError, match="airframe must be a whole number"):
        suite.load("crazyflie", "land_calm_drift", {"airframe": -1})
    with pytest.raises(suite.TaskArgumentError, match="'airframe'"):
        suite.load("crazyflie", "land_calm", {"airframe": 1})
    with pytest.raises(suite.TaskArgumentError, match="estimator"):
        suite.load("crazyflie", "land_calm_drift", {"estimator": object()})
    with pytest.raises(suite.TaskArgumentError, match="valid: random, params, variant, airframe"):
        suite.load("crazyflie", "land_calm_drift", {"wind": 3})
    with pytest.raises(ValueError, match="drift_per_m_body"):
        drift.Airframe(None, (0.0, float("nan"), 0.0), tuple(map(tuple, np.eye(3))), 0.0, 0.0)


def test_describe_records_the_airframe():
    """Fails if the estimator's description (what the eval JSON records) lacks the airframe id
    or its parameters.
    """
    env = suite.load("crazyflie", "land_light_drift", {"airframe": 7})
    desc = env.task.estimator.describe()
    assert desc["estimator"] == "drift" and desc["airframe"] == 7
    assert desc["airframe_parameters"] == drift.airframe(7).describe()
    assert (
        suite.load("crazyflie", "land_light_drift").task.estimator.describe()["airframe"]
        == drift.DEFAULT_AIRFRAME
    )
