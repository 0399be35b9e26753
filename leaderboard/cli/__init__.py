"""The ``crazyland`` command line.

Each subcommand is a module ``leaderboard/cli/<name>_cmd.py`` with ``NAME``, ``HELP``,
``add_arguments(parser)`` and ``run(args) -> int``; every such module is a subcommand (found by
file name), listed in the order of :data:`ORDER` and then alphabetically.

Bad input (an unknown task or agent, a bad number, a malformed file) ends with a one-line
``crazyland: error: ...`` on stderr and exit code 2, never a traceback; set
``CRAZYLAND_DEBUG=1`` to see tracebacks of internal errors.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path

ORDER = ("list", "eval", "bench", "perf", "model")


def command_modules() -> list[str]:
    """Module names of the subcommands, in help order."""
    found = sorted(p.stem for p in Path(__file__).parent.glob("*_cmd.py"))
    rank = {f"{n}_cmd": i for i, n in enumerate(ORDER)}
    return sorted(found, key=lambda m: (rank.get(m, len(ORDER)), m))


def build_parser() -> tuple[argparse.ArgumentParser, dict]:
    parser = argparse.ArgumentParser(
        prog="crazyland",
        description="crazyland: precise Crazyflie landing in wind, a MuJoCo/dm_control benchmark",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    modules = {}
    for name in command_modules():
        mod = importlib.import_module(f"leaderboard.cli.{name}")
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        modules[mod.NAME] = mod
    return parser, modules


def main(argv=None) -> int:
    from leaderboard.cli.common import USER_ERRORS, error

    parser, modules = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(modules[args.command].run(args) or 0)
    except USER_ERRORS as e:
        return error(str(e))
    except KeyboardInterrupt:
        return error("interrupted", code=130)
    except Exception as e:  # an internal error: one line, unless debugging
        if os.environ.get("CRAZYLAND_DEBUG"):
            raise
        return error(
            f"internal error: {type(e).__name__}: {e} (CRAZYLAND_DEBUG=1 for a traceback)", code=1
        )


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
