"""The MJCF model: names, cameras, no hidden drag, and every constant from the parameter set."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest

from suite import model as model_lib
from suite import params as params_lib

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def m(nominal):
    return model_lib.build_model(nominal)


def test_every_model_part_is_named(m):
    """Fails if a body, joint, geom, site, actuator or camera has no name (dm_control style)."""
    for objtype, count in [
        (mujoco.mjtObj.mjOBJ_BODY, m.nbody),
        (mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
        (mujoco.mjtObj.mjOBJ_GEOM, m.ngeom),
        (mujoco.mjtObj.mjOBJ_SITE, m.nsite),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu),
        (mujoco.mjtObj.mjOBJ_CAMERA, m.ncam),
    ]:
        start = 1 if objtype == mujoco.mjtObj.mjOBJ_BODY else 0  # the world body
        for i in range(start, count):
            assert mujoco.mj_id2name(m, objtype, i), f"unnamed {objtype.name} {i}"
    assert m.ncam >= 2
    for name in ("floor", "pad"):
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name) >= 0


def test_mujoco_fluid_model_is_off(m):
    """Fails if MuJoCo's own fluid drag is on: drag would be counted twice."""
    assert m.opt.density == 0.0 and m.opt.viscosity == 0.0
    assert not np.any(m.geom_fluid)


def test_constants_come_from_the_parameter_set(nominal):
    """Fails if the builder leaves a placeholder of cf2.xml or ignores a parameter."""
    p = dataclasses.replace(
        nominal,
        mass_kg=0.031,
        inertia_kg_m2=(2e-5, 2.1e-5, 3e-5),
        com_offset_m=(0.001, -0.002, 0.0),
        motor_tau_s=0.05,
        gravity_m_s2=9.81,
        thrust_scale=(1.0, 0.9, 1.0, 1.0),
    )
    m = model_lib.build_model(p)
    b = m.body(model_lib.BODY)
    assert b.mass[0] == pytest.approx(0.031)
    np.testing.assert_allclose(b.inertia, (2e-5, 2.1e-5, 3e-5))
    np.testing.assert_allclose(b.ipos, (0.001, -0.002, 0.0))
    np.testing.assert_allclose(m.opt.gravity, (0, 0, -9.81))
    kf, km = p.kf_n_s2_per_rad2, p.km_nm_s2_per_rad2
    for i, name in enumerate(model_lib.ROTORS):
        a = m.actuator(name)
        np.testing.assert_allclose(m.site(name).pos, p.rotor_positions_m[i])
        assert a.dynprm[0] == pytest.approx(0.05)
        assert a.gear[5] == pytest.approx(p.yaw_torque_sign[i] * km[i] / kf[i])
        assert a.ctrlrange[1] == pytest.approx(p.max_rotor_speed_rad_s)
    cfg = model_lib.plugin_config(p)
    assert [float(x) for x in cfg["kf"].split()] == pytest.approx(list(kf))


def test_motor_lag_off_means_instant_motors(nominal):
    """Fails if switching the motor_lag effect off keeps a time constant."""
    p = dataclasses.replace(nominal, motor_tau_s=0.07, effects=nominal.effects - {"motor_lag"})
    m = model_lib.build_model(p)
    assert all(m.actuator(n).dynprm[0] == 0.0 for n in model_lib.ROTORS)


def test_variants(nominal):
    """Fails if the bare variant keeps the plugin or the reference variant applies forces."""
    bare = model_lib.build_model(nominal, variant="bare")
    assert bare.nplugin == 0 and bare.na == 0
    ref = model_lib.build_model(nominal, variant="reference")
    d = mujoco.MjData(ref)
    d.qpos[2] = 1.0
    d.ctrl[:] = 2000.0
    d.act[:] = 2000.0
    mujoco.mj_forward(ref, d)
    assert np.all(d.actuator_force == 0) and np.all(d.qfrc_passive == 0)
    with pytest.raises(ValueError, match="unknown model variant"):
        model_lib.build_spec(nominal, variant="fast")


def test_resolved_xml_round_trips(nominal):
    """Fails if the exported MJCF does not compile back to the same physics constants
    (MuJoCo writes numbers with 6 significant digits)."""
    xml = model_lib.resolved_xml(nominal)
    m2 = mujoco.MjModel.from_xml_string(xml)
    m1 = model_lib.build_model(nominal)
    np.testing.assert_allclose(m2.body_mass, m1.body_mass, rtol=1e-5)
    np.testing.assert_allclose(m2.actuator_gear, m1.actuator_gear, rtol=1e-5)
    np.testing.assert_allclose(m2.actuator_ctrlrange, m1.actuator_ctrlrange, rtol=1e-5)
    assert m2.na == m1.na == 4


def test_shipped_parameter_sets_all_build():
    """Fails if a parameter set shipped in assets/ is not listed, or does not load and compile."""
    shipped = sorted(p.stem for p in (ROOT / "assets" / "crazyflie" / "params").glob("*.toml"))
    assert shipped and {"cf2x_pybullet", "nanobench-fitted"} <= set(shipped)
    assert sorted(params_lib.available()) == shipped
    for name in shipped:
        m = model_lib.build_model(params_lib.load(name))
        assert m.nplugin == 1 and m.nu == 4
