"""Checking a results document against the schema and the protocol, naming the first problem.

:func:`check` raises :class:`leaderboard.results.ResultsError` whose ``path`` is the JSON path
(``$.episodes[12].radial_error_m``) of the first problem found, in this order:

1. the schema (``leaderboard/schema/results-v1.json``): shape and types;
2. the protocol: its name and the sha256 of its file, a complete run (not ``--quick``, every
   task at its pinned version), exactly the protocol's episodes (every (task, seed, airframe)
   once, none missing, none extra);
3. the numbers: every metric within the protocol's ``limits``, and consistent with the others
   (the radial error is the distance of the final position from the pad; a landing has a
   touchdown speed);
4. summaries and aggregate, when present, equal to what the episodes give.

Nothing in a document is executed: it is data, parsed by :func:`leaderboard.results.loads`.
"""

from __future__ import annotations

import math
from typing import Any

from leaderboard import results
from leaderboard.protocol import Protocol
from leaderboard.results import ResultsError


def json_path(parts) -> str:
    out = "$"
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else f".{p}"
    return out


def _sort_key(parts) -> tuple:
    return tuple((0, p, "") if isinstance(p, int) else (1, 0, str(p)) for p in parts)


def check_schema(doc: Any) -> None:
    import jsonschema

    validator = jsonschema.Draft202012Validator(results.schema())
    errors = sorted(validator.iter_errors(doc), key=lambda e: _sort_key(e.absolute_path))
    if errors:
        e = errors[0]
        raise ResultsError(json_path(e.absolute_path), e.message[:300])


def check_protocol(doc: dict, protocol: Protocol, require_complete: bool = True) -> None:
    p = doc["protocol"]
    if p["name"] != protocol.name:
        raise ResultsError(
            "$.protocol.name",
            f"results of protocol {p['name']} cannot enter the {protocol.name} "
            "leaderboard: results of two protocols are never mixed",
        )
    if p["version"] != protocol.version:
        raise ResultsError(
            "$.protocol.version",
            f"{p['version']} is not {protocol.name}'s version {protocol.version}",
        )
    if p["sha256"] != protocol.sha256:
        raise ResultsError(
            "$.protocol.sha256",
            f"the results were made with a different {protocol.name} file "
            f"(sha256 {p['sha256'][:12]}..., this one is {protocol.sha256[:12]}...)",
        )
    if require_complete:
        if doc["quick"]:
            raise ResultsError("$.quick", "a --quick run is not a leaderboard result")
        if not doc["complete"]:
            raise ResultsError("$.complete", "a partial run is not a leaderboard result")
    want = {t.task: t for t in protocol.tasks}
    seen = set()
    for i, t in enumerate(doc["tasks"]):
        spec = want.get(t["task"])
        if spec is None:
            raise ResultsError(
                f"$.tasks[{i}].task", f"{t['task']!r} is not a task of {protocol.name}"
            )
        if t["version"] != spec.version:
            raise ResultsError(
                f"$.tasks[{i}].version",
                f"{t['version']!r}, but {protocol.name} pins {spec.version}",
            )
        if t["task"] in seen:
            raise ResultsError(f"$.tasks[{i}].task", f"{t['task']!r} is listed twice")
        seen.add(t["task"])
    tasks = [t["task"] for t in doc["tasks"]]
    if require_complete:
        missing = [t for t in protocol.task_names if t not in seen]
        if missing:
            raise ResultsError(
                "$.tasks",
                f"missing task(s) {', '.join(missing)}: every task of {protocol.name} is needed",
            )
    expected = {}
    for e in protocol.all_episodes(tasks, quick=doc["quick"]):
        expected[(e.task, e.seed, e.airframe)] = e
    found = set()
    for i, ep in enumerate(doc["episodes"]):
        key = (ep["task"], ep["seed"], ep["airframe"])
        if key not in expected:
            if ep["task"] not in seen:
                raise ResultsError(
                    f"$.episodes[{i}].task", f"{ep['task']!r} is not among the document's tasks"
                )
            raise ResultsError(
                f"$.episodes[{i}]",
                f"seed {ep['seed']} with airframe {ep['airframe']} is not an "
                f"episode of {ep['task']} in {protocol.name}",
            )
        if key in found:
            raise ResultsError(f"$.episodes[{i}]", f"episode {key} appears twice")
        found.add(key)
    for key in expected:
        if key not in found:
            task, seed, airframe = key
            frame = "" if airframe is None else f", airframe {airframe}"
            raise ResultsError(
                "$.episodes", f"task {task} lacks the episode with seed {seed}{frame}"
            )


def check_numbers(doc: dict, protocol: Protocol) -> None:
    limits = protocol.limits
    for i, ep in enumerate(doc["episodes"]):
        for key, (lo, hi) in limits.items():
            values = ep.get(key)
            if key == "final_position_m":
                items = [(f"{key}[{j}]", v) for j, v in enumerate(values)]
            else:
                items = [(key, values)]
            for name, v in items:
                if v is None:
                    if key == "touchdown_speed_m_s" and ep["outcome"] != "landed":
                        continue  # no touchdown
                    if ep["outcome"] == "diverged" and key != "touchdown_speed_m_s":
                        continue  # a blown-up state has no finite numbers
                    raise ResultsError(
                        f"$.episodes[{i}].{name}", f"must be a number in a {ep['outcome']} episode"
                    )
                if not (lo <= v <= hi):
                    raise ResultsError(
                        f"$.episodes[{i}].{name}",
                        f"{v} is outside the protocol's range [{lo}, {hi}]",
                    )
        fp, err = ep["final_position_m"], ep["radial_error_m"]
        if err is not None and fp[0] is not None and fp[1] is not None:
            if abs(math.hypot(fp[0], fp[1]) - err) > 1e-6:
                raise ResultsError(
                    f"$.episodes[{i}].radial_error_m",
                    f"{err} is not the distance of final_position_m from the pad "
                    f"({math.hypot(fp[0], fp[1]):.9f})",
                )


def _first_difference(a: Any, b: Any, path: str, tol: float = 1e-9) -> str | None:
    """The path of the first place where ``a`` (submitted) differs from ``b`` (recomputed)."""
    if isinstance(b, dict):
        if not isinstance(a, dict):
            return path
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}.{k}"
            d = _first_difference(a[k], b[k], f"{path}.{k}", tol)
            if d:
                return d
        return None
    if isinstance(b, list):
        if not isinstance(a, list) or len(a) != len(b):
            return path
        for j, (x, y) in enumerate(zip(a, b, strict=True)):
            d = _first_difference(x, y, f"{path}[{j}]", tol)
            if d:
                return d
        return None
    if isinstance(b, float) and isinstance(a, int | float) and not isinstance(a, bool):
        return None if abs(a - b) <= tol * max(1.0, abs(b)) else path
    return None if a == b else path


def check_summaries(doc: dict, protocol: Protocol) -> None:
    tasks = [t["task"] for t in doc["tasks"]]
    if "summaries" in doc:
        want = results.summaries(protocol, doc["episodes"], tasks)
        d = _first_difference(doc["summaries"], want, "$.summaries")
        if d:
            raise ResultsError(
                d,
                "does not follow from the episodes (summaries are recomputed "
                "from the per-episode records)",
            )
    if "aggregate" in doc:
        want = results.aggregate(protocol, doc["episodes"], tasks)
        d = _first_difference(doc["aggregate"], want, "$.aggregate")
        if d:
            raise ResultsError(d, "does not follow from the episodes")


def check(doc: Any, protocol: Protocol, require_complete: bool = True) -> dict:
    """Every check, in order; returns the document when it passes."""
    check_schema(doc)
    check_protocol(doc, protocol, require_complete)
    check_numbers(doc, protocol)
    check_summaries(doc, protocol)
    return doc
