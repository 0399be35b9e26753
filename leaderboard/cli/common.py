"""Shared CLI pieces: errors, argument types, output helpers."""

from __future__ import annotations

import argparse
import json
import sys

from suite import TaskArgumentError, UnknownTaskError
from suite.params import ParameterError


class CLIError(Exception):
    """Bad input from the user: reported on one line, exit code 2."""


def _agent_error():
    from baselines import UnknownAgentError

    return UnknownAgentError


def _error_model_error():
    from baselines.error_model import ErrorModelError

    return ErrorModelError


def _checkpoint_error():
    from baselines.sac.checkpoint import CheckpointError

    return CheckpointError


USER_ERRORS = (
    CLIError,
    ParameterError,
    UnknownTaskError,
    TaskArgumentError,
    _agent_error(),
    _checkpoint_error(),
    _error_model_error(),
    FileNotFoundError,
    PermissionError,
    IsADirectoryError,
    json.JSONDecodeError,
)


def error(message: str, code: int = 2) -> int:
    print(f"crazyland: error: {message}", file=sys.stderr)
    return code


def int_at_least(lo: int):
    """An argparse type: a whole number >= lo, with a message that says what was wrong."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"must be at least {lo}, got {v}")
        return v

    return parse


positive_int = int_at_least(1)
nonneg_int = int_at_least(0)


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
    (:func:`leaderboard.runner.backends.run_chunks`; the records never depend on them)."""
    from leaderboard.runner.backends import BACKENDS, VECTOR_WORLDS

    p.add_argument(
        "--workers",
        type=positive_int,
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
        type=positive_int,
        default=None,
        help=f"worlds stepped together: with --backend vector (default "
        f"{VECTOR_WORLDS}); with --backend ray, each Ray task then flies a "
        "batched group instead of one environment (default 1)",
    )
    p.add_argument(
        "--threads",
        type=positive_int,
        default=None,
        help="with --backend vector: MuJoCo threads (default: one per CPU, or one "
        "per worker with --workers)",
    )


def backend_options(args) -> dict:
    """The run_chunks keyword arguments of :func:`add_backend_arguments`'s flags, checked
    together (a bad combination is a CLIError naming the flags)."""
    if args.worlds is not None and args.backend == "local":
        raise CLIError(
            "--worlds applies to --backend vector or ray, not local (one environment per process)"
        )
    if args.address is not None and args.backend != "ray":
        raise CLIError("--address applies to --backend ray")
    return {
        "workers": args.workers,
        "backend": args.backend,
        "address": args.address,
        "worlds": args.worlds,
        "threads": args.threads or 0,
    }
