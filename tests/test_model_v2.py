"""Model version 2 (the plugin's closed-form rotor wrench) against model 1, and model 1 as the
default everywhere.

Model 2 computes the same forces as model 1 in another order (one wrench on the free body
instead of four site-transmission moment arms), so the two agree to floating-point rounding,
not bit for bit: the tolerances below are a few hundred ulps of each quantity.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import suite
from baselines import make_agent
from suite import crazyflie, plugin
from suite import model as model_lib
from suite.batched.batch import BatchPhysics, state_row
from suite.dynamics import wind as wind_lib
from suite.episode import run_episode

TRN, DYN = mujoco.mjtTrn, mujoco.mjtDyn


def _random_state(m, d, rng, height_m: float) -> None:
    """A tilted, moving, spinning drone at ``height_m`` with unequal rotor commands and speeds."""
    mujoco.mj_resetData(m, d)
    d.qpos[0:3] = [rng.uniform(-1, 1), rng.uniform(-1, 1), height_m]
    q = rng.normal(size=4) * [1.0, 0.2, 0.2, 0.5] + [3.0, 0, 0, 0]
    d.qpos[3:7] = q / np.linalg.norm(q)
    d.qvel[:] = rng.normal(size=6) * [0.5, 0.5, 0.5, 2.0, 2.0, 2.0]
    d.ctrl[:4] = rng.uniform(1500, 2600, size=4)
    d.act[:4] = rng.uniform(1500, 2600, size=4)


def test_model_1_is_the_default_and_unchanged(nominal):
    """Fails if the default model is not model 1 (four site transmissions with the yaw gear,
    the exact filter, no rotor_wrench in the plugin's configuration), if the tasks do not fly
    model 1, or if asking for model 1 explicitly builds anything else.
    """
    assert model_lib.DEFAULT_MODEL_VERSION == 1 and crazyflie.TASK_MODEL_VERSION == 1
    m = model_lib.build_model(nominal)
    ids = [m.actuator(n).id for n in model_lib.ROTORS]
    assert all(m.actuator_trntype[i] == TRN.mjTRN_SITE for i in ids)
    assert all(m.actuator_dyntype[i] == DYN.mjDYN_FILTEREXACT for i in ids)
    assert [m.actuator_gear[i, 2] for i in ids] == [1.0] * 4
    assert "rotor_wrench" not in model_lib.plugin_config(nominal)
    explicit = model_lib.build_spec(nominal, model_version=1).to_xml()
    assert explicit == model_lib.build_spec(nominal).to_xml()
    env = suite.load("crazyflie", "land_calm")
    assert env.physics.model_version == 1
    assert env.physics.model.actuator_trntype[0] == TRN.mjTRN_SITE


def test_model_2_structure(nominal):
    """Fails if model 2's rotor actuators keep a site transmission or a nonzero gear (then
    MuJoCo would build site Jacobians, or the thrust would count twice), if an instant motor is
    not the Euler filter with tau equal to the timestep, or if the transmission leaves any
    nonzero moment arm.
    """
    m = model_lib.build_model(nominal, timestep_s=0.002, model_version=2)
    root = m.joint(model_lib.ROOT_JOINT).id
    for name in model_lib.ROTORS:
        a = m.actuator(name)
        assert a.trntype[0] == TRN.mjTRN_JOINT and a.trnid[0] == root
        assert np.all(a.gear == 0)
        assert a.dyntype[0] == DYN.mjDYN_FILTER and a.dynprm[0] == 0.002
    d = mujoco.MjData(m)
    _random_state(m, d, np.random.default_rng(1), 1.0)
    mujoco.mj_forward(m, d)
    assert np.all(d.actuator_moment == 0) and np.all(d.qfrc_actuator == 0)


@pytest.mark.parametrize("height_m", [1.0, 0.03])  # free flight; ground effect at the clip
def test_model_2_applies_model_1s_forces(nominal, height_m):
    """Fails if model 2's generalized force (qfrc_passive, the rotor wrench included) differs
    from model 1's qfrc_actuator + qfrc_passive beyond rounding, or if the rotor forces,
    power, drag, wind or ground effect it reports or its gyro and accelerometer differ, in
    random tilted, spinning states with unequal rotors, in vortex wind, in the air and in
    ground effect.
    """
    rng = np.random.default_rng(7)
    vortices = wind_lib.sample(np.random.RandomState(3), 2.0)
    m1 = model_lib.build_model(nominal)
    m2 = model_lib.build_model(nominal, model_version=2)
    d1, d2 = mujoco.MjData(m1), mujoco.MjData(m2)
    for _ in range(20):
        _random_state(m1, d1, rng, height_m)
        for d in (d1, d2):
            s = d.plugin_state[m1.plugin_stateadr[0] :]
            plugin.write_wind(s, vortices, plugin.max_vortices(m1))
        for f in ("qpos", "qvel", "ctrl", "act"):
            getattr(d2, f)[:] = getattr(d1, f)
        mujoco.mj_forward(m1, d1)
        mujoco.mj_forward(m2, d2)
        f1 = d1.qfrc_actuator + d1.qfrc_passive
        np.testing.assert_allclose(d2.qfrc_passive, f1, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(d2.actuator_force, d1.actuator_force)
        np.testing.assert_array_equal(d2.plugin_state, d1.plugin_state)
        np.testing.assert_allclose(d2.sensordata, d1.sensordata, rtol=1e-12, atol=1e-12)
    assert np.any(d1.plugin_state[plugin.QS_GROUND : plugin.QS_GROUND + 3] != 0)


def test_model_2_motor_lag_and_euler_filter(nominal):
    """Fails if model 2 with a real motor lag (the exact filter, tau = 30 ms) steps differently
    from model 1 beyond rounding, or if the plugin's rotor speed under MuJoCo's Euler filter
    with another tau is not the activation MuJoCo integrates (actearly: the force of a step
    uses the activation at its end).
    """
    m1 = model_lib.build_model(nominal)
    m2 = model_lib.build_model(nominal, model_version=2)
    for m in (m1, m2):
        m.actuator_dyntype[:4] = DYN.mjDYN_FILTEREXACT
        m.actuator_dynprm[:4, 0] = 0.03
    d1, d2 = mujoco.MjData(m1), mujoco.MjData(m2)
    _random_state(m1, d1, np.random.default_rng(5), 1.0)
    for f in ("qpos", "qvel", "ctrl", "act"):
        getattr(d2, f)[:] = getattr(d1, f)
    mujoco.mj_step(m1, d1, 200)
    mujoco.mj_step(m2, d2, 200)
    np.testing.assert_allclose(d2.act, d1.act, rtol=1e-13)
    np.testing.assert_allclose(d2.qpos, d1.qpos, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(d2.qvel, d1.qvel, rtol=1e-10, atol=1e-11)

    m2.actuator_dyntype[:4] = DYN.mjDYN_FILTER
    m2.actuator_dynprm[:4, 0] = 0.01
    d = mujoco.MjData(m2)
    _random_state(m2, d, np.random.default_rng(6), 1.0)
    mujoco.mj_step(m2, d)
    kf = np.asarray(nominal.kf_n_s2_per_rad2)
    np.testing.assert_array_equal(d.actuator_force[:4], kf * (d.act[:4] * d.act[:4]))


def test_landings_on_model_1_and_model_2_agree():
    """Fails if a DSLPID landing in extreme vortex wind (down to floor contact) on model 2
    leaves model 1's trajectory by more than 1e-9 (position m, quaternion, rotor speeds relative)
    at any control step, takes another number of steps, ends differently, or lands at another
    radial error beyond 1e-9 m. Measured on this episode: 3e-16 m, 3e-15, 5e-14 (the 15-episode
    maxima are in docs/design.md).
    """
    trajs, recs = {}, {}
    for version in (1, 2):
        env = suite.load("crazyflie", "land_extreme", task_kwargs={"model_version": version})
        rows = []

        def observe(env, ts, action, rows=rows):  # noqa: ARG001
            d = env.physics.data
            rows.append(np.concatenate([d.qpos[:7], d.act[:4]]))

        recs[version] = run_episode(env, make_agent("dslpid"), 0, observer=observe)
        trajs[version] = np.array(rows)
    a, b = trajs[1], trajs[2]
    assert a.shape == b.shape
    assert recs[1]["outcome"] == recs[2]["outcome"] == "landed"
    assert np.abs(a[:, 0:7] - b[:, 0:7]).max() < 1e-9
    assert (np.abs(a[:, 7:] - b[:, 7:]) / np.abs(a[:, 7:]).clip(1.0)).max() < 1e-9
    assert abs(recs[1]["radial_error_m"] - recs[2]["radial_error_m"]) < 1e-9


def test_batch_of_model_2_equals_single_steps(nominal):
    """Fails if a batched world of model 2 (whose batch model drops rendering-only sites)
    differs from ``mj_step`` on the full model 2 bit for bit, e.g. because the batch model lost
    the rotor sites that model 2's plugin names.
    """
    physics = crazyflie.make_physics(nominal, model_version=2)
    with physics.reset_context():
        physics.data.qpos[2] = 0.5
        physics.data.qvel[:] = [0.2, -0.1, 0.3, 1.0, -0.5, 0.2]
        physics.set_rotor_commands([2100.0, 2000.0, 2200.0, 1900.0])
        physics.set_wind(wind_lib.sample(np.random.RandomState(2), 2.0))
    row = state_row(physics)
    b = BatchPhysics(nominal, 2, nthread=1, model_version=2)
    b.state[:] = row
    b.step(60)
    m, d = physics.model.ptr, physics.data.ptr
    mujoco.mj_step(m, d, 60)
    np.testing.assert_array_equal(b.state[0], state_row(physics))
    assert b.model_version == 2


def test_bad_model_versions_are_refused(nominal):
    """Fails if an unknown model version, model 2 with a variant it does not have, or a
    model 2 whose rotor actuators would carry the thrust a second time (nonzero gear) builds.
    """
    with pytest.raises(ValueError, match="unknown model version 3"):
        model_lib.build_spec(nominal, model_version=3)
    with pytest.raises(ValueError, match="only the 'full' variant"):
        model_lib.build_spec(nominal, variant="bare", model_version=2)
    spec = model_lib.build_spec(nominal, model_version=2)
    spec.actuator(model_lib.ROTORS[0]).gear = [0, 0, 1, 0, 0, 0]
    with pytest.raises(ValueError):
        spec.compile()


def test_perf_times_model_2_beside_model_1(nominal):
    """Fails if ``perf.batch_rates`` drops a key it reported before, does not time model 2's
    full physics, or reports model 2's ratios as anything but the ratios of the rates it
    measured against the same bare model (no thresholds: timings are not tested).
    """
    from leaderboard import perf

    r = perf.batch_rates(nominal, nworlds=4, nthread=1, steps=10, repeats=1)
    for k in ("bare", "full", "full_v2", "full_before"):
        assert r[f"batch_{k}_steps_per_s"] > 0 and r[f"batch_{k}_steps_per_cpu_s"] > 0
    assert r["batch_full_to_bare"] == r["batch_full_steps_per_s"] / r["batch_bare_steps_per_s"]
    assert r["batch_full_v2_to_bare"] == (
        r["batch_full_v2_steps_per_s"] / r["batch_bare_steps_per_s"]
    )
    assert r["batch_full_v2_to_full"] == (
        r["batch_full_v2_steps_per_s"] / r["batch_full_steps_per_s"]
    )
    assert len(r["batch_full_v2_runs"]) == 1


def test_rl_vector_env_flies_model_2_through_task_kwargs():
    """Fails if the Gymnasium vector env (through VectorLanding) ignores the ``model_version``
    task argument, or if its observations on model 2 leave model 1's beyond 1e-9 over 30 steps
    of a DSLPID-like constant action, or if a contradicting ``model_version`` is accepted.
    """
    from baselines.gymnasium_env import VectorLandingEnv
    from suite.batched.vector import VectorLanding

    obs = {}
    for version in (1, 2):
        env = VectorLandingEnv("land_extreme", num_envs=2, task_kwargs={"model_version": version})
        assert env.vec.batch.model_version == version
        o, _ = env.reset(seed=3)
        for _ in range(30):
            o, *_ = env.step(np.full((2, 3), -0.05))
        obs[version] = o
    for k in obs[1]:
        np.testing.assert_allclose(obs[2][k], obs[1][k], rtol=1e-9, atol=1e-9)
    with pytest.raises(ValueError, match="model_version"):
        VectorLanding("land_calm", 1, task_kwargs={"model_version": 1}, model_version=2)
