"""Evaluating an agent on a task: fixed seeds, per-episode records, a deterministic summary.

Episode i of ``evaluate(..., seed=s)`` runs with task seed ``s + i``
(:func:`suite.episode.run_episode`). The result holds no times or host names: the same
arguments give the same JSON, byte for byte.
"""

from __future__ import annotations

from typing import Any

import baselines
import suite
from leaderboard.runner.episodes import SeedGroup, run_groups
from suite import crazyflie
from suite.episode import episode_seeds, run_episode
from suite.metrics import summarize
from suite.progress import Progress
from suite.versions import software_versions

FORMAT = "crazyland-eval-v1"


def task_info(task_name: str, env) -> dict[str, Any]:
    """What an eval result records about the task: name, version, wind and rates."""
    cfg = env.task.config
    return {
        "name": task_name,
        "version": crazyflie.task_version(task_name),
        "w_max_per_s": cfg.w_max_per_s,
        "control_rate_hz": cfg.control_rate_hz,
        "physics_rate_hz": cfg.physics_rate_hz,
        "time_limit_s": cfg.time_limit_s,
    }


def _note(rec: dict) -> str:
    return f"last {rec['outcome']} {1000 * (rec['radial_error_m'] or 0):.1f} mm"


def evaluate(
    agent,
    agent_name: str,
    task_name: str,
    episodes: int,
    seed: int = 0,
    task_kwargs: dict | None = None,
    progress: bool = True,
    agent_info: dict | None = None,
) -> dict[str, Any]:
    """Evaluate the agent object ``agent`` on ``episodes`` seeded episodes, in this process."""
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    env = suite.load("crazyflie", task_name, task_kwargs=dict(task_kwargs or {}))
    records = []
    bar = Progress(episodes, f"{agent_name} on {task_name}", enabled=progress)
    for s in episode_seeds(seed, episodes):
        rec = run_episode(env, agent, s)
        records.append(rec)
        bar.update(note=_note(rec))
    bar.close()
    describe = getattr(agent, "describe", None)  # e.g. a +corr agent's error model
    if callable(describe):
        agent_info = {**(agent_info or {}), **describe()}
    return result_document(env, agent_name, task_name, seed, records, task_kwargs, agent_info)


def evaluate_named(
    agent_name: str,
    task_name: str,
    episodes: int,
    seed: int = 0,
    context=None,
    task_kwargs: dict | None = None,
    progress: bool = True,
    agent_info: dict | None = None,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    worlds: int | None = None,
    threads: int = 0,
) -> dict[str, Any]:
    """Evaluates a registered agent on ``episodes`` seeded episodes of one task.

    The episodes go through :func:`leaderboard.runner.episodes.run_groups` on ``backend``
    (this process, local processes, batched worlds or a Ray cluster); the result is the same
    for any workers and backend.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    # what the agent is built from in this context (e.g. a +corr agent's error model)
    agent_info = {**(agent_info or {}), **baselines.agent_info(agent_name, context)}
    group = SeedGroup(task_name, tuple(episode_seeds(seed, episodes)), context, task_kwargs or {})
    bar = Progress(episodes, f"{agent_name} on {task_name}", enabled=progress)
    (records,) = run_groups(
        agent_name,
        [group],
        on_chunk=lambda c, recs: bar.update(len(recs), _note(recs[-1])),
        workers=workers,
        backend=backend,
        address=address,
        worlds=worlds,
        threads=threads,
    )
    bar.close()
    env = suite.load("crazyflie", task_name, task_kwargs=dict(task_kwargs or {}))
    return result_document(env, agent_name, task_name, seed, records, task_kwargs, agent_info)


def result_document(
    env,
    agent_name: str,
    task_name: str,
    seed: int,
    records: list[dict],
    task_kwargs: dict | None,
    agent_info: dict | None,
) -> dict[str, Any]:
    """The eval JSON: metadata from the environment, the records and their summary."""
    episodes = len(records)
    physics = env.physics
    return {
        "format": FORMAT,
        "agent": {"name": agent_name, **(agent_info or {})},
        "task": task_info(task_name, env),
        "task_kwargs": {k: v for k, v in (task_kwargs or {}).items() if k != "random"},
        "params": physics.params.summary(),
        "estimator": env.task.estimator.describe(),
        "seed": int(seed),
        "episodes": int(episodes),
        "summary": summarize(records, seed=seed),
        "records": records,
        "software": software_versions(),
    }
