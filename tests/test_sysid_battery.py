"""The battery fit of ``crazyland sysid`` (suite.sysid.battery) on traces of a known battery."""

from __future__ import annotations

import numpy as np
import pytest

from suite.sysid import battery


def _traces(rng, flights=12, drain=0.0025, sag=0.8, noise_v=0.02):
    """Flights of a battery with per-flight start voltages, shared drain and sag, noise."""
    out = []
    for f in range(flights):
        t = np.arange(0.0, 60.0, 0.12)
        load = 0.7 + 0.1 * np.sin(0.3 * t + f) + 0.02 * rng.standard_normal(t.size)
        v0 = 4.1 + 0.05 * rng.standard_normal()
        v = v0 - drain * t - sag * load + noise_v * rng.standard_normal(t.size)
        out.append(battery.Trace(f"f{f}", t, load, v))
    return out


def test_battery_fit_recovers_drain_and_sag():
    """Fails if the drain or the sag of a known battery (2.5 mV/s, 0.8 V at full load, 20 mV
    noise, 12 flights) is missed by more than 10 %, the intervals over flights do not cover
    them, or the residual is not the noise.
    """
    b = battery.fit(_traces(np.random.default_rng(1)), 100, np.random.default_rng(0))
    assert b.drain_v_per_s == pytest.approx(0.0025, rel=0.1)
    assert b.sag_v_per_load == pytest.approx(0.8, rel=0.1)
    for key, truth in (("drain_v_per_s", 0.0025), ("sag_v_per_load", 0.8)):
        lo, hi = b.ci95[key]
        assert lo <= truth <= hi
    assert b.v_start_v == pytest.approx(4.1, abs=0.05)
    assert b.residual_rms_v == pytest.approx(0.02, rel=0.1)
    assert b.flights == 12


def test_battery_fit_equals_the_joint_least_squares():
    """Fails if the within-flight solution differs from the joint least squares with one
    start voltage per flight (the two are the same fit).
    """
    traces = _traces(np.random.default_rng(2), flights=4)
    rows = sum(tr.t_s.size for tr in traces)
    A = np.zeros((rows, 2 + len(traces)))
    y = np.zeros(rows)
    i = 0
    for k, tr in enumerate(traces):
        m = tr.t_s.size
        A[i : i + m, 0], A[i : i + m, 1], A[i : i + m, 2 + k] = -tr.t_s, -tr.load, 1.0
        y[i : i + m] = tr.vbat_v
        i += m
    x, *_ = np.linalg.lstsq(A, y, rcond=None)
    b = battery.fit(traces, 10, np.random.default_rng(0))
    assert (b.drain_v_per_s, b.sag_v_per_load) == pytest.approx((x[0], x[1]), rel=1e-9)
    assert b.v_start_v == pytest.approx(float(np.median(x[2:])), rel=1e-12)


def test_battery_fit_needs_two_flights():
    """Fails if one flight (no spread between flights to resample) is fitted silently."""
    with pytest.raises(ValueError, match="at least 2 flights"):
        battery.fit(_traces(np.random.default_rng(3), flights=1), 10, np.random.default_rng(0))


BATTERY_SET = """
[motor_map]
rpm_const = 4070.3
rpm_per_pwm = 0.2685
thrust_per_volt = 0.43
vbat_ref_v = 3.7

[battery]
v_start_v = 4.14
drain_v_per_s = 0.0023
sag_v_per_load = 0.84
"""


def test_battery_round_trip_through_sysid(tmp_path):
    """Fails if, on simulated flights of a set with a sagging battery (PWM commands and vbat
    logged, the set under test without a battery), sysid does not add battery_voltage with
    the flown thrust per volt (0.43, within 2 %), does not recover the flown start voltage,
    drain and sag (within 1 %), reports a declared parameter as moved (the battery's share of
    the torques would show as a yaw or roll-pitch finding), or the written set does not
    replay the held-out flights through the simulator 10 times closer than the given set.
    """
    import re
    from pathlib import Path

    from baselines.dslpid import StraightToTarget
    from suite import params as params_lib
    from suite.flightlog import simulated
    from suite.sysid import SysidConfig, validate

    text = (Path(params_lib.PARAMS_DIR) / "cf2x_pybullet.toml").read_text()
    text = text.replace('name = "cf2x_pybullet"', 'name = "battery-truth"')
    text = re.sub(r"^motor_lag = (true|false)", r"\g<0>\nbattery = true", text, count=1, flags=re.M)
    truth = tmp_path / "battery-truth.toml"
    truth.write_text(text + BATTERY_SET)
    logs = [simulated.fly(StraightToTarget(), "land_calm", s, params=str(truth)) for s in range(8)]
    assert {g.input_kind for g in logs} == {"pwm"} and all(g.has("vbat") for g in logs)
    v = validate.validate(logs, "cf2x_pybullet", SysidConfig(bootstrap=30), holdout_fraction=0.25)
    r = v.result.report
    assert [e["name"] for e in r["effects_added"]] == ["battery_voltage"]
    assert r["effects_added"][0]["params"]["thrust_per_volt"] == pytest.approx(0.43, rel=0.02)
    assert r["declared_moved"] == []
    b = v.identified.battery
    assert (b["v_start_v"], b["drain_v_per_s"], b["sag_v_per_load"]) == pytest.approx(
        (4.14, 0.0023, 0.84), rel=0.01
    )
    assert v.identified.has("battery")
    val = r["validation"]
    assert val["simulator_identified"] < 0.1 * val["simulator_given"]


def _pwm_round_trip(tmp_path, truth_edit, drop_logged_mass=False):
    """8 ``land_calm`` flights (PWM + vbat logs) of the battery set with ``truth_edit``
    applied to its text, identified against the battery set as given, 2 held out
    (:func:`suite.sysid.validate.validate`)."""
    import re
    from pathlib import Path

    from baselines.dslpid import StraightToTarget
    from suite import params as params_lib
    from suite.flightlog import simulated
    from suite.sysid import SysidConfig, validate

    text = (Path(params_lib.PARAMS_DIR) / "cf2x_pybullet.toml").read_text()
    text = re.sub(r"^motor_lag = (true|false)", r"\g<0>\nbattery = true", text, count=1, flags=re.M)
    given, truth = tmp_path / "given.toml", tmp_path / "truth.toml"
    given.write_text(text.replace('name = "cf2x_pybullet"', 'name = "given"') + BATTERY_SET)
    flown = truth_edit(text.replace('name = "cf2x_pybullet"', 'name = "truth"') + BATTERY_SET)
    truth.write_text(flown)
    logs = [simulated.fly(StraightToTarget(), "land_calm", s, params=str(truth)) for s in range(8)]
    assert {g.input_kind for g in logs} == {"pwm"}
    if drop_logged_mass:
        for g in logs:
            del g.meta["vehicle"]["mass_kg"]
    return validate.validate(logs, str(given), SysidConfig(bootstrap=30), holdout_fraction=0.25)


def test_motor_map_error_is_found_and_replayed(tmp_path):
    """Fails if, on PWM logs of a vehicle whose PWM-to-rpm slope is 0.2500 where the declared
    set says 0.2685 (-6.9 %, both with the same battery), sysid does not add the motor map as
    its one effect with the slope within 0.1 % of 0.25 (and its interval over flights within
    1 %), reports anything but that one finding (a separate thrust, torque or drag move), the
    written set does not carry the slope with kf, km, inertia and drag as declared, or it does
    not replay the held-out flights through the simulator 1000 times closer than the given
    set.
    """
    v = _pwm_round_trip(
        tmp_path, lambda t: t.replace("rpm_per_pwm = 0.2685", "rpm_per_pwm = 0.2500")
    )
    r = v.result.report
    assert [e["name"] for e in r["effects_added"]] == ["motor_map"]
    slope = r["effects_added"][0]["params"]["rpm_per_pwm"]
    assert slope == pytest.approx(0.25, rel=1e-3)
    lo, hi = r["effects_added"][0]["params_ci"]["rpm_per_pwm"]
    assert 0.2475 <= lo <= slope <= hi <= 0.2525
    assert [m["term"] for m in r["declared_moved"]] == ["motor_map"]
    assert "motor map: rpm_per_pwm 0.2685 -> 0.25 (-6.9 %);" in r["declared_moved"][0]["finding"]
    new, given = v.identified, v.result.model.params
    assert new.motor.rpm_per_pwm == pytest.approx(slope, rel=1e-12)
    assert new.motor.rpm_const == given.motor.rpm_const
    for field in ("kf_n_per_rpm2", "km_nm_per_rpm2", "drag_k_xy", "drag_k_z", "mass_kg"):
        assert getattr(new, field) == pytest.approx(getattr(given, field), rel=1e-4), field
    assert new.inertia_kg_m2 == pytest.approx(given.inertia_kg_m2, rel=1e-4)
    val = r["validation"]
    assert val["simulator_identified"] < 1e-3 * val["simulator_given"]


def test_motor_map_intercept_error_is_found_as_the_intercept(tmp_path):
    """Fails if, on PWM logs of a vehicle whose PWM-to-rpm intercept is 3,663.27 rpm where the
    declared set says 4,070.3 (-10 %, same slope), sysid does not add the motor map with the
    intercept fitted (within 0.1 %) and the slope kept (within 0.1 %), reports another
    finding, or the written set does not replay the held-out flights 1000 times closer than
    the given set (the slope alone cannot: it explains less than the declared fit).
    """
    v = _pwm_round_trip(tmp_path, lambda t: t.replace("rpm_const = 4070.3", "rpm_const = 3663.27"))
    r = v.result.report
    assert [e["name"] for e in r["effects_added"]] == ["motor_map"]
    line = r["effects_added"][0]["params"]
    assert line["rpm_const"] == pytest.approx(3663.27, rel=1e-3)
    assert line["rpm_per_pwm"] == pytest.approx(0.2685, rel=1e-3)
    ranked = next(e for e in r["rounds"][0]["ranking"] if e["name"] == "motor_map")
    assert ranked["explained_fraction_heldout_slope"] < 0.0 < ranked["explained_fraction_heldout"]
    assert [m["param"] for m in r["declared_moved"]] == ["rpm_const"]
    assert v.identified.motor.rpm_const == pytest.approx(line["rpm_const"], rel=1e-12)
    val = r["validation"]
    assert val["simulator_identified"] < 1e-3 * val["simulator_given"]


def test_payload_on_pwm_logs_is_not_a_motor_map(tmp_path):
    """Fails if, on PWM logs of a 31 g vehicle (the set under test: 27 g; the logs state no
    mass), sysid adds the motor map or reports anything but the moved thrust ("mass or
    thrust: -13 %"): under a payload the thrust over the mass moves and the torques and the
    drag do not, which a slower motor map cannot reproduce; or if the written set does not
    replay the held-out flights 100 times closer than the given set.
    """
    v = _pwm_round_trip(
        tmp_path, lambda t: t.replace("mass_kg = 0.027", "mass_kg = 0.031"), drop_logged_mass=True
    )
    r = v.result.report
    ranked = {e["name"]: e["explained_fraction_heldout"] for e in r["effects_ranked"]}
    assert ranked["motor_map"] < 0.0
    assert r["effects_added"] == []
    assert [m["finding"] for m in r["declared_moved"]] == ["mass or thrust: -13 %"]
    val = r["validation"]
    assert val["simulator_identified"] < 0.01 * val["simulator_given"]
