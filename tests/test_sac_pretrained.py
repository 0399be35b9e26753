"""The shipped SAC policy (baselines/sac/pretrained): loads, records its provenance, flies
deterministically through the numpy path, and needs no torch at evaluation time."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

import baselines
from baselines.features import OBSERVATION_SHAPES
from baselines.sac import PRETRAINED


def test_sac_is_registered_with_the_shipped_policy():
    """Fails if `sac` is not a registered agent, if its default (the shipped policy) does not
    load as the ensemble of four seeds of one recipe, or does not record each member's
    training command, seed, budget and policy hash, its prior (pd_dob's gated law) and its
    training reward, if the files are not small, or if it does not act inside the task's
    action box."""
    assert "sac" in baselines.AGENTS
    agent = baselines.make_agent("sac")
    man = agent.policy.manifest
    assert agent.policy.members == 4 and man["network"]["members"] == 4
    assert man["training"]["command"].startswith("crazyland ensemble ")
    members = man["training"]["members"]
    assert [m["seed"] for m in members] == [0, 1, 2, 3]
    assert len({m["policy_sha256"] for m in members}) == 4
    for m in members:
        assert m["command"].startswith("crazyland train sac") and "--episodes 600" in m["command"]
        assert m["episodes"] <= 600
    assert man["action"]["map"]["prior"] == "linear"  # a residual on the linear law
    assert man["action"]["map"]["gate_height_m"] == 0.07  # with pd_dob's descent gate
    assert man["reward"]["training"]["kind"] == "precision"  # recorded, never evaluated
    assert sum(p.stat().st_size for p in PRETRAINED.iterdir()) < 4_000_000
    rng = np.random.default_rng(0)
    obs = {k: rng.normal(size=s) for k, s in OBSERVATION_SHAPES.items()}
    obs["rotor_speeds"] = np.full(4, 1500.0)
    agent.reset(obs)
    a = agent.act(obs)
    assert a.shape == (3,) and np.all(np.abs(a) <= 0.5)


def test_shipped_policy_evaluates_deterministically_without_torch(tmp_path):
    """Fails if evaluating the shipped policy imports torch (evaluation must run on numpy
    alone) or if two evaluations of the same seeds differ."""
    code = (
        "import sys, json\n"
        "import baselines\n"
        "from leaderboard.runner.evaluate import evaluate\n"
        "r = evaluate(baselines.make_agent('sac'), 'sac', 'land_strong', 2, seed=3,"
        " progress=False)\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
        "print(json.dumps(r['records']))\n"
    )
    runs = [
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
        for _ in range(2)
    ]
    for r in runs:
        assert r.returncode == 0, r.stderr
    assert runs[0].stdout == runs[1].stdout
    records = json.loads(runs[0].stdout)
    assert [e["seed"] for e in records] == [3, 4]


def test_the_shipped_policy_reproduces_its_protocol_records():
    """Fails if the shipped ensemble, re-run on a few protocol episodes (a drift-free task and,
    through `sac+corr`, a drift task), does not give the committed board's records, byte for
    byte on the platform that recorded them (the policy or its inference changed, or the board
    is stale)."""
    from pathlib import Path

    from records import assert_reproduces

    from leaderboard import protocol as protocol_lib
    from leaderboard.runner.episodes import AgentSpec, run_episodes

    results = Path(__file__).resolve().parents[1] / "leaderboard" / "results"
    proto = protocol_lib.load()
    tol = float(proto.verification["tolerance"])
    for agent, task in (("sac", "land_extreme"), ("sac+corr", "land_calm_drift")):
        doc = json.loads((results / f"{agent}.json").read_text())
        assert doc["protocol"]["sha256"] == proto.sha256
        want = {(e["task"], e["seed"]): e for e in doc["episodes"]}
        eps = proto.episodes(task)[:2]
        got = run_episodes(proto, AgentSpec(agent), eps, backend="vector", worlds=2)
        for e, r in zip(eps, got, strict=True):
            assert_reproduces(r, want[(e.task, e.seed)], doc, tol)
