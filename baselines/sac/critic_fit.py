"""How well a run's critics fit the returns: ``python -m baselines.sac.critic_fit RUN``.

Reads the newest checkpoint of a run folder (its critics and replay buffer), rebuilds each
training environment's stream of transitions from the buffer (the collector writes each batch
of ``frames_per_batch`` frames environment by environment), and compares the twin-Q estimate
min(Q1, Q2)(s, u) of the stored transitions of the last ``--frames`` frames with their
discounted Monte-Carlo return (gamma of the config; the reward the buffer holds, in scaled
units; episodes still running at the end of the buffer, or cut by the time limit, are left
out). Prints the correlation and the RMS difference over all of them and by steps before the
episode's end (in task reward units: scaled units over ``env.reward_scale``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from baselines.sac import checkpoint as ckpt
from baselines.sac import utils


def streams(done: np.ndarray, envs: int, per_batch: int) -> list[np.ndarray]:
    """The buffer indices of each environment's transitions, in time order."""
    n = len(done) - len(done) % per_batch
    idx = np.arange(n).reshape(-1, envs, per_batch // envs)  # (batches, envs, steps)
    return [idx[:, e, :].reshape(-1) for e in range(envs)]


def mc_returns(reward: np.ndarray, done: np.ndarray, truncated: np.ndarray, gamma: float):
    """Discounted returns of one stream and each step's distance to its episode's end (steps);
    NaN where the episode does not end inside the stream or ends by truncation.
    """
    g, left = np.full(len(reward), np.nan), np.full(len(reward), -1)
    acc, k, valid = 0.0, -1, False
    for t in range(len(reward) - 1, -1, -1):
        if done[t]:
            acc, k, valid = 0.0, 0, not truncated[t]
        else:
            k += 1 if k >= 0 else 0
        acc = reward[t] + gamma * acc
        if valid:
            g[t], left[t] = acc, k
    return g, left


def fit(run: Path, frames: int) -> dict:
    """The critics' fit on the last ``frames`` frames of the run's newest checkpoint."""
    cfg = json.loads((run / "config.json").read_text())["config"]
    name = (run / "checkpoints" / "LATEST").read_text().strip()
    man = ckpt.read_manifest(run / "checkpoints" / name)
    if int(cfg["optim"]["n_steps"]) != 1:
        raise ValueError(
            f"{run}: optim.n_steps = {cfg['optim']['n_steps']}: the buffer holds n-step "
            "rewards, which this one-step Monte-Carlo sum would count again"
        )
    written, size = int(man["training"]["frames"]), int(cfg["replay"]["size"])
    if written > size:
        raise ValueError(
            f"{run}: {written} frames written into a buffer of {size}: it has wrapped, so its "
            "storage is no longer in time order"
        )
    tensors = ckpt.read_tensors(man, ckpt.STATE_FILE)
    actor, critic = utils.make_sac_agent(cfg)
    loss, _ = utils.make_loss_module(cfg, actor, critic)
    opts = utils.make_sac_optimizer(cfg, loss)
    buffer = utils.make_replay_buffer(cfg)
    ckpt.restore_training_state(tensors, man["training_state"], loss, opts, buffer, None)
    data = buffer.storage[: len(buffer)]
    envs, per_batch = int(cfg["collector"]["envs"]), int(cfg["collector"]["frames_per_batch"])
    gamma, scale = float(cfg["optim"]["gamma"]), float(cfg["env"]["reward_scale"])
    reward = data["next", "reward"].reshape(-1).double().numpy()
    done = data["next", "done"].reshape(-1).numpy()
    terminated = data["next", "terminated"].reshape(-1).numpy()
    g, left = np.full(len(reward), np.nan), np.full(len(reward), -1)
    for s in streams(done, envs, per_batch):
        g[s], left[s] = mc_returns(reward[s], done[s], done[s] & ~terminated[s], gamma)
    keep = np.zeros(len(reward), dtype=bool)
    keep[max(0, len(reward) - frames) :] = True
    keep &= np.isfinite(g)
    td = data[torch.from_numpy(np.flatnonzero(keep))]
    qs = []
    with torch.no_grad():
        for p in loss.qvalue_network_params.unbind(0):
            with p.to_module(loss.qvalue_network):
                qs.append(loss.qvalue_network(td.clone())["state_action_value"].reshape(-1))
    q = torch.stack(qs).min(0).values.double().numpy()
    mc, k = g[keep], left[keep]
    diff = (q - mc) / scale
    by_left: dict[str, dict] = {}
    out = {
        "run": str(run),
        "checkpoint": name,
        "privileged": utils.privileged(cfg),
        "transitions": int(keep.sum()),
        "corr": float(np.corrcoef(q, mc)[0, 1]),
        "rms_reward_units": float(np.sqrt(np.mean(diff**2))),
        "by_steps_left": by_left,
    }
    for lo, hi in ((0, 0), (1, 5), (6, 20), (21, 60), (61, 500)):
        m = (k >= lo) & (k <= hi)
        if m.any():
            by_left[f"{lo}-{hi}"] = {
                "n": int(m.sum()),
                "rms_reward_units": float(np.sqrt(np.mean(diff[m] ** 2))),
                "mean_reward_units": float(np.mean(diff[m])),
            }
    return out


def main(argv=None) -> int:
    """The command line: prints the fit of each run folder as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--frames", type=int, default=5000, help="the last this many frames")
    args = ap.parse_args(argv)
    for run in args.runs:
        print(json.dumps(fit(run, args.frames), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
