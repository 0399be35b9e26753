"""Every parameter a set can hold is flown: the firmware's motor map, the battery, and round
trips (the simulator flies a set with an effect, ``crazyland sysid`` recovers it, and the
recovered set flies the same flights again).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import suite
from baselines.dslpid import StraightToTarget
from suite import params as params_lib
from suite.dslpid import DSLPIDControl, DSLPIDGains
from suite.flightlog import simulated
from suite.sysid import SysidConfig, identify, paramset

NOMINAL = Path(params_lib.PARAMS_DIR) / "cf2x_pybullet.toml"
FLIGHTS = 8
CFG = SysidConfig(bootstrap=60)


def variant(tmp: Path, name: str, changes: dict[str, str], extra: str = "") -> str:
    """A copy of the nominal set with lines changed (pattern -> replacement) and text added."""
    text = NOMINAL.read_text().replace('name = "cf2x_pybullet"', f'name = "{name}"')
    for pattern, replacement in changes.items():
        text, n = re.subn(pattern, replacement, text, flags=re.M)
        assert n == 1, pattern
    path = tmp / f"{name}.toml"
    path.write_text(text + extra)
    return str(path)


def fly_many(params: str | None, n: int = FLIGHTS):
    return [
        simulated.fly(StraightToTarget(), "land_calm", seed, params=params) for seed in range(n)
    ]


def position_rms_m(logs_a, logs_b) -> float:
    """RMS distance between the positions of two sets of flights of the same seeds (m), over
    the common length of each pair."""
    sq = []
    for a, b in zip(logs_a, logs_b, strict=True):
        n = min(len(a), len(b))
        sq.append(np.sum((a.position_m[:n] - b.position_m[:n]) ** 2, axis=1))
    return float(np.sqrt(np.mean(np.concatenate(sq))))


@pytest.fixture(scope="module")
def tmp_params(tmp_path_factory):
    return tmp_path_factory.mktemp("params")


@pytest.fixture(scope="module")
def nominal_flights():
    return fly_many(None)


# ---- the firmware flies the set's motor map --------------------------------------------


def test_default_set_keeps_the_gym_pybullet_drones_firmware():
    """Fails if the nominal set (no [motor_map]) changes the firmware's PWM line or limits, or
    its rotor-speed limit (the protocol's records depend on both)."""
    p = params_lib.load()
    assert DSLPIDControl(p, 0.01).gains == DSLPIDGains()
    assert p.max_rotor_speed_rad_s / params_lib.RPM_TO_RAD_S == pytest.approx(21702.6, abs=0.1)
    assert p.hover_margin == pytest.approx(2.25)


def test_firmware_takes_the_motor_map_and_pwm_limits_from_the_set():
    """Fails if the identified set's PWM-to-rpm line or PWM limits are not the firmware's, or
    the simulator's rotor-speed limit is not the map at full PWM."""
    p = params_lib.load("nanobench-fitted")
    g = DSLPIDControl(p, 0.01).gains
    assert g.pwm2rpm_const == p.motor_map["rpm_const"]
    assert g.pwm2rpm_scale == p.motor_map["rpm_per_pwm"]
    assert (g.pwm_min, g.pwm_max) == p.pwm_limits == (20000.0, 65535.0)
    rpm_max = p.motor_map["rpm_const"] + p.motor_map["rpm_per_pwm"] * 65535.0
    assert p.max_rotor_speed_rad_s == pytest.approx(rpm_max * params_lib.RPM_TO_RAD_S)
    m = suite.load("crazyflie", "land_calm", task_kwargs={"params": p.source}).physics.model
    assert m.actuator_ctrlrange[:, 1] == pytest.approx(p.max_rotor_speed_rad_s)


def test_identified_nanobench_set_has_a_hover_margin():
    """Fails if full throttle of the identified set does not lift at least 1.3 times its weight
    (gym-pybullet-drones' line topped out at 0.97 times it)."""
    p = params_lib.load("nanobench-fitted")
    assert p.hover_margin >= 1.3
    old = DSLPIDGains()
    old_rpm = old.pwm2rpm_const + old.pwm2rpm_scale * old.pwm_max
    old_margin = 4 * p.kf_n_per_rpm2 * old_rpm**2 / p.weight_n
    assert old_margin < 1.0


def test_identified_nanobench_set_lands():
    """Fails if DSLPID does not land every one of 10 land_calm episodes with the identified
    set (crazyland eval over 100 episodes: 100 %)."""
    logs = fly_many("nanobench-fitted", 10)
    assert [g.meta["outcome"] for g in logs] == ["landed"] * 10


def test_motor_map_limits_are_checked(tmp_params):
    """Fails if a PWM minimum at or above the maximum loads."""
    bad = variant(
        tmp_params,
        "bad-pwm",
        {},
        "\n[motor_map]\nrpm_const = 4070.3\nrpm_per_pwm = 0.2685\npwm_min = 60000.0\n"
        "pwm_max = 50000.0\n",
    )
    with pytest.raises(params_lib.ParameterError, match="pwm_min"):
        params_lib.load(bad)


# ---- the battery ----------------------------------------------------------------------

BATTERY = (
    "\n[motor_map]\nrpm_const = 4070.3\nrpm_per_pwm = 0.2685\nthrust_per_volt = 0.43\n"
    "vbat_ref_v = 3.5\n\n[battery]\nv_start_v = 4.14\ndrain_v_per_s = 0.05\n"
    "sag_v_per_load = 0.84\n"
)


@pytest.fixture(scope="module")
def battery_set(tmp_params):
    return variant(
        tmp_params, "battery", {r"^motor_lag = true": "motor_lag = true\nbattery = true"}, BATTERY
    )


def test_battery_sags_and_thrust_follows(battery_set):
    """Fails if the simulated voltage under load is not v_start - drain t - sag load, or the
    rotors do not carry the motor map's voltage term on their thrust."""
    env = suite.load("crazyflie", "land_calm", task_kwargs={"random": 0, "params": battery_set})
    p = env.physics.params
    ts = env.reset()
    for _ in range(50):
        ts = env.step(-0.5 * ts.observation["position"])
    ph = env.physics
    omega = ph.rotor_speeds()
    load = float(np.sum(omega**2) / (4 * p.max_rotor_speed_rad_s**2))
    t_substep = ph.time() - ph.model.opt.timestep  # the last substep's start
    v = 4.14 - 0.05 * t_substep - 0.84 * load
    assert ph.battery_voltage() == pytest.approx(v, abs=1e-9)
    thrust = ph.data.actuator_force.copy()
    gain = 1 + 0.43 * (v - 3.5)
    np.testing.assert_allclose(thrust, np.asarray(p.kf_n_s2_per_rad2) * omega**2 * gain)
    assert np.isnan(suite.load("crazyflie", "land_calm").physics.battery_voltage())


def test_simulated_logs_record_the_battery_voltage(battery_set):
    """Fails if a flight of a set with the battery effect has no ``vbat`` column, its values
    are not the simulator's sagging voltage (between 3 and 4.2 V, falling on average), or a
    flight without the effect has one."""
    log = simulated.fly(StraightToTarget(), "land_calm", 0, params=battery_set)
    vbat = log.columns["vbat"]
    assert np.all((vbat > 3.0) & (vbat < 4.2))
    assert vbat[-1] < vbat[1]
    assert "vbat" not in simulated.fly(StraightToTarget(), "land_calm", 0).columns


def test_simulated_log_of_a_battery_set_is_a_pwm_log(battery_set, tmp_path):
    """Fails if a flight of a battery set does not log PWM commands with vbat (and no rotor
    speeds) by default, the commands are not the firmware's motor map inverted (within its
    PWM limits, 0 once the motors are cut), the log does not load back through the strict
    loader as a PWM log, or ``inputs="pwm"`` is accepted for a set without a battery."""
    from suite import flightlog

    log = simulated.fly(StraightToTarget(), "land_calm", 0, params=battery_set)
    assert log.input_kind == "pwm" and log.meta["inputs"] == "pwm"
    assert not any(f"rpm{i}" in log.columns for i in range(1, 5))
    pwm, cmd = log.pwm, np.column_stack([log.extras[f"rpm_command{i}"] for i in range(1, 5)])
    on = cmd > 0
    assert on.any() and (~on).any()  # flown, then cut at touchdown
    np.testing.assert_allclose(4070.3 + 0.2685 * pwm[on], cmd[on], rtol=1e-12)
    assert np.all((pwm[on] > 20000.0 - 1e-6) & (pwm[on] < 65535.0 + 1e-6))
    assert np.all(pwm[~on] == 0)
    path = tmp_path / "battery.parquet"
    flightlog.write(log, path)
    back = flightlog.load(path)
    assert back.input_kind == "pwm"
    np.testing.assert_array_equal(back.pwm, pwm)
    np.testing.assert_array_equal(back["vbat"], log["vbat"])
    rpm_log = simulated.fly(StraightToTarget(), "land_calm", 0, params=battery_set, inputs="rpm")
    assert rpm_log.input_kind == "rpm" and "vbat" in rpm_log.columns
    np.testing.assert_array_equal(rpm_log.position_m, log.position_m)
    with pytest.raises(ValueError, match="battery"):
        simulated.fly(StraightToTarget(), "land_calm", 0, inputs="pwm")


def test_battery_needs_its_section_and_the_voltage_term(tmp_params):
    """Fails if the battery effect loads without [battery], or [battery] without the motor
    map's thrust_per_volt."""
    on = {r"^motor_lag = true": "motor_lag = true\nbattery = true"}
    with pytest.raises(params_lib.ParameterError, match="together"):
        params_lib.load(variant(tmp_params, "bat-a", on))
    no_term = BATTERY.replace("thrust_per_volt = 0.43\n", "")
    with pytest.raises(params_lib.ParameterError, match="thrust_per_volt"):
        params_lib.load(variant(tmp_params, "bat-b", on, no_term))


# ---- round trips: fly an effect, identify it, fly the identified set --------------------


def round_trip(truth: str, blind: str, tmp: Path, name: str, nominal_flights, undeclared=()):
    """Flies ``truth``, identifies against ``blind``, writes and flies the identified set;
    returns the report, the identified set, and the position RMS (m) of the blind and of the
    identified set's flights against the truth's. The vehicle fields named in ``undeclared``
    are dropped from the logs' metadata (the logs do not know them)."""
    logs = fly_many(truth)
    for g in logs:
        for key in undeclared:
            g.meta["vehicle"][key] = None
    result = identify(logs, blind, CFG)
    path = tmp / f"{name}.toml"
    paramset.write(result, path, command="test")
    again = fly_many(str(path))
    blind_logs = nominal_flights if blind == "cf2x_pybullet" else fly_many(blind)
    return (
        result.report,
        params_lib.load(path),
        position_rms_m(blind_logs, logs),
        (position_rms_m(again, logs)),
    )


def test_payload_round_trip(tmp_params, nominal_flights):
    """Fails if a 4 g payload (mass 0.031 kg flown, undeclared in the logs, 0.027 kg in the
    set) does not come back as the declared thrust scale moved to 0.871 +- 0.01 (the finding
    "mass or thrust: -13 %"), written as a mass within 2 % with no effect added, or the
    identified set's flights are not at least 2 times closer to the truth's than the declared
    set's."""
    truth = variant(tmp_params, "payload", {r"^mass_kg = 0.027": "mass_kg = 0.031"})
    r, p, before, after = round_trip(
        truth, "cf2x_pybullet", tmp_params, "payload-fit", nominal_flights, undeclared=("mass_kg",)
    )
    assert r["declared_fit"]["thrust"]["params"]["thrust_scale"] == pytest.approx(0.871, abs=0.01)
    moved = {(m["term"], m["param"]): m for m in r["declared_moved"]}
    assert moved[("thrust", "thrust_scale")]["finding"] == "mass or thrust: -13 %"
    assert r["effects_added"] == []
    assert p.mass_kg == pytest.approx(0.031, rel=0.02)
    # roll, pitch and yaw: the torques over the inertia are unchanged by the payload
    nominal = params_lib.load()
    assert p.inertia_kg_m2[:2] == pytest.approx(nominal.inertia_kg_m2[:2], rel=0.01)
    yaw = p.km_nm_per_rpm2 / p.inertia_kg_m2[2]
    assert yaw == pytest.approx(nominal.km_nm_per_rpm2 / nominal.inertia_kg_m2[2], rel=0.01)
    assert after < before / 2


KM_FIRMWARE = 0.005964552 * 3.16e-10  # the Crazyflie firmware's thrustToTorque times kf

#: effect -> (lines changed in the nominal set, check of the identified set, required ratio of
#: the identified set's position RMS to the declared set's against the truth's flights)
ROUND_TRIPS = {
    "yaw_torque": (
        {r"^km_nm_per_rpm2 = .*$": f"km_nm_per_rpm2 = {KM_FIRMWARE!r}"},
        lambda p: p.km_nm_per_rpm2 == pytest.approx(KM_FIRMWARE, rel=0.05),
        1.0,  # yaw barely moves the position (0.7 mm before)
    ),
    "motor_asymmetry": (
        {r"^thrust_scale = \[1.0, 1.0, 1.0, 1.0\]": "thrust_scale = [0.9, 1.0, 1.0, 1.0]"},
        lambda p: p.thrust_scale == pytest.approx((0.9, 1.0, 1.0, 1.0), abs=0.02),
        1 / 3,
    ),
    "steady_wind": (
        {r"^steady_m_s = \[0.0, 0.0, 0.0\]": "steady_m_s = [0.0, 0.8, 0.0]"},
        lambda p: p.steady_wind_m_s == pytest.approx((0.0, 0.8, 0.0), abs=0.05),
        1 / 3,
    ),
    "com_offset": (
        {r"^com_offset_m = \[0.0, 0.0, 0.0\]": "com_offset_m = [0.001, -0.0005, 0.0]"},
        lambda p: p.com_offset_m == pytest.approx((0.001, -0.0005, 0.0), abs=1e-4),
        1 / 3,
    ),
    "motor_lag": (
        {r"^motor_tau_s = 0.0": "motor_tau_s = 0.03"},
        lambda p: p.motor_tau_s == pytest.approx(0.03, abs=0.003),
        0.4,  # 0.34 measured since the yaw reaction has its own scale (0.12 before)
    ),
    "inertia": (
        {r"^inertia_kg_m2 = .*$": "inertia_kg_m2 = [2.1e-5, 2.1e-5, 3.2e-5]"},
        # roll and pitch through the torque scale; yaw inertia is not identified
        lambda p: p.inertia_kg_m2[:2] == pytest.approx((2.1e-5, 2.1e-5), rel=0.02),
        1 / 3,
    ),
}


@pytest.mark.parametrize("effect", sorted(ROUND_TRIPS))
def test_round_trip(effect, tmp_params, nominal_flights):
    """Fails if the simulator's flights of a set with one effect, identified against the
    nominal set, do not give back the effect's parameters (see ROUND_TRIPS for the
    tolerances), or the identified set does not fly the same seeds closer to the truth's
    flights than the nominal set by the case's ratio."""
    changes, check, ratio = ROUND_TRIPS[effect]
    truth = variant(tmp_params, f"rt-{effect}", changes)
    r, p, before, after = round_trip(
        truth, "cf2x_pybullet", tmp_params, f"rt-{effect}-fit", nominal_flights
    )
    assert check(p), (effect, r["effects_added"])
    assert after < ratio * before, (before, after)


# ---- which simulator is which -----------------------------------------------------------


def _passive_force_n(name: str) -> tuple[np.ndarray, np.ndarray]:
    """(passive force, Eq. 5 drag) on the drone at 1 m above the floor, 1 m/s along x, level,
    the rotors at hover speed (world frame, N)."""
    import mujoco

    from suite import model

    p = params_lib.load(name)
    m = model.build_model(p)
    d = mujoco.MjData(m)
    d.qpos[2] = 1.0
    d.qvel[0] = 1.0
    d.ctrl[:] = d.act[:] = p.hover_rotor_speed_rad_s
    mujoco.mj_forward(m, d)
    return d.qfrc_passive[:3].copy(), d.plugin_state[0:3].copy()


def test_parity_set_flies_pybullet_damping():
    """Fails if the parity set's extra force at 1 m/s is not pybullet's 2.2 mN (0.04 + 0.04
    |v| per second of the mass) or not 39 % of the Eq. 5 drag at hover (the peer's figures),
    or it differs from cf2x_pybullet in anything else."""
    nominal, drag = _passive_force_n("cf2x_pybullet")
    parity, _ = _passive_force_n("gpd_pybullet_parity")
    extra = parity - nominal
    assert extra[0] == pytest.approx(-0.027 * 0.08, rel=1e-9)
    assert abs(extra[0]) == pytest.approx(0.0022, abs=0.0001)
    assert extra[0] / drag[0] == pytest.approx(0.39, abs=0.01)
    a, b = params_lib.load("cf2x_pybullet"), params_lib.load("gpd_pybullet_parity")
    assert b.effects - a.effects == {"pybullet_damping"}
    assert (a.mass_kg, a.kf_n_per_rpm2, a.km_nm_per_rpm2, a.drag_k_xy, a.ge_coeff) == (
        b.mass_kg,
        b.kf_n_per_rpm2,
        b.km_nm_per_rpm2,
        b.drag_k_xy,
        b.ge_coeff,
    )


def test_identified_set_carries_the_firmware_yaw_reaction():
    """Fails if the identified set keeps gym-pybullet-drones' km/kf (0.0251 m) instead of the
    firmware's thrustToTorque (0.005964552 m), or the nominal set stops being the former."""
    fitted, nominal = params_lib.load("nanobench-fitted"), params_lib.load()
    assert fitted.km_nm_per_rpm2 / fitted.kf_n_per_rpm2 == pytest.approx(0.005964552, rel=1e-4)
    assert nominal.km_nm_per_rpm2 / nominal.kf_n_per_rpm2 == pytest.approx(0.0251, abs=1e-4)


def test_fly_cli_writes_pwm_logs_and_refuses_pwm_without_a_battery(battery_set, tmp_path, capsys):
    """Fails if ``crazyland fly --inputs pwm`` does not write a PWM log of a battery set, or
    asks for PWM inputs of a set without a battery without a one-line error (exit 2) that
    names the option, before flying."""
    from leaderboard.cli import main
    from suite import flightlog

    out = tmp_path / "a.parquet"
    argv = ["fly", "--agent", "dslpid", "--task", "land_calm", "--log", str(out)]
    assert main([*argv, "--params", battery_set, "--inputs", "pwm"]) == 0
    assert flightlog.load(out).input_kind == "pwm"
    capsys.readouterr()
    assert main([*argv.copy()[:-1], str(tmp_path / "b.parquet"), "--inputs", "pwm"]) == 2
    err = capsys.readouterr().err
    assert "--inputs pwm" in err and "battery" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "b.parquet").exists()
