"""Submissions to a leaderboard: a results file, or a policy folder that is evaluated here.

``submit_results(path, board)``
    Parse strictly (:func:`leaderboard.results.load`), check against the schema and the
    protocol (:func:`leaderboard.validate.check`), then: when the agent is registered here
    (``agent.source == "builtin"``), re-run a random sample of its episodes
    (:mod:`leaderboard.verify`; never fewer than :func:`leaderboard.verify.min_per_task` per
    task) and accept it as ``verified`` only if they reproduce; otherwise accept it as
    ``self-reported`` (listed apart, unranked). Names of the protocol's built-in agents are
    reserved for built-in results, and an existing built-in entry is only replaced by a file
    whose every episode reproduces when re-run here (its own re-run).
``submit_policy(folder, board, name)``
    Check the folder (:func:`leaderboard.policy.check_folder`: JSON and safetensors only),
    check that the registered agent (``sac`` by default) reads a checkpoint at all (it must
    fail to build without one), load the folder through it, evaluate it on every episode of
    the protocol here, and accept it as ``verified``, with the sha256 of the files it loaded.

A rejected submission raises :class:`SubmissionRejected` (naming the JSON path or the file of
the first problem) before anything is written. An accepted one is written under the board's
file lock (:meth:`leaderboard.board.Board.put`): results file and both pages, each replaced
atomically; concurrent submissions are serialized and all land.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import baselines
from leaderboard import policy, results, validate, verify
from leaderboard.board import Board, EntryExistsError
from leaderboard.results import ResultsError
from leaderboard.runner.episodes import AgentSpec, agent_context, run_episodes


class SubmissionRejected(ValueError):
    """A submission that was refused; nothing was written."""


@dataclass(frozen=True)
class Accepted:
    name: str
    status: str
    path: Path
    verification: dict[str, Any]


def _reserved(board: Board) -> set[str]:

    return set(board.protocol.agents) | set(baselines.AGENTS)


def _check_name_free(board: Board, name: str, replace: bool) -> None:
    if board.path_for(name).exists() and not replace:
        raise SubmissionRejected(
            f"$.agent.name: the leaderboard already has an entry {name!r}; --replace replaces it"
        )


def submit_results(
    path: str | Path,
    board: Board,
    replace: bool = False,
    per_task: int | None = None,
    seed: int | None = None,
    on_chunk=None,
    on_plan: Callable[[int], None] | None = None,
) -> Accepted:
    """Check a results file and enter it (``verified`` when its re-run sample reproduces).

    ``per_task`` is the re-run sample per task (default and least:
    :func:`leaderboard.verify.min_per_task`); ``on_plan(n)`` is told how many episodes will be
    re-run before they are.
    """
    proto = board.protocol
    try:
        doc = results.load(path)
        validate.check(doc, proto)
    except ResultsError as e:
        raise SubmissionRejected(f"{path}: {e}") from None
    name = doc["agent"]["name"]
    source = doc["agent"]["source"]
    entry = board.path_for(name)
    if entry.exists() and os.path.samefile(path, entry):
        raise SubmissionRejected(
            f"{path}: the leaderboard's own entry for {name!r} (the file it would write); "
            "submit a copy of it from outside the leaderboard folder"
        )
    if source == "builtin" and name not in baselines.AGENTS:
        raise SubmissionRejected(
            f"{path}: $.agent.source: 'builtin', but no agent {name!r} is "
            f"registered here (registered: {', '.join(baselines.AGENTS)})"
        )
    if source != "builtin" and name in _reserved(board):
        raise SubmissionRejected(
            f"{path}: $.agent.name: {name!r} is a built-in agent's name; name your agent otherwise"
        )
    least = verify.min_per_task(proto)
    if per_task is not None and per_task < least:
        raise SubmissionRejected(
            f"--sample-per-task: {per_task} is below the verification sample of {least} "
            f"episodes per task"
        )
    _check_name_free(board, name, replace)
    if source == "builtin":
        full = board.path_for(name).exists()  # a built-in entry is replaced by its own re-run
        if full:
            per_task = proto.episodes_per_task
        try:
            indices = verify.sample(doc, proto, per_task, seed)
        except verify.SampleTooSmallError as e:
            raise SubmissionRejected(f"--sample-per-task: {e}") from None
        if on_plan is not None:
            on_plan(len(indices))
        try:
            check = verify.rerun(doc, proto, AgentSpec(name), indices, on_chunk=on_chunk)
        except ResultsError as e:
            raise SubmissionRejected(f"{path}: {e}") from None
        n = len(indices) // max(1, len(proto.task_names))
        check.update(verify.guarantee(proto, n))
        if full:
            check["why"] = f"replaces the built-in entry {name!r}: every episode re-run"
        status = "verified"
        how = f"crazyland submit: {check['episodes_rerun']} episodes re-run here, reproduced"
    else:
        status = "self-reported"
        check = {"episodes_rerun": 0, "why": f"agent source {source!r}: it cannot be re-run here"}
        how = "crazyland submit: schema and protocol checked; not re-run (self-reported)"
    tasks = [t["task"] for t in doc["tasks"]]
    doc["summaries"] = results.summaries(proto, doc["episodes"], tasks)
    doc["aggregate"] = results.aggregate(proto, doc["episodes"], tasks)
    doc["leaderboard"] = {"status": status, "how": how, "verification": check}
    return _write(board, doc, replace, check)


def reads_checkpoint(proto, agent: str, task: str, airframe: int | None) -> bool:
    """Whether agent ``agent`` reads the checkpoint of its context: building it with a
    checkpoint path that does not exist must fail (an agent that ignores the checkpoint
    builds).
    """
    with tempfile.TemporaryDirectory() as tmp:
        spec = AgentSpec(agent, checkpoint=str(Path(tmp) / "no-such-policy"))
        try:
            baselines.make_agent(agent, agent_context(proto, spec, task, airframe))
        except Exception:  # noqa: BLE001 - any failure: it tried to read the checkpoint
            return True
    return False


def _file_hashes(folder: Path, manifest: dict) -> dict[str, str]:
    """``sha256:<file>`` of the manifest and of every file it lists, from their bytes."""
    names = [policy.MANIFEST, *sorted(manifest["files"])]
    return {f"sha256:{n}": hashlib.sha256((folder / n).read_bytes()).hexdigest() for n in names}


def _write(board: Board, doc: dict, replace: bool, check: dict) -> Accepted:
    with board.lock():
        try:
            path = board.put(doc, replace=replace)
        except EntryExistsError as e:
            raise SubmissionRejected(f"$.agent.name: {e}") from None
    return Accepted(doc["agent"]["name"], doc["leaderboard"]["status"], path, check)


def submit_policy(
    folder: str | Path,
    board: Board,
    name: str,
    agent: str = "sac",
    description: str | None = None,
    replace: bool = False,
    quick: bool = False,
    workers: int = 1,
    on_chunk=None,
    backend: str = "vector",
    address: str | None = None,
    worlds: int | None = None,
    threads: int = 0,
) -> Accepted:
    """Evaluate a safetensors + manifest policy on the whole protocol here (``verified``);
    ``backend`` and the rest as :func:`leaderboard.runner.backends.run_chunks` (the records do
    not depend on them).
    """
    proto = board.protocol
    folder = Path(folder)
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.+-]{0,63}", name):
        raise SubmissionRejected(
            f"--name: {name!r} is not a valid agent name (letters, digits, _ . + -, at most 64)"
        )
    if name in _reserved(board):
        raise SubmissionRejected(
            f"--name: {name!r} is a built-in agent's name; name the policy otherwise"
        )
    if agent not in baselines.AGENTS:
        raise SubmissionRejected(
            f"--agent: no agent {agent!r} is registered here to load the "
            f"policy (registered: {', '.join(baselines.AGENTS)})"
        )
    _check_name_free(board, name, replace)
    try:
        manifest = policy.check_folder(folder)
    except policy.PolicyError as e:
        raise SubmissionRejected(str(e)) from None
    spec = AgentSpec(agent, checkpoint=str(folder))
    episodes = proto.all_episodes(quick=quick)
    first = episodes[0]
    if not reads_checkpoint(proto, agent, first.task, first.airframe):
        raise SubmissionRejected(
            f"--agent: {agent!r} does not load a policy (it builds without one), so it would "
            "not fly the submitted one; name an agent that loads the checkpoint format "
            f"{manifest['format']!r} (e.g. sac, sac+corr)"
        )
    hashes = _file_hashes(folder, manifest)
    try:  # the agent's loader checks the hashes, tensor names and shapes against the manifest
        baselines.make_agent(agent, agent_context(proto, spec, first.task, first.airframe))
    except (ValueError, OSError) as e:  # CheckpointError is a ValueError
        raise SubmissionRejected(f"{folder}: {e}") from None
    records = run_episodes(
        proto,
        spec,
        episodes,
        workers=workers,
        on_chunk=on_chunk,
        backend=backend,
        address=address,
        worlds=worlds,
        threads=threads,
    )
    if _file_hashes(folder, manifest) != hashes:
        raise SubmissionRejected(f"{folder}: its files changed while it was evaluated")
    info = {
        "name": name,
        "source": "policy",
        "base_agent": agent,
        "description": description
        or str(manifest.get("description") or f"a policy loaded by {agent} from {folder.name}"),
        "checkpoint": {"folder": folder.name, "format": manifest["format"], **hashes},
    }
    doc = results.build(proto, info, records, proto.task_names, quick=quick)
    check = {"episodes_rerun": len(records), "why": "evaluated here on every protocol episode"}
    doc["leaderboard"] = {
        "status": "verified",
        "how": "crazyland submit --policy: evaluated here",
        "verification": check,
    }
    return _write(board, doc, replace, check)
