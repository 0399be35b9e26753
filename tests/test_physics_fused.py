"""The fused control step (firmware ticks in C, suite._quadrotor.control_step) against the
Python inner loop, and the one-world step's C state save and snapshot."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import suite
from baselines import make_agent
from suite import _quadrotor
from suite import model as model_lib
from suite import plugin as qs
from suite.episode import seed_environment
from suite.physics import Kinematics


def _python_loop(env) -> None:
    """Wraps the task's inner loop, so that the step runs it from Python."""
    hook = env.physics.inner_loop
    env.physics.inner_loop = lambda physics, first: hook(physics, first)


def _state(env, ts) -> list[np.ndarray]:
    p, t = env.physics, env.task
    ctl = t.controller
    obs = [np.asarray(ts.observation[k], dtype=float) for k in sorted(ts.observation)]
    return [
        *obs,
        np.array([ts.reward if ts.reward is not None else np.nan, float(t.motors_cut)]),
        p.data.qpos.copy(),
        p.data.qvel.copy(),
        p.data.act.copy(),
        p.data.ctrl.copy(),
        ctl.integral_pos.copy(),
        ctl.integral_att.copy(),
        ctl.last_rpy.copy(),
    ]


def _fly(task: str, seed: int, fused: bool, push_nan_at: int | None = None):
    env = suite.load("crazyflie", task)
    agent = make_agent("dslpid")
    seed_environment(env, seed)
    ts = env.reset()
    agent.reset(ts.observation)
    if not fused:
        _python_loop(env)
    states, ticks, k = [_state(env, ts)], [], 0
    while not ts.last():
        if k == push_nan_at:
            env.physics.data.qvel[0] = np.nan
        ts = env.step(agent.act(ts.observation))
        ticks.append(env.task._fw[_quadrotor.FW_TICKS])  # noqa: SLF001 - which path ran
        states.append(_state(env, ts))
        k += 1
    return states, ticks, env.task.metrics, env.task.motors_cut


@pytest.mark.parametrize("task,seed", [("land_calm", 1), ("land_extreme", 3)])
def test_fused_step_equals_the_python_inner_loop(task, seed):
    """Fails if the fused C step is not taken by default, or if any observation, reward, motor
    cut-off flag, MuJoCo state, rotor command or DSLPID integrator along a whole landing (motors
    cut at the end) differs from the Python inner loop's, bit for bit."""
    fused, fused_ticks, fused_metrics, fused_cut = _fly(task, seed, fused=True)
    plain, plain_ticks, plain_metrics, plain_cut = _fly(task, seed, fused=False)
    assert set(fused_ticks) == {1.0} and set(plain_ticks) == {0.0}
    assert fused_metrics.outcome == plain_metrics.outcome == "landed"
    assert fused_metrics == plain_metrics and fused_cut and plain_cut
    assert len(fused) == len(plain)
    for a, b in zip(fused, plain, strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


def test_fused_divergence_leaves_the_python_loops_belief():
    """Fails if a state pushed to NaN mid-episode ends otherwise on the fused step than on the
    Python inner loop: outcome, reason, restored state, or the last observation (the belief of
    the step's last tick)."""
    fused, _, fm, _ = _fly("land_strong", 2, fused=True, push_nan_at=5)
    plain, _, pm, _ = _fly("land_strong", 2, fused=False, push_nan_at=5)
    assert fm.outcome == pm.outcome == "diverged" and fm == pm
    assert len(fused) == len(plain) == 7
    for a, b in zip(fused, plain, strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


def test_fused_step_only_where_it_stands_for_the_inner_loop():
    """Fails if the fused step runs with a replaced controller or estimator method, a drifting
    estimator or a physics with its own substeps (the reference forces), or does not run by
    default."""
    from suite.reference import ReferencePhysics

    env = suite.load("crazyflie", "land_calm")
    env.reset()
    assert env.task._fused_args() is not None  # noqa: SLF001
    ctl = env.task.controller
    ctl.compute = lambda *a: ctl.compute_reference(*a)
    assert env.task._fused_args() is None  # noqa: SLF001
    env = suite.load("crazyflie", "land_calm")
    env.reset()
    env.task.estimator.update = lambda truth, dt_s: None
    assert env.task._fused_args() is None  # noqa: SLF001
    drift = suite.load("crazyflie", "land_calm_drift")
    drift.reset()
    assert drift.task._fused_args() is None  # noqa: SLF001
    ref = suite.load("crazyflie", "land_calm", {"variant": "reference"})
    assert isinstance(ref.physics, ReferencePhysics) and not ref.physics._can_fuse  # noqa: SLF001


def test_step_saves_what_mj_getstate_saves_and_restores_it():
    """Fails if the state saved after a fine step (fused or not) is not mj_getState's
    integration state, or marking divergence does not put that state back (all of it but the
    plugin's diagnostics of the last substep, which the restore's mj_forward recomputes)."""
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    for fused in (True, False):
        env = suite.load("crazyflie", "land_extreme")
        seed_environment(env, 4)
        env.reset()
        if not fused:
            _python_loop(env)
        p = env.physics
        m, d = p.model.ptr, p.data.ptr
        for _ in range(3):
            env.step(np.array([0.1, -0.2, -0.3]))
        want = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, want, spec)
        np.testing.assert_array_equal(p._saved, want)  # noqa: SLF001
        fields = [d.qpos, d.qvel, d.act, d.ctrl, d.qacc_warmstart, d.plugin_state[qs.QS_STEADY :]]
        before = [f.copy() for f in fields]
        for f in fields:
            f[:] = 5.0
        p.mark_diverged("test")
        for f, b in zip(fields, before, strict=True):
            np.testing.assert_array_equal(f, b)


def test_snapshot_equals_the_batched_kinematics():
    """Fails if Physics.kinematics differs from the batched C snapshot (with qpos[3:7] and
    qvel[3:6] as the quaternion and angular velocity), or if its arrays share memory with
    another snapshot's or with MuJoCo's state."""
    env = suite.load("crazyflie", "land_extreme")
    seed_environment(env, 5)
    env.reset()
    for _ in range(4):
        env.step(np.array([0.3, 0.1, -0.2]))
    p = env.physics
    k = p.kinematics()
    pos, vel, rot, eul, tilt = np.empty(3), np.empty(3), np.empty((3, 3)), np.empty(3), np.empty(1)
    q, v = p.data.qpos[:7].copy(), p.data.qvel[:6].copy()
    com = np.ascontiguousarray(p.model.body_ipos[p.model.name2id(model_lib.BODY, "body")])
    _quadrotor.kinematics(1, q, v, com, pos, vel, rot, eul, tilt)
    want = Kinematics(pos, vel, q[3:7], rot, eul, v[3:6], float(tilt[0]))
    assert isinstance(k, Kinematics) and k.rotation.shape == (3, 3)
    for got, ref in zip(k, want, strict=True):
        np.testing.assert_array_equal(got, ref)
    other = p.kinematics()
    for a in k[:6]:
        assert not np.shares_memory(a, p.data.qpos) and not np.shares_memory(a, p.data.qvel)
        assert all(not np.shares_memory(a, b) for b in other[:6])


def test_fused_step_runs_without_the_profiler_and_puts_it_back():
    """Fails if MuJoCo's profiler clock fills MjData.timer during a fused step, if the step
    leaves mjcb_time other than it found it, or if an open mjtimers.OFF block around the
    step is closed by it."""
    from suite import mjtimers

    env = suite.load("crazyflie", "land_calm")
    env.reset()
    d = env.physics.data
    slot = mjtimers.timer_callback()
    before = slot.value
    assert before is not None
    step_timer = d.timer[int(mujoco.mjtTimer.mjTIMER_STEP)]
    step_timer.duration, step_timer.number = 0.0, 0
    env.step(np.zeros(3))
    assert env.task._fw[_quadrotor.FW_TICKS] == 1.0  # noqa: SLF001 - the fused step ran
    assert step_timer.number == 10 and step_timer.duration == 0.0
    assert slot.value == before
    with mjtimers.OFF:
        env.step(np.zeros(3))
        assert slot.value is None
    assert slot.value == before
    mujoco.mj_step(env.physics.model.ptr, d.ptr)
    assert step_timer.duration > 0.0  # the clock is back
