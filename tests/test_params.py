"""The parameter set: values and sources, derived quantities, and strict validation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from suite import params as params_lib
from suite.params import ParameterError

NOMINAL_FILE = params_lib.PARAMS_DIR / "cf2x_pybullet.toml"


def test_nominal_values_match_gym_pybullet_drones(nominal):
    """Fails if a constant of the nominal set drifts from the cited cf2x.urdf / BaseAviary."""
    assert nominal.mass_kg == 0.027
    assert nominal.inertia_kg_m2 == (1.4e-5, 1.4e-5, 2.17e-5)
    assert nominal.kf_n_per_rpm2 == 3.16e-10 and nominal.km_nm_per_rpm2 == 7.94e-12
    assert nominal.drag_k_xy == 9.1785e-7 and nominal.drag_k_z == 10.311e-7
    assert nominal.gravity_m_s2 == 9.8
    assert nominal.yaw_torque_sign == (-1, 1, -1, 1)
    # hover ~14,468 rpm, max ~21,702 rpm (GUIDE section 2)
    assert nominal.hover_rotor_speed_rad_s * 60 / (2 * math.pi) == pytest.approx(14468, abs=1)
    assert nominal.max_rotor_speed_rad_s * 60 / (2 * math.pi) == pytest.approx(21702, abs=1)
    # the ground-effect clip derived as in BaseAviary: ~0.0378 m, where the gain is 4/15
    assert nominal.ge_h_clip_m == pytest.approx(0.0378, abs=1e-4)
    assert nominal.ge_coeff * (
        nominal.prop_radius_m / (4 * nominal.ge_h_clip_m)
    ) ** 2 == pytest.approx(4 / 15)
    assert "mujoco_fluid" not in nominal.effects


def test_rad_s_coefficients_are_the_rpm_ones_converted(nominal):
    """Fails if the rpm -> rad/s conversion of kf or km is wrong (thrust off by (60/2pi)^2)."""
    omega = 1500.0
    rpm = omega * 60 / (2 * math.pi)
    assert nominal.kf_n_s2_per_rad2[0] * omega**2 == pytest.approx(nominal.kf_n_per_rpm2 * rpm**2)
    assert nominal.km_nm_s2_per_rad2[2] * omega**2 == pytest.approx(nominal.km_nm_per_rpm2 * rpm**2)


def _write(tmp_path: Path, text: str, name: str = "bad.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _variant(old: str, new: str) -> str:
    text = NOMINAL_FILE.read_text().replace('name = "cf2x_pybullet"', 'name = "bad"')
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize(
    "old,new,field",
    [
        ("mass_kg = 0.027", "mass_kg = -0.027", "body.mass_kg"),
        ("mass_kg = 0.027", 'mass_kg = "heavy"', "body.mass_kg"),
        ("motor_tau_s = 0.0", "motor_tau_s = 0.0\nmotor_tay_s = 1.0", "rotor.motor_tay_s"),
        ("thrust_scale = [1.0, 1.0, 1.0, 1.0]", "thrust_scale = [1.0, 1.0]", "rotor.thrust_scale"),
        (
            "yaw_torque_sign = [-1, 1, -1, 1]",
            "yaw_torque_sign = [-1, 1, 0, 1]",
            "rotor.yaw_torque_sign",
        ),
        ("rotor_thrust = true", "rotor_thrust = false", "effects.rotor_thrust"),
        ("steady_m_s = [0.0, 0.0, 0.0]", "steady_m_s = [1.0, 0.0, 0.0]\n", None),
    ],
)
def test_bad_field_is_named_with_the_file(tmp_path, old, new, field):
    """Fails if a malformed field is accepted or the error does not name field and file."""
    text = _variant(old, new)
    if field is None:  # steady wind without the wind effect
        text = text.replace("wind = true ", "wind = false ")
        field = "wind.steady_m_s"
    path = _write(tmp_path, text)
    with pytest.raises(ParameterError) as e:
        params_lib.load(path)
    assert field in str(e.value) and str(path) in str(e.value)


def test_missing_field_unknown_section_bad_toml(tmp_path):
    """Fails if a missing field, an unknown section or broken TOML passes silently."""
    p = _write(tmp_path, _variant("mass_kg = 0.027", "# mass removed"))
    with pytest.raises(ParameterError, match="body.mass_kg"):
        params_lib.load(p)
    p = _write(tmp_path, _variant("[drag]", "[dragg]\n[drag]"))
    with pytest.raises(ParameterError, match=r"unknown section \[dragg\]"):
        params_lib.load(p)
    p = _write(tmp_path, "[meta\nname = 1")
    with pytest.raises(ParameterError, match="not valid TOML"):
        params_lib.load(p)
    with pytest.raises(ParameterError, match="unknown parameter set"):
        params_lib.load("no_such_set")


def test_file_name_must_match_meta_name(tmp_path):
    """Fails if a copied file keeps another set's name (runs would cite the wrong set)."""
    p = _write(tmp_path, NOMINAL_FILE.read_text(), name="copy.toml")
    with pytest.raises(ParameterError, match="meta.name"):
        params_lib.load(p)


def _numeric_fields(raw: dict):
    """(section, key) of every numeric field (number or list of numbers) of a parsed set."""
    for section, table in raw.items():
        if section in ("meta", "fitted") or not isinstance(table, dict):
            continue
        for key, v in table.items():
            if isinstance(v, bool) or key == "yaw_torque_sign":
                continue
            if isinstance(v, int | float | list):
                yield section, key


def _with(raw: dict, section: str, key: str, value) -> dict:
    doc = {s: dict(t) if isinstance(t, dict) else t for s, t in raw.items()}
    old = doc[section][key]
    if isinstance(old, list):
        value = [[value] * len(r) for r in old] if isinstance(old[0], list) else [value] * len(old)
    doc[section][key] = value
    return doc


@pytest.mark.parametrize("name", params_lib.available())
def test_shipped_sets_are_within_the_plausibility_bounds(name):
    """Fails if a shipped parameter set is refused by the plausibility bounds."""
    assert params_lib.load(name).name == name


@pytest.mark.parametrize("value", [1e300, -1e300])
def test_every_numeric_field_has_plausibility_bounds(value):
    """Fails if any numeric field of a parameter set accepts an absurd value (1e300 kg of mass
    is accepted and the episodes diverge), or if the error does not name the field and state
    the bound."""
    import tomllib

    raw = tomllib.loads(params_lib.PARAMS_DIR.joinpath("nanobench-fitted.toml").read_text())
    fields = list(_numeric_fields(raw))
    assert ("body", "mass_kg") in fields and ("motor_map", "rpm_per_pwm") in fields
    for section, key in fields:
        with pytest.raises(ParameterError) as e:
            params_lib.from_dict(_with(raw, section, key, value), source="x")
        msg = str(e.value)
        assert f"{section}.{key}" in msg and ("must be <=" in msg or "must be >" in msg), msg


def test_mass_and_inertia_bounds_name_the_bound(tmp_path):
    """Fails if a mass of 1e300 kg or an inertia too small for MuJoCo is accepted, if the
    message lacks the field or the bound, or if inertia that breaks the triangle inequality
    (which MuJoCo refuses later, as an internal error) passes."""
    p = _write(tmp_path, _variant("mass_kg = 0.027", "mass_kg = 1e300"))
    with pytest.raises(ParameterError, match=r"body\.mass_kg': must be <= 10\.0"):
        params_lib.load(p)
    nominal = "inertia_kg_m2 = [1.4e-5, 1.4e-5, 2.17e-5]"
    for i, (inertia, match) in enumerate(
        [
            ("[1e-20, 1e-20, 1e-20]", r"body\.inertia_kg_m2': must be >= 1e-08"),
            ("[1.4e-5, 1.4e-5, 5e-5]", r"body\.inertia_kg_m2': .*Ixx \+ Iyy >= Izz"),
        ]
    ):
        (tmp_path / str(i)).mkdir()
        p = _write(tmp_path / str(i), _variant(nominal, f"inertia_kg_m2 = {inertia}"))
        with pytest.raises(ParameterError, match=match):
            params_lib.load(p)


def test_a_set_is_parsed_once_until_its_file_changes(tmp_path, monkeypatch):
    """Fails if loading an unchanged set parses it again (a command loaded it three times),
    or if a changed file is not read again."""
    monkeypatch.setattr(params_lib, "_LOADED", {}, raising=False)
    calls = []
    real = params_lib.from_dict
    monkeypatch.setattr(params_lib, "from_dict", lambda *a, **k: calls.append(1) or real(*a, **k))
    path = _write(tmp_path, NOMINAL_FILE.read_text(), name="cf2x_pybullet.toml")
    first = params_lib.load(path)
    assert params_lib.load(path) is first and params_lib.load(str(path)) is first
    assert len(calls) == 1
    path.write_text(NOMINAL_FILE.read_text().replace("mass_kg = 0.027", "mass_kg = 0.0300"))
    assert params_lib.load(path).mass_kg == 0.03 and len(calls) == 2


# ---- the motor map ------------------------------------------------------------------------


def test_motor_map_of_a_set_without_one_is_gym_pybullet_drones_line(nominal):
    """Fails if a set without [motor_map] does not get DSLPID's PWM2RPM line, PWM limits and
    no battery term, or its rotor-speed limit stops being the thrust-to-weight one (21702.6
    rpm, not the line's 21666.5 at PWM 65535), or a replaced set keeps a stale map."""
    import dataclasses

    mm = nominal.motor
    assert (mm.rpm_const, mm.rpm_per_pwm, mm.pwm_min, mm.pwm_max) == (
        4070.3,
        0.2685,
        20000.0,
        65535.0,
    )
    assert mm.thrust_per_volt == 0.0 and nominal.pwm_limits is None
    assert mm.max_rotor_speed_rad_s / params_lib.RPM_TO_RAD_S == pytest.approx(21702.6, abs=0.1)
    assert nominal.motor is nominal.motor  # built once
    heavy = dataclasses.replace(nominal, mass_kg=2 * nominal.mass_kg)
    assert heavy.motor.max_rotor_speed_rad_s == pytest.approx(
        math.sqrt(2) * mm.max_rotor_speed_rad_s
    )


def test_motor_map_maps_pwm_and_voltage_to_rotor_speed():
    """Fails if the declared map's rotor speed is not rpm_const + rpm_per_pwm pwm (0 for a
    command of 0), its battery term is not sqrt(1 + thrust_per_volt (vbat - vbat_ref)) on the
    speed, pwm() is not the line's inverse, or the limit is not the line at pwm_max."""
    p = params_lib.load("nanobench-fitted")
    mm, raw = p.motor, p.motor_map
    assert (mm.rpm_const, mm.rpm_per_pwm) == (raw["rpm_const"], raw["rpm_per_pwm"])
    assert mm.source == "nanobench-fitted [motor_map]"
    pwm = np.array([0.0, 30000.0, 50000.0, 65535.0])
    line = raw["rpm_const"] + raw["rpm_per_pwm"] * pwm
    line[0] = 0.0
    np.testing.assert_allclose(mm.rotor_speed_rad_s(pwm), line * params_lib.RPM_TO_RAD_S)
    gain = 1 + raw["thrust_per_volt"] * (3.9 - raw["vbat_ref_v"])
    np.testing.assert_allclose(
        mm.rotor_speed_rad_s(pwm, 3.9), line * params_lib.RPM_TO_RAD_S * np.sqrt(gain)
    )
    assert mm.thrust_gain(raw["vbat_ref_v"]) == 1.0
    np.testing.assert_allclose(mm.pwm(line), pwm, atol=1e-9)
    assert mm.max_rotor_speed_rad_s == p.max_rotor_speed_rad_s
    assert mm.max_rotor_speed_rad_s == pytest.approx(line[-1] * params_lib.RPM_TO_RAD_S)


@pytest.mark.parametrize("name", ["cf2x_pybullet", "nanobench-fitted"])
def test_firmware_simulator_and_sysid_read_one_motor_map(name):
    """Fails if the firmware's line and PWM limits (suite.dslpid.gains_for), the simulator's
    rotor-speed limit (the actuators' control range) or sysid's declared map differ from the
    set's MotorMap."""
    import suite
    from suite.dslpid import gains_for
    from suite.sysid.motor_map import declared

    p = params_lib.load(name)
    mm = p.motor
    g = gains_for(p)
    assert (g.pwm2rpm_const, g.pwm2rpm_scale, g.pwm_min, g.pwm_max) == (
        mm.rpm_const,
        mm.rpm_per_pwm,
        mm.pwm_min,
        mm.pwm_max,
    )
    m = suite.load("crazyflie", "land_calm", task_kwargs={"params": p.source}).physics.model
    assert np.all(m.actuator_ctrlrange[:, 1] == mm.max_rotor_speed_rad_s)
    d = declared(p)
    assert (d.rpm_const, d.rpm_per_pwm, d.thrust_per_volt, d.vbat_ref_v, d.source) == (
        mm.rpm_const,
        mm.rpm_per_pwm,
        mm.thrust_per_volt,
        mm.vbat_ref_v,
        mm.source,
    )
