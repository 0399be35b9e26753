"""What crazyland perf measures, checked for form (never for speed)."""

from __future__ import annotations

import pytest

from leaderboard import perf


def test_step_shares_cover_the_control_step():
    """Fails if the parts of a control step do not add up to the whole instrumented time, if a
    part is negative, or if the physics or the firmware is never timed.
    """
    out = perf.step_shares(episodes=1)
    shares = out["step_share"]
    assert set(shares) == {"physics", "firmware", "task", "agent", "wrapper"}
    assert sum(shares.values()) == pytest.approx(1.0, abs=1e-9)
    assert all(v >= 0.0 for v in shares.values())
    assert shares["physics"] > 0.0 and shares["firmware"] > 0.0 and out["step_share_steps"] > 0
