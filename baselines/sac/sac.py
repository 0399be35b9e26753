"""Training SAC on the landing tasks: the recipe (torchrl's sota-implementations/sac shape).

    from baselines.sac import sac, utils
    summary = sac.train(utils.load_config(), "runs/sac0", episodes=1000, seed=0)

:func:`train` is the recipe in a straight line: claim the run folder, build the parts with the
``make_*`` functions of :mod:`baselines.sac.utils` (environment, agent, loss module, optimisers,
replay buffer, collector), restore the newest checkpoint, then the loop. Each step of the loop
is a module function: :func:`record_batch` (the batch into the buffer, finished episodes out),
:func:`update` (the gradient updates and the actor's average), :func:`log_episode` (the logging
step), :func:`evaluate` (the evaluation step) and :func:`save_checkpoint` (the checkpoint step).
The objects they share travel in two records: :class:`Run` (what does not change during a run)
and :class:`TrainState` (counters, logs, averaged actor, episode accumulators).

The loop: a torchrl ``Collector`` steps the training task (w_max drawn per episode) with the
stochastic actor (``collector.envs`` > 1: that many worlds in one batched torchrl env, or a
torchrl ``ParallelEnv`` of that many worker processes, ``frames_per_batch`` split between
them); every batch goes into the uniform replay buffer; once ``init_random_frames``
frames are in, ``utd_ratio`` gradient updates per collected frame follow (``SACLoss``: twin Q,
TanhNormal actor, learned temperature; ``SoftUpdate`` of the target critics). Every
``eval.every_episodes`` episodes the deterministic policy (the actor, or with
``optim.policy_ema`` > 0 a Polyak average of its weights), through the same numpy path that
``crazyland eval`` uses, flies fixed seeds of the eval tasks; the best so far (lowest mean
radial error, a failed landing counted as 1 m) is kept in ``RUN_DIR/best``.

Run folder::

    config.json                 the resolved config, seed and command (a resume must match)
    metrics.csv                 one row per training episode (return, landing error, outcome,
                                w_max, losses, alpha, wall time)
    eval.csv                    one row per periodic evaluation and task
    checkpoints/LATEST, checkpoints/epNNNNNN/   resumable checkpoints (policy + training state)
    best/, final/               policy-only checkpoints (what ``--checkpoint`` takes)
    summary.json                budget used, wall and CPU seconds, best evaluation
    tb/                         TensorBoard scalars, when tensorboard is installed

Resuming (the same command again) restores the networks, optimisers, temperature, replay
buffer, counters and random-generator states of the newest checkpoint; the episode that was in
flight when it was written restarts (its transitions stay in the buffer), so a resumed run is
not bit-identical to an uninterrupted one. With ``collector.envs`` > 1 the environments'
generators are not saved (with ``parallel`` they live in the worker processes): a resume
reseeds them with seed + frames. metrics.csv is cut back to the checkpoint.
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from baselines.features import OBSERVATION_SHAPES, ActionMap, FeatureNorm
from baselines.sac import checkpoint as ckpt
from baselines.sac import utils
from baselines.sac.config import RUN_CONFIG, check_run_folder
from baselines.sac.config import Budget as Budget
from baselines.sac.config import RunFolderError as RunFolderError
from baselines.sac.config import make_budget as make_budget
from baselines.sac.policy import NumpyPolicy
from baselines.sac.train_reward import describe as describe_train_reward
from suite.io import atomic_write_text, write_json

EPISODE_FIELDS = (
    "episode",
    "frames",
    "updates",
    "wall_s",
    "return",
    "radial_error_m",
    "landed",
    "w_max_per_s",
    "steps",
    "alpha",
    "loss_qvalue",
    "loss_actor",
)
EVAL_FIELDS = (
    "episode",
    "frames",
    "wall_s",
    "task",
    "episodes",
    "radial_error_mean_m",
    "success_rate",
    "return_mean",
)


def _software() -> dict:
    """The versions of the software the checkpoint was written with."""
    import tensordict
    import torchrl

    from suite.versions import software_versions

    return {
        **software_versions(),
        "torch": torch.__version__,
        "torchrl": torchrl.__version__,
        "tensordict": tensordict.__version__,
    }


def describe_critic(cfg: dict) -> dict:
    """The manifest's ``critic`` table: what the training critics read (never the policy)."""
    from baselines.torchrl_env import PRIVILEGED_NAMES, PRIVILEGED_SCALE

    out: dict = {"privileged": utils.privileged(cfg), "in_keys": utils.critic_in_keys(cfg)}
    if out["privileged"]:
        out["privileged_names"] = list(PRIVILEGED_NAMES)
        out["privileged_scale"] = list(PRIVILEGED_SCALE)
    out["used_in_evaluation"] = False
    return out


def policy_manifest(cfg: dict, norm: FeatureNorm, amap: ActionMap, training: dict) -> dict:
    """The manifest of a policy checkpoint (``files`` is added when it is written).

    Args:
        cfg: the training config.
        norm: the observation features' normalisation.
        amap: the u -> position difference map.
        training: how the policy was made (see :func:`training_meta`).

    Returns:
        The manifest: observation, action, network, reward, training, source, software.
    """
    return {
        "format": ckpt.POLICY_FORMAT,
        "algorithm": "SAC (torchrl SACLoss: twin Q, TanhNormal actor, learned temperature)",
        "observation": {
            "keys": {k: list(s) for k, s in OBSERVATION_SHAPES.items()},
            "features": norm.as_dict(),
            "agent_state": "step_count: control steps since reset (time_frac)",
        },
        "action": {
            "key": "action",
            "units": "m",
            "frame": "world",
            "low": -amap.action_bound_m,
            "high": amap.action_bound_m,
            "network_output": "u = tanh(loc) in [-1, 1]^3 (deterministic)",
            "map": amap.as_dict(),
        },
        "network": {
            "inputs": len(norm.loc),
            "hidden": utils.actor_hidden(cfg),
            "activation": cfg["network"]["activation"],
            "outputs": 6,
            "output_layout": "loc[0:3], scale before biased softplus[3:6]",
        },
        "reward": {
            "definition": "the task's (Eq. 8 with terminal completion)",
            "scale": cfg["env"]["reward_scale"],
            "training": describe_train_reward(cfg),
            "evaluation": "the task's reward and radial error only",
        },
        "critic": describe_critic(cfg),
        "training": training,
        "source": ckpt.git_commit(),
        "software": _software(),
    }


def _csv_text(rows: list[dict], fields) -> str:
    """The rows as CSV text with these columns (missing cells empty)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(fields), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k, "") for k in fields})
    return buf.getvalue()


def _read_csv(path: Path) -> list[dict]:
    """The rows of a CSV file as dicts of strings ([] if there is no file)."""
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# ---- evaluation ----
class PeriodicEval:
    """The deterministic numpy policy on fixed seeds of the eval tasks."""

    def __init__(self, cfg: dict):
        import suite

        self.tasks = list(cfg["eval"]["tasks"])
        self.episodes = int(cfg["eval"]["episodes"])
        self.seed = int(cfg["eval"]["seed"])
        self.envs = {t: suite.load("crazyflie", t) for t in self.tasks}

    def __call__(self, policy: NumpyPolicy) -> dict[str, dict]:
        """Flies the policy on every eval task; returns task -> error, success and return."""
        from baselines.sac.policy import SACAgent
        from suite.episode import episode_seeds, run_episode

        agent = SACAgent(policy)
        out = {}
        for t, env in self.envs.items():
            recs = [run_episode(env, agent, s) for s in episode_seeds(self.seed, self.episodes)]
            errs = [r["radial_error_m"] for r in recs]
            out[t] = {
                "episodes": len(recs),
                "radial_error_mean_m": float(
                    np.mean([e for e in errs if e is not None] or [math.nan])
                ),
                "success_rate": float(np.mean([r["outcome"] == "landed" for r in recs])),
                "return_mean": float(np.mean([r["episode_return"] for r in recs])),
            }
        return out

    @staticmethod
    def score(result: dict[str, dict]) -> float:
        """Mean over tasks of (mean radial error + 1 m per failed landing fraction)."""
        return float(
            np.mean([r["radial_error_mean_m"] + (1.0 - r["success_rate"]) for r in result.values()])
        )


# ---- what the steps share ----
@dataclass
class SACParts:
    """The torchrl pieces of a run: training env, agent, loss module, optimisers, buffer."""

    env: Any
    n_envs: int
    norm: FeatureNorm
    amap: ActionMap
    actor: Any
    loss: Any
    target_updater: Any
    opts: dict[str, torch.optim.Optimizer]
    buffer: Any
    policy: Any

    def env_random(self) -> np.random.RandomState | None:
        """The training task's generator, or None when the envs' generators are elsewhere."""
        if self.n_envs != 1:
            return None
        return self.env.base_env._env.task._random  # noqa: SLF001 - torchrl seeds it


@dataclass(frozen=True)
class Run:
    """What stays fixed during a run: config, folder, seed, command, budget, loggers."""

    cfg: dict
    folder: Path
    seed: int
    command: str
    budget: Budget
    tb: Any
    evaluator: PeriodicEval


def _new_counters() -> dict:
    """The counters of a fresh run (saved in every checkpoint's manifest)."""
    return {
        "episodes": 0,
        "frames": 0,
        "updates": 0,
        "wall_s": 0.0,
        "cpu_s": 0.0,
        "owed_updates": 0.0,
        "best_score": None,
        "best_episode": None,
    }


@dataclass
class TrainState:
    """What the loop changes: counters, the logs, the averaged actor, episode accumulators."""

    counters: dict
    rows: list[dict]
    eval_rows: list[dict]
    ema: dict[str, np.ndarray]
    ep_return: list[float]
    ep_steps: list[int]
    last: dict[str, float] = field(
        default_factory=lambda: {"loss_qvalue": math.nan, "loss_actor": math.nan}
    )
    eval_note: str = ""
    clock: tuple[float, float] = (0.0, 0.0)


# ---- setting up ----
def claim_run_folder(folder: Path, cfg: dict, seed: int, command: str) -> None:
    """Writes ``config.json``, after :func:`baselines.sac.config.check_run_folder` checks that
    the folder holds no other run and no files that are not a run's.

    Raises:
        RunFolderError: when the folder holds another run or other files.
    """
    check_run_folder(folder, cfg, seed)
    write_json(folder / RUN_CONFIG, {"config": cfg, "seed": int(seed), "command": command})


def make_sac_parts(cfg: dict, seed: int) -> SACParts:
    """The training env (seeded), the agent, loss module, optimisers and replay buffer."""
    env = utils.make_parallel_environment(cfg, seed=seed)
    norm, amap = utils.make_norm_and_action_map(cfg, env)
    actor, critic = utils.make_sac_agent(cfg)
    loss, target_updater = utils.make_loss_module(cfg, actor, critic)
    return SACParts(
        env=env,
        n_envs=int(cfg["collector"]["envs"]),
        norm=norm,
        amap=amap,
        actor=actor,
        loss=loss,
        target_updater=target_updater,
        opts=utils.make_sac_optimizer(cfg, loss),
        buffer=utils.make_replay_buffer(cfg),
        policy=utils.make_policy(actor, amap, norm),
    )


def resume_or_start(folder: Path, seed: int, parts: SACParts, progress: bool) -> TrainState:
    """The state of a fresh run, or of the newest checkpoint in ``folder`` (loaded into parts).

    A resume restores networks, optimisers, temperature, buffer, counters and generators, and
    cuts the logs back to the checkpoint's episode; with several envs it reseeds them with
    seed + frames.
    """
    n = parts.n_envs
    latest = folder / "checkpoints" / "LATEST"
    if not latest.is_file():
        ema = utils.actor_tensors(parts.actor)
        return TrainState(_new_counters(), [], [], ema, [0.0] * n, [0] * n)
    man = ckpt.read_manifest(folder / "checkpoints" / latest.read_text().strip())
    st = man["training_state"]
    tensors = ckpt.read_tensors(man, ckpt.STATE_FILE)
    ckpt.restore_training_state(
        tensors, st, parts.loss, parts.opts, parts.buffer, parts.env_random()
    )
    ema = {k[4:]: v for k, v in tensors.items() if k.startswith("ema.")}
    counters = {**_new_counters(), **st["counters"]}
    eps = counters["episodes"]
    rows = [r for r in _read_csv(folder / "metrics.csv") if int(r["episode"]) <= eps]
    eval_rows = [r for r in _read_csv(folder / "eval.csv") if int(r["episode"]) <= eps]
    if n > 1:  # the workers' generators live in their processes: reseed them
        parts.env.set_seed(int(seed) + int(counters["frames"]))
    if progress:
        note = f" (the {n} environments reseeded with seed + frames)" if n > 1 else ""
        print(f"resuming {folder} from episode {eps}, frame {counters['frames']}{note}")
    ema = ema or utils.actor_tensors(parts.actor)
    return TrainState(counters, rows, eval_rows, ema, [0.0] * n, [0] * n)


# ---- the checkpoint step ----
def training_meta(run: Run, counters: dict) -> dict:
    """The manifest's ``training`` table: how and how far the policy was trained."""
    cfg = run.cfg
    return {
        "command": run.command,
        "seed": int(run.seed),
        "config": cfg,
        "task": cfg["env"]["task"],
        "task_kwargs": {k: list(v) for k, v in utils.task_kwargs(cfg).items()},
        "episodes": counters["episodes"],
        "frames": counters["frames"],
        "updates": counters["updates"],
        "wall_s": round(counters["wall_s"], 1),
        "cpu_s": round(counters["cpu_s"], 1),
    }


def deployed(run: Run, parts: SACParts, state: TrainState) -> dict[str, np.ndarray]:
    """The weights evaluated and shipped: the actor's average, or the actor (rate 0)."""
    if float(run.cfg["optim"]["policy_ema"]) > 0:
        return state.ema
    return utils.actor_tensors(parts.actor)


def save_policy(run: Run, parts: SACParts, state: TrainState, folder: Path) -> None:
    """Writes a policy-only checkpoint of the deployed weights (``best/``, ``final/``)."""
    ckpt.write_checkpoint(
        folder,
        policy_manifest(run.cfg, parts.norm, parts.amap, training_meta(run, state.counters)),
        {ckpt.POLICY_FILE: deployed(run, parts, state)},
    )


def save_checkpoint(run: Run, parts: SACParts, state: TrainState) -> None:
    """Writes a resumable checkpoint ``checkpoints/epNNNNNN``, points LATEST at it, and the logs."""
    tensors, meta = ckpt.training_state_tensors(
        parts.loss, parts.opts, parts.buffer, parts.env_random()
    )
    tensors.update({f"ema.{k}": v for k, v in state.ema.items()})
    man = policy_manifest(run.cfg, parts.norm, parts.amap, training_meta(run, state.counters))
    man["training_state"] = {**meta, "counters": dict(state.counters)}
    name = f"ep{state.counters['episodes']:06d}"
    root = run.folder / "checkpoints"
    ckpt.write_checkpoint(
        root / name, man, {ckpt.POLICY_FILE: deployed(run, parts, state), ckpt.STATE_FILE: tensors}
    )
    ckpt.write_latest(root, name, keep=int(run.cfg["checkpoint"]["keep"]))
    write_logs(run, state)


# ---- the logging step ----
def write_logs(run: Run, state: TrainState) -> None:
    """Rewrites ``metrics.csv`` and ``eval.csv`` from the state's rows."""
    atomic_write_text(run.folder / "metrics.csv", _csv_text(state.rows, EPISODE_FIELDS))
    atomic_write_text(run.folder / "eval.csv", _csv_text(state.eval_rows, EVAL_FIELDS))


def log_episode(run: Run, parts: SACParts, state: TrainState, episode: tuple, bar) -> None:
    """Counts a finished episode: its metrics row, TensorBoard scalars and the progress bar.

    Args:
        run: the run.
        parts: the run's torchrl pieces (for the temperature).
        state: the state to count the episode in.
        episode: (return, radial error m, landed, w_max 1/s, steps) of the episode.
        bar: the progress bar (advanced here when the budget is in episodes).
    """
    ret, err, ok, w, steps = episode
    c = state.counters
    c["episodes"] += 1
    alpha = float(parts.loss.log_alpha.detach().exp())
    state.rows.append(
        {
            "episode": c["episodes"],
            "frames": c["frames"],
            "updates": c["updates"],
            "wall_s": round(c["wall_s"], 2),
            "return": round(ret, 3),
            "radial_error_m": round(err, 6),
            "landed": int(ok),
            "w_max_per_s": round(w, 4),
            "steps": steps,
            "alpha": round(alpha, 6),
            **{k: round(v, 6) for k, v in state.last.items()},
        }
    )
    if run.tb is not None:
        run.tb.add_scalar("train/return", ret, c["frames"])
        run.tb.add_scalar("train/radial_error_m", err, c["frames"])
    if run.budget.episodes:
        recent = state.rows[-20:]
        mean_err = 1000 * np.nanmean([float(r["radial_error_m"]) for r in recent])
        land = np.mean([float(r["landed"]) for r in recent])
        bar.update(
            1,
            note=f"ret {ret:7.0f} err {1000 * err:6.1f} mm | last 20: "
            f"{mean_err:5.1f} mm, {100 * land:3.0f} % landed"
            f"{state.eval_note}",
        )


def tick(state: TrainState) -> None:
    """Adds the wall and CPU seconds since the last tick to the counters."""
    now_w, now_c = time.perf_counter(), time.process_time()
    state.counters["wall_s"] += now_w - state.clock[0]
    state.counters["cpu_s"] += now_c - state.clock[1]
    state.clock = (now_w, now_c)


# ---- the evaluation step ----
def evaluate(run: Run, parts: SACParts, state: TrainState) -> dict[str, dict]:
    """Flies the deployed policy on the eval tasks, logs it, and keeps it in ``best/`` if best.

    Returns:
        Task -> episodes, mean radial error (m), success rate and mean return.
    """
    c = state.counters
    man = policy_manifest(run.cfg, parts.norm, parts.amap, training_meta(run, c))
    man["_folder"] = "<training>"
    result = run.evaluator(NumpyPolicy(man, deployed(run, parts, state)))
    for t, r in result.items():
        row = {"episode": c["episodes"], "frames": c["frames"], "wall_s": round(c["wall_s"], 1)}
        state.eval_rows.append({**row, "task": t, **r})
        if run.tb is not None:
            run.tb.add_scalar(
                f"eval/{t}/radial_error_mean_m", r["radial_error_mean_m"], c["frames"]
            )
    score = run.evaluator.score(result)
    if c["best_score"] is None or score < c["best_score"]:
        c["best_score"] = score
        c["best_episode"] = c["episodes"]
        save_policy(run, parts, state, run.folder / "best")
    return result


def periodic_steps(run: Run, parts: SACParts, state: TrainState) -> None:
    """After an episode: the evaluation and checkpoint steps when their episode comes."""
    eps = state.counters["episodes"]
    if eps % int(run.cfg["eval"]["every_episodes"]) == 0:
        res = evaluate(run, parts, state)
        state.eval_note = " | eval " + " ".join(
            f"{t}: {1000 * r['radial_error_mean_m']:.1f} mm" for t, r in res.items()
        )
    if eps % int(run.cfg["checkpoint"]["every_episodes"]) == 0:
        save_checkpoint(run, parts, state)


# ---- collecting and updating ----
def _per_env(batch, n_envs: int, key: str) -> list[list]:
    """The batch's ``("next", key)`` as one list per env, in time order."""
    per_env = batch.reshape(n_envs, -1)  # (envs, time): each row is one env's stream
    return per_env["next", key].reshape(n_envs, -1).tolist()


def record_batch(run: Run, parts: SACParts, state: TrainState, batch) -> list[tuple]:
    """Counts the batch's frames, puts it into the buffer and returns the episodes it ends.

    Returns:
        (return, radial error m, landed, w_max 1/s, steps) of each finished episode, env by env.
    """
    n_envs, scale = parts.n_envs, float(run.cfg["env"]["reward_scale"])
    state.counters["frames"] += batch.numel()
    n_steps = int(run.cfg["optim"]["n_steps"])
    if n_steps == 1:
        parts.buffer.extend(batch.select(*utils.buffer_keys(run.cfg)).reshape(-1))
    else:
        gamma = float(run.cfg["optim"]["gamma"])
        parts.buffer.extend(utils.n_step_transitions(batch, n_steps, gamma))
    keys = ("reward", "done", "radial_error_m", "landed", "episode_w_max_per_s")
    rewards, dones, errs, landed, w_max = (_per_env(batch, n_envs, k) for k in keys)
    finished = []
    for e in range(n_envs):
        for i in range(len(rewards[e])):
            state.ep_return[e] += rewards[e][i] / scale
            state.ep_steps[e] += 1
            if dones[e][i]:
                ep = (state.ep_return[e], errs[e][i], landed[e][i], w_max[e][i], state.ep_steps[e])
                finished.append(ep)
                state.ep_return[e], state.ep_steps[e] = 0.0, 0
    return finished


def sgd_step(parts: SACParts, actor_on: bool):
    """One gradient update on a buffer sample (critics only until ``actor_on``); the loss out."""
    out = parts.loss(parts.buffer.sample())
    total_loss = out["loss_qvalue"] + (out["loss_actor"] + out["loss_alpha"] if actor_on else 0.0)
    for opt in parts.opts.values():
        opt.zero_grad(set_to_none=True)
    total_loss.backward()
    for name, opt in parts.opts.items():
        if actor_on or name == "critic":
            opt.step()
    parts.target_updater.step()
    return out


def update(run: Run, parts: SACParts, state: TrainState, n: int) -> None:
    """The gradient updates owed for ``n`` new frames (``optim.utd_ratio`` per frame).

    With ``optim.policy_ema`` > 0 the actor's Polyak average follows once per batch, its rate
    compounded over the batch's updates.
    """
    o, c = run.cfg["optim"], state.counters
    c["owed_updates"] += float(o["utd_ratio"]) * n
    k = int(c["owed_updates"])
    c["owed_updates"] -= k
    if not k:
        return
    actor_on = c["frames"] >= int(o["actor_start_frames"])
    for _ in range(k):
        out = sgd_step(parts, actor_on)
        c["updates"] += 1
    rate = float(o["policy_ema"])
    if rate > 0 and actor_on:
        keep = (1.0 - rate) ** k
        for name, v in utils.actor_tensors(parts.actor).items():
            state.ema[name] = (keep * state.ema[name] + (1.0 - keep) * v).astype(np.float32)
    state.last = {
        "loss_qvalue": float(out["loss_qvalue"].detach()),
        "loss_actor": float(out["loss_actor"].detach()),
    }


def train_loop(run: Run, parts: SACParts, state: TrainState, collector, bar) -> None:
    """Collects batches and trains on them until the budget is spent."""
    budget, c = run.budget, state.counters
    init_frames = int(run.cfg["collector"]["init_random_frames"])
    state.clock = (time.perf_counter(), time.process_time())
    for batch in collector:
        if not budget.left(c):
            break
        finished = record_batch(run, parts, state, batch)
        if c["frames"] >= init_frames:
            update(run, parts, state, batch.numel())
        tick(state)
        for episode in finished:
            log_episode(run, parts, state, episode, bar)
            periodic_steps(run, parts, state)
            if not budget.left(c):
                break
        if budget.frames and not budget.episodes:
            bar.update(batch.numel(), note=f"{c['episodes']} episodes{state.eval_note}")
        elif c["episodes"] % 10 == 0 and finished:
            write_logs(run, state)


def summarize(run: Run, parts: SACParts, state: TrainState) -> dict:
    """Writes and returns ``summary.json``: budget used, times, best and last evaluation."""
    c = state.counters
    summary = {
        "run_dir": str(run.folder),
        "command": run.command,
        "seed": int(run.seed),
        "episodes": c["episodes"],
        "frames": c["frames"],
        "updates": c["updates"],
        "wall_s": round(c["wall_s"], 1),
        "cpu_s": round(c["cpu_s"], 1),
        "envs": parts.n_envs,
        "env_kind": run.cfg["collector"]["env_kind"] if parts.n_envs > 1 else "single",
        "best_episode": c["best_episode"],
        "best_score": c["best_score"],
        "threads": torch.get_num_threads(),
        "last_eval": [r for r in state.eval_rows if int(r["episode"]) == c["episodes"]],
    }
    write_json(run.folder / "summary.json", summary)
    return summary


# ---- the recipe ----
def train(
    cfg: dict,
    run_dir: str | os.PathLike,
    episodes: int | None = None,
    frames: int | None = None,
    seed: int = 0,
    command: str = "",
    progress: bool = True,
    threads: int | None = None,
) -> dict:
    """Trains (or resumes) a SAC policy in ``run_dir``.

    Args:
        cfg: the training config (:func:`baselines.sac.utils.load_config`).
        run_dir: the run folder; a checkpoint there is resumed.
        episodes: the episode budget (with ``frames`` None too: the config's).
        frames: the frame budget.
        seed: the training seed (torch's generator and the training envs).
        command: the command line recorded in the run folder and checkpoints.
        progress: whether to show a progress bar and the resume message.
        threads: torch CPU threads (None: torch's default).

    Returns:
        The summary (also written to ``summary.json``).

    Raises:
        utils.ConfigError: no budget.
        RunFolderError: the folder holds a run with another config or seed.
    """
    from suite.progress import Progress

    folder = Path(run_dir)
    folder.mkdir(parents=True, exist_ok=True)
    budget = make_budget(cfg, episodes, frames)
    claim_run_folder(folder, cfg, seed, command)
    if threads:
        torch.set_num_threads(int(threads))
    torch.manual_seed(int(seed))
    parts = make_sac_parts(cfg, int(seed))
    state = resume_or_start(folder, int(seed), parts, progress)
    tb = utils.make_logger(folder)
    run = Run(cfg, folder, int(seed), command, budget, tb, PeriodicEval(cfg))
    bar = Progress(budget.total, "sac", enabled=progress)
    bar.done = min(budget.done(state.counters), budget.total)
    if state.counters["episodes"] == 0 and not state.eval_rows:
        evaluate(run, parts, state)  # the untrained policy (with a prior: the prior) is best
    collector = utils.make_collector(cfg, parts.env, parts.policy)
    try:
        train_loop(run, parts, state, collector, bar)
    finally:
        collector.shutdown()
        if parts.n_envs > 1 and not parts.env.is_closed:
            parts.env.close()
        bar.close()
    if not state.eval_rows or int(state.eval_rows[-1]["episode"]) != state.counters["episodes"]:
        evaluate(run, parts, state)
    save_checkpoint(run, parts, state)
    save_policy(run, parts, state, folder / "final")
    summary = summarize(run, parts, state)
    if tb is not None:
        tb.close()
    return summary
