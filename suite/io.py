"""Writing files so that nothing a user has is ever lost or half-written.

Every file crazyland writes goes to a temporary file in the same folder first and is then
renamed over the target (atomic on POSIX), so a crash or a full disk leaves either the old file
or the new one, never a mixture. JSON is written with sorted keys and no NaN, so the same data
gives the same bytes.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any


class OutputPathError(ValueError):
    """An output path that cannot be written; the message says why."""


def check_writable(path: str | os.PathLike, folder: bool = False) -> Path:
    """Checks, before any work, that ``path`` can be written.

    As a file (``folder=False``, what :func:`atomic_write_bytes` writes) or as a folder to write
    files into. Nothing is left behind: missing parent folders are not made, a probe file in the
    nearest existing folder is made and removed.

    Returns:
        The path.

    Raises:
        OutputPathError: saying why the path cannot be written.
    """
    path = Path(path)
    if path.exists() or path.is_symlink():
        if folder and not path.is_dir():
            raise OutputPathError(f"{path} exists and is not a folder")
        if not folder and path.is_dir():
            raise OutputPathError(f"{path} is a folder, not a file")
    base = path if folder else path.parent
    base = Path(os.path.abspath(base))
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise OutputPathError(f"{base} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".crazyland-probe.", suffix=".tmp", dir=base)
    except OSError as e:
        raise OutputPathError(f"cannot write in {base} ({e.strerror or e})") from None
    os.close(fd)
    os.unlink(probe)
    return path


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Writes ``data`` to a temporary file beside ``path``, then renames it over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        # mkstemp makes the file private (0600): keep the target's mode, else a normal 0644
        os.chmod(tmp, path.stat().st_mode & 0o7777 if path.exists() else 0o644)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Writes UTF-8 ``text`` atomically (:func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def dumps_json(obj: Any) -> str:
    """Canonical JSON: sorted keys, 2-space indent, trailing newline, NaN refused."""
    return json.dumps(obj, sort_keys=True, indent=2, allow_nan=False) + "\n"


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Writes ``obj`` as canonical JSON (:func:`dumps_json`), atomically."""
    return atomic_write_text(path, dumps_json(obj))
