"""mujoco.batch with the crazyland plugin: every world equals its own single simulation."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest
from mujoco import batch as mj_batch

import suite
from suite import mjtimers
from suite.batched.batch import BatchPhysics, state_row
from suite.episode import seed_environment


def test_batch_worlds_equal_single_simulations(nominal):
    """Fails if a batch step differs, bit for bit, from mj_step on one MjData per world (wind,
    rotor forces and ground effect included), or if worlds leak into each other.
    """
    env = suite.load("crazyflie", "land_extreme")
    rows, datas = [], []
    for seed in range(6):
        seed_environment(env, seed)
        env.reset()
        env.physics.set_rotor_commands(env.physics.rotor_speeds() * (0.5 + 0.1 * seed))
        rows.append(state_row(env.physics))
        d = mujoco.MjData(env.physics.model.ptr)
        mujoco.mj_setState(env.physics.model.ptr, d, rows[-1], mujoco.mjtState.mjSTATE_INTEGRATION)
        datas.append(d)
    b = BatchPhysics(nominal, 6, nthread=2)
    b.set_rows(range(6), np.array(rows))
    for _ in range(80):
        b.step(10)
        for d in datas:
            mujoco.mj_step(env.physics.model.ptr, d, 10)
    for i, d in enumerate(datas):
        np.testing.assert_array_equal(b.qpos[i], d.qpos)
        np.testing.assert_array_equal(b.qvel[i], d.qvel)
        np.testing.assert_array_equal(b.plugin_state[i], d.plugin_state)
    assert len({tuple(b.qpos[i]) for i in range(6)}) == 6
    assert np.any(b.ncon > 0)  # some worlds reached the floor: contacts are exercised


def test_exact_savings_change_no_state(nominal):
    """Fails if the batch's savings (contact skipping, no sensors, the rendering-only elements
    and unused sites left out, the idle stages disabled, MuJoCo's profiler off) change any state
    bit, in the air or on the floor, against the batch with all of them off.
    """
    env = suite.load("crazyflie", "land_extreme")
    rows = []
    for seed in range(4):
        seed_environment(env, seed)
        env.reset()
        env.physics.set_rotor_commands(env.physics.rotor_speeds() * (0.4 + 0.2 * seed))
        rows.append(state_row(env.physics))
    fast = BatchPhysics(nominal, 4, nthread=2)
    plain = BatchPhysics(
        nominal,
        4,
        nthread=2,
        skip_contacts_in_air=False,
        sensors=True,
        visuals=True,
        skip_idle_stages=False,
        timers=True,
    )
    for b in (fast, plain):
        b.set_rows(range(4), np.array(rows))
    for _ in range(60):
        fast.step(10)
        plain.step(10)
    np.testing.assert_array_equal(fast.state, plain.state)
    assert np.any(fast.ncon > 0) and fast._in_air.any()  # both models were used


def test_idle_stage_flags_follow_the_model(nominal):
    """Fails if the dampers are disabled on a model with joint damping, if the constraint stage
    is disabled with a joint limit present, or if the crazyland model gets neither saving.
    """
    from suite.batched.batch import idle_stage_flags, physics_model

    bit = mujoco.mjtDisableBit
    m = physics_model(nominal)
    every, air = idle_stage_flags(m)
    assert every & bit.mjDSBL_DAMPER and air & bit.mjDSBL_CONSTRAINT
    damped = copy.copy(m)
    damped.dof_damping[0] = 0.1
    assert not idle_stage_flags(damped)[0] & bit.mjDSBL_DAMPER
    limited = copy.copy(m)
    limited.jnt_limited[0] = 1
    assert not idle_stage_flags(limited)[1] & bit.mjDSBL_CONSTRAINT


def test_timer_callback_off_during_a_step_and_restored(nominal):
    """Fails if MuJoCo's profiler callback (mjcb_time) is still installed while the batch steps,
    if it is not put back after a call, normal or raising, or if nested blocks (what batches
    stepping from two threads give) put it back before the last one ends.
    """
    slot = mjtimers.timer_callback()
    before = slot.value
    assert before is not None  # the Python bindings install one
    b = BatchPhysics(nominal, 2, nthread=1)
    b.step(5)
    assert slot.value == before
    seen = []

    def failing_step(**kwargs):
        seen.append(slot.value)
        raise mj_batch.SimulationError(np.array([0]), "raised in the test")

    b.batch.step = failing_step
    with pytest.raises(mj_batch.SimulationError):
        b.step(5)
    assert seen == [None] and slot.value == before
    with mjtimers.OFF:  # nested blocks (as when batches step from two threads): the last restores
        with mjtimers.OFF:
            pass
        assert slot.value is None
    assert slot.value == before


def test_one_world_steps_without_the_profiler(nominal):
    """Fails if the dm_control Physics still has MuJoCo's profiler callback installed while it
    steps (its firmware hook runs inside the step), or does not put it back afterwards.
    """
    env = suite.load("crazyflie", "land_calm")
    env.reset()
    physics = env.physics
    slot = mjtimers.timer_callback()
    before = slot.value
    seen = []
    firmware = physics.inner_loop

    def watching_firmware(p, first):
        seen.append(slot.value)
        firmware(p, first)

    physics.inner_loop = watching_firmware
    env.step(env.action_spec().generate_value())
    assert seen and all(v is None for v in seen)
    assert slot.value == before
