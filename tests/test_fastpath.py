"""The fast path (C plugin + C DSLPID) against the plain references over whole episodes."""

from __future__ import annotations

import numpy as np
import pytest

import suite
from baselines import make_agent
from suite.dslpid import DSLPIDControl
from suite.dynamics.rotations import euler_to_quat
from suite.episode import seed_environment


def _trajectory(
    variant: str, task: str, seed: int, reference_controller: bool, params: str | None = None
):
    kwargs = {"variant": variant} if params is None else {"variant": variant, "params": params}
    env = suite.load("crazyflie", task, kwargs)
    if reference_controller:
        ctrl = None
    agent = make_agent("dslpid")
    seed_environment(env, seed)
    ts = env.reset()
    if reference_controller:
        ctrl = env.task.controller
        ctrl.compute = lambda *a: ctrl.compute_reference(*a)  # noqa: E731
    xs, energies, drags = [], [], []
    while not ts.last():
        ts = env.step(agent.act(ts.observation))
        xs.append(
            np.concatenate(
                [
                    env.physics.position(),
                    env.physics.velocity(),
                    env.physics.quaternion(),
                    env.physics.rotor_speeds(),
                ]
            )
        )
        drags.append(env.physics.drag_force())
        energies.append(env.physics.energy())
    return np.array(xs), np.array(drags), np.array(energies), env.task.metrics


@pytest.mark.parametrize("task,seed", [("land_extreme", 3), ("land_calm", 1)])
def test_full_physics_equals_reference_over_an_episode(task, seed):
    """Fails if the C plugin's forces (thrust, yaw torque, drag, wind, ground effect, energy)
    differ from the Python reference implementation anywhere along a whole landing."""
    fast = _trajectory("full", task, seed, reference_controller=False)
    ref = _trajectory("reference", task, seed, reference_controller=True)
    assert fast[3].outcome == ref[3].outcome == "landed"
    assert len(fast[0]) == len(ref[0])
    np.testing.assert_allclose(fast[0], ref[0], rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(fast[1], ref[1], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(fast[2], ref[2], rtol=1e-9)
    assert fast[3].radial_error_m == pytest.approx(ref[3].radial_error_m, abs=1e-7)
    assert np.abs(fast[1]).max() > 1e-4  # drag was really exercised


def test_cheeseman_ground_effect_equals_reference_over_a_landing(tmp_path):
    """Fails if the C plugin's Cheeseman-Bennett ground effect differs from the Python
    reference's anywhere along a whole landing (states, touchdown), or the landing never came
    within the rotor heights where the shape differs from Shi's."""
    from suite import params as params_lib

    text = (params_lib.PARAMS_DIR / "cf2x_pybullet.toml").read_text()
    path = tmp_path / "cheeseman.toml"
    path.write_text(
        text.replace('name = "cf2x_pybullet"', 'name = "cheeseman"').replace(
            "[ground_effect]\n", '[ground_effect]\nshape = "cheeseman"\n'
        )
    )
    assert params_lib.load(path).ge_shape == "cheeseman"
    fast = _trajectory("full", "land_calm", 1, False, str(path))
    ref = _trajectory("reference", "land_calm", 1, True, str(path))
    shi = _trajectory("full", "land_calm", 1, False)
    assert fast[3].outcome == ref[3].outcome == "landed"
    assert len(fast[0]) == len(ref[0])
    np.testing.assert_allclose(fast[0], ref[0], rtol=1e-7, atol=1e-7)
    assert fast[3].radial_error_m == pytest.approx(ref[3].radial_error_m, abs=1e-7)
    n = min(len(fast[0]), len(shi[0]))
    assert np.abs(fast[0][:n, :3] - shi[0][:n, :3]).max() > 1e-6  # the shape was flown


def test_dslpid_c_equals_numpy_reference(nominal, rng):
    """Fails if the C DSLPID differs from the numpy equations (outputs or integrator state)
    over many batched steps with random states, set-points and yaw."""
    n = 32
    a, b = DSLPIDControl(nominal, 0.02, n), DSLPIDControl(nominal, 0.02, n)
    for _ in range(50):
        pos = rng.normal(size=(n, 3))
        vel = rng.normal(size=(n, 3))
        tgt = pos + rng.uniform(-0.6, 0.6, (n, 3))
        q = euler_to_quat(rng.uniform(-0.8, 0.8, (n, 3)) * [1, 1, 4])
        yaw = rng.uniform(-3, 3, n)
        np.testing.assert_allclose(
            a.compute(pos, q, vel, tgt, yaw), b.compute_reference(pos, q, vel, tgt, yaw), rtol=1e-10
        )
    np.testing.assert_allclose(a.integral_pos, b.integral_pos, rtol=1e-12)
    np.testing.assert_allclose(a.integral_att, b.integral_att, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(a.last_rpy, b.last_rpy, rtol=1e-12)
