"""Results files (format ``crazyland-results-v1``, schema ``leaderboard/schema/results-v1.json``).

A results file holds one agent's per-episode records on a protocol, the per-task summaries
(:func:`suite.metrics.summarize`, seeded bootstrap 95 % intervals), the cross-task aggregate
(:mod:`leaderboard.stats`), and where the numbers came from: software versions, commit,
machine. The ``leaderboard`` block (status ``verified`` or ``self-reported`` and how it was
checked) is written by the leaderboard itself, never taken from a submitter.

Files are canonical: sorted keys, one episode per line, no NaN, so the same results give the
same bytes (the ``commit`` and ``machine`` fields name where they were produced).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

from leaderboard import stats
from leaderboard.protocol import Protocol
from suite.io import atomic_write_bytes
from suite.metrics import summarize
from suite.versions import software_versions

FORMAT = "crazyland-results-v1"
SCHEMA_PATH = Path(__file__).resolve().parent / "schema" / "results-v1.json"
MAX_BYTES = 64 * 1024 * 1024  # a results file is about 0.3 MB; refuse anything absurd


class ResultsError(ValueError):
    """A results file that cannot be read; ``path`` is the JSON path of the first problem."""

    def __init__(self, path: str, message: str):
        super().__init__(f"{path}: {message}")
        self.path = path
        self.message = message


# ---- provenance ----
_OUTPUTS = ("results", "README.md", "index.html", "replays")


def commit() -> dict[str, Any]:
    """The project's git commit and whether the working tree had changes (``unknown`` outside
    a git checkout). The leaderboard's own outputs (results, its README.md and index.html,
    replays) do not count: a refresh rewrites them, and they do not change how a number is
    computed.
    """
    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10
        )
        if head.returncode != 0:
            return {"sha": "unknown", "dirty": None}
        dirty = subprocess.run(
            [
                "git",
                "status",
                "--porcelain",
                "--untracked-files=no",
                "--",
                ".",
                *(f":!leaderboard/{p}" for p in _OUTPUTS),
            ],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
        )
        return {"sha": head.stdout.strip(), "dirty": bool(dirty.stdout.strip())}
    except (OSError, subprocess.SubprocessError):
        return {"sha": "unknown", "dirty": None}


def machine() -> dict[str, Any]:
    """The machine kind (no host names) and its numerical platform (:func:`numerics`)."""
    return {
        "system": platform.system(),
        "machine": platform.machine(),
        "processor": platform.processor() or "unknown",
        "cpus": os.cpu_count() or 0,
        "python": platform.python_version(),
        "numerics": numerics(),
    }


def numerics() -> str:
    """What picks numpy's and OpenBLAS's kernels on this machine, as one line: the CPU model
    and the SIMD targets numpy dispatches to (``"AMD EPYC; numpy X86_V3"``).

    Records are byte-reproducible on one numerical platform; on another (an AVX-512 machine
    against an AVX2 one, say) numpy's transcendental functions and the BLAS products round
    differently in the last bits, and re-flown records agree within the protocol's
    verification tolerance instead.
    """
    from numpy._core import _multiarray_umath as umath

    features = umath.__cpu_features__
    simd = [t for t in umath.__cpu_dispatch__ if features.get(t)]
    return f"{_cpu_model()}; numpy {' '.join(simd) or 'baseline'}"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def software() -> dict[str, str]:

    out = software_versions()
    try:
        from importlib import metadata

        out["rerun-sdk"] = metadata.version("rerun-sdk")
    except Exception:  # noqa: BLE001 - an optional extra
        pass
    return out


# ---- building ----
def summaries(protocol: Protocol, episodes: list[dict], tasks) -> dict[str, dict]:

    seed = int(protocol.bootstrap["seed"])
    return {t: summarize([e for e in episodes if e["task"] == t], seed=seed) for t in tasks}


def aggregate(protocol: Protocol, episodes: list[dict], tasks) -> dict[str, Any]:
    """Across the tasks: IQM of the radial error with its interval, the pooled success rate."""
    b = protocol.bootstrap
    by_task = stats.scores_by_task(episodes, tasks, protocol.max_radial_error_m)
    point, (lo, hi) = stats.iqm_with_ci(
        by_task, int(b["aggregate_resamples"]), int(b["seed"]), float(b["level"])
    )
    n = len(episodes)
    landed = sum(e["outcome"] == "landed" for e in episodes)
    pooled = [v for t in sorted(by_task) for v in by_task[t]]
    return {
        "episodes": n,
        "tasks": len(list(tasks)),
        "iqm_radial_error_m": round(point, 9),
        "iqm_radial_error_ci95_m": [round(lo, 9), round(hi, 9)],
        "mean_radial_error_m": round(sum(pooled) / len(pooled), 9),
        "success_rate": round(landed / n, 9),
    }


def build(
    protocol: Protocol, agent: dict[str, Any], episodes: list[dict], tasks, quick: bool = False
) -> dict[str, Any]:
    """A results document for ``episodes`` (records as
    :func:`leaderboard.runner.episodes.record`).
    """
    tasks = list(tasks)
    specs = [protocol.task(t) for t in tasks]
    complete = (not quick) and set(tasks) == set(protocol.task_names)
    return {
        "format": FORMAT,
        "protocol": protocol.summary(),
        "agent": agent,
        "complete": complete,
        "quick": bool(quick),
        "tasks": [
            {"task": s.task, "version": s.version, "w_max_per_s": s.w_max_per_s, "drift": s.drift}
            for s in specs
        ],
        "summaries": summaries(protocol, episodes, tasks),
        "aggregate": aggregate(protocol, episodes, tasks),
        "software": software(),
        "commit": commit(),
        "machine": machine(),
        "episodes": episodes,
    }


# ---- reading and writing ----
def dumps(doc: dict[str, Any]) -> str:
    """Canonical text: sorted keys, 2-space indent, the episodes last and one per line."""
    body = {k: v for k, v in doc.items() if k != "episodes"}
    text = json.dumps(body, sort_keys=True, indent=2, allow_nan=False)
    eps = doc.get("episodes", [])
    lines = ",\n".join("    " + json.dumps(e, sort_keys=True, allow_nan=False) for e in eps)
    return text[:-2] + ',\n  "episodes": [\n' + lines + "\n  ]\n}\n"


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` atomically (temporary file, then rename; no temporary file is left on
    failure); an OSError (a full disk) names ``path``.
    """
    try:
        return atomic_write_bytes(path, data)
    except OSError as e:
        if e.filename:
            raise
        raise OSError(e.errno, e.strerror or str(e), str(path)) from e


def write_text(path, text: str) -> Path:
    """:func:`write_bytes` of ``text`` in UTF-8."""
    return write_bytes(path, text.encode("utf-8"))


def write(path, doc: dict[str, Any]) -> Path:
    return write_text(path, dumps(doc))


def _no_constants(name: str):
    raise ValueError(f"{name} is not a number JSON allows")


def _no_duplicates(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"the key {k!r} appears twice in one object")
        out[k] = v
    return out


def loads(data: bytes, source: str = "<results>") -> Any:
    """Parse JSON strictly: UTF-8, no NaN or Infinity, no duplicate keys. Nothing is executed."""
    if len(data) > MAX_BYTES:
        raise ResultsError(
            "$", f"{source} is {len(data)} bytes, more than the {MAX_BYTES} a results file may have"
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ResultsError(
            "$", f"{source} is not UTF-8 text ({e.reason} at byte {e.start})"
        ) from None
    try:
        return json.loads(text, parse_constant=_no_constants, object_pairs_hook=_no_duplicates)
    except RecursionError:
        raise ResultsError("$", f"{source} is nested too deeply to be a results file") from None
    except json.JSONDecodeError as e:
        raise ResultsError(
            "$", f"{source} is not valid JSON: {e.msg} at line {e.lineno} column {e.colno}"
        ) from None
    except ValueError as e:
        raise ResultsError("$", f"{source}: {e}") from None


def load(path) -> Any:
    p = Path(path)
    if not p.is_file():
        raise ResultsError("$", f"no results file {p}")
    if p.stat().st_size > MAX_BYTES:
        raise ResultsError("$", f"{p} is larger than the {MAX_BYTES} bytes a results file may have")
    return loads(p.read_bytes(), str(p))


def schema() -> dict[str, Any]:
    return json.loads(SCHEMA_PATH.read_text())
