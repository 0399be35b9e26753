"""SAC checkpoints: safetensors files and a JSON manifest; loading never unpickles anything.

A checkpoint is a folder::

    manifest.json              what the policy needs (observation keys and shapes, feature
                               normalisation, action bound and map, network sizes), how it was
                               made (training command, config, seed, commit, software) and the
                               sha256 and size of every file below
    policy.safetensors         the actor's weights (float32; an ensemble's: every member's):
                               all that evaluation reads
    training_state.safetensors (training checkpoints only) critics, target critics, entropy
                               temperature, optimiser moments, random-generator states and the
                               replay buffer, for resuming

Reading checks, in order, and stops at the first problem with a :class:`CheckpointError` that
names the file: the manifest parses and has this format; every file the manifest lists exists
with the recorded size (else: truncated) and sha256 (else: corrupt or tampered); the
safetensors header parses; the tensors have the names, dtypes and shapes the manifest's network
implies (else: mismatched). Only JSON and safetensors are parsed, never pickle.

Writing is crash-safe: a checkpoint is written into a temporary folder, then renamed into
place; in a run folder the file ``LATEST`` (rewritten atomically) names the newest complete
checkpoint.

:func:`training_state_tensors` and :func:`restore_training_state` turn the training objects
(loss module, optimisers, replay buffer, generators) into the tensors of
``training_state.safetensors`` and back; they import torch when called, so reading a policy
needs numpy alone.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from suite.io import atomic_write_bytes, atomic_write_text, dumps_json

POLICY_FORMAT = "crazyland-sac-policy-v1"
MANIFEST = "manifest.json"
POLICY_FILE = "policy.safetensors"
STATE_FILE = "training_state.safetensors"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used: missing, truncated, tampered, corrupt or mismatched."""


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def git_commit(root: str | os.PathLike | None = None) -> dict[str, Any]:
    """The commit of the source tree and whether it had uncommitted changes."""
    root = Path(root or Path(__file__).resolve().parents[2])
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        dirty = (
            subprocess.run(
                ["git", "status", "--porcelain", "--untracked-files=no"],
                cwd=root,
                capture_output=True,
                text=True,
                timeout=10,
                check=True,
            ).stdout.strip()
            != ""
        )
    except (OSError, subprocess.SubprocessError):
        return {"commit": "unknown", "dirty": None}
    return {"commit": commit, "dirty": dirty}


def _serialize(tensors: dict[str, np.ndarray]) -> bytes:
    from safetensors.numpy import save

    clean = {}
    for name, t in tensors.items():
        a = np.asarray(t)  # (np.ascontiguousarray would turn 0-d arrays into (1,))
        if not a.flags.c_contiguous:
            a = a.copy(order="C")
        if a.dtype == object:
            raise TypeError(f"tensor {name!r} has dtype object")
        clean[name] = a
    return save(clean, metadata={"writer": "crazyland"})


def write_checkpoint(
    folder: str | os.PathLike, manifest: dict, files: dict[str, dict[str, np.ndarray]]
) -> Path:
    """Write ``files`` (name -> tensors) and the manifest (with their hashes) as ``folder``.

    The folder appears complete or not at all: everything is written into a temporary folder
    next to it, which then replaces it.
    """
    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
    try:
        os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp's folder is private; a folder is not
        listed = {}
        for name, tensors in files.items():
            data = _serialize(tensors)
            atomic_write_bytes(tmp / name, data)
            listed[name] = {"sha256": sha256_bytes(data), "bytes": len(data)}
        atomic_write_text(tmp / MANIFEST, dumps_json({**manifest, "files": listed}))
        old = None
        if folder.exists():
            old = folder.with_name(f".{folder.name}.old")
            if old.exists():
                shutil.rmtree(old)
            os.replace(folder, old)
        os.replace(tmp, folder)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return folder


def _umask() -> int:
    """The process's file-mode creation mask (read by setting it and putting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def resolve(path: str | os.PathLike) -> Path:
    """A checkpoint folder from a folder, its manifest.json, or a run folder (its LATEST)."""
    p = Path(path)
    if p.is_file() and p.name == MANIFEST:
        return p.parent
    if not p.exists():
        raise CheckpointError(f"{p}: no such checkpoint folder")
    if (p / MANIFEST).is_file():
        return p
    latest = p / "checkpoints" / "LATEST"
    if latest.is_file():
        return p / "checkpoints" / latest.read_text().strip()
    raise CheckpointError(f"{p}: no {MANIFEST} here (not a crazyland SAC checkpoint or run folder)")


def read_manifest(folder: str | os.PathLike) -> dict:
    folder = resolve(folder)
    path = folder / MANIFEST
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CheckpointError(f"{path}: missing") from None
    except UnicodeDecodeError:
        raise CheckpointError(f"{path}: not UTF-8 text (corrupt)") from None
    try:
        manifest = json.loads(text)
    except json.JSONDecodeError as e:
        raise CheckpointError(
            f"{path}: not valid JSON (line {e.lineno}: {e.msg}); the "
            "manifest is corrupt or truncated"
        ) from None
    if not isinstance(manifest, dict) or manifest.get("format") != POLICY_FORMAT:
        got = manifest.get("format") if isinstance(manifest, dict) else type(manifest).__name__
        raise CheckpointError(f"{path}: format {got!r}, expected {POLICY_FORMAT!r}")
    if not isinstance(manifest.get("files"), dict):
        raise CheckpointError(f"{path}: no 'files' table (corrupt manifest)")
    manifest["_folder"] = str(folder)
    return manifest


def read_tensors(manifest: dict, name: str) -> dict[str, np.ndarray]:
    """The tensors of one file the manifest lists, after checking its size and sha256."""
    from safetensors import SafetensorError
    from safetensors.numpy import load

    folder = Path(manifest["_folder"])
    path = folder / name
    entry = manifest["files"].get(name)
    if not isinstance(entry, dict) or "sha256" not in entry or "bytes" not in entry:
        raise CheckpointError(f"{folder / MANIFEST}: does not list {name} with its sha256 and size")
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"{path}: missing (the manifest lists it)") from None
    if len(data) != entry["bytes"]:
        raise CheckpointError(
            f"{path}: {len(data)} bytes, the manifest says {entry['bytes']} (truncated or replaced)"
        )
    if sha256_bytes(data) != entry["sha256"]:
        raise CheckpointError(f"{path}: sha256 differs from the manifest (corrupt or tampered)")
    try:
        return load(data)
    except SafetensorError as e:
        raise CheckpointError(f"{path}: not a readable safetensors file ({e})") from None


def write_latest(run_checkpoints: str | os.PathLike, name: str, keep: int = 2) -> None:
    """Point ``LATEST`` at checkpoint ``name`` and delete all but the newest ``keep``."""
    root = Path(run_checkpoints)
    atomic_write_text(root / "LATEST", name + "\n")
    done = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    for p in done[:-keep]:
        if p.name != name:
            shutil.rmtree(p, ignore_errors=True)


# ---- training state <-> tensors ----
def _optimizer_tensors(name: str, opt) -> tuple[dict[str, np.ndarray], list]:
    """One optimiser's per-parameter state as ``opt.NAME.IDX.KEY`` tensors, and its groups."""
    import torch

    sd = opt.state_dict()
    tensors = {}
    for idx, st in sd["state"].items():
        for k, v in st.items():
            tensors[f"opt.{name}.{idx}.{k}"] = torch.as_tensor(v).detach().cpu().numpy()
    return tensors, sd["param_groups"]


def _load_optimizer(name: str, opt, tensors: dict[str, np.ndarray], groups: list) -> None:
    """Loads one optimiser's state from the tensors :func:`_optimizer_tensors` wrote."""
    import torch

    state: dict = {}
    prefix = f"opt.{name}."
    for key, v in tensors.items():
        if key.startswith(prefix):
            idx, k = key[len(prefix) :].split(".", 1)
            state.setdefault(int(idx), {})[k] = torch.from_numpy(v.copy())
    for g in groups:
        if "betas" in g:
            g["betas"] = tuple(g["betas"])
    opt.load_state_dict({"state": state, "param_groups": groups})


def training_state_tensors(loss, opts: dict, buffer, env_random) -> tuple[dict, dict]:
    """The training state as (tensors, manifest metadata).

    Args:
        loss: the ``SACLoss`` (critics, target critics, temperature, actor).
        opts: optimiser name -> optimiser.
        buffer: the replay buffer (its filled part and write cursor are kept).
        env_random: the training env's ``numpy.random.RandomState``, or None when the
            environments' generators are not in this process.

    Returns:
        The tensors (``loss.*``, ``opt.*``, ``buffer.*``, ``rng.*``) and the JSON metadata
        (optimiser groups, buffer length and cursor, the env generator's scalars).
    """
    import torch

    tensors = {f"loss.{k}": v.detach().cpu().numpy() for k, v in loss.state_dict().items()}
    groups = {}
    for name, opt in opts.items():
        t, g = _optimizer_tensors(name, opt)
        tensors.update(t)
        groups[name] = g
    n = len(buffer)
    if n:
        stored = buffer.storage[:n].flatten_keys(".")
        for k, v in stored.items():
            tensors[f"buffer.{k}"] = v.cpu().numpy()
    tensors["rng.torch"] = torch.get_rng_state().numpy()
    meta = {
        "optimizer_groups": groups,
        "buffer_len": n,
        "buffer_cursor": int(buffer._writer._cursor),  # noqa: SLF001
        "rng_env": None,
    }
    if env_random is not None:
        kind, keys, pos, has_gauss, cached = env_random.get_state()
        tensors["rng.env.keys"] = np.asarray(keys)
        meta["rng_env"] = {
            "kind": kind,
            "pos": int(pos),
            "has_gauss": int(has_gauss),
            "cached_gaussian": float(cached),
        }
    return tensors, meta


def restore_training_state(
    tensors: dict[str, np.ndarray], meta: dict, loss, opts: dict, buffer, env_random
) -> None:
    """Loads what :func:`training_state_tensors` wrote into the training objects.

    Args:
        tensors: the tensors of ``training_state.safetensors``.
        meta: the manifest's ``training_state`` table.
        loss: the ``SACLoss`` to load.
        opts: optimiser name -> optimiser to load.
        buffer: an empty replay buffer, refilled with the stored transitions.
        env_random: the training env's generator to restore, or None to leave it.
    """
    import torch
    from tensordict import TensorDict

    loss.load_state_dict(
        {k[5:]: torch.from_numpy(v.copy()) for k, v in tensors.items() if k.startswith("loss.")}
    )
    for name, opt in opts.items():
        _load_optimizer(name, opt, tensors, meta["optimizer_groups"][name])
    n = int(meta["buffer_len"])
    if n:
        flat = {
            k[7:]: torch.from_numpy(v.copy()) for k, v in tensors.items() if k.startswith("buffer.")
        }
        buffer.extend(TensorDict(flat, batch_size=[n]).unflatten_keys("."))
        buffer._writer._cursor = int(meta["buffer_cursor"])  # noqa: SLF001
    torch.set_rng_state(torch.from_numpy(tensors["rng.torch"].copy()))
    r = meta["rng_env"]
    if env_random is None or r is None:
        return
    env_random.set_state(
        (r["kind"], tensors["rng.env.keys"].copy(), r["pos"], r["has_gauss"], r["cached_gaussian"])
    )
