"""Flight logs: the schema loader's errors, corrupt-sample detection, unit flags, importers."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from suite import flightlog
from suite.flightlog import nanobench, quality, thrust_stand
from suite.flightlog.log import FlightLogError

ROOT = Path(__file__).resolve().parent.parent
NANOBENCH = ROOT / "assets" / "data" / "nanobench"
STAND = ROOT / "assets" / "data" / "bitcraze-thrust-stand"
CORRUPT = NANOBENCH / "B6_linear_ramp_rep4.parquet"
CLEAN = NANOBENCH / "B8_star_medium_rep2.parquet"


def _hover_columns(n=300, dt=0.01, rng=None):
    rng = rng or np.random.default_rng(0)
    t = np.arange(n) * dt
    cols = {
        "t": t,
        "px": 0.01 * rng.standard_normal(n),
        "py": 0.01 * rng.standard_normal(n),
        "pz": 1.0 + 0.01 * rng.standard_normal(n),
        "qw": np.ones(n),
        "qx": np.zeros(n),
        "qy": np.zeros(n),
        "qz": np.zeros(n),
    }
    for i in range(1, 5):
        cols[f"rpm{i}"] = 15000 + 50 * rng.standard_normal(n)
    return cols


def _write_csv(path: Path, cols: dict) -> Path:
    names = list(cols)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for i in range(len(cols[names[0]])):
            w.writerow([cols[k][i] for k in names])
    return path


# ---- NanoBench: the real files --------------------------------------------------------------


@pytest.fixture(scope="module")
def corrupt():
    return flightlog.load(CORRUPT)


@pytest.fixture(scope="module")
def clean():
    return flightlog.load(CLEAN)


def test_corrupt_flight_tail_is_detected_and_excluded(corrupt):
    """Fails if the extrapolated tail of B6_linear_ramp_rep4 (PWM above 65535 and below 0,
    EKF drifting away from Vicon) is not found, or if the detection leaks into the good part.
    """
    pwm = corrupt.pwm
    out_of_range = (pwm > 65535).any(axis=1) | (pwm < 0).any(axis=1)
    assert out_of_range.sum() == 910  # counted in the raw file
    assert np.array_equal(corrupt.flags["pwm_out_of_range"], out_of_range)
    tail = corrupt.flags["onboard_extrapolated"]
    first = int(np.flatnonzero(tail[100:])[0]) + 100  # skip the short extrapolation at start
    # the fill starts a few samples before PWM crosses 65535 and runs to the end
    assert tail[first:].all()
    assert 0 < int(np.flatnonzero(out_of_range)[0]) - first < 10
    assert 23.0 < corrupt.t[first] < 23.2
    # every sample whose EKF is off by metres is excluded; what is left agrees with Vicon
    err = np.linalg.norm(corrupt.estimate_position_m - corrupt.position_m, axis=1)
    assert err.max() > 1.0
    assert corrupt.excluded[err > 0.5].all()
    assert err[corrupt.valid].max() < 0.1
    counts = corrupt.exclusion_counts()
    assert counts["pwm_out_of_range"] == 910 and counts["total"] == 913
    assert counts["estimate_divergence"] > 400


def test_clean_flight_keeps_almost_everything(clean):
    """Fails if the checks reject real data (a false positive) or the EKF-Vicon difference of
    a clean flight is not the few centimetres the dataset documents.
    """
    counts = clean.exclusion_counts()
    assert "pwm_out_of_range" not in counts and "estimate_divergence" not in counts
    assert counts["total"] < 0.02 * len(clean)
    err = np.linalg.norm(clean.estimate_position_m - clean.position_m, axis=1)[clean.valid]
    assert 0.01 < np.sqrt(np.mean(err**2)) < 0.10
    assert clean.unit_flags == []


def test_nanobench_mapping_to_canonical_columns(clean):
    """Fails if the importer mixes up the quaternion order, the accelerometer unit, the EKF
    pitch sign or the time origin.
    """
    q = clean.quaternion
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-3)
    assert np.all(q[:, 0] > 0.9)  # nearly level: w is the scalar part
    assert clean.t[0] == 0.0 and clean.meta["t0_unix_s"] > 1.7e9
    # accelerometer: at rest before take-off, about +g along body z, in m/s^2
    rest = slice(5, 60)
    assert 9.0 < np.median(clean["acc_z"][rest]) < 10.5
    # EKF attitude in rad with Vicon's pitch sign
    ok = clean.valid
    assert np.corrcoef(clean["epitch"][ok], clean["pitch"][ok])[0, 1] > 0.9
    assert np.corrcoef(clean["eroll"][ok], clean["roll"][ok])[0, 1] > 0.9
    assert abs(np.dot(clean.estimate_quaternion[1000], q[1000])) > 0.99
    assert clean.meta["nanobench"]["trajectory_type"] == "star"
    assert clean.meta["vehicle"]["params"] == "cf2x_pybullet"
    assert clean.meta["vehicle"]["mass_kg"] is None
    assert clean.input_kind == "pwm"


def test_gaps_in_time_are_found():
    """Fails if the 20-30 ms holes of B5_helix_fast_rep1 (five of them) are missed."""
    log = flightlog.load(NANOBENCH / "B5_helix_fast_rep1.parquet")
    assert len(log.gaps) == 5
    assert all(0.015 < g.duration_s < 0.045 for g in log.gaps)
    assert log.flags["gap"].sum() == 5


def test_load_many_folder_and_unique_ids(tmp_path):
    """Fails if a folder is not expanded into its flights, or a duplicate id passes."""
    logs = flightlog.load_many([NANOBENCH])
    assert [g.flight_id for g in logs] == sorted(p.stem for p in NANOBENCH.glob("*.parquet"))
    cols = _hover_columns()
    _write_csv(tmp_path / "a.csv", cols)
    (tmp_path / "sub").mkdir()
    _write_csv(tmp_path / "sub" / "a.csv", cols)
    with pytest.raises(FlightLogError, match="appears twice"):
        flightlog.load_many([tmp_path / "a.csv", tmp_path / "sub"])


def test_metadata_yaml_subset():
    """Fails if the metadata parser drops nested maps or lists."""
    text = "a: 1\nparams:\n  speeds:\n  - 0.25\n  - 0.5\n  x: 2.0\nname: 'B6'\nflag: true\n"
    meta = nanobench.parse_metadata(text)
    assert meta == {"a": 1, "params": {"speeds": [0.25, 0.5], "x": 2.0}, "name": "B6", "flag": True}
    with pytest.raises(FlightLogError, match="line 1"):
        nanobench.parse_metadata("not yaml at all\n", where="m.yaml")


# ---- the canonical loader: strict and clear --------------------------------------------------


def test_missing_required_column_is_named(tmp_path):
    """Fails if a log without 'pz' loads, or the message does not name 'pz' and the file."""
    cols = _hover_columns()
    del cols["pz"]
    p = _write_csv(tmp_path / "f.csv", cols)
    with pytest.raises(FlightLogError, match=r"f\.csv.*missing required column\(s\) 'pz'"):
        flightlog.load(p)


def test_incomplete_inputs_are_named(tmp_path):
    """Fails if a log with pwm1..pwm3 (no pwm4) or pwm without vbat loads silently."""
    cols = _hover_columns()
    for i in range(1, 5):
        cols[f"pwm{i}"] = cols.pop(f"rpm{i}") * 3
    cols["vbat"] = np.full(cols["t"].size, 3.9)
    del cols["pwm4"]
    with pytest.raises(FlightLogError, match="'pwm4'"):
        flightlog.load(_write_csv(tmp_path / "a.csv", cols))
    cols["pwm4"] = cols["pwm1"]
    del cols["vbat"]
    with pytest.raises(FlightLogError, match="'vbat'"):
        flightlog.load(_write_csv(tmp_path / "b.csv", cols))
    cols = _hover_columns()
    del cols["rpm3"]
    with pytest.raises(FlightLogError, match="'rpm3'"):
        flightlog.load(_write_csv(tmp_path / "c.csv", cols))


def test_partial_group_non_numeric_and_time_order(tmp_path):
    """Fails if half an estimate group, a word in a number column or time running backwards
    is accepted, or the message does not say which column and row.
    """
    cols = _hover_columns()
    cols["ex"] = cols["px"]
    with pytest.raises(FlightLogError, match="estimate_position is incomplete.*ey"):
        flightlog.load(_write_csv(tmp_path / "a.csv", cols))
    cols = _hover_columns()
    cols["px"] = cols["px"].astype(object)
    cols["px"][7] = "oops"
    with pytest.raises(FlightLogError, match=r"column 'px' row 9: 'oops'"):
        flightlog.load(_write_csv(tmp_path / "b.csv", cols))
    cols = _hover_columns()
    cols["t"][50] = cols["t"][48]
    with pytest.raises(FlightLogError, match="'t' must increase; row 50"):
        flightlog.load(_write_csv(tmp_path / "c.csv", cols))


def test_missing_file_and_unknown_format(tmp_path):
    """Fails if a missing file or a .txt log is not reported with its name."""
    with pytest.raises(FlightLogError, match="nope.parquet: no such flight-log file"):
        flightlog.load(tmp_path / "nope.parquet")
    (tmp_path / "x.txt").write_text("t,px\n")
    with pytest.raises(FlightLogError, match="unknown flight-log format '.txt'"):
        flightlog.load(tmp_path / "x.txt")
    (tmp_path / "bad.parquet").write_bytes(b"not parquet")
    with pytest.raises(FlightLogError, match="bad.parquet: not a readable Parquet file"):
        flightlog.load(tmp_path / "bad.parquet")


def test_round_trip_parquet_and_csv(tmp_path):
    """Fails if writing then reading a log changes a column, the metadata or the extras."""
    cols = _hover_columns()
    cols["vx"] = cols["vy"] = cols["vz"] = np.zeros(cols["t"].size)
    log = flightlog.make(
        cols,
        {
            "flight_id": "hover",
            "origin": "simulated",
            "vehicle": {"mass_kg": 0.027, "params": "cf2x_pybullet"},
        },
        extras={"note": np.arange(cols["t"].size, dtype=float)},
    )
    for name in ("h.parquet", "h.csv"):
        flightlog.write(log, tmp_path / name)
        back = flightlog.load(tmp_path / name)
        assert back.flight_id == "hover"
        assert back.meta["vehicle"]["mass_kg"] == 0.027
        for k, v in log.columns.items():
            np.testing.assert_array_equal(back[k], v)
        np.testing.assert_array_equal(back["note"], log["note"])
    assert (tmp_path / "h.json").exists()  # the CSV's sidecar


# ---- corrupt samples and units on synthetic logs --------------------------------------------


def test_synthetic_corruptions_are_each_named(rng):
    """Fails if a NaN, an out-of-range PWM, an estimate jump, a gap or a bad quaternion is
    missed, or blamed on another reason.
    """
    cols = _hover_columns(rng=rng)
    n = cols["t"].size
    for i in range(1, 5):
        cols[f"pwm{i}"] = 50000 + 500 * rng.standard_normal(n)
        del cols[f"rpm{i}"]
    cols["vbat"] = np.linspace(4.1, 3.6, n)
    cols["ex"], cols["ey"], cols["ez"] = cols["px"] + 0.02, cols["py"].copy(), cols["pz"].copy()
    cols["pwm2"][40] = 70000
    cols["px"][60] = np.nan
    cols["ex"][80:] += 2.0  # a jump of the estimate, which then stays off
    cols["t"][200:] += 0.03  # a 40 ms step
    cols["qw"][250] = 0.5
    log = flightlog.make(cols, {"flight_id": "synthetic"})
    f = log.flags
    assert np.flatnonzero(f["pwm_out_of_range"]).tolist() == [40]
    assert 60 in np.flatnonzero(f["nonfinite"])
    assert np.flatnonzero(f["estimate_jump"]).tolist() == [80]
    assert f["estimate_divergence"][80:].all() and not f["estimate_divergence"][:80].any()
    assert np.flatnonzero(f["gap"]).tolist() == [200]
    assert np.flatnonzero(f["nonunit_quaternion"]).tolist() == [250]
    assert not f["onboard_extrapolated"].any() and not f["onboard_gap"].any()
    counts = log.exclusion_counts()
    assert counts["pwm_out_of_range"] == 1 and counts["gap"] == 1
    kept = log.excluding(["pwm_out_of_range"])
    assert kept.exclusion_counts() == {"pwm_out_of_range": 1, "total": 1}


def test_straight_runs_find_fills_not_noise_or_saturation(rng):
    """Fails if a linear fill is missed, or a noisy or saturated (constant) signal is called
    a fill.
    """
    x = 50000 + 300 * rng.standard_normal(200)
    x[100:130] = np.linspace(x[99], x[99] + 3000, 31)[1:]
    x[150:180] = 65535.0
    mask = quality.straight_runs(x.astype(np.float32), 10, 1e-3)
    assert mask[101:129].all()
    assert not mask[:98].any() and not mask[150:180].any() and not mask[182:].any()


def test_unit_flags(rng):
    """Fails if degrees in a rate column, g in the accelerometer, mm positions or Euler
    degrees go unflagged, or a correct log is flagged.
    """
    cols = _hover_columns(rng=rng)
    n = cols["t"].size
    cols["wx"], cols["wy"], cols["wz"] = 0.3 * rng.standard_normal((3, n))
    cols["acc_x"], cols["acc_y"], cols["acc_z"] = np.zeros(n), np.zeros(n), np.full(n, 9.81)
    assert flightlog.make(cols).unit_flags == []
    bad = dict(cols)
    bad["wx"] = np.degrees(cols["wx"]) * 60
    bad["acc_z"] = np.ones(n)
    bad["px"] = cols["px"] * 1000 + 500
    flags = {
        u.column for u in flightlog.make(bad, extras={"roll": np.linspace(-30, 30, n)}).unit_flags
    }
    assert flags == {"wx", "acc_x,acc_y,acc_z", "px", "roll"}


# ---- the thrust stand -----------------------------------------------------------------------


def test_thrust_stand_import():
    """Fails if the Bitcraze load-cell files are misread (row count, units, rotor columns)."""
    d = thrust_stand.read(STAND / "cf2.1-stock-prop.csv")
    assert len(d) == 2573 and d.rpm.shape == (2573, 4)
    top = d.pwm == d.pwm.max()
    # full throttle lifts nearly twice the 27 g drone (0.26 N): about 50 g-force in all
    assert 0.4 < np.median(d.thrust_n[top]) < 0.6
    assert 3.0 < np.median(d.vbat_v) < 4.3
    assert d.spinning.sum() > 1000
    assert len(thrust_stand.read_folder(STAND)) == 2


def test_thrust_stand_missing_column(tmp_path):
    """Fails if a thrust-stand file without 'vbat[V]' loads, or the message does not say so."""
    p = tmp_path / "s.csv"
    p.write_text("weight[g],pwm,rpm1,rpm2,rpm3,rpm4,v[V],i[A],p[W]\n1,2,3,4,5,6,7,8,9\n")
    with pytest.raises(FlightLogError, match=r"missing column\(s\) 'vbat\[V\]'"):
        thrust_stand.read(p)


def test_smooth_clean_commands_are_not_called_a_fill():
    """Fails if a clean, noise-free log whose four motor commands ramp smoothly together
    (one mixer: one source, not four) has any sample excluded as onboard_extrapolated or
    onboard_gap while its gyro does not ramp; a fill of every onboard channel at once is
    still found (the corrupt tail of B6_linear_ramp_rep4 elsewhere in this file).
    """
    from suite.flightlog.log import make

    t = np.arange(0.0, 10.0, 0.01)
    cols = {
        "t": t,
        "px": 0.1 * t,
        "py": np.zeros_like(t),
        "pz": 1.0 + 0.0 * t,
        "qw": np.ones_like(t),
        "qx": np.zeros_like(t),
        "qy": np.zeros_like(t),
        "qz": np.zeros_like(t),
        "wx": 0.2 * np.sin(3.0 * t),
        "wy": 0.1 * np.cos(2.0 * t),
        "wz": np.zeros_like(t),
        "vbat": 4.0 - 0.01 * t,
    }
    for i in range(1, 5):
        cols[f"pwm{i}"] = 40000.0 + 300.0 * t + 10.0 * i
    log = make(cols, {"flight_id": "smooth", "origin": "real"})
    counts = log.exclusion_counts()
    assert counts.get("onboard_extrapolated", 0) == 0
    assert counts.get("onboard_gap", 0) == 0
    assert log.valid.all()


def test_sidecar_vehicle_of_a_wrong_type_is_one_line_naming_file_and_field(tmp_path):
    """Fails if a CSV log whose sidecar gives ``vehicle`` as a string (or a mass as a word)
    is not refused with a FlightLogError naming the sidecar and the field.
    """
    import json

    t = np.arange(0.0, 1.0, 0.01)
    cols = {
        "t": t,
        "px": 0 * t,
        "py": 0 * t,
        "pz": 0 * t + 1,
        "qw": 1 + 0 * t,
        "qx": 0 * t,
        "qy": 0 * t,
        "qz": 0 * t,
    }
    cols.update({f"rpm{i}": 0 * t + 15000 for i in range(1, 5)})
    p = _write_csv(tmp_path / "f.csv", cols)
    for vehicle, field in (("cf2", "'vehicle'"), ({"mass_kg": "heavy"}, "'vehicle.mass_kg'")):
        (tmp_path / "f.json").write_text(json.dumps({"vehicle": vehicle}))
        with pytest.raises(flightlog.FlightLogError) as e:
            flightlog.load(p)
        msg = str(e.value)
        assert "f.json" in msg and field in msg and "\n" not in msg


def test_published_nanobench_csv_is_read_like_the_parquet(tmp_path):
    """Fails if a NanoBench flight written as the dataset publishes it (CSV, quaternion
    scalar last, the upstream column names, metadata YAML beside it) is not read, or reads
    differently from the same flight's Parquet file.
    """
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    src = NANOBENCH / "B2_circle_slow_rep2.parquet"
    dst = tmp_path / src.with_suffix(".csv").name
    pacsv.write_csv(pq.read_table(src), dst)
    meta = src.with_name(src.stem + "_metadata.yaml")
    (tmp_path / meta.name).write_text(meta.read_text())
    a, b = flightlog.load(dst), flightlog.load(src)
    assert a.input_kind == "pwm" and a.flight_id == b.flight_id
    assert a.meta["nanobench"] == b.meta["nanobench"]
    np.testing.assert_allclose(a["pz"], b["pz"], atol=1e-6)
    np.testing.assert_allclose(a.pwm, b.pwm, atol=1e-3)
    assert (a.valid == b.valid).all()
