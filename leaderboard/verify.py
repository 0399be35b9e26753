"""Re-running a sample of a results file's episodes: the simulator is deterministic.

An episode's record depends only on (agent, task, seed, airframe) (see
:mod:`leaderboard.runner.episodes`), so re-running it here must give the same outcome and the same
numbers; anything else means the file was not produced by that agent on this protocol.

The sample is the same number of episodes of every task, drawn by a generator that the
submitter cannot predict (the operating system's entropy) unless a seed is given (tests). Its
size (:func:`min_per_task`) is the smallest that catches, with probability at least
:data:`CATCH_PROBABILITY`, a results file in which at least :data:`FAKED_FRACTION` of the
episodes are faked, wherever the faked episodes sit (:func:`miss_probability`, hypergeometric),
and never less than the protocol's ``verification.sample_per_task``. A smaller sample is
refused.
"""

from __future__ import annotations

import math
import random
from typing import Any

from leaderboard.protocol import Episode, Protocol
from leaderboard.results import ResultsError
from leaderboard.runner.episodes import EPISODE_FIELDS, AgentSpec, run_episodes

NUMERIC = (
    "radial_error_m",
    "landing_time_s",
    "touchdown_speed_m_s",
    "max_tilt_rad",
    "energy_j",
    "episode_return",
)


#: the share of a results file's episodes that, faked, the re-run catches ...
FAKED_FRACTION = 0.05
#: ... with at least this probability
CATCH_PROBABILITY = 0.99


class SampleTooSmallError(ValueError):
    """A re-run sample below :func:`min_per_task`."""


def task_miss_probability(episodes: int, faked: int, sampled: int) -> float:
    """P(a uniform sample of ``sampled`` of a task's ``episodes`` holds none of its ``faked``):
    the hypergeometric C(episodes - faked, sampled) / C(episodes, sampled).
    """
    if faked <= 0:
        return 1.0
    return math.comb(episodes - faked, sampled) / math.comb(episodes, sampled)


def miss_probability(episodes_per_task: int, tasks: int, faked: int, per_task: int) -> float:
    """The largest probability, over every way to place ``faked`` faked episodes among
    ``tasks`` tasks of ``episodes_per_task`` episodes, that a sample of ``per_task`` episodes of
    every task (drawn independently per task) holds none of them.

    The log of :func:`task_miss_probability` is concave in the number faked, so the largest
    product comes from the most even spread (task counts that differ by at most one).
    """
    q, r = divmod(int(faked), int(tasks))
    q = min(q, episodes_per_task)
    hi = task_miss_probability(episodes_per_task, min(q + 1, episodes_per_task), per_task)
    return hi**r * task_miss_probability(episodes_per_task, q, per_task) ** (tasks - r)


def catch_probability(
    episodes_per_task: int, tasks: int, faked_per_task: int, per_task: int
) -> float:
    """P(a sample of ``per_task`` of every task holds a faked episode) when every task has
    ``faked_per_task`` faked episodes.
    """
    miss = task_miss_probability(episodes_per_task, faked_per_task, per_task)
    return 1.0 - miss**tasks


def min_per_task(protocol: Protocol) -> int:
    """The re-run sample per task: the smallest that catches a file with at least
    FAKED_FRACTION of its episodes faked with probability >= CATCH_PROBABILITY, and at least
    the protocol's ``verification.sample_per_task``.
    """
    m, t = protocol.episodes_per_task, len(protocol.task_names)
    faked = max(1, math.ceil(FAKED_FRACTION * m * t - 1e-9))
    floor = int(protocol.verification["sample_per_task"])
    for n in range(min(floor, m), m + 1):
        if miss_probability(m, t, faked, n) <= 1.0 - CATCH_PROBABILITY:
            return max(n, floor)
    return m


def guarantee(protocol: Protocol, per_task: int) -> dict[str, Any]:
    """What a sample of ``per_task`` episodes of every task catches (recorded with an entry)."""
    m, t = protocol.episodes_per_task, len(protocol.task_names)
    faked = max(1, math.ceil(FAKED_FRACTION * m * t - 1e-9))
    return {
        "sample_per_task": int(per_task),
        "faked_fraction": FAKED_FRACTION,
        "catch_probability": round(1.0 - miss_probability(m, t, faked, per_task), 6),
    }


def sample(
    doc: dict, protocol: Protocol, per_task: int | None = None, seed: int | None = None
) -> list[int]:
    """Indices into ``doc['episodes']``: ``per_task`` of every task (default and least:
    :func:`min_per_task`), sorted; raises SampleTooSmallError below the least.
    """
    least = min_per_task(protocol)
    per_task = least if per_task is None else int(per_task)
    if per_task < least:
        raise SampleTooSmallError(
            f"{per_task} episodes per task is below the verification sample of {least} "
            f"(the protocol's minimum is {protocol.verification['sample_per_task']}; {least} "
            f"catch a file with {FAKED_FRACTION:.0%} of its episodes faked with probability "
            f">= {CATCH_PROBABILITY})"
        )
    rng = random.Random(seed) if seed is not None else random.SystemRandom()
    by_task: dict[str, list[int]] = {}
    for i, ep in enumerate(doc["episodes"]):
        by_task.setdefault(ep["task"], []).append(i)
    out = []
    for t in sorted(by_task):
        idx = by_task[t]
        out.extend(rng.sample(idx, min(per_task, len(idx))))
    return sorted(out)


def _differs(a: float | None, b: float | None, tol: float) -> bool:
    """Whether two numbers differ by more than ``tol`` times max(1, |a|, |b|): absolute below 1
    (errors, positions, times), relative above (returns, energies).
    """
    if a is None or b is None:
        return (a is None) != (b is None)
    return abs(a - b) > tol * max(1.0, abs(a), abs(b))


def mismatch(submitted: dict, rerun: dict, tol: float) -> str | None:
    """The first field where a submitted record differs from its re-run, or None."""
    for k in EPISODE_FIELDS:
        a, b = submitted[k], rerun[k]
        if k in NUMERIC:
            if _differs(a, b, tol):
                return k
        elif k == "final_position_m":
            for j, (x, y) in enumerate(zip(a, b, strict=True)):
                if _differs(x, y, tol):
                    return f"{k}[{j}]"
        elif a != b:
            return k
    return None


def rerun(
    doc: dict, protocol: Protocol, spec: AgentSpec, indices: list[int], on_chunk=None
) -> dict[str, Any]:
    """Re-run ``doc['episodes'][i]`` for every i; raises ResultsError on the first mismatch."""
    tol = float(protocol.verification["tolerance"])
    eps = [
        Episode(
            doc["episodes"][i]["task"],
            doc["episodes"][i]["seed"],
            doc["episodes"][i]["airframe"],
            i,
        )
        for i in indices
    ]
    # grouped by (task, airframe) so that each group is one chunk; then mapped back
    order = sorted(range(len(eps)), key=lambda j: (eps[j].task, eps[j].airframe or -1, eps[j].seed))
    records = run_episodes(protocol, spec, [eps[j] for j in order], on_chunk=on_chunk)
    for j, rec in zip(order, records, strict=True):
        i = indices[j]
        field = mismatch(doc["episodes"][i], rec, tol)
        if field:
            key = field.split("[")[0]
            where = f"{rec['task']} seed {rec['seed']}"
            if rec["airframe"] is not None:
                where += f" airframe {rec['airframe']}"
            raise ResultsError(
                f"$.episodes[{i}].{field}",
                f"does not reproduce: the re-run of {where} gives "
                f"{rec[key]!r}, the file says {doc['episodes'][i][key]!r}",
            )
    return {"episodes_rerun": len(indices), "indices": indices, "tolerance": tol}
