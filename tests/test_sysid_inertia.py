"""Yaw inertia through ``crazyland sysid``: identified when the flights turn about z while
they roll and pitch (the gyroscopic coupling), kept when they do not.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from suite import params as params_lib
from suite.dynamics.rotations import quat_to_mat
from suite.flightlog.log import make
from suite.sysid import SysidConfig, paramset, simreplay, validate

NOMINAL = Path(params_lib.PARAMS_DIR) / "cf2x_pybullet.toml"


def excitation_flight(p: params_lib.ParameterSet, seed: int, duration_s: float = 2.0):
    """A system-identification flight of the simulator of ``p``: from a level hover 1 m up,
    rotor commands of a stabilising attitude and yaw-rate loop plus seeded sinusoids on roll,
    pitch and yaw rate (about 3 rad/s), logged at 100 Hz like a simulated log (the command
    held over each interval).
    """
    dt = 0.01
    rng = np.random.default_rng(seed)
    sim = simreplay.Simulator(p, dt)
    hover = p.hover_rotor_speed_rad_s
    pos = np.asarray(p.rotor_positions_m, dtype=float)
    roll_mix, pitch_mix = np.sign(pos[:, 1]), -np.sign(pos[:, 0])
    yaw_mix = np.asarray(p.yaw_torque_sign, dtype=float)
    yaw0 = rng.uniform(-np.pi, np.pi)
    q0 = np.array([np.cos(yaw0 / 2), 0.0, 0.0, np.sin(yaw0 / 2)])
    sim.set_state(np.array([0.0, 0.0, 1.0]), np.zeros(3), q0, np.zeros(3), np.full(4, hover))
    f = rng.uniform(0.8, 2.0, 3)
    ph = rng.uniform(0, 2 * np.pi, 3)
    rows = []
    for k in range(int(duration_s / dt)):
        t = k * dt
        d = sim.d
        q = np.array(d.qpos[3:7])
        R = quat_to_mat(q[None])[0]
        w = np.array(d.qvel[3:6])
        p_com = sim.com()
        v_com = np.array(d.qvel[0:3]) + np.cross(R @ w, R @ sim.com_body)
        roll, pitch = np.arctan2(R[2, 1], R[2, 2]), np.arcsin(-R[2, 0])
        a_roll = -0.09 * roll - 0.013 * w[0] + 0.01 * np.sin(2 * np.pi * f[0] * t + ph[0])
        a_pitch = -0.09 * pitch - 0.013 * w[1] + 0.01 * np.sin(2 * np.pi * f[1] * t + ph[1])
        a_yaw = 0.016 * (3.0 * np.sin(2 * np.pi * f[2] * t + ph[2]) - w[2])
        a_z = 0.3 * (1.0 - p_com[2]) - 0.2 * v_com[2]
        omega = hover * (1 + a_z + roll_mix * a_roll + pitch_mix * a_pitch + yaw_mix * a_yaw)
        rows.append(np.r_[t, p_com, q, v_com, w, omega / params_lib.RPM_TO_RAD_S])
        sim.step(omega, dt)
    data = np.array(rows)
    names = "t px py pz qw qx qy qz vx vy vz wx wy wz rpm1 rpm2 rpm3 rpm4".split()
    meta = {
        "flight_id": f"excitation-{seed}",
        "origin": "simulated",
        "vehicle": {"mass_kg": p.mass_kg, "params": p.name},
        "rest_pz_m": sim.physics.rest_height(),
    }
    return make({n: data[:, i] for i, n in enumerate(names)}, meta, where=meta["flight_id"])


def test_yaw_inertia_round_trip(tmp_path):
    """Fails if, on excitation flights of a set whose I_zz is 2.7e-5 kg m^2 (the set under
    test: 2.17e-5), sysid does not report I_zz / I_xx as moved (1.929 within 2 %), or the
    written set does not carry I_zz within 2 % with km unchanged (the yaw channel gives km /
    I_zz only: km follows the written I_zz), or the identified set does not replay the held-out
    flights through the simulator at least 2 times closer than the given set (I_zz hardly moves
    the centre of mass: 0.26 mm given).
    """
    text = NOMINAL.read_text().replace('name = "cf2x_pybullet"', 'name = "izz-truth"')
    text, n = re.subn(
        r"^inertia_kg_m2 = .*$", "inertia_kg_m2 = [1.4e-5, 1.4e-5, 2.7e-5]", text, flags=re.M
    )
    assert n == 1
    (tmp_path / "izz-truth.toml").write_text(text)
    truth = params_lib.load(tmp_path / "izz-truth.toml")
    logs = [excitation_flight(truth, seed) for seed in range(6)]
    assert max(np.max(np.abs(g.columns["wz"])) for g in logs) > 2.0
    v = validate.validate(logs, "cf2x_pybullet", SysidConfig(bootstrap=30), holdout_fraction=0.25)
    result, r = v.result, v.result.report
    moved = {(m["term"], m["param"]): m for m in r["declared_moved"]}
    assert moved[("yaw_inertia", "izz_over_ixx")]["fitted"] == pytest.approx(2.7 / 1.4, rel=0.02)
    assert r["declared_support"]["yaw_inertia.izz_over_ixx"] > 100
    p = params_lib.load(paramset.write(result, tmp_path / "izz-fit.toml", command="test"))
    nominal = params_lib.load()
    assert p.inertia_kg_m2[2] == pytest.approx(2.7e-5, rel=0.02)
    assert p.km_nm_per_rpm2 == pytest.approx(nominal.km_nm_per_rpm2, rel=0.02)
    val = r["validation"]
    assert val["simulator_identified"] < 0.5 * val["simulator_given"]
