"""The ``crazyland`` command line.

Each subcommand is a module ``leaderboard/cli/<name>_cmd.py`` with ``NAME``, ``HELP``,
``add_arguments(parser)`` and ``run(args) -> int``; every such module is a subcommand (found by
file name), listed in the order of :data:`ORDER` and then alphabetically.

Bad input (an unknown task or agent, a bad number or seed range, a malformed or too deeply
nested file, an output that cannot be written or that is one of the command's input files, a
README.md or index.html that a leaderboard folder's rebuild would replace but crazyland did not
write, a Ray address with no cluster, an option the agent or the chosen mode does not use)
ends with a one-line ``crazyland: error: ...`` on stderr and exit code 2
before the work starts, never a traceback; set ``CRAZYLAND_DEBUG=1`` to see tracebacks of
internal errors (exit code 1). Output into a closed pipe (``crazyland list --json | head -1``)
ends quietly with exit code 141, as a command killed by SIGPIPE does.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path

from leaderboard.cli.common import USER_ERRORS, error

ORDER = ("list", "eval", "bench", "perf", "model")


def command_modules() -> list[str]:
    """Module names of the subcommands, in help order."""
    found = sorted(p.stem for p in Path(__file__).parent.glob("*_cmd.py"))
    rank = {f"{n}_cmd": i for i, n in enumerate(ORDER)}
    return sorted(found, key=lambda m: (rank.get(m, len(ORDER)), m))


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line, like every other crazyland error."""

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.commands: dict[str, argparse.ArgumentParser] = {}

    def parse_args(self, args=None, namespace=None):  # type: ignore[override]
        """As argparse's, but an argument no option takes is the subcommand's usage error
        (``crazyland list extra``: see ``crazyland list --help``).
        """
        parsed, extra = self.parse_known_args(args, namespace)
        if extra:
            where = self.commands.get(getattr(parsed, "command", None) or "", self)
            where.error(f"unrecognized arguments: {' '.join(extra)}")
        return parsed

    def error(self, message: str):
        sub = self.prog.removeprefix("crazyland").strip()
        where = f"{sub}: " if sub else ""
        see = f"crazyland {sub} --help" if sub else "crazyland --help"
        self.exit(2, f"crazyland: error: {where}{message} (see {see})\n")


def build_parser() -> tuple[argparse.ArgumentParser, dict]:
    """The parser, and each subcommand's module by name (its parser in ``parser.commands``)."""
    parser = _Parser(
        prog="crazyland",
        description="crazyland: precise Crazyflie landing in wind, a MuJoCo/dm_control benchmark",
    )
    parser.add_argument("--version", action="version", version=f"crazyland {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    modules = {}
    for name in command_modules():
        mod = importlib.import_module(f"leaderboard.cli.{name}")
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        modules[mod.NAME] = mod
        parser.commands[mod.NAME] = p
    return parser, modules


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("crazyland")
    except PackageNotFoundError:  # pragma: no cover - run from a source tree
        return "unknown (not installed)"


#: the exit code of a command whose output pipe was closed (128 + SIGPIPE)
EXIT_CLOSED_PIPE = 141


def _stdout_closed() -> bool:
    """Whether stdout is a pipe whose reading end has gone (poll reports an error on it)."""
    import select

    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(ev & (select.POLLERR | select.POLLHUP) for _, ev in poller.poll(0))
    except (AttributeError, OSError, ValueError):
        return False


def _closed_pipe() -> int:
    """Points stdout at /dev/null, so that the interpreter's last flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return EXIT_CLOSED_PIPE


def main(argv=None) -> int:

    parser, modules = build_parser()
    try:
        args = parser.parse_args(argv)
        code = int(modules[args.command].run(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return code
    except BrokenPipeError as e:
        if _stdout_closed():
            return _closed_pipe()
        return _internal(e)
    except USER_ERRORS as e:
        return error(str(e))
    except RecursionError:
        return error("an input file is nested too deeply to read (JSON or TOML)")
    except KeyboardInterrupt:
        return error("interrupted", code=130)
    except Exception as e:
        return _internal(e)


def _internal(e: Exception) -> int:
    """An internal error: one line, exit code 1, unless debugging (CRAZYLAND_DEBUG=1)."""
    if os.environ.get("CRAZYLAND_DEBUG"):
        raise e
    return error(
        f"internal error: {type(e).__name__}: {e} (CRAZYLAND_DEBUG=1 for a traceback)", code=1
    )


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
