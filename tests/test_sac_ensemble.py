"""Ensembles of SAC policies (baselines/sac/ensemble.py, ``crazyland ensemble``): one checkpoint
of K actors acting on the mean of their u, in numpy and in torch, and the inputs it refuses."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from sac_inputs import random_observations

from baselines.features import (
    DISTURBANCE_KEY,
    STEP_KEY,
    disturbance_of,
    features,
    to_action,
)
from baselines.sac import PRETRAINED
from baselines.sac import checkpoint as ckpt
from baselines.sac.policy import NumpyPolicy, SACAgent, member_prefix, members_of
from leaderboard.cli import main


def _write_member(folder, seed: int, action_change: dict | None = None, extra: dict | None = None):
    """A single-actor checkpoint: the shipped policy's first actor, perturbed by a seeded draw."""
    man = ckpt.read_manifest(PRETRAINED)
    tensors = ckpt.read_tensors(man, ckpt.POLICY_FILE)
    prefix = member_prefix(0, members_of(man))
    rng = np.random.default_rng(seed)
    mine = {
        n[len(prefix) :]: (t + rng.normal(0, 0.05, t.shape)).astype(np.float32)
        for n, t in tensors.items()
        if n.startswith(prefix)
    }
    man = {k: v for k, v in man.items() if k not in ("_folder", "files")}
    man["network"] = {k: v for k, v in man["network"].items() if k != "members"}
    man["training"] = {"command": f"synthetic member {seed}", "seed": seed, "episodes": 10}
    if action_change:
        man["action"] = {**man["action"], "map": {**man["action"]["map"], **action_change}}
    man.update(extra or {})
    return ckpt.write_checkpoint(folder, man, {ckpt.POLICY_FILE: mine})


@pytest.fixture(scope="module")
def members(tmp_path_factory):
    root = tmp_path_factory.mktemp("ens")
    return [_write_member(root / f"m{s}", s) for s in range(3)]


def test_the_ensemble_acts_on_the_mean_of_its_members_u(members, tmp_path, capsys):
    """Fails if the CLI does not write a checkpoint whose u is the members' mean u (float32,
    summed in member order), whose action is the action map of that mean, or whose manifest does
    not record the members' count, origins, policy hashes and summed episodes."""
    out = tmp_path / "ens"
    assert main(["ensemble", *map(str, members), "-o", str(out)]) == 0
    ens = NumpyPolicy.load(out)
    singles = [NumpyPolicy.load(m) for m in members]
    obs = random_observations(32)
    steps = np.arange(32) * 5
    dist = np.random.default_rng(1).normal(size=(32, 6)).astype(np.float32)
    us = [p.u(obs, steps, dist) for p in singles]
    expected = (us[0] + us[1] + us[2]) / np.float32(3)
    assert ens.members == 3
    assert np.array_equal(ens.u(obs, steps, dist), expected)
    assert not np.array_equal(ens.u(obs, steps, dist), us[0])
    o32 = ens.float_observation(obs)
    o32[STEP_KEY] = steps.reshape(-1, 1).astype(np.float32)
    o32[DISTURBANCE_KEY] = dist[:, 0:2]
    a = to_action(
        expected,
        o32["position"],
        o32["target"],
        ens.action_map,
        velocity_m_s=o32["velocity"],
        disturbance_m_s2=disturbance_of(features(o32, ens.norm), ens.norm),
    )
    assert np.array_equal(ens.act(obs, steps, dist), a.astype(np.float64))
    man = json.loads((out / ckpt.MANIFEST).read_text())
    assert man["network"]["members"] == 3
    assert [m["seed"] for m in man["training"]["members"]] == [0, 1, 2]
    assert [m["policy_sha256"] for m in man["training"]["members"]] == [
        json.loads((m / ckpt.MANIFEST).read_text())["files"][ckpt.POLICY_FILE]["sha256"]
        for m in members
    ]
    assert man["training"]["episodes"] == 30
    assert man["training"]["command"].startswith("crazyland ensemble ")


def test_a_run_folder_member_brings_only_its_policy(members, tmp_path):
    """Fails if a member given as a run folder (its LATEST training checkpoint) is not read,
    or if its checkpoint-only tables (the training state's) reach the ensemble's manifest."""
    run = tmp_path / "run"
    _write_member(run / "checkpoints" / "ep000007", 9, extra={"training_state": {"kept": 1}})
    (run / "checkpoints" / "LATEST").write_text("ep000007\n")
    out = tmp_path / "ens"
    assert main(["ensemble", str(members[0]), str(run), "-o", str(out)]) == 0
    man = json.loads((out / ckpt.MANIFEST).read_text())
    assert "training_state" not in man and list(man["files"]) == [ckpt.POLICY_FILE]
    assert man["training"]["members"][1]["from"].endswith("ep000007")
    assert NumpyPolicy.load(out).members == 2


def test_an_ensemble_agent_batched_equals_each_world_alone(members, tmp_path):
    """Fails if a batched ensemble agent's row differs in any bit from that world flown alone."""
    out = tmp_path / "ens"
    assert main(["ensemble", *map(str, members[:2]), "-o", str(out)]) == 0
    obs = random_observations(6, seed=2)
    batched, alone = SACAgent(NumpyPolicy.load(out)), SACAgent(NumpyPolicy.load(out))
    for w in range(6):
        batched.reset({k: v[w] for k, v in obs.items()}, world=w)
    rows = batched.act(obs, worlds=np.arange(6))
    for w in range(6):
        alone.reset({k: v[w] for k, v in obs.items()})
        assert np.array_equal(rows[w], alone.act({k: v[w] for k, v in obs.items()}))


def test_the_torch_policy_of_an_ensemble_agrees_with_numpy(members, tmp_path):
    """Fails if the torch policy of an ensemble acts differently from the numpy path beyond
    float32 rounding (it would then average something else, or one member only)."""
    torch = pytest.importorskip("torch")
    from tensordict import TensorDict

    from baselines.torchrl_policies import sac_policy

    out = tmp_path / "ens"
    assert main(["ensemble", *map(str, members), "-o", str(out)]) == 0
    npol = NumpyPolicy.load(out)
    obs = random_observations(16, seed=3)
    steps = np.arange(16) * 3
    td = TensorDict(
        {k: torch.as_tensor(v, dtype=torch.float32) for k, v in obs.items()}, batch_size=[16]
    )
    td["step_count"] = torch.as_tensor(steps).reshape(16, 1)
    dist = np.zeros((16, 6), dtype=np.float32)
    if npol.norm.disturbance is not None:
        td["disturbance"] = torch.zeros(16, 2)
    td["observation"] = features({k: td[k] for k in td.keys()}, npol.norm, xp=torch)
    with torch.no_grad():
        a_torch = sac_policy(out)(td)["action"].numpy()
    a_numpy = npol.act(obs, steps, dist if npol.norm.disturbance is not None else None)
    np.testing.assert_allclose(a_numpy, a_torch, atol=2e-6)
    one = NumpyPolicy.load(members[0]).act(obs, steps, dist)
    assert np.abs(one - a_numpy).max() > 1e-4


def test_bad_ensembles_are_refused_by_name_and_nothing_is_written(members, tmp_path, capsys):
    """Fails if a member listed twice, members of different recipes, a single member, an
    ensemble as a member, a tampered member, an existing -o folder or one inside a member's
    folder is accepted, if the
    message does not name the problem's file or field, if the exit code is not 2, or if a
    refused command leaves an output folder (or changes an existing one)."""
    a, b = map(str, members[:2])
    other = str(_write_member(tmp_path / "other", 7, {"kp": 1.5}))
    ens = tmp_path / "ens"
    assert main(["ensemble", a, b, "-o", str(ens)]) == 0
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "notes.txt").write_text("mine")
    tampered = tmp_path / "tampered"
    shutil.copytree(b, tampered)
    data = bytearray((tampered / ckpt.POLICY_FILE).read_bytes())
    data[-1] ^= 1
    (tampered / ckpt.POLICY_FILE).write_bytes(bytes(data))
    cases = [
        ([a, a], "listed twice"),
        ([a, other], "'action' table differs"),
        ([a], "at least 2"),
        ([str(ens), a], "already an ensemble of 2"),
        ([a, str(tampered)], "sha256 differs"),
    ]
    for i, (args, needle) in enumerate(cases):
        out = tmp_path / f"out{i}"
        capsys.readouterr()
        assert main(["ensemble", *args, "-o", str(out)]) == 2, needle
        err = capsys.readouterr().err
        assert needle in err and err.count("\n") == 1, err
        assert not out.exists(), needle
    capsys.readouterr()
    assert main(["ensemble", a, b, "-o", str(kept)]) == 2
    assert "already exists" in capsys.readouterr().err
    assert (kept / "notes.txt").read_text() == "mine" and len(list(kept.iterdir())) == 1
    before = sorted(p.name for p in members[0].iterdir())
    assert main(["ensemble", a, b, "-o", str(members[0] / "ens")]) == 2
    assert "inside the member checkpoint" in capsys.readouterr().err
    assert sorted(p.name for p in members[0].iterdir()) == before


def test_a_written_checkpoint_folder_has_a_normal_folder_s_mode(members, tmp_path):
    """Fails if a checkpoint folder (a member here, the ensemble the CLI writes) keeps the
    private mode (0700) of the temporary folder it is written into, instead of the mode a
    plain mkdir would give under the process's umask.
    """
    import os

    mask = os.umask(0o022)  # a umask under which mkdtemp's 0700 differs from a plain mkdir's
    try:
        out = tmp_path / "ens"
        assert main(["ensemble", *map(str, members), "-o", str(out)]) == 0
        member = _write_member(tmp_path / "m", 7)
    finally:
        os.umask(mask)
    for folder in (member, out):
        assert (os.stat(folder).st_mode & 0o777) == 0o755, oct(os.stat(folder).st_mode)
