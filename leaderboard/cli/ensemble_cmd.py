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

    from baselines.sac.ensemble import check_output, combine, write_ensemble
    from leaderboard.cli.common import writable_folder

    out = Path(args.out)
    command = "crazyland ensemble " + " ".join(
        shlex.quote(a) for a in [*args.members, "-o", args.out]
    )
    manifest, tensors = combine(args.members, command)  # every member checked first
    check_output(out, manifest)  # not a member's folder, nor inside one, nor a non-empty one
    writable_folder(out, "-o")
    folder = write_ensemble(out, manifest, tensors)
    print(f"wrote {folder}: an ensemble of {len(args.members)} policies")
    return 0
