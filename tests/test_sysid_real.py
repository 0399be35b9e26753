"""The loop on real data (the shipped NanoBench subset, the Bitcraze thrust stand) and the
``crazyland fly`` / ``crazyland sysid`` commands.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from baselines.dslpid import StraightToTarget
from leaderboard.cli import main
from suite import flightlog
from suite import params as params_lib
from suite.flightlog import files, simulated, thrust_stand
from suite.sysid import SysidConfig, identify, paramset
from suite.sysid.motor_map import fit_thrust_stand

ROOT = Path(__file__).resolve().parent.parent
NANOBENCH = ROOT / "assets" / "data" / "nanobench"
STAND = ROOT / "assets" / "data" / "bitcraze-thrust-stand"


@pytest.fixture(scope="module")
def stand():
    return thrust_stand.read_folder(STAND)


def test_thrust_stand_fit(stand):
    """Fails if the load-cell fit gives a thrust coefficient or a battery dependence far from
    the data (kf about 2.2e-10 N/rpm^2; thrust grows with the voltage).
    """
    fit = fit_thrust_stand(stand)
    assert 2.0e-10 < fit.kf_n_per_rpm2 < 2.4e-10
    assert fit.kf_rms_n < 0.006
    assert 0.2 < fit.with_battery.thrust_per_volt < 0.45
    assert fit.pwm_only.rotor_speed_rad_s(np.array([0.0]))[0] == 0.0  # a stopped motor


@pytest.fixture(scope="module")
def nanobench_result(stand):
    logs = flightlog.load_many([NANOBENCH])
    return identify(logs, "cf2x_pybullet", SysidConfig(bootstrap=40), thrust_stand=stand)


def test_nanobench_subset_finds_the_battery(nanobench_result):
    """Fails if, on the five shipped real flights, the loop adds nothing, does not lower the
    held-out error, misses the battery sag (more thrust per volt at the same command: the
    thrust stand says +0.30 of thrust per volt at hover commands; the flights say more) or
    lets the corrupt tail of B6_linear_ramp_rep4 in.
    """
    r = nanobench_result.report
    added = {e["name"]: e for e in r["effects_added"]}
    assert "battery_voltage" in added
    beta = added["battery_voltage"]["params"]["thrust_per_volt"]
    assert 0.15 < beta < 1.0
    assert r["regression_heldout_error_identified"] < r["regression_heldout_error_declared_refit"]
    ex = r["excluded_samples"]
    assert ex["reasons"]["pwm_out_of_range"] == 910
    assert ex["per_flight"]["B6_linear_ramp_rep4"]["onboard_extrapolated"] >= 910
    names = [x["name"] for x in r["effects_ranked"]]
    assert len(names) == len(set(names)) >= 8
    assert r["mass_known"] is False


def test_nanobench_parameter_set(nanobench_result, tmp_path):
    """Fails if the set written from real data does not load, has no motor map with the
    battery term, or the mass it implies is not a plausible Crazyflie (20-60 g).
    """
    path = tmp_path / "nb-fitted.toml"
    paramset.write(nanobench_result, path, command="test")
    p = params_lib.load(path)
    assert p.motor_map is not None and p.motor_map["thrust_per_volt"] > 0.1
    assert 0.02 < p.mass_kg < 0.06
    assert p.kf_n_per_rpm2 == pytest.approx(2.2e-10, rel=0.1)


def test_nanobench_set_is_complete_without_hand_edits(nanobench_result, tmp_path):
    """Fails if the set sysid writes from real PWM logs lacks what the shipped
    nanobench-fitted carries: the battery's sag over a flight (effect and [battery], fitted by
    suite.sysid.battery to the logged vbat, as the result document says), the firmware's PWM
    clip, and the yaw reaction km (the fitted yaw scale is implausible on these flights, so
    the firmware's thrustToTorque times the stand's kf, with the reason in the comment).
    """
    from suite.sysid import battery
    from suite.sysid.motor_map import CRAZYFLIE_THRUST_TO_TORQUE_M

    r = nanobench_result.report
    path = tmp_path / "nb-complete.toml"
    paramset.write(nanobench_result, path, command="test")
    p = params_lib.load(path)
    assert p.has("battery")
    for key in ("v_start_v", "drain_v_per_s", "sag_v_per_load"):
        assert p.battery[key] == r["battery"][key]
    assert 3.7 < p.battery["v_start_v"] < 4.3 and 0.3 < p.battery["sag_v_per_load"] < 1.5
    # the pipeline's battery is suite.sysid.battery on the same flights and motor map
    logs = [g for g in flightlog.load_many([NANOBENCH]) if g.flight_id in r["flights"]]
    m = nanobench_result.model.motor_map
    again = battery.fit_logs(logs, m, r["battery"]["omega_max_rad_s"], 5, np.random.default_rng(0))
    assert again.drain_v_per_s == pytest.approx(r["battery"]["drain_v_per_s"], rel=1e-9)
    assert p.pwm_limits == (params_lib.DEFAULT_PWM_MIN, params_lib.DEFAULT_PWM_MAX)
    km_scale = r["fitted"]["yaw_torque"]["params"]["km_scale"]
    assert km_scale < 0.05  # the logged commands do not predict the yaw accelerations
    assert p.km_nm_per_rpm2 == pytest.approx(CRAZYFLIE_THRUST_TO_TORQUE_M * p.kf_n_per_rpm2)
    text = path.read_text()
    assert "outside [0.002, 0.075] m" in text and "Inherited from cf2x_pybullet" in text


def test_fly_and_sysid_commands(tmp_path, capsys):
    """Fails if `crazyland fly` does not write logs in the schema, or `crazyland sysid` does
    not write the JSON fields the issue lists and the report's sections and plots.
    """
    out = tmp_path / "flights"
    assert (
        main(
            [
                "fly",
                "--agent",
                "dslpid",
                "--task",
                "land_calm",
                "--seed",
                "0",
                "--episodes",
                "3",
                "--log",
                str(out),
            ]
        )
        == 0
    )
    files = sorted(out.glob("*.parquet"))
    assert len(files) == 3
    log = flightlog.load(files[0])
    assert log.meta["origin"] == "simulated" and log.meta["vehicle"]["mass_kg"] == 0.027
    assert log.meta["task"] == "land_calm-v1" and log.meta["seed"] == 0
    assert log.has("rpm1", "rpm2", "rpm3", "rpm4", "ex", "ey", "ez", "vx", "wx")
    one = tmp_path / "one.csv"
    assert (
        main(["fly", "--agent", "dslpid", "--task", "land_calm", "--seed", "5", "--log", str(one)])
        == 0
    )
    assert flightlog.load(one).meta["seed"] == 5

    js = tmp_path / "r.json"
    rep = tmp_path / "report"
    assert (
        main(
            [
                "sysid",
                str(out),
                "--json",
                str(js),
                "--bootstrap",
                "20",
                "--quiet",
                "--report",
                str(rep),
            ]
        )
        == 0
    )
    md = (rep / "report.md").read_text()
    for section in (
        "## Data",
        "## Declared model, fitted",
        "## Residual",
        "## Candidate",
        "## Effects added",
        "## The simulator's error",
        "## The regression's own held-out error",
    ):
        assert section in md
    assert (rep / "ranking.png").stat().st_size > 1000
    assert json.loads((rep / "sysid.json").read_text())["flights"] == [p.stem for p in files]
    r = json.loads(js.read_text())
    for key in (
        "excluded_samples",
        "effects_ranked",
        "effects_added",
        "heldout_error_before",
        "regression_heldout_error_declared_refit",
        "regression_heldout_error_identified",
        "heldout_metric",
        "params_out",
    ):
        assert key in r
    assert {"count", "reasons"} <= set(r["excluded_samples"])
    assert all(set(x) >= {"name", "explained_fraction_heldout"} for x in r["effects_ranked"])
    vals = [x["explained_fraction_heldout"] for x in r["effects_ranked"]]
    assert vals == sorted(vals, reverse=True)
    assert r["heldout_metric"]["unit"] == "m" and r["heldout_metric"]["name"]
    assert r["effects_added"] == [] and r["params_out"] is None
    assert "run time" in capsys.readouterr().out


def test_sysid_bad_input_is_one_line(tmp_path, capsys):
    """Fails if a missing log or a log without a required column gives a traceback, or the
    message does not name the file and the column.
    """
    assert main(["sysid", str(tmp_path / "nope.parquet")]) == 2
    err = capsys.readouterr().err.strip()
    assert "nope.parquet" in err and "\n" not in err
    bad = tmp_path / "bad.csv"
    bad.write_text("t,px,py,qw,qx,qy,qz,rpm1,rpm2,rpm3,rpm4\n0,0,0,1,0,0,0,1,1,1,1\n")
    assert main(["sysid", str(bad), str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "bad.csv" in err and "'pz'" in err
    assert (
        main(["fly", "--agent", "dslpid", "--task", "land_calm", "--log", str(tmp_path / "x.txt")])
        == 2
    )
    assert "x.txt" in capsys.readouterr().err


@pytest.fixture(scope="module")
def three_flights():
    return [simulated.fly(StraightToTarget(), "land_calm", seed) for seed in range(3)]


def test_log_in_millimetres_names_the_unit(three_flights, tmp_path, capsys):
    """Fails if sysid on logs whose positions are in millimetres stops with "only 0 flight(s)
    have usable samples" without the unit flag that says pz looks like mm.
    """
    for log in three_flights:
        mm = flightlog.FlightLog(
            {k: (v * 1000.0 if k in ("px", "py", "pz") else v) for k, v in log.columns.items()},
            log.meta,
            log.extras,
        )
        files.write(mm, tmp_path / f"{log.flight_id}.csv")
    assert main(["sysid", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "only 0 flight(s) have usable samples" in err and "\n" not in err
    assert "pz: |values| up to" in err and "mm in a metre column?" in err


def test_excluded_samples_line_says_the_parts_overlap(three_flights, tmp_path, capsys):
    """Fails if the excluded-samples line gives the log checks' total (a sample failing several
    checks counted once) beside per-check counts that add up to more without saying so, or
    counts the not-flight samples (on or near the floor, motors off) among the checks.
    """
    paths = []
    for log in three_flights:
        cols = dict(log.columns)
        cols["px"] = cols["px"].copy()
        cols["px"][100:104] += 5.0  # a jump away from the estimate: two checks per sample
        paths.append(
            files.write(
                flightlog.FlightLog(cols, log.meta, log.extras),
                tmp_path / f"{log.flight_id}.parquet",
            )
        )
    logs = [flightlog.load(p) for p in paths]
    union = sum(g.exclusion_counts()["total"] for g in logs)
    per_check: dict[str, int] = {}
    for g in logs:
        for k, v in g.exclusion_counts().items():
            if k != "total":
                per_check[k] = per_check.get(k, 0) + v
    assert len(per_check) >= 2 and sum(per_check.values()) > union  # the parts overlap
    args = ["sysid", str(tmp_path), "--quiet", "--max-effects", "0", "--bootstrap", "10"]
    assert main(args) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("excluded samples"))
    checks_part, _, rest = line.partition("); ")
    assert f"excluded samples: {union} failed the log checks, each counted once" in checks_part
    assert "a sample can fail several" in checks_part
    for k, v in per_check.items():
        assert f"{k} {v}" in checks_part
    assert "on_or_near_floor" not in checks_part and "motors_off" not in checks_part
    assert "not flight (on_or_near_floor" in rest


def _edit_sidecar(log_path, edit) -> None:
    """Rewrites the JSON sidecar of a written CSV log after ``edit(meta)`` changed it in place."""
    side = files.sidecar_path(log_path)
    meta = json.loads(side.read_text())
    edit(meta)
    side.write_text(json.dumps(meta))


def test_sidecar_vehicle_string_is_exit_2_naming_file_and_field(three_flights, tmp_path, capsys):
    """Fails if `crazyland sysid` on a CSV log whose sidecar's ``vehicle`` is a string ends
    in an internal error (exit 1) instead of one line naming the sidecar and the field, exit
    2.
    """
    path = files.write(three_flights[0], tmp_path / "a.csv")
    _edit_sidecar(path, lambda meta: meta.update(vehicle="cf2"))
    assert main(["sysid", str(path), str(path), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "a.json" in err and "'vehicle'" in err and "\n" not in err
    assert "internal error" not in err


def test_bad_physics_step_or_mixed_masses_are_exit_2_naming_the_field(
    three_flights, tmp_path, capsys
):
    """Fails if `crazyland sysid` on a log whose sidecar's ``physics_step_s`` is a string, or
    on logs stating different vehicle masses, ends in an internal error (or runs) instead of
    one line naming the field, exit 2.
    """
    a = files.write(three_flights[0], tmp_path / "a.csv")
    b = files.write(three_flights[1], tmp_path / "b.csv")
    _edit_sidecar(a, lambda meta: meta.update(physics_step_s="2 ms"))
    assert main(["sysid", str(a), str(b), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "'physics_step_s'" in err and "\n" not in err and "internal error" not in err

    def another_mass(meta):
        meta["physics_step_s"] = 0.002
        meta["vehicle"]["mass_kg"] = 0.031

    _edit_sidecar(a, another_mass)
    assert main(["sysid", str(a), str(b), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "'vehicle.mass_kg'" in err and "different" in err and "\n" not in err


def test_sysid_validate_on_the_shipped_flights(tmp_path, capsys):
    """Fails if `crazyland sysid --validate` on the five shipped NanoBench flights does not
    hold out a flight, replay it through the simulator with the given and the identified set
    (the identified set nearer the logs: the given 27 g set with DSLPID's PWM line climbs
    away), print both beside the regression's figure, and plot simulated against measured
    paths in the report.
    """
    rep = tmp_path / "rep"
    js = tmp_path / "v.json"
    args = ["sysid", str(NANOBENCH), "--thrust-stand", str(STAND), "--validate", "--quiet"]
    args += ["--bootstrap", "20", "--report", str(rep), "--json", str(js)]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "simulator replay of 1 held-out flights" in out and "the regression on" in out
    v = json.loads(js.read_text())["validation"]
    (held,) = v["heldout_flights"]
    assert held not in json.loads(js.read_text())["flights"]
    assert v["simulator_identified"] < 0.5 * v["simulator_given"]
    assert (rep / f"replay_{held}.png").stat().st_size > 5000
    assert "## The simulator's error on held-out flights" in (rep / "report.md").read_text()


def test_rotational_trace_on_the_shipped_flights(stand):
    """Fails if the rotational trace on the shipped flights does not find what docs/sysid.md
    reports: the nominal M1..M4 layout the best of the 96 orders and signs, the commands
    coherent with the angular accelerations at 2-5 Hz (> 0.5) while the zero-lag torque
    scale stays far below 1 (< 0.2) at every latency of the scan.
    """
    import dataclasses

    from suite.sysid import rotation

    logs = flightlog.load_many([NANOBENCH])
    fit = fit_thrust_stand(stand)
    mm = dataclasses.replace(fit.pwm_only, thrust_per_volt=0.41)
    r = rotation.trace(logs, params_lib.load("cf2x_pybullet"), mm, fit.kf_n_per_rpm2)
    assert r["layout_best"]["order"] == [0, 1, 2, 3] and r["layout_best"]["signs"] == [1, 1]
    assert r["coherence_bands"]["2-5 Hz"]["coherence"] > 0.5
    assert max(x["scale"] for x in r["latency_scan"]) < 0.2
