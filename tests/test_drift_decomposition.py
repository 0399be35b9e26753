"""The drift-task error decomposition study (leaderboard.studies.drift_decomposition)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import suite
from baselines import AgentContext, make_agent
from leaderboard.studies import drift_decomposition as study
from suite.episode import run_episode


def test_parts_are_the_corrected_belief_s_distances_from_truth_and_target():
    """Fails if a part is not what the study says: for a correcting agent on a drift task, the
    residual must be the xy distance from the true landing point to the estimator's belief
    plus the agent's live correction, and the own part that belief's xy distance from the
    target (both read here from a second flight of the same seeds), and the cut-off flag the
    firmware's; and if the correction is left out (the residual would then equal the
    uncorrected belief's)."""
    task, af = "land_calm_drift", 3
    d = study.decompose(task, "dslpid+corr", airframes=[af])
    env = suite.load("crazyflie", task, task_kwargs={"airframe": af})
    ag = make_agent("dslpid+corr", AgentContext(task=task, airframe=af))
    res, own, raw, radial, cut = [], [], [], [], []
    first = study.EPISODES_PER_AIRFRAME * af
    for seed in range(first, first + study.EPISODES_PER_AIRFRAME):
        rec = run_episode(env, ag, seed)
        truth = env.physics.position()
        belief = np.asarray(env.task.estimator.position_m) + ag.live.error_m
        res.append(math.hypot(*(truth - belief)[:2]))
        own.append(math.hypot(*belief[:2]))
        raw.append(math.hypot(*(truth - env.task.estimator.position_m)[:2]))
        radial.append(rec["radial_error_m"])
        cut.append(env.task.motors_cut)
    assert d["radial_m"] == radial
    assert d["motors_cut"] == cut
    np.testing.assert_allclose(d["residual_m"], res, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d["own_m"], own, rtol=0, atol=1e-12)
    assert np.max(np.abs(np.subtract(raw, res))) > 1e-3  # the correction moved the belief


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["land_calm"], "task"),
        (["land_calm_drift", "--agents", "nobody"], "--agents"),
        (["land_calm_drift", "--airframes", "20", "10"], "--airframes"),
        (["land_calm_drift", "--checkpoint", "/nonexistent/run/best"], "--checkpoint"),
    ],
)
def test_bad_input_is_refused_naming_the_field(argv, field, capsys):
    """Fails if a drift-free task (its residual is zero by construction), an unknown agent, an
    empty airframe range or a checkpoint folder without a manifest runs instead of exiting
    with code 2 and a message naming the field."""
    with pytest.raises(SystemExit) as e:
        study.main(argv)
    assert e.value.code == 2
    assert field in capsys.readouterr().err


def _broken_checkpoint(tmp_path) -> str:
    broken = tmp_path / "ckpt"
    broken.mkdir()
    (broken / "manifest.json").write_text("{not json")
    return str(broken)


def _pretrained(tmp_path) -> str:
    from baselines.sac import PRETRAINED

    return str(PRETRAINED)


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["land_foo_drift", "--airframes", "0", "1"], "task"),
        (["land_calm_drift", "--checkpoint", _broken_checkpoint], "--checkpoint"),
        (["land_calm_drift", "--agents", "sac", "--checkpoint", _broken_checkpoint], "manifest"),
        (["land_calm_drift", "--agents", "pd_dob+corr", "--checkpoint", _pretrained], "loads"),
    ],
)
def test_bad_task_or_checkpoint_is_refused_before_flying(
    argv, field, tmp_path, capsys, monkeypatch
):
    """Fails if an unregistered ``*_drift`` task name, a checkpoint folder whose manifest is
    broken, or a --checkpoint that none of --agents loads (it would be silently ignored)
    reaches the flying, or is refused with anything but exit code 2 and a message naming the
    field."""

    def flown(*a, **k):
        raise AssertionError("decompose() ran on bad input")

    monkeypatch.setattr(study, "decompose", flown)
    argv = [a(tmp_path) if callable(a) else a for a in argv]
    with pytest.raises(SystemExit) as e:
        study.main(argv)
    assert e.value.code == 2
    assert field in capsys.readouterr().err


def test_protocol_seeds_are_the_board_s_episodes():
    """Fails if ``--protocol`` flies other episodes than the board's: the protocol's airframes
    in their blocks of seeds, and, flown by ``dslpid`` and by the oracle (which needs its
    privileged observations), the radial errors its results files record for airframe 100.
    """
    import json
    from pathlib import Path

    from leaderboard import protocol as protocol_lib

    task = "land_calm_drift"
    proto = protocol_lib.load(protocol_lib.CURRENT)
    seeds = study.protocol_seeds(proto, task)
    assert list(seeds) == list(range(100, 110))
    assert seeds[100] == list(range(100000, 100010))
    assert seeds[109] == list(range(100090, 100100))
    for agent in ("dslpid", "oracle"):
        d = study.decompose(task, agent, [100], seeds=seeds)
        path = Path(__file__).resolve().parents[1] / "leaderboard" / "results" / f"{agent}.json"
        board = json.loads(path.read_text())
        want = [
            e["radial_error_m"]
            for e in board["episodes"]
            if e["task"] == task and e["airframe"] == 100
        ]
        np.testing.assert_allclose(d["radial_m"], want, rtol=0, atol=1e-9)
    # the oracle lands on the truth, so what the belief would have missed is most of nothing
    assert np.mean(d["residual_m"]) > 3 * np.mean(d["radial_m"])


def test_protocol_and_airframes_together_are_refused(capsys):
    """Fails if ``--protocol`` with ``--airframes`` runs (one of them would be ignored)."""
    with pytest.raises(SystemExit) as e:
        study.main(["land_calm_drift", "--protocol", "--airframes", "0", "1"])
    assert e.value.code == 2
    assert "--protocol" in capsys.readouterr().err
