"""Training SAC on the landing tasks: the recipe (torchrl's sota-implementations/sac shape).

    from baselines.sac import sac, utils
    summary = sac.train(utils.load_config(), "runs/sac0", episodes=1000, seed=0)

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
import importlib.util
import io
import json
import math
import os
import time
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict

from baselines.features import OBSERVATION_SHAPES, ActionMap, FeatureNorm
from baselines.sac import checkpoint as ckpt
from baselines.sac import utils
from baselines.sac.policy import NumpyPolicy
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


class RunFolderError(ValueError):
    """A run folder that belongs to another run (different config or seed)."""


def _software() -> dict:
    import tensordict
    import torchrl

    from suite.versions import software_versions

    return {
        **software_versions(),
        "torch": torch.__version__,
        "torchrl": torchrl.__version__,
        "tensordict": tensordict.__version__,
    }


def policy_manifest(cfg: dict, norm: FeatureNorm, amap: ActionMap, training: dict) -> dict:
    """The manifest of a policy checkpoint (``files`` is added when it is written)."""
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
        },
        "training": training,
        "source": ckpt.git_commit(),
        "software": _software(),
    }


def _csv_text(rows: list[dict], fields) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(fields), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k, "") for k in fields})
    return buf.getvalue()


def _read_csv(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# ---- training state <-> tensors ----
def _optimizer_tensors(name: str, opt: torch.optim.Optimizer) -> tuple[dict, list]:
    sd = opt.state_dict()
    tensors = {}
    for idx, st in sd["state"].items():
        for k, v in st.items():
            tensors[f"opt.{name}.{idx}.{k}"] = torch.as_tensor(v).detach().cpu().numpy()
    return tensors, sd["param_groups"]


def _load_optimizer(name: str, opt, tensors: dict, groups: list) -> None:
    state: dict = {}
    prefix = f"opt.{name}."
    for key, v in tensors.items():
        if key.startswith(prefix):
            idx, k = key[len(prefix) :].split(".", 1)
            state.setdefault(int(idx), {})[k] = torch.from_numpy(v.copy())
    for g in groups:
        if "betas" in g:
            g["betas"] = tuple(g["betas"])
    opt.load_state_dict({"state": state, "param_groups": groups})


def _env_random(env):
    return env.base_env._env.task._random  # noqa: SLF001 - the task's generator (torchrl seeds it)


def _state_tensors(loss, opts, buffer, env) -> tuple[dict, dict]:
    tensors = {f"loss.{k}": v.detach().cpu().numpy() for k, v in loss.state_dict().items()}
    groups = {}
    for name, opt in opts.items():
        t, g = _optimizer_tensors(name, opt)
        tensors.update(t)
        groups[name] = g
    n = len(buffer)
    if n:
        stored = buffer.storage[:n].flatten_keys(".")
        for k, v in stored.items():
            tensors[f"buffer.{k}"] = v.cpu().numpy()
    tensors["rng.torch"] = torch.get_rng_state().numpy()
    meta = {
        "optimizer_groups": groups,
        "buffer_len": n,
        "buffer_cursor": int(buffer._writer._cursor),  # noqa: SLF001
        "rng_env": None,
    }
    if env is not None:  # one environment in this process (ParallelEnv: see train)
        kind, keys, pos, has_gauss, cached = _env_random(env).get_state()
        tensors["rng.env.keys"] = np.asarray(keys)
        meta["rng_env"] = {
            "kind": kind,
            "pos": int(pos),
            "has_gauss": int(has_gauss),
            "cached_gaussian": float(cached),
        }
    return tensors, meta


def _restore_state(tensors: dict, meta: dict, loss, opts, buffer, env) -> None:
    loss.load_state_dict(
        {k[5:]: torch.from_numpy(v.copy()) for k, v in tensors.items() if k.startswith("loss.")}
    )
    for name, opt in opts.items():
        _load_optimizer(name, opt, tensors, meta["optimizer_groups"][name])
    n = int(meta["buffer_len"])
    if n:
        flat = {
            k[7:]: torch.from_numpy(v.copy()) for k, v in tensors.items() if k.startswith("buffer.")
        }
        buffer.extend(TensorDict(flat, batch_size=[n]).unflatten_keys("."))
        buffer._writer._cursor = int(meta["buffer_cursor"])  # noqa: SLF001
    torch.set_rng_state(torch.from_numpy(tensors["rng.torch"].copy()))
    r = meta["rng_env"]
    if env is None or r is None:
        return
    _env_random(env).set_state(
        (r["kind"], tensors["rng.env.keys"].copy(), r["pos"], r["has_gauss"], r["cached_gaussian"])
    )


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


# ---- the loop ----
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
    """Train (or resume) a SAC policy; returns the summary (also written to summary.json)."""
    from suite.progress import Progress

    run = Path(run_dir)
    run.mkdir(parents=True, exist_ok=True)
    if episodes is None and frames is None:
        episodes = int(cfg["collector"]["episodes"]) or None
        frames = int(cfg["collector"]["frames"]) or None
    if not episodes and not frames:
        raise utils.ConfigError("no budget: set collector.episodes or collector.frames")
    identity = {"config": cfg, "seed": int(seed)}
    cfg_path = run / "config.json"
    if cfg_path.exists():
        old = json.loads(cfg_path.read_text())
        if {"config": old.get("config"), "seed": old.get("seed")} != identity:
            raise RunFolderError(
                f"{run}: this run folder was started with another config or "
                "seed; give another -o or the same arguments"
            )
    write_json(cfg_path, {**identity, "command": command})
    if threads:
        torch.set_num_threads(int(threads))
    torch.manual_seed(int(seed))

    n_envs = int(cfg["collector"]["envs"])
    env = utils.make_parallel_environment(cfg, seed=int(seed))
    probe = env if n_envs == 1 else utils.make_environment(cfg)
    norm = utils.feature_norm_of(probe)
    amap = utils.action_map(cfg, float(probe.action_spec.space.high.max()))
    actor = utils.make_actor(cfg)
    critic = utils.make_critic(cfg)
    loss, target_updater = utils.make_loss(cfg, actor, critic)
    opts = utils.make_optimizers(cfg, loss)
    buffer = utils.make_replay_buffer(cfg)
    policy = utils.make_policy(actor, amap)
    ema_rate = float(cfg["optim"]["policy_ema"])
    ema = utils.actor_tensors(actor)  # what is evaluated and shipped (= the actor if rate 0)

    counters = {
        "episodes": 0,
        "frames": 0,
        "updates": 0,
        "wall_s": 0.0,
        "cpu_s": 0.0,
        "owed_updates": 0.0,
        "best_score": None,
        "best_episode": None,
    }
    rows = _read_csv(run / "metrics.csv")
    eval_rows = _read_csv(run / "eval.csv")
    ck_root = run / "checkpoints"
    latest = ck_root / "LATEST"
    if latest.is_file():
        man = ckpt.read_manifest(ck_root / latest.read_text().strip())
        st = man["training_state"]
        _restore_state(
            ckpt.read_tensors(man, ckpt.STATE_FILE),
            st,
            loss,
            opts,
            buffer,
            env if n_envs == 1 else None,
        )
        state = ckpt.read_tensors(man, ckpt.STATE_FILE)
        ema = {k[4:]: v for k, v in state.items() if k.startswith("ema.")} or utils.actor_tensors(
            actor
        )
        counters.update(st["counters"])
        rows = [r for r in rows if int(r["episode"]) <= counters["episodes"]]
        eval_rows = [r for r in eval_rows if int(r["episode"]) <= counters["episodes"]]
        if n_envs > 1:  # the workers' generators live in their processes: reseed them
            env.set_seed(int(seed) + int(counters["frames"]))
        if progress:
            print(
                f"resuming {run} from episode {counters['episodes']}, frame "
                f"{counters['frames']}"
                + (
                    f" (the {n_envs} environments reseeded with seed + frames)"
                    if n_envs > 1
                    else ""
                )
            )
    else:
        rows, eval_rows = [], []

    tb = None
    if importlib.util.find_spec("tensorboard") is not None:
        from torch.utils.tensorboard import SummaryWriter

        tb = SummaryWriter(str(run / "tb"))
    evaluator = PeriodicEval(cfg)
    scale = float(cfg["env"]["reward_scale"])
    utd = float(cfg["optim"]["utd_ratio"])
    init_frames = int(cfg["collector"]["init_random_frames"])
    actor_start = int(cfg["optim"]["actor_start_frames"])
    every_eval = int(cfg["eval"]["every_episodes"])
    every_ck = int(cfg["checkpoint"]["every_episodes"])

    def training_meta() -> dict:
        return {
            "command": command,
            "seed": int(seed),
            "config": cfg,
            "task": cfg["env"]["task"],
            "task_kwargs": {k: list(v) for k, v in utils.task_kwargs(cfg).items()},
            "episodes": counters["episodes"],
            "frames": counters["frames"],
            "updates": counters["updates"],
            "wall_s": round(counters["wall_s"], 1),
            "cpu_s": round(counters["cpu_s"], 1),
        }

    def deployed() -> dict[str, np.ndarray]:
        return ema if ema_rate > 0 else utils.actor_tensors(actor)

    def save_policy(folder: Path) -> None:
        ckpt.write_checkpoint(
            folder,
            policy_manifest(cfg, norm, amap, training_meta()),
            {ckpt.POLICY_FILE: deployed()},
        )

    def save_checkpoint() -> None:
        tensors, meta = _state_tensors(loss, opts, buffer, env if n_envs == 1 else None)
        tensors.update({f"ema.{k}": v for k, v in ema.items()})
        man = policy_manifest(cfg, norm, amap, training_meta())
        man["training_state"] = {**meta, "counters": dict(counters)}
        name = f"ep{counters['episodes']:06d}"
        ckpt.write_checkpoint(
            ck_root / name, man, {ckpt.POLICY_FILE: deployed(), ckpt.STATE_FILE: tensors}
        )
        ckpt.write_latest(ck_root, name, keep=int(cfg["checkpoint"]["keep"]))
        write_logs()

    def write_logs() -> None:
        atomic_write_text(run / "metrics.csv", _csv_text(rows, EPISODE_FIELDS))
        atomic_write_text(run / "eval.csv", _csv_text(eval_rows, EVAL_FIELDS))

    def run_eval() -> None:
        man = policy_manifest(cfg, norm, amap, training_meta())
        man["_folder"] = "<training>"
        result = evaluator(NumpyPolicy(man, deployed()))
        for t, r in result.items():
            eval_rows.append(
                {
                    "episode": counters["episodes"],
                    "frames": counters["frames"],
                    "wall_s": round(counters["wall_s"], 1),
                    "task": t,
                    **r,
                }
            )
            if tb is not None:
                tb.add_scalar(
                    f"eval/{t}/radial_error_mean_m", r["radial_error_mean_m"], counters["frames"]
                )
        score = evaluator.score(result)
        if counters["best_score"] is None or score < counters["best_score"]:
            counters["best_score"] = score
            counters["best_episode"] = counters["episodes"]
            save_policy(run / "best")
        return result

    def budget_left() -> bool:
        return not (
            (episodes and counters["episodes"] >= episodes)
            or (frames and counters["frames"] >= frames)
        )

    total = episodes or frames
    bar = Progress(total, "sac", enabled=progress)
    bar.done = min(counters["episodes"] if episodes else counters["frames"], total)
    if counters["episodes"] == 0 and not eval_rows:
        run_eval()  # the untrained policy (with a prior: the prior itself) is the first "best"
    collector = utils.make_collector(cfg, env, policy)
    ep_return, ep_steps = [0.0] * n_envs, [0] * n_envs
    last = {"loss_qvalue": math.nan, "loss_actor": math.nan}
    t_wall, t_cpu = time.perf_counter(), time.process_time()
    eval_note = ""
    try:
        for batch in collector:
            if not budget_left():
                break
            n = batch.numel()
            counters["frames"] += n
            buffer.extend(batch.select(*utils.BUFFER_KEYS).reshape(-1))
            per_env = batch.reshape(n_envs, -1)  # (envs, time): each row is one env's stream

            def column(key, per_env=per_env):
                return per_env["next", key].reshape(n_envs, -1).tolist()

            rewards, dones, errs = column("reward"), column("done"), column("radial_error_m")
            landed, w_max = column("landed"), column("episode_w_max_per_s")
            finished = []
            for e in range(n_envs):
                for i in range(len(rewards[e])):
                    ep_return[e] += rewards[e][i] / scale
                    ep_steps[e] += 1
                    if dones[e][i]:
                        finished.append(
                            (ep_return[e], errs[e][i], landed[e][i], w_max[e][i], ep_steps[e])
                        )
                        ep_return[e], ep_steps[e] = 0.0, 0
            if counters["frames"] >= init_frames:
                counters["owed_updates"] += utd * n
                k = int(counters["owed_updates"])
                counters["owed_updates"] -= k
                for _ in range(k):
                    sample = buffer.sample()
                    out = loss(sample)
                    actor_on = counters["frames"] >= actor_start
                    total_loss = out["loss_qvalue"] + (
                        out["loss_actor"] + out["loss_alpha"] if actor_on else 0.0
                    )
                    for opt in opts.values():
                        opt.zero_grad(set_to_none=True)
                    total_loss.backward()
                    for name, opt in opts.items():
                        if actor_on or name == "critic":
                            opt.step()
                    target_updater.step()
                    counters["updates"] += 1
                if k and ema_rate > 0 and actor_on:
                    # Polyak average of the actor, once per batch with the rate compounded
                    keep = (1.0 - ema_rate) ** k
                    for name, v in utils.actor_tensors(actor).items():
                        ema[name] = (keep * ema[name] + (1.0 - keep) * v).astype(np.float32)
                if k:
                    last = {
                        "loss_qvalue": float(out["loss_qvalue"].detach()),
                        "loss_actor": float(out["loss_actor"].detach()),
                    }
            now_w, now_c = time.perf_counter(), time.process_time()
            counters["wall_s"] += now_w - t_wall
            counters["cpu_s"] += now_c - t_cpu
            t_wall, t_cpu = now_w, now_c
            for ret, err, ok, w, steps in finished:
                counters["episodes"] += 1
                alpha = float(loss.log_alpha.detach().exp())
                rows.append(
                    {
                        "episode": counters["episodes"],
                        "frames": counters["frames"],
                        "updates": counters["updates"],
                        "wall_s": round(counters["wall_s"], 2),
                        "return": round(ret, 3),
                        "radial_error_m": round(err, 6),
                        "landed": int(ok),
                        "w_max_per_s": round(w, 4),
                        "steps": steps,
                        "alpha": round(alpha, 6),
                        **{k: round(v, 6) for k, v in last.items()},
                    }
                )
                if tb is not None:
                    tb.add_scalar("train/return", ret, counters["frames"])
                    tb.add_scalar("train/radial_error_m", err, counters["frames"])
                recent = rows[-20:]
                mean_err = 1000 * np.nanmean([float(r["radial_error_m"]) for r in recent])
                land = np.mean([float(r["landed"]) for r in recent])
                if episodes:
                    bar.update(
                        1,
                        note=f"ret {ret:7.0f} err {1000 * err:6.1f} mm | last 20: "
                        f"{mean_err:5.1f} mm, {100 * land:3.0f} % landed"
                        f"{eval_note}",
                    )
                if counters["episodes"] % every_eval == 0:
                    res = run_eval()
                    eval_note = " | eval " + " ".join(
                        f"{t}: {1000 * r['radial_error_mean_m']:.1f} mm" for t, r in res.items()
                    )
                if counters["episodes"] % every_ck == 0:
                    save_checkpoint()
                if not budget_left():
                    break
            if frames and not episodes:
                bar.update(n, note=f"{counters['episodes']} episodes{eval_note}")
            elif counters["episodes"] % 10 == 0 and finished:
                write_logs()
    finally:
        collector.shutdown()
        if n_envs > 1 and not env.is_closed:
            env.close()
        bar.close()
    if eval_rows == [] or int(eval_rows[-1]["episode"]) != counters["episodes"]:
        run_eval()
    save_checkpoint()
    save_policy(run / "final")
    summary = {
        "run_dir": str(run),
        "command": command,
        "seed": int(seed),
        "episodes": counters["episodes"],
        "frames": counters["frames"],
        "updates": counters["updates"],
        "wall_s": round(counters["wall_s"], 1),
        "cpu_s": round(counters["cpu_s"], 1),
        "envs": n_envs,
        "env_kind": cfg["collector"]["env_kind"] if n_envs > 1 else "single",
        "best_episode": counters["best_episode"],
        "best_score": counters["best_score"],
        "threads": torch.get_num_threads(),
        "last_eval": [r for r in eval_rows if int(r["episode"]) == counters["episodes"]],
    }
    write_json(run / "summary.json", summary)
    if tb is not None:
        tb.close()
    return summary
