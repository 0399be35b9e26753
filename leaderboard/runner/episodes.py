"""Evaluating agents on protocol episodes, as independent chunks of work.

The work is cut into :class:`leaderboard.runner.backends.EpisodeChunk` s: consecutive seeds (at most
:data:`CHUNK_SEEDS`) of one agent on one task and airframe, each run by
:func:`leaderboard.runner.backends.run_chunk` (its own environment and agent; every episode
starts from ``RandomState(seed)``, :func:`suite.episode.run_episode`). A record therefore
depends only
on (agent, task, seed, airframe), never on the chunking or the number of workers: a single
episode re-run in a fresh process reproduces its record exactly (``crazyland submit`` relies on
this; ``tests/test_leaderboard.py`` checks it). ``workers > 1`` spreads the chunks over local
processes (:func:`leaderboard.runner.backends.run_chunks`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from leaderboard.protocol import Episode, Protocol

#: the per-episode fields a results file records (results-v1), in order
EPISODE_FIELDS = (
    "task",
    "seed",
    "airframe",
    "outcome",
    "reason",
    "radial_error_m",
    "landing_time_s",
    "touchdown_speed_m_s",
    "max_tilt_rad",
    "energy_j",
    "episode_return",
    "steps",
    "final_position_m",
)

#: seeds per chunk: small enough for a smooth progress bar, large enough to amortise set-up
CHUNK_SEEDS = 10


@dataclass(frozen=True)
class AgentSpec:
    """How to build an agent here: a registered name plus what its context needs."""

    name: str  # the registered agent (baselines.AGENTS) that builds it
    checkpoint: str | None = None
    correction: str | None = None
    options: dict[str, Any] = field(default_factory=dict)


def agent_context(protocol: Protocol, spec: AgentSpec, task: str, airframe: int | None):
    """The AgentContext of a protocol run: the task, the airframe and, for the correcting
    agents, the protocol's calibration budget (``options['flights']``)."""
    import baselines

    options = dict(spec.options)
    if spec.name.endswith("+corr"):
        options.setdefault("flights", protocol.calibration_flights)
    return baselines.AgentContext(
        task=task,
        airframe=airframe,
        checkpoint=spec.checkpoint,
        correction=spec.correction,
        options=options,
    )


def task_kwargs(airframe: int | None) -> dict[str, Any]:
    return {} if airframe is None else {"airframe": int(airframe)}


def make_environment(task: str, airframe: int | None):
    import suite

    return suite.load("crazyflie", task, task_kwargs=task_kwargs(airframe))


def record(task: str, airframe: int | None, rec: dict[str, Any]) -> dict[str, Any]:
    """A results-v1 episode record from :func:`suite.episode.run_episode`'s record."""
    full = {"task": task, "airframe": None if airframe is None else int(airframe), **rec}
    return {k: full[k] for k in EPISODE_FIELDS}


def chunks(protocol: Protocol, spec: AgentSpec, episodes: Iterable[Episode]) -> list:
    """Consecutive episodes of one task and airframe, at most CHUNK_SEEDS seeds each."""
    from leaderboard.runner.backends import EpisodeChunk

    groups: list[tuple[str, int | None, list[int]]] = []
    for e in episodes:
        if (
            groups
            and groups[-1][0] == e.task
            and groups[-1][1] == e.airframe
            and len(groups[-1][2]) < CHUNK_SEEDS
        ):
            groups[-1][2].append(e.seed)
        else:
            groups.append((e.task, e.airframe, [e.seed]))
    return [
        EpisodeChunk(
            spec.name,
            task,
            tuple(seeds),
            agent_context(protocol, spec, task, airframe),
            task_kwargs(airframe),
            i,
        )
        for i, (task, airframe, seeds) in enumerate(groups)
    ]


def chunk_airframe(chunk) -> int | None:
    a = chunk.task_kwargs.get("airframe")
    return None if a is None else int(a)


def run_episodes(
    protocol: Protocol,
    spec: AgentSpec,
    episodes: Iterable[Episode],
    workers: int = 1,
    on_chunk: Callable[[Any, list[dict]], None] | None = None,
    backend: str = "local",
    address: str | None = None,
    worlds: int | None = None,
    threads: int = 0,
) -> list[dict[str, Any]]:
    """Evaluate ``spec`` on ``episodes``; returns results-v1 records in the episodes' order.

    ``on_chunk(chunk, records)`` is called as each chunk finishes (progress bars); the backend
    arguments are :func:`leaderboard.runner.backends.run_chunks`'s (the records do not depend
    on them).
    """
    from leaderboard.runner.backends import run_chunks

    work = chunks(protocol, spec, episodes)

    def done(chunk, recs):
        if on_chunk is not None:
            on_chunk(chunk, [record(chunk.task, chunk_airframe(chunk), r) for r in recs])

    per_chunk = run_chunks(
        work,
        workers=workers,
        on_done=done,
        backend=backend,
        address=address,
        worlds=worlds,
        threads=threads,
    )
    return [
        record(c.task, chunk_airframe(c), r)
        for c, recs in zip(work, per_chunk, strict=True)
        for r in recs
    ]
