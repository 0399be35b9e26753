"""The classical reference ``pd``, the ``oracle`` and the privileged observations, and how the
leaderboard shows them (headroom, never ranking the oracle)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from records import assert_reproduces
from tensordict import TensorDict

import baselines
import suite
from baselines import oracle, pd
from baselines.torchrl_policies import make_torchrl_policy, pd_policy
from leaderboard import protocol as protocol_lib
from leaderboard.render import pages
from leaderboard.runner.episodes import AgentSpec, protocol_groups, run_episodes
from suite.batched.vector import VectorLanding

RESULTS = Path(__file__).resolve().parents[1] / "leaderboard" / "results"
PRIVILEGED = ("true_position", "true_velocity", "wind_velocity")


def _obs(n: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    return {
        "position": rng.uniform(-1, 1, (n, 3)),
        "velocity": rng.uniform(-1, 1, (n, 3)),
        "target": np.zeros((n, 3)),
        "true_position": rng.uniform(-1, 1, (n, 3)),
        "true_velocity": rng.uniform(-1, 1, (n, 3)),
        "wind_velocity": rng.uniform(-1, 1, (n, 3)),
    }


def test_privileged_keys_are_absent_by_default():
    """Fails if a task without ``privileged=True`` shows the true state or the wind, on the
    dm_control path or the batched one."""
    env = suite.load("crazyflie", "land_extreme")
    assert not set(PRIVILEGED) & set(env.reset().observation)
    vec = VectorLanding("land_extreme", nworlds=2)
    vec.start(0, 1)
    vec.start(1, 2)
    assert not set(PRIVILEGED) & set(vec.observation(np.array([0, 1])))


def test_privileged_observations_are_the_truth_on_both_paths():
    """Fails if ``privileged=True`` does not add the true state and the wind at the drone, or if
    the batched worlds give other values than the dm_control task, step for step."""
    kw = {"privileged": True, "airframe": 100}
    env = suite.load("crazyflie", "land_extreme_drift", task_kwargs=kw)
    vec = VectorLanding("land_extreme_drift", nworlds=1, task_kwargs=kw)
    seed = 7
    env.task.random.seed(seed)
    ts = env.reset()
    vec.start(0, seed)
    agent = oracle.Oracle()
    for _ in range(30):
        one = vec.observation(np.array([0]))
        for k in PRIVILEGED + ("position",):
            np.testing.assert_array_equal(one[k][0], ts.observation[k])
        a = agent.act(ts.observation)
        ts = env.step(a)
        vec.step(np.array([0]), a[None, :])
    obs = ts.observation
    np.testing.assert_array_equal(obs["true_position"], env.physics.position())
    np.testing.assert_allclose(obs["wind_velocity"], env.physics.wind_velocity(), atol=1e-12)
    assert np.linalg.norm(obs["wind_velocity"]) > 0  # land_extreme has wind at the drone
    assert not np.array_equal(obs["true_position"], obs["position"])  # the drift is hidden


def test_pd_batch_rows_are_the_single_world_actions():
    """Fails if row k of a batched ``pd`` or ``oracle`` action differs (bit for bit) from the
    action of that observation alone, or the law is not a = g (T - p) - h v."""
    obs = _obs(5)
    for agent in (pd.LinearLanding(), oracle.Oracle(kw=0.3)):
        batch = agent.act(obs, worlds=np.arange(5))
        for k in range(5):
            np.testing.assert_array_equal(
                batch[k], agent.act({key: v[k] for key, v in obs.items()})
            )
    a = pd.LinearLanding(2.0, 0.5, 1.0, 0.1).act({key: v[0] for key, v in obs.items()})
    p, v = obs["position"][0], obs["velocity"][0]
    np.testing.assert_allclose(a[:2], -2.0 * p[:2] - 0.5 * v[:2])
    np.testing.assert_allclose(a[2], -1.0 * p[2] - 0.1 * v[2])


def test_oracle_names_the_missing_privileged_observations():
    """Fails if the oracle acts on an ordinary observation instead of saying what it needs."""
    obs = {k: v[0] for k, v in _obs(1).items() if k not in PRIVILEGED}
    with pytest.raises(ValueError, match="privileged"):
        oracle.Oracle().act(obs)


def test_oracle_flies_pd_dobs_descent_gate_on_the_true_error():
    """Fails if the oracle's gate is not pd_dob's constants, if it changes x or y, if it raises
    a_z by other than kz * descent_gate_m of the true (not the believed) horizontal error, or
    if gate_height_m = 0 differs from the gateless law."""
    from baselines import pd_dob
    from baselines.features import descent_gate_m

    obs = {k: v[0] for k, v in _obs(1, seed=5).items()}
    obs["true_position"] = np.array([0.04, -0.03, 0.2])
    obs["position"] = np.array([0.5, 0.5, 0.2])  # a belief far off: the gate must not read it
    gated, plain = oracle.Oracle(), oracle.Oracle(gate_height_m=0.0)
    g = gated.gate
    assert (g.gate_height_m, g.gate_error_m, g.gate_width_m) == (
        pd_dob.GATE_HEIGHT_M,
        pd_dob.GATE_ERROR_M,
        pd_dob.GATE_WIDTH_M,
    )
    a, b = gated.act(obs), plain.act(obs)
    np.testing.assert_array_equal(a[0:2], b[0:2])
    raise_m = oracle.KZ * descent_gate_m(obs["true_position"] - obs["target"], g)[0]
    assert raise_m > 0
    np.testing.assert_allclose(a[2] - b[2], raise_m, rtol=0, atol=1e-15)
    err = obs["target"] - obs["true_position"]
    want = (
        np.array([oracle.KP_PER_S, oracle.KP_PER_S, oracle.KZ]) * err
        - np.array([oracle.KV_S, oracle.KV_S, oracle.KVZ_S]) * obs["true_velocity"]
        - np.array([oracle.KW_S, oracle.KW_S, 0.0]) * obs["wind_velocity"]
    )
    np.testing.assert_allclose(b, want, rtol=0, atol=1e-15)


def test_torchrl_pd_policy_gives_the_agents_actions():
    """Fails if the torch ``pd`` policy's action differs from the numpy agent's on the same
    (float32) observations, or make_torchrl_policy does not pick it."""
    obs = {k: v.astype(np.float32) for k, v in _obs(8, seed=3).items()}
    td = TensorDict({k: torch.as_tensor(obs[k]) for k in ("position", "velocity", "target")}, [8])
    out = pd_policy()(td)["action"].numpy()
    want = pd.LinearLanding().act({k: v.astype(np.float64) for k, v in obs.items()})
    np.testing.assert_array_equal(out, want.astype(np.float32))
    td2 = TensorDict({k: torch.as_tensor(obs[k]) for k in ("position", "velocity", "target")}, [8])
    np.testing.assert_array_equal(make_torchrl_policy("pd")(td2)["action"].numpy(), out)


def test_registry_marks_the_oracle_unranked_and_privileged():
    """Fails if the oracle is ranked, does not ask for the privileged task argument, if the
    protocol runner does not pass it, or if pd (and its twin) are missing from the bench."""
    assert not baselines.is_ranked("oracle") and baselines.is_ranked("pd")
    assert baselines.agent_task_kwargs("oracle") == {"privileged": True}
    assert baselines.agent_task_kwargs("pd") == {}
    proto = protocol_lib.load()
    eps = proto.episodes("land_calm_drift")[:2]
    (g,) = protocol_groups(proto, AgentSpec("oracle"), eps)
    assert g.task_kwargs == {"airframe": 100, "privileged": True}
    (g,) = protocol_groups(proto, AgentSpec("pd"), eps)
    assert g.task_kwargs == {"airframe": 100}
    assert proto.agents == ("dslpid", "dslpid+corr", "sac", "sac+corr")  # the file unchanged
    assert proto.bench_agents[4:] == ("pd", "pd+corr", "pd_dob", "pd_dob+corr", "oracle")


@pytest.mark.parametrize("agent", ["pd", "oracle"])
def test_reference_agents_reproduce_their_protocol_records(agent):
    """Fails if the reference or the oracle, re-run on a few protocol episodes here (on the
    dm_control path, one episode at a time), does not give the committed board's records
    exactly: the agent is not deterministic, or the board is stale."""
    doc = json.loads((RESULTS / f"{agent}.json").read_text())
    proto = protocol_lib.load()
    assert doc["protocol"]["sha256"] == proto.sha256
    want = {(e["task"], e["seed"]): e for e in doc["episodes"]}
    eps = proto.episodes("land_extreme")[:2] + proto.episodes("land_strong_drift")[:1]
    got = run_episodes(proto, AgentSpec(agent), eps, backend="local")
    tol = float(proto.verification["tolerance"])
    for e, r in zip(eps, got, strict=True):
        assert_reproduces(r, want[(e.task, e.seed)], doc, tol)


def _doc(name: str, means: dict, iqm: float) -> dict:
    return {
        "agent": {"name": name, "description": name, "source": "builtin"},
        "leaderboard": {"status": "verified"},
        "aggregate": {
            "iqm_radial_error_m": iqm,
            "iqm_radial_error_ci95_m": [iqm, iqm],
            "mean_radial_error_m": iqm,
            "success_rate": 1.0,
        },
        "summaries": {
            t: {
                "radial_error_mean_m": m,
                "radial_error_mean_ci95_m": [m, m],
                "success_rate": 1.0,
            }
            for t, m in means.items()
        },
    }


def test_gap_share_and_the_oracle_is_never_ranked():
    """Fails if the headroom share is not (dslpid - agent) / (dslpid - oracle), if the oracle
    takes a rank or becomes the P(better) reference, or if the README lacks the headroom."""
    assert pages.gap_share(0.02, 0.04, 0.01) == pytest.approx(2 / 3)
    assert pages.gap_share(0.02, 0.01, 0.01) is None  # no gap to close
    proto = protocol_lib.load()
    docs = [
        _doc("dslpid", {"land_calm": 0.040}, 0.040),
        _doc("pd", {"land_calm": 0.020}, 0.020),
        _doc("oracle", {"land_calm": 0.010}, 0.005),
    ]
    ranked, refs = pages.split_rankable(pages.ranked(docs))
    assert [d["agent"]["name"] for d in ranked] == ["pd", "dslpid"]
    assert [d["agent"]["name"] for d in refs] == ["oracle"]
    room = pages.headroom(proto, ranked, refs)
    assert room["names"] == ["oracle", "pd", "dslpid"]
    ((task, cells),) = room["rows"]
    assert task == "land_calm"
    assert [c[2] for c in cells] == [pytest.approx(1.0), pytest.approx(2 / 3), pytest.approx(0.0)]
    text = "\n".join(pages._headroom_md(proto, ranked, refs))
    assert "20.0 [20.0, 20.0] (67 %)" in text and "(100 %)" in text
    assert pages._reference(ranked) == "dslpid"


def test_committed_board_shows_the_headroom_and_never_ranks_the_oracle():
    """Fails if the committed leaderboard README ranks the oracle, uses it as the P(better)
    reference, or lacks the headroom table with the oracle first and dslpid last."""
    text = (RESULTS.parent / "README.md").read_text()
    ranking = text.split("\n\n")[3]  # the ranking table, after the title and two paragraphs
    assert ranking.startswith("| rank |") and "P(better than dslpid)" in ranking
    assert "`oracle`" not in ranking and "`pd`" in ranking
    assert "Not ranked" in text and "## Headroom per task" in text
    head = next(line for line in text.splitlines() if line.startswith("| task | `oracle`"))
    assert head.rstrip(" |").endswith("`dslpid`")
    page = (RESULTS.parent / "index.html").read_text()
    ranking_html = page.split('id="ranking"')[1].split("</table>")[0]
    assert ">oracle<" not in ranking_html and 'id="headroom"' in page
