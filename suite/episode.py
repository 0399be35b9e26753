"""Flying one seeded episode of a task with an agent object.

Episode seeds are explicit: before the reset the task's random generator is replaced by
``RandomState(seed)`` (as torchrl's seeding does), so an episode's record depends only on its
seed, never on the episodes flown before it in the same environment.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

#: the largest task seed: numpy's ``RandomState`` takes seeds 0 .. 2^32 - 1
SEED_MAX = 2**32 - 1


def episode_seeds(seed: int, episodes: int) -> Iterator[int]:
    """The seeds ``seed, seed + 1, ..., seed + episodes - 1``, one at a time."""
    return (int(seed) + i for i in range(int(episodes)))


def seed_environment(env, seed: int) -> None:
    """Gives the task a fresh generator for one episode."""
    env.task._random = np.random.RandomState(int(seed))  # noqa: SLF001 - dm_control's field


def run_episode(env, agent, seed: int, observer=None) -> dict[str, Any]:
    """Runs one episode to its end and returns its per-episode record.

    Args:
        env: a task's dm_control environment (``suite.load``).
        agent: an object with ``reset(observation)`` and ``act(observation) -> action``.
        seed: the episode's task seed.
        observer: ``observer(env, timestep, action)``, called after the reset (action None)
            and after every step with the action that made it (replays and flight logs record
            through it); it must not change the environment or the agent.

    Returns:
        The task's metrics (:meth:`suite.metrics.EpisodeMetrics.as_dict`) and the seed.
    """
    seed_environment(env, seed)
    ts = env.reset()
    agent.reset(ts.observation)
    if observer is not None:
        observer(env, ts, None)
    while not ts.last():
        action = agent.act(ts.observation)
        ts = env.step(action)
        if observer is not None:
            observer(env, ts, action)
    rec = env.task.metrics.as_dict()
    rec["seed"] = int(seed)
    return rec
