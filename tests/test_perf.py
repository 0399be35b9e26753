"""What crazyland perf measures, checked for form (never for speed)."""

from __future__ import annotations

import pytest

from leaderboard import perf


@pytest.mark.parametrize("python_loop", [False, True])
def test_step_shares_cover_the_control_step(python_loop, monkeypatch):
    """Fails if the parts of a control step do not add up to the whole instrumented time, if a
    part is negative, if the physics is never timed, if the default run does not fly the
    fused C step (or the Python-loop run does), or if the firmware is timed on the fused step
    (it runs inside physics) or not timed on the Python inner loop.
    """
    from suite import physics as physics_lib

    calls = [0]
    fused = physics_lib._quadrotor.control_step

    def counted(*args):
        calls[0] += 1
        return fused(*args)

    monkeypatch.setattr(physics_lib._quadrotor, "control_step", counted)
    out = perf.step_shares(episodes=1, python_loop=python_loop)
    end = "_python_loop" if python_loop else ""
    assert calls[0] == (0 if python_loop else out[f"step_share_steps{end}"])  # one a step
    shares = out[f"step_share{end}"]
    assert set(shares) == {"physics", "firmware", "task", "agent", "wrapper"}
    assert sum(shares.values()) == pytest.approx(1.0, abs=1e-9)
    assert all(v >= 0.0 for v in shares.values())
    assert shares["physics"] > 0.0 and out[f"step_share_steps{end}"] > 0
    assert (shares["firmware"] > 0.0) == python_loop


def test_env_kind_rates_and_sac_collection_form():
    """Fails if the RL env comparison misses an env kind or a ratio, if a ratio is not the
    ratio of the reported rates, or if the SAC collection stores fewer transitions in its
    replay buffer than it collected."""
    (row,) = perf.env_kind_rates(worlds=(4,), frames=40, repeats=1, min_steps=20)
    assert row["worlds"] == 4 and row["env_steps_per_run"] == 20
    for kind in ("torchrl", "gymnasium"):
        assert row[f"{kind}_to_bare"] == pytest.approx(
            row[f"{kind}_frames_per_s"] / row["bare_control_steps_per_s"]
        )
    c = perf.sac_collection_rate(worlds=4, batches=2, per_world=5)
    assert c["sac_collect_frames"] == 2 * 4 * 5
    assert c["sac_collect_buffer_len"] == 3 * 4 * 5
    assert 0.0 < c["sac_collect_env_share"] < 1.0
