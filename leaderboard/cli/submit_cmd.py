"""crazyland submit: add a results file, or a policy evaluated here, to the leaderboard.

    crazyland submit RESULTS.json              validate, re-run a sample, accept or reject
    crazyland submit --policy DIR --name NAME  evaluate a safetensors + manifest policy here

A results file is checked against the schema and the protocol (right seeds, every task,
numbers in range, summaries that follow from the episodes); if its agent is registered here a
random sample of its episodes is re-run and must reproduce (``verified``), otherwise it enters
as ``self-reported`` (unranked). The sample is never below the verification minimum
(:func:`leaderboard.verify.min_per_task`; a smaller ``--sample-per-task`` is refused), and an
existing built-in entry is only replaced when every episode of the file reproduces. With
``--policy``, ``--agent`` must be an agent that loads the policy. A rejected submission changes
nothing and the message names the JSON path (or file) of the first problem; exit code 2.
Nothing in a submission is executed or unpickled.
"""

from __future__ import annotations

from leaderboard import protocol as protocol_lib
from leaderboard import verify
from leaderboard.board import DEFAULT_ROOT, PAGES, Board, LockTimeoutError
from leaderboard.cli.common import (
    CLIError,
    add_backend_arguments,
    backend_options,
    check_outputs_apart,
    nonneg_int,
    writable_folder,
)
from leaderboard.submit import SubmissionRejected, submit_policy, submit_results
from suite.progress import Progress

NAME = "submit"
HELP = "submit a results file or a policy folder to the leaderboard (validated, re-run)"


def add_arguments(p) -> None:

    p.add_argument("file", nargs="?", help="a results JSON (crazyland-results-v1)")
    p.add_argument(
        "--policy",
        metavar="DIR",
        help="a policy folder (safetensors + manifest.json) to evaluate here",
    )
    p.add_argument("--name", help="the entry's agent name (with --policy)")
    p.add_argument("--description", help="the entry's description (with --policy)")
    p.add_argument(
        "--agent",
        default="sac",
        help="registered agent that loads the policy (with --policy; default sac)",
    )
    p.add_argument(
        "--leaderboard",
        default=None,
        help="leaderboard folder (default: the project's leaderboard/)",
    )
    p.add_argument(
        "--protocol",
        default=None,
        help="protocol name or JSON path (default: the current, crazyland-v1)",
    )
    p.add_argument("--replace", action="store_true", help="replace an entry of the same name")
    p.add_argument(
        "--sample-per-task",
        type=nonneg_int,
        default=None,
        help="episodes re-run per task (default and least: the verification sample, "
        "docs/benchmark.md)",
    )
    p.add_argument(
        "--verify-seed",
        type=nonneg_int,
        default=None,
        help="seed of the re-run sample (default: unpredictable)",
    )
    add_backend_arguments(
        p,
        "vector",
        " for --policy (the re-run of a results file's sample always uses one environment)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _printable(text: str) -> str:
    """``text`` with control characters (a terminal's escape sequences) shown as escapes."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def run(args) -> int:

    spread = backend_options(args)

    if (args.file is None) == (args.policy is None):
        raise CLIError("give either a results FILE or --policy DIR (not both)")
    if args.policy and not args.name:
        raise CLIError("--policy needs --name (the entry's agent name)")
    try:
        proto = protocol_lib.load(args.protocol or protocol_lib.CURRENT)
    except protocol_lib.ProtocolError as e:
        raise CLIError(str(e)) from None
    if args.file is None and (args.sample_per_task is not None or args.verify_seed is not None):
        raise CLIError("--sample-per-task and --verify-seed apply to a results FILE")
    least = verify.min_per_task(proto)
    if args.sample_per_task is not None and args.sample_per_task < least:
        raise CLIError(
            f"--sample-per-task: {args.sample_per_task} is below the verification sample of "
            f"{least} episodes per task (protocol {proto.name}'s minimum is "
            f"{proto.verification['sample_per_task']}; {least} catch a file with "
            f"{verify.FAKED_FRACTION:.0%} of its episodes faked with probability >= "
            f"{verify.CATCH_PROBABILITY})"
        )
    writable_folder(args.leaderboard or DEFAULT_ROOT, "--leaderboard")
    board = Board(args.leaderboard or DEFAULT_ROOT, proto)
    flag = "--leaderboard"
    check_outputs_apart(
        [("FILE", args.file), ("--policy", args.policy)],
        [(flag, board.root), *((flag, board.root / p) for p in PAGES), (flag, board.results_dir)],
    )
    board.check_pages()  # README.md / index.html of another kind are never replaced
    bar = None
    try:
        if args.file:

            def plan(n: int) -> None:
                nonlocal bar
                bar = Progress(n, f"re-running {n} episodes of {args.file}", enabled=not args.quiet)

            acc = submit_results(
                args.file,
                board,
                replace=args.replace,
                per_task=args.sample_per_task,
                seed=args.verify_seed,
                on_chunk=lambda c, recs: bar.update(len(recs), note=c.task),
                on_plan=plan,
            )
        else:
            bar = Progress(
                len(proto.all_episodes()), f"evaluating {args.name}", enabled=not args.quiet
            )
            acc = submit_policy(
                args.policy,
                board,
                args.name,
                agent=args.agent,
                description=args.description,
                replace=args.replace,
                **spread,
                on_chunk=lambda c, recs: bar.update(len(recs), note=c.task),
            )
    except SubmissionRejected as e:
        raise CLIError(f"rejected: {_printable(str(e))}") from None
    except LockTimeoutError as e:
        raise CLIError(f"not written: {e}") from None
    finally:
        if bar is not None:
            bar.close()
    n = acc.verification.get("episodes_rerun", 0)
    how = f"{n} episodes run here" if n else acc.verification.get("why", "")
    print(
        f"accepted {acc.name} as {acc.status} ({how}); wrote {acc.path} and rebuilt "
        f"{board.root / 'README.md'}, {board.root / 'index.html'}"
    )
    return 0
