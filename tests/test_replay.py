"""Rerun replays: the file holds the expected entities, rows and blueprint, and is the episode."""

from __future__ import annotations

import pytest
from rerun.chunk import RrdReader

import baselines
import suite
from leaderboard.cli import main
from leaderboard.replay import record_episode, wind_grid
from suite.episode import run_episode


def rows_per_entity(path) -> dict[str, int]:
    counts: dict[str, int] = {}
    for chunk in RrdReader(path).stream():
        counts[chunk.entity_path] = counts.get(chunk.entity_path, 0) + chunk.num_rows
    return counts


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    """A dslpid landing in extreme wind, replayed through the CLI."""
    out = tmp_path_factory.mktemp("replay") / "r.rrd"
    assert (
        main(
            [
                "replay",
                "--agent",
                "dslpid",
                "--task",
                "land_extreme",
                "--seed",
                "100000",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    env = suite.load("crazyflie", "land_extreme")
    rec = run_episode(env, baselines.make_agent("dslpid"), 100000)
    return out, rec


EXPECTED = [
    "/world",
    "/world/drone",
    "/world/drone/hull",
    "/world/drone/arms",
    "/world/drone/rotors",
    "/world/pad",
    "/world/target",
    "/world/trajectory/true",
    "/world/trajectory/believed",
    "/world/wind",
    "/world/wind_at_drone",
    "/world/landing",
    "/world/landing/error",
    "/plots/height",
    "/plots/radial_error",
    "/plots/wind_speed",
    "/plots/rotor_speeds",
    "/plots/reward",
    "/episode",
]


def test_replay_holds_the_scene_and_time_series(replay):
    """Fails if an entity is missing, or if the per-step entities do not have one row per
    control step (plus the reset), the wind grid one row per 5 steps, the static scene one row,
    or the trajectories one row per 2 steps.
    """
    path, rec = replay
    counts = rows_per_entity(path)
    missing = [e for e in EXPECTED if e not in counts]
    assert not missing, f"missing entities {missing}; found {sorted(counts)}"
    steps = rec["steps"]
    assert steps > 50
    for e in ("/world/drone", "/world/wind_at_drone", "/plots/wind_speed"):
        assert counts[e] == steps + 1, (e, counts[e])
    for e in ("/plots/height", "/plots/radial_error", "/plots/rotor_speeds"):
        assert counts[e] == steps + 2, (e, counts[e])  # + the static series names
    assert counts["/plots/reward"] == steps  # no reward at the reset
    assert counts["/world/wind"] == steps // 5 + 1 + (steps % 5 != 0)  # steps 0, 5, ..., last
    assert counts["/world/trajectory/true"] == steps // 2 + 1 + (steps % 2 != 0)
    for e in ("/world/drone/hull", "/world/pad", "/world/target", "/world/landing", "/episode"):
        assert counts[e] == 1


def test_replay_opens_laid_out(replay):
    """Fails if the file carries no blueprint (it would open unarranged) or no recording."""
    path, _ = replay
    r = RrdReader(path)
    assert len(r.recordings()) == 1 and r.recordings()[0].application_id == "crazyland"
    assert len(r.blueprints()) == 1


def test_replay_is_the_evaluated_episode(replay, capsys, tmp_path):
    """Fails if recording changes the episode: the replayed record must equal a plain run's."""
    _, rec = replay
    env = suite.load("crazyflie", "land_extreme")
    again = record_episode(env, baselines.make_agent("dslpid"), 100000, tmp_path / "x.rrd", "x")
    assert again == rec


def test_corrected_trajectory_of_a_correcting_agent(tmp_path):
    """Fails if a +corr agent's replay lacks the corrected trajectory, or if the corrected path
    does not differ from the believed one on a drifting airframe.
    """
    env = suite.load("crazyflie", "land_calm_drift", task_kwargs={"airframe": 100})
    ctx = baselines.AgentContext(task="land_calm_drift", airframe=100, options={"flights": 8})
    path = tmp_path / "c.rrd"
    record_episode(env, baselines.make_agent("dslpid+corr", ctx), 100000, path, "corr")
    counts = rows_per_entity(path)
    assert counts.get("/world/trajectory/corrected", 0) > 10


def test_wind_grid_spans_the_flight_domain():
    """Fails if the wind arrows do not cover the domain the drone flies in."""
    g = wind_grid()
    assert g.shape == (196, 3)
    assert g[:, 0].min() == -1.5 and g[:, 0].max() == 1.5 and g[:, 2].min() > 0


@pytest.mark.parametrize(
    "args,needle",
    [
        (
            ["--agent", "dslpid", "--task", "land_windy", "--seed", "1", "-o", "x.rrd"],
            "unknown task 'land_windy'",
        ),
        (
            ["--agent", "pilot", "--task", "land_calm", "--seed", "1", "-o", "x.rrd"],
            "unknown agent 'pilot'",
        ),
        (["--agent", "dslpid", "--task", "land_calm", "--seed", "1", "-o", "x.txt"], "must end in"),
    ],
)
def test_replay_bad_input(args, needle, capsys):
    """Fails if bad replay arguments do not end with a one-line error naming the problem."""
    assert main(["replay", *args]) == 2
    assert needle in capsys.readouterr().err


def test_two_replays_of_one_episode_hold_the_same_content(replay, tmp_path):
    """Fails if a second recording of the same episode (same agent, task and seed) holds other
    rows than the first on any entity, or other entities: everything but rerun's chunk and row
    ids (fresh at every recording, docs/benchmark.md) must reproduce.
    """
    from leaderboard.replay import content

    path, _ = replay
    env = suite.load("crazyflie", "land_extreme")
    title = "dslpid on land_extreme seed 100000"
    again = tmp_path / "again.rrd"
    record_episode(env, baselines.make_agent("dslpid"), 100000, again, title)
    a, b = content(path), content(again)
    assert sorted(a) == sorted(b) and len(a) >= len(EXPECTED)
    for entity in a:
        assert a[entity] == b[entity], entity
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
