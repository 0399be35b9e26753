"""The committed leaderboard is what the code flies today (slow: ``make test-slow``)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest
from records import assert_reproduces, same_platform

from leaderboard import protocol as protocol_lib
from leaderboard import results as results_lib
from leaderboard.runner.episodes import AgentSpec, run_episodes

BOARD = Path(__file__).resolve().parents[1] / "leaderboard" / "results"


@pytest.mark.slow
@pytest.mark.parametrize(
    "agent",
    [
        "dslpid",
        "dslpid+corr",
        "sac",
        "sac+corr",
        "pd",
        "pd+corr",
        "pd_dob",
        "pd_dob+corr",
        "oracle",
    ],
)
def test_committed_records_reproduce(agent):
    """Fails if re-flying every protocol episode of a built-in agent (batched worlds) gives a
    record other than the one committed in leaderboard/results/<agent>.json: byte for byte on
    the numerical platform that recorded it (same CPU model and numpy SIMD targets), within the
    protocol's verification tolerance on any other (a warning says which comparison ran).
    """
    committed = json.loads((BOARD / f"{agent}.json").read_text())
    proto = protocol_lib.load(committed["protocol"]["name"])
    episodes = proto.all_episodes()
    flown = run_episodes(proto, AgentSpec(agent), episodes, backend="vector", worlds=64)
    assert len(flown) == len(committed["episodes"]) == len(episodes)
    same = same_platform(committed)
    if not same:
        warnings.warn(
            f"{agent}: recorded on {committed['machine'].get('numerics', 'an unrecorded platform')}"
            f", flown on {results_lib.numerics()}: compared within the verification tolerance",
            stacklevel=1,
        )
    tol = float(proto.verification["tolerance"])
    for got, want in zip(flown, committed["episodes"], strict=True):
        assert_reproduces(got, want, committed, tol)
    if not same:
        differing = sum(got != want for got, want in zip(flown, committed["episodes"], strict=True))
        warnings.warn(
            f"{agent}: {differing} of {len(flown)} records differ in the last digits", stacklevel=1
        )
