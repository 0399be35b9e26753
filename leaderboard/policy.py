"""Checking a submitted policy folder before anything reads it: JSON and safetensors only.

A policy submission is a folder in the SAC checkpoint format (``baselines/sac/checkpoint.py``):
``manifest.json`` and safetensors files. Before the agent's own loader sees it (which checks
the hashes, names and shapes against the manifest), :func:`check_folder` makes sure that the
folder holds nothing else, that the manifest is strict JSON listing only plain file names in
the folder, and that every safetensors file has a well-formed header whose tensors fit the file
exactly. A pickle or a ``torch.save`` archive is recognised by its first bytes and refused by
name: nothing in a submission is ever unpickled or executed. Text notes (README, logs, the
training recipe) may sit beside them; they are never read.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from leaderboard.results import ResultsError, loads

MANIFEST = "manifest.json"
MAX_FILE_BYTES = 256 * 1024 * 1024
MAX_HEADER_BYTES = 16 * 1024 * 1024
#: safetensors dtypes and their sizes in bytes
DTYPES = {
    "F64": 8,
    "F32": 4,
    "F16": 2,
    "BF16": 2,
    "I64": 8,
    "I32": 4,
    "I16": 2,
    "I8": 1,
    "U64": 8,
    "U32": 4,
    "U16": 2,
    "U8": 1,
    "BOOL": 1,
}
PICKLE_PREFIXES = (b"\x80\x02", b"\x80\x03", b"\x80\x04", b"\x80\x05")
ZIP_PREFIX = b"PK\x03\x04"
#: other files a policy folder may hold: text that nothing reads (a README, the training log,
#: the training recipe)
NOTES = (".md", ".txt", ".csv", ".json", ".toml")


class PolicyError(ValueError):
    """A policy folder that is refused; the message names the file and the problem."""


def check_safetensors(path: Path) -> dict[str, Any]:
    """The parsed header of a safetensors file, after checking that it is one."""
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise PolicyError(f"{path}: {size} bytes, more than the {MAX_FILE_BYTES} allowed")
    data = path.read_bytes()
    if data[:2] in PICKLE_PREFIXES:
        raise PolicyError(
            f"{path}: a Python pickle, not a safetensors file: refused (nothing in "
            "a submission is ever unpickled)"
        )
    if data[:4] == ZIP_PREFIX:
        raise PolicyError(
            f"{path}: a zip archive (torch.save format, which holds a pickle), not "
            "a safetensors file: refused"
        )
    if len(data) < 8:
        raise PolicyError(f"{path}: {len(data)} bytes, too short for a safetensors header")
    n = int.from_bytes(data[:8], "little")
    if n < 2 or n > min(MAX_HEADER_BYTES, len(data) - 8):
        raise PolicyError(
            f"{path}: not a safetensors file (its header length {n} does not fit "
            f"the file's {len(data)} bytes)"
        )
    try:
        header = json.loads(data[8 : 8 + n].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        raise PolicyError(f"{path}: not a safetensors file (its header is not JSON)") from None
    if not isinstance(header, dict):
        raise PolicyError(f"{path}: the safetensors header is not a JSON object")
    body = len(data) - 8 - n
    spans = []
    for name, t in header.items():
        if name == "__metadata__":
            continue
        if not isinstance(t, dict) or set(t) != {"dtype", "shape", "data_offsets"}:
            raise PolicyError(f"{path}: tensor {name!r}: malformed header entry")
        if t["dtype"] not in DTYPES:
            raise PolicyError(f"{path}: tensor {name!r}: unknown dtype {t['dtype']!r}")
        shape, offs = t["shape"], t["data_offsets"]
        if not (isinstance(shape, list) and all(isinstance(s, int) and s >= 0 for s in shape)):
            raise PolicyError(f"{path}: tensor {name!r}: malformed shape {shape!r}")
        if not (
            isinstance(offs, list)
            and len(offs) == 2
            and all(isinstance(o, int) for o in offs)
            and 0 <= offs[0] <= offs[1] <= body
        ):
            raise PolicyError(f"{path}: tensor {name!r}: data offsets {offs!r} outside the file")
        if offs[1] - offs[0] != math.prod(shape) * DTYPES[t["dtype"]]:
            raise PolicyError(
                f"{path}: tensor {name!r}: {offs[1] - offs[0]} bytes for shape "
                f"{shape} of {t['dtype']}"
            )
        spans.append(tuple(offs))
    spans.sort()
    for (_, a1), (b0, _) in zip(spans, spans[1:], strict=False):
        if b0 < a1:
            raise PolicyError(f"{path}: tensors overlap in the file")
    return header


def check_folder(folder: str | Path) -> dict[str, Any]:
    """Check a policy folder; returns its manifest (parsed strictly)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise PolicyError(f"{folder}: no such policy folder")
    mpath = folder / MANIFEST
    if not mpath.is_file():
        raise PolicyError(
            f"{folder}: no {MANIFEST} (a policy is safetensors files and a JSON manifest)"
        )
    try:
        manifest = loads(mpath.read_bytes(), str(mpath))
    except ResultsError as e:
        raise PolicyError(f"{mpath}: {e.message}") from None
    if not isinstance(manifest, dict):
        raise PolicyError(f"{mpath}: the manifest must be a JSON object")
    if not isinstance(manifest.get("format"), str):
        raise PolicyError(f"{mpath}: no 'format' (the checkpoint format's name)")
    files = manifest.get("files")
    if not isinstance(files, dict) or not files:
        raise PolicyError(f"{mpath}: no 'files' table listing the safetensors files")
    for name in files:
        if not isinstance(name, str) or Path(name).name != name or name.startswith("."):
            raise PolicyError(f"{mpath}: files: {name!r} is not a plain file name in the folder")
        if not name.endswith(".safetensors"):
            raise PolicyError(f"{mpath}: files: {name!r} is not a .safetensors file")
        if not (folder / name).is_file():
            raise PolicyError(f"{folder / name}: missing (the manifest lists it)")
    for p in sorted(folder.iterdir()):
        if p.name == MANIFEST:
            continue
        if p.is_dir() or p.is_symlink():
            raise PolicyError(f"{p}: a policy folder holds only files (no folders or links)")
        if p.suffix == ".safetensors":
            check_safetensors(p)
        elif p.suffix not in NOTES:
            raise PolicyError(
                f"{p}: neither the manifest, a .safetensors file nor notes "
                f"({', '.join(NOTES)}): refused"
            )
    return manifest
