"""SAC: a tiny training run, checkpoints (round trip, resume, training state, corruption), the
budget, the numpy and torch inference paths, and the agent ``sac`` in ``crazyland eval``. No
test trains for real."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("torchrl")

from sac_inputs import random_observations  # noqa: E402

from baselines.features import OBSERVATION_SHAPES  # noqa: E402
from baselines.sac import checkpoint as ckpt  # noqa: E402
from baselines.sac.policy import NumpyPolicy, SACAgent  # noqa: E402
from leaderboard.cli import main  # noqa: E402

TINY = """
[env]
reward_scale = 0.01
[eval]
tasks = ["land_calm"]
episodes = 1
every_episodes = 1
[network]
hidden = [16, 16]
actor_hidden = [16, 16]
zero_last = false
[collector]
frames_per_batch = 50
init_random_frames = 100
[optim]
batch_size = 32
actor_start_frames = 0
policy_ema = 0.0
[replay]
size = 2000
[checkpoint]
every_episodes = 1
"""


def run_cli(capsys, *args):
    """The CLI in this process: (exit code, stderr)."""
    capsys.readouterr()
    code = main(list(args))
    return code, capsys.readouterr().err


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A training run of 300 frames (a few hundred updates), through the CLI."""
    root = tmp_path_factory.mktemp("sac")
    (root / "tiny.toml").write_text(TINY)
    run = root / "run"
    assert (
        main(
            [
                "train",
                "sac",
                "--config",
                str(root / "tiny.toml"),
                "--frames",
                "300",
                "--seed",
                "3",
                "--threads",
                "1",
                "-o",
                str(run),
                "--quiet",
            ]
        )
        == 0
    )
    return root, run


def test_tiny_training_writes_a_complete_run(tiny_run):
    """Fails if the run folder lacks its logs or checkpoints, if the manifest does not record
    observation keys, action bounds, normalisation, network, command, seed, commit and file
    hashes, or if a checkpoint's policy does not load."""
    _, run = tiny_run
    for name in (
        "config.json",
        "metrics.csv",
        "eval.csv",
        "summary.json",
        "checkpoints/LATEST",
        "best/manifest.json",
        "final/policy.safetensors",
    ):
        assert (run / name).is_file(), name
    summary = json.loads((run / "summary.json").read_text())
    assert summary["frames"] >= 300 and summary["updates"] > 0
    man = ckpt.read_manifest(run / "final")
    assert man["observation"]["keys"]["rotor_speeds"] == [4]
    assert len(man["observation"]["features"]["scale"]) == 18
    assert man["observation"]["features"]["max_steps"] == 500
    assert man["action"]["low"] == -0.5 and man["action"]["high"] == 0.5
    assert man["network"]["hidden"] == [16, 16]
    assert man["training"]["seed"] == 3 and "--frames 300" in man["training"]["command"]
    assert len(man["source"]["commit"]) in (40, 7) or man["source"]["commit"] == "unknown"
    assert len(man["files"][ckpt.POLICY_FILE]["sha256"]) == 64
    NumpyPolicy.load(run)  # the run folder resolves to its newest checkpoint
    rows = (run / "metrics.csv").read_text().splitlines()
    assert rows[0].startswith("episode,frames,updates")


def test_eval_with_a_checkpoint_is_deterministic(tiny_run, tmp_path):
    """Fails if `crazyland eval --agent sac --checkpoint` cannot fly a trained checkpoint or if
    two evaluations of it differ by a byte."""
    _, run = tiny_run
    out = [tmp_path / "a.json", tmp_path / "b.json"]
    for o in out:
        assert (
            main(
                [
                    "eval",
                    "--agent",
                    "sac",
                    "--checkpoint",
                    str(run / "final"),
                    "--task",
                    "land_moderate",
                    "--episodes",
                    "2",
                    "--seed",
                    "5",
                    "--quiet",
                    "--json",
                    str(o),
                ]
            )
            == 0
        )
    assert out[0].read_bytes() == out[1].read_bytes()
    assert json.loads(out[0].read_text())["episodes"] == 2


def test_numpy_and_torch_inference_agree(tiny_run):
    """Fails if the numpy path's actions differ from the torch actor's (deterministic mode, same
    action map) beyond float32 rounding, on single observations or batches."""
    import torch
    from tensordict import TensorDict

    from baselines.features import features
    from baselines.torchrl_policies import sac_policy

    _, run = tiny_run
    numpy_policy = NumpyPolicy.load(run / "final")
    torch_policy = sac_policy(run / "final")
    obs = random_observations(64)
    steps = np.arange(64) * 7
    td = TensorDict(
        {k: torch.as_tensor(v, dtype=torch.float32) for k, v in obs.items()}, batch_size=[64]
    )
    td["step_count"] = torch.as_tensor(steps).reshape(64, 1)
    td["observation"] = features(
        {k: td[k] for k in [*obs, "step_count"]}, numpy_policy.norm, xp=torch
    )
    with torch.no_grad():
        a_torch = torch_policy(td)["action"].numpy()
    a_numpy = numpy_policy.act(obs, steps)
    np.testing.assert_allclose(a_numpy, a_torch, atol=2e-6)
    single = numpy_policy.act({k: v[7] for k, v in obs.items()}, 49)
    assert single.shape == (3,)
    np.testing.assert_allclose(single, a_numpy[7], atol=1e-7)


def test_torch_policy_on_the_torchrl_env_acts_as_the_numpy_agent(tiny_run):
    """Fails if, along a whole episode on the torchrl-wrapped task, the numpy agent (with its own
    step counter) would act differently from the torch policy that flew it."""
    import torch

    from baselines.torchrl_env import make_torchrl_env, seed_episode
    from baselines.torchrl_policies import sac_policy

    _, run = tiny_run
    env = make_torchrl_env("land_strong")
    seed_episode(env, 11)
    with torch.no_grad():
        td = env.rollout(500, sac_policy(run / "final"), break_when_any_done=True)
    agent = SACAgent(NumpyPolicy.load(run / "final"))
    keys = list(OBSERVATION_SHAPES)
    agent.reset({k: td[0][k].numpy() for k in keys})
    for i in range(td.shape[0]):
        a = agent.act({k: td[i][k].numpy() for k in keys})
        np.testing.assert_allclose(a, td[i]["action"].numpy(), atol=2e-6)


def test_resume_continues_from_the_last_checkpoint(tiny_run, tmp_path, capsys):
    """Fails if running the same command again with a larger budget does not continue from the
    checkpoint (counters, logs cut back and extended, weights restored) or if a different seed
    is accepted in the same run folder."""
    root, run = tiny_run
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    before = json.loads((copy / "summary.json").read_text())
    args = [
        "train",
        "sac",
        "--config",
        str(root / "tiny.toml"),
        "--seed",
        "3",
        "--threads",
        "1",
        "-o",
        str(copy),
        "--quiet",
    ]
    assert main([*args, "--frames", "450"]) == 0
    after = json.loads((copy / "summary.json").read_text())
    assert after["frames"] >= 450 and after["updates"] > before["updates"]
    eps = [int(r.split(",")[0]) for r in (copy / "metrics.csv").read_text().splitlines()[1:]]
    assert eps == list(range(1, len(eps) + 1)) and len(eps) == after["episodes"]
    code, err = run_cli(
        capsys,
        "train",
        "sac",
        "--config",
        str(root / "tiny.toml"),
        "--seed",
        "4",
        "--frames",
        "500",
        "-o",
        str(copy),
        "--quiet",
    )
    assert code == 2 and "another config or seed" in err and "differs: seed" in err


def test_a_run_recorded_before_a_config_key_existed_resumes(tiny_run, tmp_path, capsys):
    """Fails if a run folder whose config.json lacks keys added since (here the descent gate's,
    the training reward's and the actor's own sizes) does not resume with what those keys meant
    before (the defaults; for the actor, network.hidden), or if a config
    that really differs is accepted or not named in the refusal."""
    root, run = tiny_run
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    cfg_path = copy / "config.json"
    recorded = json.loads(cfg_path.read_text())
    for key in ("gate_height_m", "gate_error_m", "gate_width_m"):
        del recorded["config"]["action"][key]
    del recorded["config"]["train_reward"]
    del recorded["config"]["network"]["actor_hidden"]  # absent: the actor had network.hidden
    cfg_path.write_text(json.dumps(recorded))
    args = ["train", "sac", "--config", str(root / "tiny.toml"), "--seed", "3"]
    args += ["--threads", "1", "-o", str(copy), "--quiet"]
    assert main([*args, "--frames", "450"]) == 0
    assert json.loads((copy / "summary.json").read_text())["frames"] >= 450
    other = tmp_path / "other.toml"
    other.write_text((root / "tiny.toml").read_text() + '\n[train_reward]\nkind = "precision"\n')
    code, err = run_cli(
        capsys,
        *[str(other) if a == str(root / "tiny.toml") else a for a in args],
        "--frames",
        "500",
    )
    assert code == 2 and "differs: train_reward.kind" in err


def test_training_state_round_trips(tiny_run):
    """Fails if restoring a checkpoint's training state (loss module, optimisers, replay buffer,
    torch and env generators) into parts built with another seed and saving it again changes a
    tensor or the metadata: a resume would not continue from the state that was saved."""
    import torch

    from baselines.sac import sac

    _, run = tiny_run
    man = ckpt.read_manifest(run)
    meta = man["training_state"]
    saved = ckpt.read_tensors(man, ckpt.STATE_FILE)
    cfg = json.loads((run / "config.json").read_text())["config"]
    torch_state = torch.get_rng_state()
    try:
        parts = sac.make_sac_parts(cfg, seed=99)
        ckpt.restore_training_state(
            saved, meta, parts.loss, parts.opts, parts.buffer, parts.env_random()
        )
        again, meta_again = ckpt.training_state_tensors(
            parts.loss, parts.opts, parts.buffer, parts.env_random()
        )
    finally:
        torch.set_rng_state(torch_state)
    state = {k: v for k, v in saved.items() if not k.startswith("ema.")}
    assert sorted(again) == sorted(state)
    assert any(k.startswith("buffer.") for k in state) and "rng.env.keys" in state
    for k, v in state.items():
        np.testing.assert_array_equal(again[k], v, err_msg=k)
    as_json = json.loads(json.dumps({k: meta[k] for k in meta_again}))
    assert json.loads(json.dumps(meta_again)) == as_json


def test_budget_stops_at_the_first_limit():
    """Fails if the budget does not fall back to the config's, does not stop at the episode or
    frame limit, or accepts no budget at all."""
    from baselines.sac import sac, utils

    cfg = utils.load_config()
    assert sac.make_budget(cfg, None, None) == sac.Budget(cfg["collector"]["episodes"], None)
    frames = sac.make_budget(cfg, None, 300)
    assert frames.left({"episodes": 10**6, "frames": 299})
    assert not frames.left({"episodes": 0, "frames": 300})
    episodes = sac.make_budget(cfg, 3, None)
    assert episodes.left({"episodes": 2, "frames": 10**6})
    assert not episodes.left({"episodes": 3, "frames": 0})
    none = utils.load_config(overrides={"collector": {"episodes": 0, "frames": 0}})
    with pytest.raises(utils.ConfigError, match="no budget"):
        sac.make_budget(none, None, None)


def _broken_copy(run, tmp_path, how):
    dst = tmp_path / how
    shutil.copytree(run / "final", dst)
    path = dst / ckpt.POLICY_FILE
    data = bytearray(path.read_bytes())
    if how == "truncated":
        path.write_bytes(bytes(data[: len(data) // 2]))
    elif how == "tampered":
        data[-5] ^= 0x01
        path.write_bytes(bytes(data))
    elif how == "manifest":
        (dst / ckpt.MANIFEST).write_text((dst / ckpt.MANIFEST).read_text()[:100])
    elif how == "mismatched":
        man = json.loads((dst / ckpt.MANIFEST).read_text())
        man["network"]["hidden"] = [32, 16]
        (dst / ckpt.MANIFEST).write_text(json.dumps(man))
    elif how == "pickle":
        # a torch.save-style pickle with a correct hash in the manifest: still refused
        import hashlib
        import pickle

        blob = pickle.dumps({"layer0.weight": [1.0]})
        path.write_bytes(blob)
        man = json.loads((dst / ckpt.MANIFEST).read_text())
        man["files"][ckpt.POLICY_FILE] = {
            "sha256": hashlib.sha256(blob).hexdigest(),
            "bytes": len(blob),
        }
        (dst / ckpt.MANIFEST).write_text(json.dumps(man))
    return dst


@pytest.mark.parametrize(
    "how,needle",
    [
        ("truncated", "truncated"),
        ("tampered", "sha256 differs"),
        ("manifest", "not valid JSON"),
        ("mismatched", "mismatched"),
        ("pickle", "not a readable safetensors file"),
    ],
)
def test_broken_checkpoints_fail_cleanly(tiny_run, tmp_path, capsys, how, needle):
    """Fails if a truncated, tampered, half-written, mismatched or pickled checkpoint loads, or
    if `crazyland eval` reports it with anything but a one-line error naming the file and exit
    code 2."""
    _, run = tiny_run
    bad = _broken_copy(run, tmp_path, how)
    with pytest.raises(ckpt.CheckpointError, match=needle):
        NumpyPolicy.load(bad)
    code, err = run_cli(
        capsys,
        "eval",
        "--agent",
        "sac",
        "--checkpoint",
        str(bad),
        "--task",
        "land_calm",
        "--episodes",
        "1",
        "--quiet",
    )
    assert code == 2, err
    assert err.count("\n") == 1 and needle in err and str(bad) in err


def test_observation_mismatch_is_reported(tiny_run):
    """Fails if the agent accepts an observation without a key or with another shape than the
    policy was trained on."""
    _, run = tiny_run
    agent = SACAgent(NumpyPolicy.load(run / "final"))
    obs = {k: v[0] for k, v in random_observations(1).items()}
    agent.reset(obs)
    with pytest.raises(ckpt.CheckpointError, match="rotor_speeds"):
        agent.reset({k: v for k, v in obs.items() if k != "rotor_speeds"})
    with pytest.raises(ckpt.CheckpointError, match="shape"):
        agent.reset({**obs, "velocity": np.zeros(2)})


def test_config_errors_name_the_key_and_file(tmp_path, capsys):
    """Fails if an unknown or mistyped config key is not reported with its name and file, in
    one line with exit code 2 (also through a real process: no traceback)."""
    bad = tmp_path / "bad.toml"
    bad.write_text("[optim]\nbatch_sise = 3\n")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "leaderboard.cli",
            "train",
            "sac",
            "--config",
            str(bad),
            "--frames",
            "10",
            "-o",
            str(tmp_path / "r"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 2 and "optim.batch_sise" in r.stderr and str(bad) in r.stderr
    assert "Traceback" not in r.stderr
    bad.write_text('[optim]\nlr = "fast"\n')
    code, err = run_cli(
        capsys, "train", "sac", "--config", str(bad), "--frames", "10", "-o", str(tmp_path / "r")
    )
    assert code == 2 and "optim.lr" in err


@pytest.mark.parametrize("kind", ["batched", "parallel"])
def test_parallel_environments_train_reproducibly(tmp_path, kind):
    """Fails if training on two environments (--envs 2: two batched worlds in one torchrl env,
    or a torchrl ParallelEnv of two worker processes) does not run, mixes the two
    environments' episodes (an episode longer than the task's 500 steps, or more finished steps
    than frames), or is not reproducible: two runs with the same seed must write the same
    episodes."""
    (tmp_path / "tiny.toml").write_text(TINY)
    metrics = []
    for k in (1, 2):
        run = tmp_path / f"run{k}"
        assert (
            main(
                [
                    "train",
                    "sac",
                    "--config",
                    str(tmp_path / "tiny.toml"),
                    "--frames",
                    "1200",
                    "--seed",
                    "5",
                    "--threads",
                    "1",
                    "--envs",
                    "2",
                    "--env-kind",
                    kind,
                    "-o",
                    str(run),
                    "--quiet",
                ]
            )
            == 0
        )
        summary = json.loads((run / "summary.json").read_text())
        assert summary["envs"] == 2 and summary["env_kind"] == kind
        assert summary["frames"] >= 1200
        rows = (run / "metrics.csv").read_text().splitlines()[1:]
        assert rows, "no episode finished"
        steps = [int(r.split(",")[8]) for r in rows]
        assert max(steps) <= 500 and sum(steps) <= summary["frames"]
        metrics.append([r.split(",")[4:10] for r in rows])  # return .. alpha, not wall times
    assert metrics[0] == metrics[1]


def test_precision_training_reward_changes_only_the_last_step():
    """Fails if the "precision" training reward changes any step but an episode's last, or if
    its last-step term is not -weight * min(error, cap) / scale_m (times the reward scale)."""
    from baselines.sac import utils
    from baselines.torchrl_env import seed_episode
    from baselines.torchrl_policies import dslpid_policy

    over = {"train_reward": {"kind": "precision", "weight": 50.0, "scale_m": 0.01}}
    tds = []
    for cfg in (utils.load_config(overrides=over), utils.load_config()):
        env = utils.make_environment(cfg, seed=0)
        seed_episode(env, 5)
        tds.append(env.rollout(500, dslpid_policy()))
    r_train, r_task = (td["next", "reward"][:, 0].double().numpy() for td in tds)
    np.testing.assert_array_equal(r_train[:-1], r_task[:-1])
    err = float(tds[1]["next", "radial_error_m"][-1])
    assert bool(tds[1]["next", "landed"][-1]) and 0 < err < 0.2
    assert r_train[-1] - r_task[-1] == pytest.approx(-50.0 * 0.01 * err / 0.01, rel=1e-5)


def test_training_reward_is_recorded_and_never_evaluated(tmp_path):
    """Fails if a run trained on the "precision" reward does not record it in its manifest, if
    the trainer's evaluation reports another return than the task's own reward summed over the
    same episode, or if evaluating the checkpoint depends on the recorded training reward."""
    import copy

    import suite
    from suite.episode import run_episode, seed_environment

    cfg = TINY + '[train_reward]\nkind = "precision"\nweight = 300.0\n'
    (tmp_path / "tiny.toml").write_text(cfg)
    run = tmp_path / "run"
    args = ["train", "sac", "--config", str(tmp_path / "tiny.toml"), "--frames", "150"]
    assert main([*args, "--seed", "1", "--threads", "1", "-o", str(run), "--quiet"]) == 0
    man = ckpt.read_manifest(run / "final")
    tr = man["reward"]["training"]
    assert tr["kind"] == "precision" and tr["weight"] == 300.0
    assert tr["used_in_evaluation"] is False
    assert man["reward"]["evaluation"] == "the task's reward and radial error only"
    tensors = ckpt.read_tensors(man, ckpt.POLICY_FILE)
    env = suite.load("crazyflie", "land_calm")
    seed = 7_000_000  # the tiny config's one eval episode
    rec = run_episode(env, SACAgent(NumpyPolicy(man, tensors)), seed)
    seed_environment(env, seed)  # the same episode by hand: the task's reward, summed
    agent = SACAgent(NumpyPolicy(man, tensors))
    ts = env.reset()
    agent.reset(ts.observation)
    total = 0.0
    while not ts.last():
        ts = env.step(agent.act(ts.observation))
        total += float(ts.reward)
    assert rec["episode_return"] == pytest.approx(total, rel=1e-12)
    from baselines.sac import sac, utils

    periodic = sac.PeriodicEval(utils.load_config(tmp_path / "tiny.toml"))
    got = periodic(NumpyPolicy(man, tensors))["land_calm"]
    assert got["return_mean"] == pytest.approx(rec["episode_return"], rel=1e-12)
    assert got["radial_error_mean_m"] == pytest.approx(rec["radial_error_m"], rel=1e-12)
    other = copy.deepcopy(man)
    other["reward"]["training"] = {"kind": "task"}
    assert run_episode(env, SACAgent(NumpyPolicy(other, tensors)), seed) == rec


def test_train_refuses_a_folder_of_other_files(tmp_path, capsys):
    """Fails if ``crazyland train`` trains into a non-empty -o folder that is not a run folder
    (no config.json), so overwriting the user's metrics.csv, if the refusal does not exit 2
    naming the folder, or if an absent or empty folder is refused."""
    from baselines.sac import config

    out = tmp_path / "mine"
    out.mkdir()
    (out / "metrics.csv").write_text("my,own\n1,2\n")
    code, err = run_cli(capsys, "train", "sac", "--episodes", "1", "-o", str(out), "--quiet")
    assert code == 2 and str(out) in err and "metrics.csv" in err
    assert (out / "metrics.csv").read_text() == "my,own\n1,2\n"
    assert sorted(p.name for p in out.iterdir()) == ["metrics.csv"]
    cfg = config.load_config()
    config.check_run_folder(tmp_path / "absent", cfg, 0)
    (tmp_path / "empty").mkdir()
    config.check_run_folder(tmp_path / "empty", cfg, 0)


@pytest.mark.parametrize("text", ["{garbage", "[1, 2]", "\xff"])
def test_a_broken_run_record_is_named(tmp_path, capsys, text):
    """Fails if an -o folder whose config.json is not valid JSON, not a JSON object or not
    UTF-8 gives anything but exit 2 with a message naming DIR/config.json, or if the refusal
    changes the file."""
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.json").write_bytes(text.encode("latin-1"))
    code, err = run_cli(capsys, "train", "sac", "--episodes", "1", "-o", str(out), "--quiet")
    assert code == 2 and str(out / "config.json") in err
    assert (out / "config.json").read_bytes() == text.encode("latin-1")


@pytest.mark.parametrize(
    ("toml", "key"),
    [
        ("[eval]\nepisodes = -1\n", "eval.episodes"),
        ("[eval]\nevery_episodes = 0\n", "eval.every_episodes"),
        ("[eval]\nseed = -3\n", "eval.seed"),
        ("[eval]\nseed = 4294967290\n", "eval.seed"),
        ("[eval]\ntasks = []\n", "eval.tasks"),
        ("[optim]\nlr = inf\n", "optim.lr"),
        ("[optim]\nalpha_init = 0.0\n", "optim.alpha_init"),
        ('[optim]\ntarget_entropy = "low"\n', "optim.target_entropy"),
        ("[optim]\nactor_start_frames = -1\n", "optim.actor_start_frames"),
        ("[collector]\ninit_random_frames = -5\n", "collector.init_random_frames"),
        ("[collector]\nepisodes = -1\n", "collector.episodes"),
        ("[env]\nw_max_range_per_s = [2.0, 1.0]\n", "env.w_max_range_per_s"),
        ("[network]\ninit_scale = nan\n", "network.init_scale"),
        ("[checkpoint]\nkeep = 0\n", "checkpoint.keep"),
        ("[collector]\nenvs = 100000\nframes_per_batch = 100000\n", "collector.envs"),
    ],
)
def test_impossible_config_values_are_refused_before_training(tmp_path, capsys, toml, key):
    """Fails if ``crazyland train --config`` accepts an impossible value (a count below its
    least meaningful value, a rate of 0, inf or nan, seeds past 2^32 - 1, an empty task list),
    if the refusal does not exit 2 naming the key and the file, or if it leaves a run folder."""
    bad = tmp_path / "bad.toml"
    bad.write_text(toml)
    out = tmp_path / "run"
    code, err = run_cli(capsys, "train", "sac", "--config", str(bad), "-o", str(out), "--quiet")
    assert code == 2 and key in err and str(bad) in err
    assert not out.exists()


def _numeric_keys(table: dict, where: str = ""):
    """Every number of a config table and the lists of numbers, as (dotted key, value)."""
    for k, v in table.items():
        key = f"{where}.{k}" if where else k
        if isinstance(v, dict):
            yield from _numeric_keys(v, key)
        elif isinstance(v, (int, float, list)) and not isinstance(v, bool):
            yield key, v


def test_every_numeric_config_key_is_range_checked():
    """Fails if some number of baselines/sac/config.toml (each count, rate, gain, size, seed and
    each list of them) takes nan or -1.0 (a float) or -1 (a whole number) without a ConfigError
    naming it: a key added to the config without a check (-1.0 catches a float key whose only
    check is the blanket finiteness one)."""
    import copy

    from baselines.sac import config

    base = config.load_config()
    keys = list(_numeric_keys(base))
    assert len(keys) > 40
    for key, v in keys:
        if isinstance(v, list) and not v:
            continue
        table, name = key.split(".")
        floats = isinstance(v, float) or (isinstance(v, list) and isinstance(v[0], float))
        for bad_float in (math.nan, -1.0) if floats else (math.nan,):
            cfg = copy.deepcopy(base)
            if isinstance(v, list):
                bad = [bad_float if isinstance(x, float) else -1 for x in v]
            else:
                bad = bad_float if isinstance(v, float) else -1
            cfg[table][name] = bad
            named = rf"{re.escape(key)}|\[{table}\].*\b{name}\b"  # table.name or [table] name
            with pytest.raises(config.ConfigError, match=named):
                config.check_config(cfg, "c.toml")


def test_train_refuses_bad_input_before_loading_torch(tmp_path):
    """Fails if ``crazyland train`` imports torch or torchrl before it has checked the config
    file, the budget and the run folder (every refusal then waits for them to load)."""
    script = (
        "import sys\n"
        "from leaderboard.cli import main\n"
        "code = main(['train', 'sac', '--config', sys.argv[1], '-o', sys.argv[2]])\n"
        "print(code, 'torch' in sys.modules, 'torchrl' in sys.modules)\n"
    )
    for toml in ("[eval]\nepisodes = -1\n", "[collector]\nepisodes = 0\n"):
        (tmp_path / "c.toml").write_text(toml)
        r = subprocess.run(
            [sys.executable, "-c", script, str(tmp_path / "c.toml"), str(tmp_path / "r")],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert r.stdout.split() == ["2", "False", "False"], r.stdout + r.stderr


def test_the_config_s_activations_are_the_ones_the_networks_build():
    """Fails if the torch-free config check (baselines.sac.config) accepts an activation that
    the torch networks or the numpy policy cannot build, or refuses one they can."""
    from baselines.sac import config, policy, utils

    assert set(config.ACTIVATION_NAMES) == set(utils.ACTIVATIONS) == set(policy.ACTIVATIONS)
