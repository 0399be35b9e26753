"""Spreading independent episodes over local processes or a Ray cluster.

An episode's result depends only on (agent name and context, task, task arguments, seed), so
work is cut into :class:`EpisodeChunk` s of consecutive seeds, each run by a worker that builds
its own environment and agent, and the records are put back in seed order: the result is the
same, record for record, whatever the number of workers or the backend.

Backends:

``local``  ``workers`` processes on this machine (``spawn`` start method: nothing of the
           parent's MuJoCo or torch state is inherited); ``workers=1`` runs in this process.
``ray``    Ray tasks, one per chunk, on the cluster at ``address`` (``ray.init(address)``;
           without an address a local Ray instance is started); with ``worlds`` > 1 one task
           per part of a batched group instead (each node then steps its worlds together).
           Ray is an optional extra (``pip install 'crazyland[cluster]'``); an actor-free
           design keeps the workers stateless, so any node can run any chunk.
``vector`` the chunks of each (agent, task, task arguments) pooled into one
           :class:`suite.batched.vector.VectorLanding` run of up to ``worlds`` worlds stepped
           together on MuJoCo's thread pool (``threads``); with ``workers`` > 1 the groups are
           spread
           over that many local processes (one MuJoCo thread each unless ``threads`` says
           otherwise). The records equal the other backends'.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import baselines
import suite
from suite.batched.vector import VectorLanding
from suite.episode import run_episode

BACKENDS = ("local", "ray", "vector")

#: seconds to wait for a Ray cluster's address to answer before giving up
RAY_CONNECT_TIMEOUT_S = 5.0


class BackendError(RuntimeError):
    """A backend that cannot run here: Ray is not installed, or the cluster does not answer."""


#: worlds and threads of the vector backend unless given
VECTOR_WORLDS = 64
VECTOR_THREADS = 0  # 0: one per CPU


@dataclass(frozen=True)
class EpisodeChunk:
    """Consecutive seeds of one (agent, task) pair: the unit of work of a worker."""

    agent: str
    task: str
    seeds: tuple[int, ...]
    context: Any = None  # baselines.AgentContext (kept untyped: no import at module load)
    task_kwargs: dict = field(default_factory=dict)
    index: int = 0  # position of the chunk in the whole job


def run_chunk(chunk: EpisodeChunk) -> list[dict]:
    """Run a chunk's episodes in this process (what every worker executes)."""
    env = suite.load("crazyflie", chunk.task, task_kwargs=dict(chunk.task_kwargs))
    agent = baselines.make_agent(chunk.agent, chunk.context)
    return [run_episode(env, agent, s) for s in chunk.seeds]


def split(
    agent: str,
    task: str,
    seeds: Sequence[int],
    parts: int,
    context=None,
    task_kwargs: dict | None = None,
) -> list[EpisodeChunk]:
    """Cut a seed list into ``parts`` chunks of consecutive seeds (sizes differ by at most 1)."""
    seeds = list(seeds)
    parts = max(1, min(int(parts), len(seeds)))
    size = len(seeds) / parts
    bounds = [round(i * size) for i in range(parts + 1)]
    return [
        EpisodeChunk(
            agent,
            task,
            tuple(seeds[bounds[i] : bounds[i + 1]]),
            context,
            dict(task_kwargs or {}),
            i,
        )
        for i in range(parts)
    ]


def run_chunks(
    chunks: Sequence[EpisodeChunk],
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    on_done: Callable[[EpisodeChunk, list[dict]], None] | None = None,
    worlds: int | None = None,
    threads: int = VECTOR_THREADS,
) -> list[list[dict]]:
    """Run chunks and return their records in chunk order.

    ``on_done(chunk, records)`` is called as each chunk finishes (for progress bars).
    ``worlds``: the vector backend's batch (default :data:`VECTOR_WORLDS`); with the ray
    backend and ``worlds`` > 1, each Ray task flies one :func:`vector_groups` group on that
    many batched worlds (one MuJoCo thread unless ``threads`` says otherwise) instead of a
    chunk on one environment. ``threads``: MuJoCo threads of the batched backends.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid: {', '.join(BACKENDS)}")
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    results: list[list[dict] | None] = [None] * len(chunks)

    def done(i: int, recs: list[dict]) -> None:
        results[i] = recs
        if on_done is not None:
            on_done(chunks[i], recs)

    if worlds is not None and worlds < 1:
        raise ValueError(f"worlds must be at least 1, got {worlds}")
    if worlds is not None and backend == "local":
        raise ValueError(
            "worlds (batched worlds) applies to the vector and ray backends, not "
            "to local (one environment per process)"
        )
    if backend == "ray":
        _run_ray(chunks, address, done, worlds or 1, threads)
    elif backend == "vector":
        _run_vector(chunks, worlds or VECTOR_WORLDS, threads, done, workers)
    elif workers == 1:
        for i, c in enumerate(chunks):
            done(i, run_chunk(c))
    else:
        import concurrent.futures as cf
        import multiprocessing as mp

        ctx = mp.get_context("spawn")
        with cf.ProcessPoolExecutor(
            max_workers=workers, mp_context=ctx, initializer=_worker_init
        ) as pool:
            futures = {pool.submit(run_chunk, c): i for i, c in enumerate(chunks)}
            for fut in cf.as_completed(futures):
                done(futures[fut], fut.result())
    return [r for r in results if r is not None]


def vector_groups(chunks) -> list[list[int]]:
    """Chunk indices pooled by (agent, task, task arguments, context), largest group first.

    A group is what one :class:`suite.batched.vector.VectorLanding` run can take together.
    """
    groups: dict[tuple, list[int]] = {}
    for i, c in enumerate(chunks):
        key = (c.agent, c.task, repr(sorted(c.task_kwargs.items())), repr(c.context))
        groups.setdefault(key, []).append(i)
    return sorted(groups.values(), key=lambda m: -sum(len(chunks[i].seeds) for i in m))


def _run_one_env(chunks: Sequence[EpisodeChunk]) -> list[list[dict]]:
    """:func:`run_chunk` over chunks, records per chunk (the shape of :func:`run_group`)."""
    return [run_chunk(c) for c in chunks]


def run_group(chunks: Sequence[EpisodeChunk], worlds: int, threads: int) -> list[list[dict]]:
    """Flies the chunks of one :func:`vector_groups` group on one VectorLanding.

    It has up to ``worlds`` worlds on ``threads`` MuJoCo threads (0: one per CPU); the
    records come back per chunk.
    """
    first = chunks[0]
    seeds = [s for c in chunks for s in c.seeds]
    vec = VectorLanding(
        first.task,
        nworlds=max(1, min(worlds, len(seeds))),
        nthread=threads,
        task_kwargs=dict(first.task_kwargs),
    )
    recs = vec.run(baselines.make_agent(first.agent, first.context), seeds)
    out, k = [], 0
    for c in chunks:
        out.append(recs[k : k + len(c.seeds)])
        k += len(c.seeds)
    return out


def _run_vector(chunks, worlds: int, threads: int, done, workers: int = 1) -> None:
    groups = vector_groups(chunks)
    if workers == 1:
        for members in groups:
            for i, recs in zip(
                members, run_group([chunks[i] for i in members], worlds, threads), strict=True
            ):
                done(i, recs)
        return
    import concurrent.futures as cf
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with cf.ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_worker_init
    ) as pool:
        futures = {
            pool.submit(run_group, [chunks[i] for i in members], worlds, threads or 1): members
            for members in groups
        }
        for fut in cf.as_completed(futures):
            for i, recs in zip(futures[fut], fut.result(), strict=True):
                done(i, recs)


def task_parts(chunks, worlds: int) -> list[list[int]]:
    """The batched groups cut into parts of consecutive chunks of at least ``worlds`` seeds.

    The last part of a group may be smaller. Each part is one Ray task, so a big job still
    spreads over the cluster while each task fills its worlds.
    """
    parts = []
    for members in vector_groups(chunks):
        part, seeds = [], 0
        for i in members:
            part.append(i)
            seeds += len(chunks[i].seeds)
            if seeds >= worlds:
                parts.append(part)
                part, seeds = [], 0
        if part:
            parts.append(part)
    return parts


def _worker_init() -> None:
    """One thread per worker process: the parallelism is across processes."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("MKL_NUM_THREADS", "1")


def check_ray_address(address: str, timeout_s: float = RAY_CONNECT_TIMEOUT_S) -> None:
    """Checks that a Ray cluster address accepts a TCP connection within ``timeout_s``.

    ``HOST:PORT`` or ``ray://HOST:PORT`` are probed (``auto`` and ``local`` are left to Ray),
    since ``ray.init`` retries an address with nothing there for over a minute.

    Raises:
        BackendError: naming the address, when nothing answers.
    """
    if address in ("auto", "local"):
        return
    hostport = address.removeprefix("ray://")
    host, sep, port_text = hostport.rpartition(":")
    host = host.removeprefix("[").removesuffix("]")  # [IPv6]:PORT
    if not sep or not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise BackendError(
            f"Ray address {address!r}: expected HOST:PORT (the head node's GCS port, 6379 by "
            "default), ray://HOST:PORT or auto"
        )
    import socket

    try:
        with socket.create_connection((host, int(port_text)), timeout=timeout_s):
            pass
    except TimeoutError:
        raise BackendError(
            f"Ray address {address}: no answer within {timeout_s:g} s (is the cluster up? "
            "`ray start --head` prints its address)"
        ) from None
    except OSError as e:
        raise BackendError(
            f"Ray address {address}: cannot connect ({e.strerror or e}; is the cluster up? "
            "`ray start --head` prints its address)"
        ) from None


def _run_ray(chunks, address, done, worlds: int = 1, threads: int = 0) -> None:
    try:
        import ray
    except ImportError:
        raise BackendError("the ray backend needs Ray: pip install 'crazyland[cluster]'") from None
    started = False
    if not ray.is_initialized():
        if address:
            check_ray_address(address)
        kwargs = {"address": address} if address else {}
        # no runtime_env: Ray already sets OMP_NUM_THREADS to a task's num_cpus (1), and a
        # runtime_env costs a second worker start-up (docs/design.md)
        ray.init(include_dashboard=False, logging_level="WARNING", log_to_driver=False, **kwargs)
        started = True
    try:
        if worlds > 1:  # a part of a batched group per task
            remote = ray.remote(num_cpus=max(1, threads))(run_group)
            refs = {
                remote.remote([chunks[i] for i in members], worlds, threads or 1): members
                for members in task_parts(chunks, worlds)
            }
        else:  # one chunk per task, on one environment
            remote = ray.remote(num_cpus=1)(_run_one_env)
            refs = {remote.remote([c]): [i] for i, c in enumerate(chunks)}
        pending = list(refs)
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for r in ready:
                for i, recs in zip(refs[r], ray.get(r), strict=True):
                    done(i, recs)
    finally:
        if started:
            ray.shutdown()
