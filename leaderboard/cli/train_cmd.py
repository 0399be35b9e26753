"""crazyland train: train a learned agent (SAC) on the landing tasks; resumable."""

from __future__ import annotations

NAME = "train"
HELP = "train a learned agent (sac) with torchrl; resumes from RUN_DIR's last checkpoint"

ALGORITHMS = ("sac",)


def add_arguments(p) -> None:
    from baselines.sac.config import MAX_ENVS
    from leaderboard.cli.common import MAX_THREADS, int_in, positive_int, seed_int

    p.add_argument("algorithm", choices=ALGORITHMS, help="what to train")
    p.add_argument(
        "--config",
        default=None,
        help="TOML merged over baselines/sac/config.toml (only the keys it sets)",
    )
    budget = p.add_mutually_exclusive_group()
    budget.add_argument(
        "--episodes",
        type=positive_int,
        default=None,
        help="stop after this many training episodes (default: the config's)",
    )
    budget.add_argument(
        "--frames",
        type=positive_int,
        default=None,
        help="stop after this many environment steps (frames)",
    )
    p.add_argument("--seed", type=seed_int, default=0, help="training seed (default 0)")
    p.add_argument(
        "--threads",
        type=int_in(1, MAX_THREADS),
        default=None,
        help="torch CPU threads (default: torch's)",
    )
    p.add_argument(
        "--envs",
        type=int_in(1, MAX_ENVS, "one environment or process each"),
        default=None,
        help="training environments (collector.envs; >1: batched worlds in one "
        "torchrl env, or with --env-kind parallel a torchrl ParallelEnv)",
    )
    p.add_argument(
        "--env-kind",
        choices=["batched", "parallel"],
        default=None,
        help="collector.env_kind (default: the config's, batched)",
    )
    p.add_argument(
        "-o",
        "--out",
        required=True,
        metavar="RUN_DIR",
        help="run folder: config, metrics.csv, eval.csv, checkpoints, best/, final/",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args) -> int:
    import shlex
    import warnings

    from baselines.sac import config as sac_config
    from leaderboard.cli.common import CLIError, writable_folder

    # the config, the budget and the run folder are checked before torch and torchrl load
    writable_folder(args.out, "-o")
    try:
        over = {k: v for k, v in (("envs", args.envs), ("env_kind", args.env_kind)) if v}
        cfg = sac_config.load_config(args.config, overrides={"collector": over} if over else None)
        sac_config.make_budget(cfg, args.episodes, args.frames)
        sac_config.check_run_folder(args.out, cfg, args.seed)
    except (sac_config.ConfigError, sac_config.RunFolderError) as e:
        raise CLIError(str(e)) from None
    try:
        import torch  # noqa: F401
        import torchrl  # noqa: F401
    except ImportError as e:
        raise CLIError(f"training needs the 'rl' extra (pip install -e '.[rl]'): {e}") from None
    import logging

    warnings.filterwarnings("ignore", module="torchrl")
    logging.getLogger("torchrl").setLevel(logging.WARNING)
    from baselines.sac import checkpoint, sac, utils

    command = "crazyland " + " ".join(shlex.quote(a) for a in _argv(args))
    try:
        summary = sac.train(
            cfg,
            args.out,
            episodes=args.episodes,
            frames=args.frames,
            seed=args.seed,
            command=command,
            progress=not args.quiet,
            threads=args.threads,
        )
    except (utils.ConfigError, sac.RunFolderError, checkpoint.CheckpointError) as e:
        raise CLIError(str(e)) from None
    print(
        f"trained {summary['episodes']} episodes, {summary['frames']} frames, "
        f"{summary['updates']} updates in {summary['wall_s']:.0f} s wall "
        f"({summary['cpu_s']:.0f} s CPU)"
    )
    for r in summary["last_eval"]:
        print(
            f"  eval {r['task']}: radial error {1000 * float(r['radial_error_mean_m']):.1f} mm, "
            f"{100 * float(r['success_rate']):.0f} % landed ({r['episodes']} seeds)"
        )
    print(f"wrote {args.out} (best policy: {args.out}/best, last: {args.out}/final)")
    return 0


def _argv(args) -> list[str]:
    """The training command line, canonical (recorded in the run folder and checkpoints)."""
    out = ["train", args.algorithm]
    for flag in ("config", "episodes", "frames", "seed", "threads", "envs", "env_kind"):
        v = getattr(args, flag)
        if v is not None:
            out += [f"--{flag.replace('_', '-')}", str(v)]
    return [*out, "-o", args.out]
