"""Re-running a sample of a results file's episodes: the simulator is deterministic.

An episode's record depends only on (agent, task, seed, airframe) (see
:mod:`leaderboard.runner.episodes`), so re-running it here must give the same outcome and the same
numbers; anything else means the file was not produced by that agent on this protocol. The
sample is ``verification.sample_per_task`` episodes of every task, drawn by a generator that the
submitter cannot predict (the operating system's entropy) unless a seed is given (tests).
"""

from __future__ import annotations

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


def sample(
    doc: dict, protocol: Protocol, per_task: int | None = None, seed: int | None = None
) -> list[int]:
    """Indices into ``doc['episodes']``: ``per_task`` of every task, sorted."""
    per_task = int(protocol.verification["sample_per_task"] if per_task is None else per_task)
    rng = random.Random(seed) if seed is not None else random.SystemRandom()
    by_task: dict[str, list[int]] = {}
    for i, ep in enumerate(doc["episodes"]):
        by_task.setdefault(ep["task"], []).append(i)
    out = []
    for t in sorted(by_task):
        idx = by_task[t]
        out.extend(rng.sample(idx, min(per_task, len(idx))))
    return sorted(out)


def mismatch(submitted: dict, rerun: dict, tol: float) -> str | None:
    """The first field where a submitted record differs from its re-run, or None."""
    for k in EPISODE_FIELDS:
        a, b = submitted[k], rerun[k]
        if k in NUMERIC:
            if (a is None) != (b is None) or (a is not None and abs(a - b) > tol):
                return k
        elif k == "final_position_m":
            for j, (x, y) in enumerate(zip(a, b, strict=True)):
                if (x is None) != (y is None) or (x is not None and abs(x - y) > tol):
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
