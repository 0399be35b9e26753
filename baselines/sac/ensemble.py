"""Ensembles of SAC policies: K trained actors in one checkpoint, acting on the mean of their u.

:func:`write_ensemble` takes K >= 2 policy checkpoints of one recipe (the same observation,
action, network, reward and critic tables; typically ``best/`` of runs with different seeds)
and writes one checkpoint folder holding all K actors: tensors ``member{k}.layer{i}.*`` in
``policy.safetensors``, ``network.members`` = K in the manifest, and each member's provenance
(where it came from, its policy file's sha256, its training table) under ``training.members``.
The numpy path (:class:`baselines.sac.policy.NumpyPolicy`) and the torch policy
(:func:`baselines.torchrl_policies.sac_policy`) act on u = (u_0 + ... + u_{K-1}) / K, each
u_k = tanh(loc_k) the member's deterministic action, through the members' shared action map.
"""

from __future__ import annotations

import os
from pathlib import Path

from baselines.sac import checkpoint as ckpt
from baselines.sac.policy import NumpyPolicy, members_of
from suite.versions import software_versions

#: the manifest tables every member must share exactly (one recipe)
SHARED = ("algorithm", "observation", "action", "network", "reward", "critic")
#: the training table's fields that add up over the members
SUMMED = ("episodes", "frames", "updates", "wall_s", "cpu_s")


def _member(path: str | os.PathLike) -> tuple[dict, dict]:
    """A member's manifest and actor tensors, after every check the numpy path makes."""
    manifest = ckpt.read_manifest(path)
    if members_of(manifest) != 1:
        raise ckpt.CheckpointError(
            f"{manifest['_folder']}: already an ensemble of {members_of(manifest)}; "
            "name its members' checkpoints instead"
        )
    tensors = ckpt.read_tensors(manifest, ckpt.POLICY_FILE)
    NumpyPolicy(manifest, tensors)
    return manifest, tensors


def ensemble_manifest(manifests: list[dict], command: str) -> dict:
    """The ensemble's manifest (``files`` is added when it is written) from its members'.

    Raises:
        CheckpointError: fewer than two members, a member listed twice (the same policy file),
            or members that differ in one of the :data:`SHARED` tables (named).
    """
    if len(manifests) < 2:
        raise ckpt.CheckpointError(f"an ensemble needs at least 2 members, got {len(manifests)}")
    first = manifests[0]
    shas = [m["files"][ckpt.POLICY_FILE]["sha256"] for m in manifests]
    for k, m in enumerate(manifests):
        if shas.index(shas[k]) != k:
            raise ckpt.CheckpointError(
                f"{m['_folder']}: the same policy as {manifests[shas.index(shas[k])]['_folder']} "
                "(a member listed twice)"
            )
        for table in SHARED:
            if m.get(table) != first.get(table):
                raise ckpt.CheckpointError(
                    f"{m['_folder']}: its '{table}' table differs from {first['_folder']}'s "
                    "(members must come from one recipe)"
                )
    members = [
        {
            "member": k,
            "from": m["_folder"],
            "policy_sha256": shas[k],
            "source": m.get("source"),
            "software": m.get("software"),
            **m.get("training", {}),
        }
        for k, m in enumerate(manifests)
    ]
    training: dict = {
        "command": command,
        "summed": "episodes, frames, updates, wall_s, cpu_s: over the members, each up to "
        "its checkpoint",
        "members": members,
    }
    for field in SUMMED:
        values = [m.get("training", {}).get(field) for m in manifests]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            total = sum(values)
            training[field] = round(total, 6) if isinstance(total, float) else total
    out = {"format": first["format"], **{table: first[table] for table in SHARED if table in first}}
    out["network"] = {**first["network"], "members": len(manifests)}
    out["action"] = {
        **first["action"],
        "network_output": (
            "u = (u_0 + ... + u_{K-1}) / K over the K members, u_k = tanh(loc_k) (deterministic)"
        ),
    }
    out["training"] = training
    out["source"] = ckpt.git_commit()
    out["software"] = software_versions()
    return out


def combine(members: list[str | os.PathLike], command: str) -> tuple[dict, dict]:
    """The ensemble's manifest and tensors from the ``members`` checkpoints (folders, their
    manifests or run folders), each read and checked; nothing is written.
    """
    read = [_member(p) for p in members]
    manifest = ensemble_manifest([m for m, _ in read], command)
    tensors = {
        f"member{k}.{name}": t for k, (_, member) in enumerate(read) for name, t in member.items()
    }
    return manifest, tensors


def check_output(out: str | os.PathLike, manifest: dict) -> None:
    """Refuse an output folder that exists and is not empty, or that lies in a member's folder.

    Raises:
        CheckpointError: naming the folder.
    """
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ckpt.CheckpointError(
            f"{out}: already exists and is not an empty folder (choose a new one)"
        )
    where = out.resolve()
    for m in manifest["training"]["members"]:
        folder = Path(m["from"]).resolve()
        if where == folder or folder in where.parents:
            raise ckpt.CheckpointError(
                f"{out}: inside the member checkpoint {m['from']} (choose a folder outside the "
                "members)"
            )


def write_ensemble(out: str | os.PathLike, manifest: dict, tensors: dict) -> Path:
    """Write :func:`combine`'s ensemble as the checkpoint folder ``out`` (temporary folder,
    then rename), after :func:`check_output`.
    """
    check_output(out, manifest)
    return ckpt.write_checkpoint(out, manifest, {ckpt.POLICY_FILE: tensors})
