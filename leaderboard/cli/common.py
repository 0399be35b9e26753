"""Shared CLI pieces: errors, argument types, output helpers."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Iterable
from pathlib import Path

import baselines
from baselines import UnknownAgentError
from baselines.correction import SUFFIX
from baselines.error_model import ErrorModelError
from baselines.sac.checkpoint import CheckpointError
from leaderboard.board import ForeignPageError
from leaderboard.runner.backends import BACKENDS, VECTOR_WORLDS, BackendError
from suite import TaskArgumentError, UnknownTaskError
from suite.episode import SEED_MAX
from suite.flightlog import FlightLogError
from suite.io import OutputPathError, check_writable
from suite.params import ParameterError


class CLIError(Exception):
    """Bad input from the user: reported on one line, exit code 2."""


def _agent_error():

    return UnknownAgentError


def _error_model_error():

    return ErrorModelError


def _checkpoint_error():

    return CheckpointError


def _backend_error():

    return BackendError


USER_ERRORS = (
    CLIError,
    OutputPathError,
    _backend_error(),
    ParameterError,
    UnknownTaskError,
    TaskArgumentError,
    _agent_error(),
    _checkpoint_error(),
    _error_model_error(),
    FlightLogError,
    ForeignPageError,
    FileNotFoundError,
    PermissionError,
    IsADirectoryError,
    json.JSONDecodeError,
)


def error(message: str, code: int = 2) -> int:
    print(f"crazyland: error: {message}", file=sys.stderr)
    return code


#: The most episodes one command runs: every record is held in memory until the run ends.
MAX_EPISODES = 1_000_000
#: A bound for counts that size work (steps, frames), far above any use.
MAX_COUNT = 1_000_000_000
#: The most worker processes, batched worlds and MuJoCo threads a command starts.
MAX_WORKERS = 4096
MAX_WORLDS = 65_536
MAX_THREADS = 1024


def int_in(lo: int, hi: int, why: str = ""):
    """An argparse type: a whole number in [lo, hi], with a message that says what was wrong
    and, for the upper limit, ``why`` it is there.
    """

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"must be at least {lo}, got {v}")
        if v > hi:
            raise argparse.ArgumentTypeError(
                f"must be at most {hi}{f' ({why})' if why else ''}, got {v}"
            )
        return v

    return parse


def int_at_least(lo: int, hi: int = MAX_COUNT):
    """An argparse type: a whole number >= lo (and at most ``hi``)."""
    return int_in(lo, hi)


positive_int = int_at_least(1)
nonneg_int = int_at_least(0)
#: a task or airframe seed
seed_int = int_in(0, SEED_MAX, "2^32 - 1, the largest seed")
#: a number of episodes
episodes_int = int_in(1, MAX_EPISODES, "the records of a run are held in memory")


def check_seed_range(first: int, count: int, seed_flag: str, count_flag: str) -> None:
    """Refuses seeds ``first .. first + count - 1`` that run past :data:`SEED_MAX`."""
    last = first + count - 1
    if last > SEED_MAX:
        raise CLIError(
            f"{seed_flag} {first} {count_flag} {count}: the last seed, {last}, is past "
            f"{SEED_MAX} (2^32 - 1, the largest seed); give {seed_flag} at most "
            f"{SEED_MAX - count + 1}"
        )


def writable_file(path, flag: str) -> Path:
    """Checks, before the work, that output file ``path`` (given as ``flag``) can be written;
    a CLIError naming the flag and the path if not.
    """
    try:
        return check_writable(path)
    except OutputPathError as e:
        raise CLIError(f"{flag} {path}: cannot write the output: {e}") from None


def writable_folder(path, flag: str) -> Path:
    """Checks, before the work, that output folder ``path`` (given as ``flag``) can be made or
    written into; a CLIError naming the flag and the path if not.
    """
    try:
        return check_writable(path, folder=True)
    except OutputPathError as e:
        raise CLIError(f"{flag} {path}: cannot write the output folder: {e}") from None


#: (option, path) pairs; a None path is left out
Paths = Iterable[tuple[str, "str | os.PathLike | None"]]


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether paths ``a`` and ``b`` name one file: :func:`os.path.samefile` where both exist
    (a symbolic or hard link, another spelling of the path), else their resolved paths.
    """
    try:
        if os.path.exists(a) and os.path.exists(b):
            return os.path.samefile(a, b)
    except OSError:
        pass
    try:
        return Path(a).resolve() == Path(b).resolve()
    except (OSError, RuntimeError):  # a symbolic-link loop
        return os.path.abspath(a) == os.path.abspath(b)


def check_outputs_apart(inputs: Paths, outputs: Paths) -> None:
    """Refuses, before the work, an output path that names one of the files the command
    reads (writing it would replace the input): a CLIError naming both options and paths.

    Args:
        inputs: (option, path) of every file the command reads (a folder's files each with
            the folder's option).
        outputs: (option, path) of every file or folder the command writes.
    """
    ins = [(flag, p) for flag, p in inputs if p is not None]
    for out_flag, out in outputs:
        if out is None:
            continue
        for in_flag, src in ins:
            if same_file(out, src):
                raise CLIError(
                    f"{out_flag} {out} and {in_flag} {src} are one path: the output would "
                    f"overwrite the input; give {out_flag} another path"
                )


def checkpoint_files(path) -> list[Path]:
    """The files a policy checkpoint (folder, manifest or run folder) is read from: its
    manifest and tensors (none when ``path`` is None or not a checkpoint, which loading it
    reports).
    """
    if path is None:
        return []
    from baselines.sac.checkpoint import MANIFEST, resolve

    try:
        folder = resolve(path)
    except CheckpointError:
        return []
    return [folder / MANIFEST, *sorted(folder.glob("*.safetensors"))]


def params_file(name_or_path) -> Path | None:
    """The file a parameter-set option (a name or a .toml path) reads, or None for None."""
    if name_or_path is None:
        return None
    from suite.params import resolve_path

    return resolve_path(name_or_path)


def check_agent_options(agent: str, checkpoint=None, correction=None) -> None:
    """Refuses ``--checkpoint`` / ``--correction`` for an agent that would ignore them: a
    checkpoint is read by the learned agents (sac and its +corr twin), an error model by the
    +corr agents only. An unknown agent name is left to :func:`baselines.make_agent`.
    """
    if agent not in baselines.AGENTS:
        return
    if correction is not None and not agent.endswith(SUFFIX):
        twins = ", ".join(a for a in baselines.AGENTS if a.endswith(SUFFIX))
        raise CLIError(
            f"--correction applies to the +corr agents ({twins}); agent {agent!r} does not "
            "use an error model"
        )
    if checkpoint is not None and not baselines.AGENTS[agent].loads_checkpoint:
        learned = ", ".join(a for a, s in baselines.AGENTS.items() if s.loads_checkpoint)
        raise CLIError(
            f"--checkpoint applies to the learned agents ({learned}); agent {agent!r} has no "
            "policy to load"
        )


def table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
    line = "  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))
    out = [line, "  ".join("-" * w for w in widths)]
    out += ["  ".join(str(x).ljust(w) for x, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(out)


def fmt_m(x, scale=1000.0, unit="mm", digits=1) -> str:
    return "-" if x is None else f"{x * scale:.{digits}f} {unit}"


def add_backend_arguments(p, default_backend: str, what: str = "") -> None:
    """--workers, --backend, --address, --worlds, --threads: how episodes are spread
    (:func:`leaderboard.runner.backends.run_chunks`; the records never depend on them).
    """
    p.add_argument(
        "--workers",
        type=int_in(1, MAX_WORKERS),
        default=1,
        help=f"worker processes{what} (default 1: this process; with the vector "
        "backend they share out the (agent, task, airframe) groups)",
    )
    p.add_argument(
        "--backend",
        choices=list(BACKENDS),
        default=default_backend,
        help="vector: batched worlds (--worlds, the fastest here); local: one "
        "environment per process (--workers, the reference path); ray: a Ray "
        f"cluster (--address; pip install 'crazyland[cluster]'). Default "
        f"{default_backend}; results are identical",
    )
    p.add_argument(
        "--address", default=None, help="Ray cluster address (default: start a local Ray instance)"
    )
    p.add_argument(
        "--worlds",
        type=int_in(1, MAX_WORLDS, "each world holds its own MuJoCo data"),
        default=None,
        help=f"worlds stepped together: with --backend vector (default "
        f"{VECTOR_WORLDS}); with --backend ray, each Ray task then flies a "
        "batched group instead of one environment (default 1)",
    )
    p.add_argument(
        "--threads",
        type=int_in(1, MAX_THREADS),
        default=None,
        help="with --backend vector: MuJoCo threads (default: one per CPU, or one "
        "per worker with --workers)",
    )


def backend_options(args) -> dict:
    """The run_chunks keyword arguments of :func:`add_backend_arguments`'s flags, checked
    together (a bad combination is a CLIError naming the flags).
    """
    if args.worlds is not None and args.backend == "local":
        raise CLIError(
            "--worlds applies to --backend vector or ray, not local (one environment per process)"
        )
    if args.address is not None and args.backend != "ray":
        raise CLIError("--address applies to --backend ray")
    if args.backend == "ray" and args.address is not None:
        from leaderboard.runner.backends import check_ray_address

        check_ray_address(args.address)  # seconds, not Ray's minute of retries
    return {
        "workers": args.workers,
        "backend": args.backend,
        "address": args.address,
        "worlds": args.worlds,
        "threads": args.threads or 0,
    }
