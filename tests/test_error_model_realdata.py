"""The error model on the real NanoBench flights shipped in assets/data/nanobench."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from baselines.error_model import ErrorModelError, realdata
from suite import flightlog

SUBSET = Path(__file__).resolve().parents[1] / "assets" / "data" / "nanobench"


@pytest.fixture(scope="module")
def flights():
    return realdata.load_flights([SUBSET])


@pytest.fixture(scope="module")
def result(flights):
    return realdata.evaluate(flights)


def test_corrupt_samples_are_excluded_and_counted(flights):
    """Fails if the corrupt tail of B6_linear_ramp_rep4 is used, if its exclusion is not
    counted by reason, or if a flight keeps a sample the quality checks rejected.
    """
    by_id = {f.flight.flight_id: f for f in flights}
    b6 = by_id["B6_linear_ramp_rep4"]
    assert b6.excluded["total"] > 900 and b6.excluded["pwm_out_of_range"] > 900
    assert not b6.landed and b6.flight.true_end_m is None
    for log in flightlog.load_many([SUBSET]):
        f = by_id[log.flight_id]
        assert f.flight.samples == int(log.valid.sum())
        assert f.excluded["total"] == log.exclusion_counts()["total"]
        # the kept truth is exactly the valid Vicon samples
        np.testing.assert_array_equal(f.flight.true_position_m, log.position_m[log.valid])


def test_split_by_flight_never_by_sample(result, flights):
    """Fails if a landed flight is not held out exactly once, is calibrated on itself, or a
    flight that did not land is reported with an end-point error.
    """
    landed = [f.flight.flight_id for f in flights if f.landed]
    held = [r["flight"] for r in result["records"] if r["landed"]]
    assert sorted(held) == sorted(landed)
    for r in result["records"]:
        if r["landed"]:
            fold_size = sum(1 for q in result["records"] if q["fold"] == r["fold"])
            assert r["calibration_flights"] == len(landed) - fold_size
        else:
            assert r["end_xy_m"] is None and r["calibration_flights"] == len(landed)
    assert result["not_landed_flights"] == ["B6_linear_ramp_rep4"]


def test_before_after_are_reported_per_flight(result):
    """Fails if a held-out flight lacks the before/after end-point or along-path error of the
    paper's model, or the EKF-Vicon error is not the order the data README states (cm along
    the path).
    """
    for r in result["records"]:
        assert {"before", "spherical", "spherical+lag"} <= set(r["path_rms_xy_m"])
        assert all(np.isfinite(v) for v in r["path_rms_xy_m"].values())
        if r["end_xy_m"] is not None:
            assert {"before", "spherical"} <= set(r["end_xy_m"])
    s = result["summary"]
    assert 0.005 < s["path_rms_xy_mean_m"]["before"] < 0.08
    assert result["lag"]["tau_median_s"] > 0  # the EKF trails the truth


def test_flights_without_an_onboard_estimate_are_refused():
    """Fails if a log without the EKF belief is silently evaluated."""
    log = flightlog.load_many([SUBSET])[0]
    for name in ("evx", "evy", "evz"):
        log.columns.pop(name)
    with pytest.raises(ErrorModelError, match="no onboard estimate column"):
        realdata.from_log(log)
