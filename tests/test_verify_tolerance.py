"""The re-run comparison's tolerance: absolute for small numbers, relative for large ones."""

from __future__ import annotations

import json
from pathlib import Path

from leaderboard import protocol as protocol_lib
from leaderboard.verify import mismatch

RECORD = json.loads(
    (Path(__file__).resolve().parents[1] / "leaderboard" / "results" / "pd+corr.json").read_text()
)["episodes"][0]
TOL = float(protocol_lib.load().verification["tolerance"])


def _with(**changes) -> dict:
    return {**RECORD, **changes}


def test_last_bits_of_a_large_return_pass():
    """Fails if a return that differs in its ninth significant digit (what another numerical
    platform gives: docs/benchmark.md) counts as a mismatch.
    """
    r = RECORD["episode_return"]
    assert abs(r) > 100
    assert mismatch(RECORD, _with(episode_return=r * (1 + 5e-9)), TOL) is None


def test_a_changed_return_or_error_is_caught():
    """Fails if a return moved by 0.01 % or a radial error moved by 2 um passes the check."""
    r = RECORD["episode_return"]
    assert mismatch(RECORD, _with(episode_return=r * (1 + 1e-4)), TOL) == "episode_return"
    e = RECORD["radial_error_m"]
    assert mismatch(RECORD, _with(radial_error_m=e + 2e-6), TOL) == "radial_error_m"
    p = list(RECORD["final_position_m"])
    p[1] += 2e-6
    assert mismatch(RECORD, _with(final_position_m=p), TOL) == "final_position_m[1]"


def test_none_against_a_number_is_caught():
    """Fails if a missing value (an episode that never touched down) matches a number."""
    assert mismatch(RECORD, _with(landing_time_s=None), TOL) == "landing_time_s"
