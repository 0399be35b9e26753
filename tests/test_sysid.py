"""The identification loop on simulated flights with an undeclared effect, and with none.

Each case flies the simulator with a parameter set that has an effect the parameter set under
test does not declare, runs the loop blind and checks that it names the effect, recovers its
parameters and at least halves the held-out error; the null case must add nothing.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import suite
from baselines.dslpid import StraightToTarget
from suite import params as params_lib
from suite.flightlog import simulated
from suite.sysid import SysidConfig, SysidError, identify, paramset, trace
from suite.sysid.trace import make_folds

NOMINAL = Path(params_lib.PARAMS_DIR) / "cf2x_pybullet.toml"
FLIGHTS = 8
CFG = SysidConfig(bootstrap=60)


def variant(tmp: Path, name: str, pattern: str, replacement: str) -> str:
    """A copy of the nominal parameter set with one line changed (written to tmp)."""
    text = NOMINAL.read_text().replace('name = "cf2x_pybullet"', f'name = "{name}"')
    text, n = re.subn(pattern, replacement, text, flags=re.M)
    assert n == 1, pattern
    path = tmp / f"{name}.toml"
    path.write_text(text)
    return str(path)


def fly_many(params: str | None, n: int = FLIGHTS):
    return [
        simulated.fly(StraightToTarget(), "land_calm", seed, params=params) for seed in range(n)
    ]


@pytest.fixture(scope="module")
def tmp_params(tmp_path_factory):
    return tmp_path_factory.mktemp("params")


@pytest.fixture(scope="module")
def nominal_flights():
    return fly_many(None)


@pytest.fixture(scope="module")
def ground_effect_case(tmp_params, nominal_flights):
    """Truth: the nominal set (ground effect on). Under test: the same without it."""
    blind = variant(
        tmp_params, "no-ground-effect", r"^ground_effect = true", "ground_effect = false"
    )
    return identify(nominal_flights, blind, CFG), blind


def test_ground_effect_is_found_and_recovered(ground_effect_case):
    """Fails if the loop does not rank ground effect first, misses its coefficient (11.37,
    the simulator's) by more than 2 %, or cuts the held-out error by less than half.
    """
    r = ground_effect_case[0].report
    assert r["effects_ranked"][0]["name"] == "ground_effect"
    assert [e["name"] for e in r["effects_added"]] == ["ground_effect"]
    coeff = r["effects_added"][0]["params"]["coeff"]
    assert coeff == pytest.approx(11.36859, rel=0.02)
    lo, hi = r["effects_added"][0]["params_ci"]["coeff"]
    assert lo <= coeff <= hi
    assert (
        r["regression_heldout_error_identified"]
        <= 0.5 * r["regression_heldout_error_declared_refit"]
    )
    assert r["params_in"]["name"] == "no-ground-effect"


def test_weak_motor_is_found_and_recovered(tmp_params):
    """Fails if a motor at 90 % thrust is not named (motor_asymmetry), its scale is off by more
    than 0.02, another motor is blamed, or the held-out error is not at least halved.
    """
    truth = variant(
        tmp_params,
        "weak-motor",
        r"^thrust_scale = \[1.0, 1.0, 1.0, 1.0\]",
        "thrust_scale = [0.9, 1.0, 1.0, 1.0]",
    )
    logs = fly_many(truth)
    assert all(g.meta["outcome"] == "landed" for g in logs)
    r = identify(logs, "cf2x_pybullet", CFG).report
    assert r["effects_ranked"][0]["name"] in ("motor_asymmetry", "sindy")
    assert r["effects_added"][0]["name"] == "motor_asymmetry"
    s = r["effects_added"][0]["params"]
    assert s["thrust_scale_1"] == pytest.approx(0.9, abs=0.02)
    for k in (2, 3, 4):
        assert s[f"thrust_scale_{k}"] == pytest.approx(1.0, abs=0.02)
    assert (
        r["regression_heldout_error_identified"]
        <= 0.5 * r["regression_heldout_error_declared_refit"]
    )
    # the windows integrate as the simulator steps: its discretisation is no drag finding
    assert r["declared_moved"] == []


def test_windows_take_the_left_sum_of_the_stated_physics_step():
    """Fails if a flight whose log states a physics step equal to its sample period is not
    integrated as a left sum (the simulator's Euler step), or one without it not by the
    trapezoid.
    """
    from suite.sysid.data import FlightData, window_average

    n = 11
    t = np.arange(n) * 0.002
    z3, q = np.zeros((n, 3)), np.tile([1.0, 0, 0, 0], (n, 1))
    fd = FlightData(
        "f",
        t,
        z3,
        z3,
        q,
        np.tile(np.eye(3), (n, 1, 1)),
        z3,
        np.zeros((n, 4)),
        None,
        "rpm",
        np.ones(n, bool),
        np.array([[0, 10]]),
    )
    f = t**2  # a quantity growing along the flight
    exact_left = float(np.sum(f[:-1]) * 0.002 / 0.02)
    trapezoid = float(np.sum(0.5 * (f[:-1] + f[1:])) * 0.002 / 0.02)
    assert window_average(fd, f[:-1], f[1:])[0] == pytest.approx(trapezoid, rel=1e-12)
    fd.step_s = 0.002
    assert window_average(fd, f[:-1], f[1:])[0] == pytest.approx(exact_left, rel=1e-12)


def test_lagged_rotor_speeds_are_the_simulators(tmp_params):
    """Fails if the rotor speeds the windows use for a 30 ms motor lag are not the simulator's:
    at every tick the logged rotor speeds (from the speeds at the log's start, not from a
    settled start: a land_calm flight starts in the air), and within each 2 ms step the speed
    at its end (MuJoCo's exact filter with actearly).
    """
    from suite.params import RPM_TO_RAD_S
    from suite.sysid import data as data_lib
    from suite.sysid.motor_map import declared
    from suite.sysid.terms import Vehicle

    truth = variant(tmp_params, "lag-speeds", r"^motor_tau_s = 0.0", "motor_tau_s = 0.03")
    log = simulated.fly(StraightToTarget(), "land_calm", 0, params=truth)
    p = params_lib.load(truth)
    fd = data_lib.prepare(log, Vehicle.from_params(p), declared(p), 0.0, 0.05, 0.05)
    measured = np.stack([log.extras[f"rpm_actual{i}"] for i in range(1, 5)], 1) * RPM_TO_RAD_S
    start, end = fd.rotor_speeds(0.03)
    held, early = fd.cmd[:-1], np.exp(-0.002 / 0.03)
    assert fd.step_s == 0.002
    np.testing.assert_allclose(start, held + (measured[:-1] - held) * early, rtol=1e-9)
    np.testing.assert_allclose(end, held + (measured[1:] - held) * early, rtol=1e-9)


def test_steady_side_wind_is_found_and_recovered(tmp_params):
    """Fails if a steady 0.8 m/s wind along x is not named steady_wind, is recovered off by
    more than 0.05 m/s per axis, or the held-out error is not at least halved.
    """
    truth = variant(
        tmp_params, "side-wind", r"^steady_m_s = \[0.0, 0.0, 0.0\]", "steady_m_s = [0.8, 0.0, 0.0]"
    )
    r = identify(fly_many(truth), "cf2x_pybullet", CFG).report
    assert r["effects_ranked"][0]["name"] == "steady_wind"
    assert r["effects_added"][0]["name"] == "steady_wind"
    w = r["effects_added"][0]["params"]
    assert w["wind_x_m_s"] == pytest.approx(0.8, abs=0.05)
    assert abs(w["wind_y_m_s"]) < 0.05
    assert (
        r["regression_heldout_error_identified"]
        <= 0.5 * r["regression_heldout_error_declared_refit"]
    )


def test_side_wind_gets_no_vertical_component(tmp_params, tmp_path):
    """Fails if a steady side wind (0, 0.8, 0) m/s comes back with a vertical component: the
    vertical wind (its force 0.99 collinear with the thrust, so that a 0.1 % thrust error reads
    as 0.04 m/s) must earn its own place on held-out flights and does not here, so the written
    set's W_z is exactly 0 and its (W_x, W_y) within 0.05 m/s of the flown wind.
    """
    truth = variant(
        tmp_params,
        "side-wind-y",
        r"^steady_m_s = \[0.0, 0.0, 0.0\]",
        "steady_m_s = [0.0, 0.8, 0.0]",
    )
    result = identify(fly_many(truth), "cf2x_pybullet", CFG)
    r = result.report
    assert [e["name"] for e in r["effects_added"]] == ["steady_wind"]
    ranked = {x["name"]: x["explained_fraction_heldout"] for x in r["effects_ranked"]}
    assert ranked["vertical_wind"] < CFG.min_explained
    p = params_lib.load(paramset.write(result, tmp_path / "sw-fit.toml", command="test"))
    assert p.steady_wind_m_s[2] == 0.0
    assert p.steady_wind_m_s[:2] == pytest.approx((0.0, 0.8), abs=0.05)


def test_nothing_undeclared_adds_nothing(nominal_flights):
    """Fails if the loop adds an effect to flights of the very model under test (the null
    case), reports a different error after than before, or the windows of the true model
    leave more than 1 mm/s^2 RMS in an acceleration channel (the trapezoid against MuJoCo's
    left sum left 3-4 mm/s^2). A candidate may explain up to 15 % of that floor (vertical wind
    explains 8 % of 0.1-0.4 mm/s^2, with a 1 % rollout cut: rejected).
    """
    r = identify(nominal_flights, "cf2x_pybullet", CFG).report
    assert r["effects_added"] == []
    assert r["regression_heldout_error_identified"] == r["regression_heldout_error_declared_refit"]
    # the set as given, replayed through the simulator, reproduces its own flights exactly
    assert r["heldout_error_before"] < 1e-9
    best = max(x["explained_fraction_heldout"] for x in r["effects_ranked"] if x["expressible"])
    assert best < 0.15
    rms = r["residual_rms"]["before"]
    assert max(rms["ax_world"], rms["ay_world"], rms["az_world"]) < 1e-3
    # the declared fit recovers the simulator's own constants
    assert r["declared_fit"]["thrust"]["params"]["thrust_scale"] == pytest.approx(1.0, abs=1e-3)
    assert r["declared_fit"]["ground_effect"]["params"]["coeff"] == pytest.approx(11.37, rel=0.02)


def test_fitted_parameter_set_loads_and_flies(ground_effect_case, tmp_path):
    """Fails if the new parameter set does not load, lacks the added effect, or the simulator
    cannot fly a landing task with it.
    """
    r = ground_effect_case[0]
    path = tmp_path / "ge-fitted.toml"
    paramset.write(r, path, command="test")
    p = params_lib.load(path)
    assert p.name == "ge-fitted" and p.has("ground_effect")
    assert p.ge_coeff == pytest.approx(11.37, rel=0.02)
    assert p.fitted["effects_added"] == ["ground_effect"]
    env = suite.load("crazyflie", "land_calm", task_kwargs={"random": 0, "params": str(path)})
    ts = env.reset()
    for _ in range(400):
        if ts.last():
            break
        ts = env.step(-0.5 * ts.observation["position"])
    assert env.task.metrics.outcome == "landed"
    with pytest.raises(ValueError, match="named after it"):
        paramset.write(r, tmp_path / "other.toml", name="ge-fitted")


def test_folds_split_by_flight():
    """Fails if a flight lands in two folds, or one is left out."""
    ids = [f"f{i}" for i in range(11)]
    folds = make_folds(ids, 5, seed=3)
    flat = [i for f in folds for i in f]
    assert sorted(flat) == list(range(11)) and len(folds) == 5
    assert make_folds(ids, 5, seed=3) == folds
    assert len(make_folds(ids[:3], 5, 0)) == 3


def test_one_flight_is_refused(nominal_flights):
    """Fails if the loop runs without a flight-wise held-out split."""
    with pytest.raises(SysidError, match="at least 2 flights"):
        identify(nominal_flights[:1], "cf2x_pybullet", CFG)


SMALL = SysidConfig(max_effects=0, bootstrap=10)


@pytest.fixture(scope="module")
def small_result(nominal_flights):
    """Three nominal flights, nothing added: the quickest complete run."""
    return identify(nominal_flights[:3], "cf2x_pybullet", SMALL)


def test_window_residual_of_the_true_model_is_small(small_result):
    """Fails if the declared model, on flights of that very model, leaves window residuals
    above 1 % of g: the residual machinery (windows, trapezoid, frames) would be wrong.
    """
    r = small_result.report
    rms = r["residual_rms"]["before"]
    assert max(rms["ax_world"], rms["ay_world"], rms["az_world"]) < 0.098
    err = r["regression_heldout_error_declared_refit"]
    assert np.isfinite(err) and err < 0.002


def test_centre_of_mass_offset_is_found(tmp_params):
    """Fails if a 1 mm x, -0.5 mm y centre-of-mass offset is not named com_offset, is
    recovered off by more than 0.1 mm, or the held-out error is not at least halved.
    """
    truth = variant(
        tmp_params,
        "com-offset",
        r"^com_offset_m = \[0.0, 0.0, 0.0\]",
        "com_offset_m = [0.001, -0.0005, 0.0]",
    )
    r = identify(fly_many(truth), "cf2x_pybullet", CFG).report
    assert r["effects_added"][0]["name"] == "com_offset"
    c = r["effects_added"][0]["params"]
    assert c["com_x_m"] == pytest.approx(0.001, abs=1e-4)
    assert c["com_y_m"] == pytest.approx(-0.0005, abs=1e-4)
    assert (
        r["regression_heldout_error_identified"]
        <= 0.5 * r["regression_heldout_error_declared_refit"]
    )


def test_motor_lag_is_found(tmp_params):
    """Fails if a 30 ms motor time constant behind the logged commands is not named
    motor_lag, its time constant is off by more than 1 ms, the held-out error does not fall
    10-fold, or a declared parameter is reported moved (the vertical drag and the ground
    effect took up the lag's start transient and its discretisation before).
    """
    truth = variant(tmp_params, "motor-lag", r"^motor_tau_s = 0.0", "motor_tau_s = 0.03")
    r = identify(fly_many(truth), "cf2x_pybullet", CFG).report
    assert r["effects_added"][0]["name"] == "motor_lag"
    assert r["motor_tau_s"] == pytest.approx(0.03, abs=0.001)
    assert (
        r["regression_heldout_error_identified"]
        < 0.1 * r["regression_heldout_error_declared_refit"]
    )
    # the lag explains the vertical dynamics: the declared drag and ground effect stay
    assert r["declared_moved"] == []


def _live_objects(x, path="report") -> list[str]:
    """Paths of the values in ``x`` that are not plain data (dict, list, str, number, bool,
    None).
    """
    if isinstance(x, dict):
        return [p for k, v in x.items() for p in _live_objects(v, f"{path}.{k}")] + [
            f"{path} key {k!r}" for k in x if not isinstance(k, str)
        ]
    if isinstance(x, list):
        return [p for i, v in enumerate(x) for p in _live_objects(v, f"{path}[{i}]")]
    if x is None or type(x) in (str, int, float, bool):
        return []
    return [f"{path}: {type(x).__name__}"]


def test_result_report_is_plain_data(small_result):
    """Fails if the result document holds a live object (a numpy array or scalar, a model
    spec, a parameter set, a tuple) or anything json cannot write, or if the fitted objects
    the parameter-set writer and the plots need are not beside it.
    """
    import json

    assert _live_objects(small_result.report) == []
    json.dumps(small_result.report)
    assert not any(k.startswith("_") for k in small_result.report)
    m = small_result.model
    assert m.params.name == "cf2x_pybullet" and m.params_path.name == "cf2x_pybullet.toml"
    assert m.res_before.shape == m.res_after.shape and m.res_before.shape[1] == 6
    assert len(m.design.flights) == 3


def test_steps_compose_to_identify(nominal_flights, small_result):
    """Fails if running prepare, search, fit and document one by one gives another document
    than :func:`identify` (the steps would have hidden state between them).
    """
    prep = trace.prepare(nominal_flights[:3], "cf2x_pybullet", SMALL)
    found = trace.search(prep, SMALL)
    doc = trace.document(prep, found, trace.fit(prep, found, SMALL), SMALL)
    doc.update(trace.given_set_replay(nominal_flights[:3], prep, SMALL))
    doc.update(trace.battery_step(nominal_flights[:3], prep, SMALL))
    want = dict(small_result.report, run_time_s=None)
    assert doc == want


def test_replay_of_the_true_set_reproduces_its_flights(tmp_params):
    """Fails if the simulator replay (logged state, logged rotor commands, the set's MuJoCo
    model) of flights flown by a set with a weak motor and a 30 ms motor lag does not land
    on the logged positions to within a micrometre with that set: the state setting, the
    centre of mass, the command hold or the lag would be wrong.
    """
    from suite.crazyflie import make_physics
    from suite.sysid import data as data_lib
    from suite.sysid import simreplay
    from suite.sysid.motor_map import declared
    from suite.sysid.terms import Vehicle

    truth = variant(tmp_params, "weak-lagged", r"^motor_tau_s = 0.0", "motor_tau_s = 0.03")
    text = Path(truth).read_text()
    text = re.sub(r"^thrust_scale = .*$", "thrust_scale = [0.9, 1.0, 1.0, 1.0]", text, flags=re.M)
    Path(truth).write_text(text)
    p = params_lib.load(truth)
    rest = make_physics(p).rest_height()
    for log in fly_many(truth, 2):
        fd = data_lib.prepare(log, Vehicle.from_params(p), declared(p), rest, 0.05, 0.01)
        rep = simreplay.replay_flight(p, log, fd, 0.2, 0.2)
        assert rep.starts.size >= 5
        assert np.max(rep.errors_m) < 1e-6


def test_validation_replays_held_out_flights_through_the_simulator(tmp_params):
    """Fails if --validate's held-out flights are among those identified on, or if on flights
    of a weak motor the identified set's simulator replay error is not below a tenth of the
    given set's, or the regression's figure is missing beside it.
    """
    from suite.sysid import validate

    truth = variant(
        tmp_params,
        "weak-motor-v",
        r"^thrust_scale = \[1.0, 1.0, 1.0, 1.0\]",
        "thrust_scale = [0.9, 1.0, 1.0, 1.0]",
    )
    v = validate.validate(fly_many(truth, 6), "cf2x_pybullet", CFG, holdout_fraction=0.34)
    r = v.result.report
    val = r["validation"]
    assert len(val["heldout_flights"]) == 2
    assert not set(val["heldout_flights"]) & set(r["flights"])
    assert val["simulator_identified"] < 0.1 * val["simulator_given"]
    assert r["heldout_error_before"] == val["simulator_given"]
    assert r["heldout_error_after"] == val["simulator_identified"]
    assert np.isfinite(val["regression_declared_refit"]) and np.isfinite(
        val["regression_identified"]
    )
    assert v.identified.thrust_scale[0] == pytest.approx(0.9, abs=0.01)
    assert set(val["per_flight"]) == set(val["heldout_flights"])


def test_validation_needs_three_flights(nominal_flights):
    """Fails if --validate on two flights (none left to hold out) does not say so."""
    from suite.sysid import validate

    with pytest.raises(SysidError, match="at least 3 flights"):
        validate.validate(nominal_flights[:2], "cf2x_pybullet", CFG)


def test_payload_is_a_moved_declared_parameter_reported_and_written(tmp_params, tmp_path):
    """Fails if a 4 g payload (flights of a 31 g drone identified with the 27 g set, the logs
    stating 31 g) is not reported as the one finding, the logged mass replacing the set's
    ("mass (stated in the logs): +15 %"; it was read as a kf error with two drag findings),
    is not written into the new set, or the identified set's simulator replay of held-out
    flights is not far closer to the logs than the set as given.
    """
    from suite.sysid import validate

    truth = variant(tmp_params, "payload", r"^mass_kg = 0.027", "mass_kg = 0.031")
    v = validate.validate(fly_many(truth, 6), "cf2x_pybullet", CFG, holdout_fraction=0.34)
    r = v.result.report
    moved = {(m["term"], m["param"]): m for m in r["declared_moved"]}
    m = moved[("body", "mass_kg")]
    assert m["change_rel"] == pytest.approx(31 / 27 - 1, abs=1e-9)
    # the logged mass replaces the set's: the one finding, no thrust or drag moves
    assert [m["finding"] for m in r["declared_moved"]] == [
        "mass (stated in the logs): +15 % (27.0 -> 31.0 g)"
    ]
    nominal = params_lib.load("cf2x_pybullet")
    assert v.identified.mass_kg == pytest.approx(0.031, rel=1e-9)
    assert v.identified.kf_n_per_rpm2 == pytest.approx(nominal.kf_n_per_rpm2, rel=0.01)
    val = r["validation"]
    assert val["simulator_identified"] < 0.1 * val["simulator_given"]


def test_two_flights_are_too_few_to_name_an_effect(tmp_params):
    """Fails if the loop names an effect, or reports a moved declared parameter as a finding,
    from two flights of a weak motor (one per fold: candidates cannot be separated) instead
    of saying that the flights are too few.
    """
    truth = variant(
        tmp_params,
        "weak-motor-2",
        r"^thrust_scale = \[1.0, 1.0, 1.0, 1.0\]",
        "thrust_scale = [0.9, 1.0, 1.0, 1.0]",
    )
    r = identify(fly_many(truth, 2), "cf2x_pybullet", CFG).report
    assert r["effects_added"] == []
    assert r["too_few_flights"]
    assert "too few flights" in r["rounds"][-1]["stop"]
    # nor a declared parameter: an interval over two flights is no interval
    assert r["declared_moved"] == [] and r["declared_moved_unconfirmed"]


def _undeclared_mass(logs):
    """The logs without their vehicle mass (the payload is not declared)."""
    for g in logs:
        g.meta["vehicle"]["mass_kg"] = None
    return logs


def test_payload_moves_only_the_thrust_scale(tmp_params, tmp_path):
    """Fails if a 4 g payload (mass undeclared in the logs) is reported as more than the one
    finding "mass or thrust: -13 %", or pulls the ground-effect coefficient or the vertical drag
    of the written set more than 1 % / 2 % off the flown ones (one coefficient for the ground
    effect's force and torques was pulled by the mass error to +15 %, the vertical drag to
    +30 %, with it).
    """
    truth = variant(tmp_params, "payload-u", r"^mass_kg = 0.027", "mass_kg = 0.031")
    result = identify(_undeclared_mass(fly_many(truth)), "cf2x_pybullet", CFG)
    r = result.report
    assert [m["finding"] for m in r["declared_moved"]] == ["mass or thrust: -13 %"]
    p = params_lib.load(paramset.write(result, tmp_path / "payload-u-fit.toml", command="test"))
    nominal = params_lib.load()
    assert p.mass_kg == pytest.approx(0.031, rel=0.005)
    assert p.ge_coeff == pytest.approx(nominal.ge_coeff, rel=0.01)
    assert p.drag_k_z == pytest.approx(nominal.drag_k_z, rel=0.02)


def test_payload_and_a_ground_effect_of_the_other_shape_are_both_found(tmp_path):
    """Fails if flights of a 31 g drone with a Cheeseman-Bennett ground effect (the set under
    test: 27 g, Shi's shape, neither declared in the logs) do not give both findings (the
    thrust scale, and the shape with its coefficient), the written set does not carry both
    (mass within 1 %, shape "cheeseman", coefficient within 2 %), or it does not replay the
    held-out flights through the simulator at least 20 times closer than the given set.
    """
    from suite.sysid import validate

    text = NOMINAL.read_text().replace('name = "cf2x_pybullet"', 'name = "payload-cb"')
    text = re.sub(r"^mass_kg = 0.027", "mass_kg = 0.031", text, flags=re.M)
    text = re.sub(r"^(coeff = .*)$", r'\1\nshape = "cheeseman"', text, count=1, flags=re.M)
    truth = tmp_path / "payload-cb.toml"
    truth.write_text(text)
    logs = _undeclared_mass(fly_many(str(truth), 10))
    v = validate.validate(logs, "cf2x_pybullet", CFG, holdout_fraction=0.3)
    r = v.result.report
    findings = [m["finding"] for m in r["declared_moved"]]
    assert findings[0] == "mass or thrust: -13 %"
    assert any(f.startswith("ground-effect shape: shi -> cheeseman") for f in findings)
    assert [e["name"] for e in r["effects_added"]] == ["ground_effect_shape"]
    p = v.identified
    assert p.mass_kg == pytest.approx(0.031, rel=0.01)
    assert p.ge_shape == "cheeseman" and p.ge_coeff == pytest.approx(11.36859, rel=0.02)
    val = r["validation"]
    assert val["simulator_identified"] < 0.05 * val["simulator_given"]
