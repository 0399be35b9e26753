"""crazyland submit: add a results file, or a policy evaluated here, to the leaderboard.

    crazyland submit RESULTS.json              validate, re-run a sample, accept or reject
    crazyland submit --policy DIR --name NAME  evaluate a safetensors + manifest policy here

A results file is checked against the schema and the protocol (right seeds, every task,
numbers in range, summaries that follow from the episodes); if its agent is registered here a
random sample of its episodes is re-run and must reproduce (``verified``), otherwise it enters
as ``self-reported``. A rejected submission changes nothing and the message names the JSON path
(or file) of the first problem; exit code 2. Nothing in a submission is executed or unpickled.
"""

from __future__ import annotations

NAME = "submit"
HELP = "submit a results file or a policy folder to the leaderboard (validated, re-run)"


def add_arguments(p) -> None:
    from leaderboard.cli.common import add_backend_arguments, nonneg_int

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
        help="episodes re-run per task (default: the protocol's)",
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


def run(args) -> int:
    from leaderboard import protocol as protocol_lib
    from leaderboard.board import DEFAULT_ROOT, Board, LockTimeoutError
    from leaderboard.cli.common import CLIError, backend_options
    from leaderboard.submit import SubmissionRejected, submit_policy, submit_results
    from suite.progress import Progress

    spread = backend_options(args)

    if (args.file is None) == (args.policy is None):
        raise CLIError("give either a results FILE or --policy DIR (not both)")
    if args.policy and not args.name:
        raise CLIError("--policy needs --name (the entry's agent name)")
    try:
        proto = protocol_lib.load(args.protocol or protocol_lib.CURRENT)
    except protocol_lib.ProtocolError as e:
        raise CLIError(str(e)) from None
    board = Board(args.leaderboard or DEFAULT_ROOT, proto)
    try:
        if args.file:
            per = (
                proto.verification["sample_per_task"]
                if args.sample_per_task is None
                else args.sample_per_task
            )
            bar = Progress(
                per * len(proto.task_names),
                f"re-running a sample of {args.file}",
                enabled=not args.quiet,
            )
            acc = submit_results(
                args.file,
                board,
                replace=args.replace,
                per_task=args.sample_per_task,
                seed=args.verify_seed,
                on_chunk=lambda c, recs: bar.update(len(recs), note=c.task),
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
        bar.close()
    except SubmissionRejected as e:
        raise CLIError(f"rejected: {e}") from None
    except LockTimeoutError as e:
        raise CLIError(f"not written: {e}") from None
    n = acc.verification.get("episodes_rerun", 0)
    how = f"{n} episodes run here" if n else acc.verification.get("why", "")
    print(
        f"accepted {acc.name} as {acc.status} ({how}); wrote {acc.path} and rebuilt "
        f"{board.root / 'README.md'}, {board.root / 'index.html'}"
    )
    return 0
