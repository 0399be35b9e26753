"""The one episode runner: an agent on groups of seeded episodes, as independent chunks.

:func:`run_groups` cuts :class:`SeedGroup` s into :class:`~leaderboard.runner.backends.EpisodeChunk`
s of at most :data:`CHUNK_SEEDS` consecutive seeds, each run by a backend with its own environment
and agent (every episode starts from ``RandomState(seed)``, :func:`suite.episode.run_episode`). A
record therefore depends only on (agent, context, task, task arguments, seed), never on the
chunking, the number of workers or the backend: a single episode re-run in a fresh process
reproduces its record exactly (``crazyland submit`` relies on this; ``tests/test_leaderboard.py``
checks it). ``crazyland eval`` (:mod:`leaderboard.runner.evaluate`) and the protocol's runs
(:func:`run_episodes`, results-v1 records) both go through it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from leaderboard.protocol import Episode, Protocol
from leaderboard.runner.backends import EpisodeChunk, run_chunks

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
    """The AgentContext of a protocol run.

    The task, the airframe and, for the correcting agents, the protocol's calibration budget
    (``options['flights']``).
    """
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


def task_kwargs(airframe: int | None, agent: str | None = None) -> dict[str, Any]:
    """The task arguments of a protocol episode.

    The airframe, and what agent ``agent`` needs (an oracle's ``privileged``:
    :func:`baselines.agent_task_kwargs`).
    """
    out: dict[str, Any] = {} if airframe is None else {"airframe": int(airframe)}
    if agent is not None:
        import baselines

        out.update(baselines.agent_task_kwargs(agent))
    return out


def make_environment(task: str, airframe: int | None, agent: str | None = None):
    """The environment a protocol episode of ``agent`` flies (task, airframe, its arguments)."""
    import suite

    return suite.load("crazyflie", task, task_kwargs=task_kwargs(airframe, agent))


def record(task: str, airframe: int | None, rec: dict[str, Any]) -> dict[str, Any]:
    """A results-v1 episode record from :func:`suite.episode.run_episode`'s record."""
    full = {"task": task, "airframe": None if airframe is None else int(airframe), **rec}
    return {k: full[k] for k in EPISODE_FIELDS}


@dataclass(frozen=True)
class SeedGroup:
    """Seeds of one agent context on one task with the same task arguments."""

    task: str
    seeds: tuple[int, ...]
    context: Any = None  # baselines.AgentContext
    task_kwargs: dict = field(default_factory=dict)


def cut(agent: str, groups: Iterable[SeedGroup]) -> list[EpisodeChunk]:
    """The chunks of work of ``groups``: consecutive seeds of a group, at most CHUNK_SEEDS each."""
    out: list[EpisodeChunk] = []
    for g in groups:
        for k in range(0, len(g.seeds), CHUNK_SEEDS):
            seeds = tuple(g.seeds[k : k + CHUNK_SEEDS])
            out.append(EpisodeChunk(agent, g.task, seeds, g.context, dict(g.task_kwargs), len(out)))
    return out


def run_groups(
    agent: str,
    groups: Iterable[SeedGroup],
    on_chunk: Callable[[EpisodeChunk, list[dict]], None] | None = None,
    **backend: Any,
) -> list[list[dict[str, Any]]]:
    """Flies agent ``agent`` on every seed of ``groups``: the one episode runner.

    Args:
        agent: the registered agent's name (each worker builds it from its group's context).
        groups: the episodes, as groups of seeds sharing a context and task arguments.
        on_chunk: ``on_chunk(chunk, records)``, called as each chunk finishes.
        **backend: :func:`leaderboard.runner.backends.run_chunks`'s ``workers``, ``backend``,
            ``address``, ``worlds`` and ``threads`` (the records never depend on them).

    Returns:
        Per group, the :func:`suite.episode.run_episode` records in seed order.
    """
    groups = list(groups)
    work = cut(agent, groups)
    per_chunk = run_chunks(work, on_done=on_chunk, **backend)
    owner = [gi for gi, g in enumerate(groups) for _ in range(0, len(g.seeds), CHUNK_SEEDS)]
    out: list[list[dict[str, Any]]] = [[] for _ in groups]
    for gi, recs in zip(owner, per_chunk, strict=True):
        out[gi].extend(recs)
    return out


def protocol_groups(protocol: Protocol, spec: AgentSpec, episodes: Iterable[Episode]):
    """Consecutive protocol episodes of one task and airframe, as :class:`SeedGroup` s."""
    runs: list[tuple[str, int | None, list[int]]] = []
    for e in episodes:
        if runs and runs[-1][0] == e.task and runs[-1][1] == e.airframe:
            runs[-1][2].append(e.seed)
        else:
            runs.append((e.task, e.airframe, [e.seed]))
    return [
        SeedGroup(
            task,
            tuple(seeds),
            agent_context(protocol, spec, task, airframe),
            task_kwargs(airframe, spec.name),
        )
        for task, airframe, seeds in runs
    ]


def chunk_airframe(chunk) -> int | None:
    """The airframe a chunk flies (None: the task's perfect estimate)."""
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
    """Evaluates ``spec`` on protocol ``episodes``; returns results-v1 records in their order.

    ``on_chunk(chunk, records)`` is called as each chunk finishes (progress bars); the backend
    arguments are :func:`leaderboard.runner.backends.run_chunks`'s (the records do not depend
    on them).
    """
    groups = protocol_groups(protocol, spec, episodes)

    def done(chunk, recs):
        if on_chunk is not None:
            on_chunk(chunk, [record(chunk.task, chunk_airframe(chunk), r) for r in recs])

    per_group = run_groups(
        spec.name,
        groups,
        on_chunk=done,
        workers=workers,
        backend=backend,
        address=address,
        worlds=worlds,
        threads=threads,
    )
    return [
        record(g.task, g.task_kwargs.get("airframe"), r)
        for g, recs in zip(groups, per_group, strict=True)
        for r in recs
    ]
