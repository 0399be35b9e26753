"""The committed leaderboard is what the code flies today (slow: ``make test-slow``)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from leaderboard import protocol as protocol_lib
from leaderboard.runner.episodes import AgentSpec, run_episodes

BOARD = Path(__file__).resolve().parents[1] / "leaderboard" / "results"


@pytest.mark.slow
@pytest.mark.parametrize(
    "agent", ["dslpid", "dslpid+corr", "sac", "sac+corr", "pd", "pd+corr", "oracle"]
)
def test_committed_records_reproduce(agent):
    """Fails if re-flying every protocol episode of a built-in agent (batched worlds) gives any
    record other than the one committed in leaderboard/results/<agent>.json, byte for byte.
    """
    committed = json.loads((BOARD / f"{agent}.json").read_text())
    proto = protocol_lib.load(committed["protocol"]["name"])
    episodes = proto.all_episodes()
    flown = run_episodes(proto, AgentSpec(agent), episodes, backend="vector", worlds=64)
    assert len(flown) == len(committed["episodes"]) == len(episodes)
    for got, want in zip(flown, committed["episodes"], strict=True):
        assert json.dumps(got, sort_keys=True) == json.dumps(want, sort_keys=True), got
