"""mujoco.batch with the crazyland plugin: every world equals its own single simulation."""

from __future__ import annotations

import mujoco
import numpy as np

import suite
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
