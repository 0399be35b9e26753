"""crazyland ensemble: one checkpoint from several trained SAC policies of one recipe."""

from __future__ import annotations

NAME = "ensemble"
HELP = (
    "combine SAC policies of one recipe (e.g. best/ of several seeds) into one checkpoint "
    "that acts on the mean of their deterministic actions"
)


def add_arguments(p) -> None:
    p.add_argument(
        "members",
        nargs="+",
        metavar="CHECKPOINT",
        help="policy checkpoints (folders, their manifest.json, or run folders), at least 2",
    )
    p.add_argument(
        "-o", "--out", required=True, metavar="DIR", help="new checkpoint folder (must not exist)"
    )


def run(args) -> int:
    import shlex
    from pathlib import Path

    from leaderboard.cli.common import CLIError, writable_folder

    if len(args.members) < 2:
        raise CLIError(f"an ensemble needs at least 2 checkpoints, got {len(args.members)}")
    out = Path(args.out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise CLIError(f"-o {out}: already exists and is not an empty folder (choose a new one)")
    from baselines.sac.ensemble import combine, write_ensemble

    command = "crazyland ensemble " + " ".join(
        shlex.quote(a) for a in [*args.members, "-o", args.out]
    )
    manifest, tensors = combine(args.members, command)  # every member checked first
    writable_folder(out, "-o")
    folder = write_ensemble(out, manifest, tensors)
    print(f"wrote {folder}: an ensemble of {len(args.members)} policies")
    return 0
