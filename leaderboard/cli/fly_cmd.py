"""crazyland fly: fly seeded episodes and write their flight logs (the flight-log schema)."""

from __future__ import annotations

import baselines
import suite
from leaderboard.cli.common import (
    CLIError,
    check_outputs_apart,
    check_seed_range,
    episodes_int,
    params_file,
    seed_int,
    writable_file,
    writable_folder,
)
from suite import flightlog
from suite.flightlog import simulated

NAME = "fly"
#: the flight-log formats, the default first
FORMATS = ("parquet", "csv")
HELP = (
    "fly an agent on a task and write the flight log (Parquet or CSV, the same schema as real logs)"
)


def add_arguments(p) -> None:

    p.add_argument("--agent", required=True, help="agent name (crazyland list)")
    p.add_argument("--task", required=True, help="task name (crazyland list)")
    p.add_argument("--seed", type=seed_int, default=0, help="episode seed (default 0)")
    p.add_argument(
        "--log",
        required=True,
        metavar="OUT",
        help="output .parquet or .csv file (its suffix is its format); with --episodes > 1 a "
        "folder",
    )
    p.add_argument(
        "--episodes",
        type=episodes_int,
        default=1,
        help="fly seeds SEED .. SEED+N-1, one log each (default 1)",
    )
    p.add_argument(
        "--params",
        default=None,
        help="parameter set name or .toml path the simulator flies (default: the task's)",
    )
    p.add_argument(
        "--inputs",
        choices=simulated.INPUTS,
        default="auto",
        help="the log's inputs: rotor speeds rpm1..4, or motor commands pwm1..4 with vbat as a "
        "real Crazyflie logs them (needs a set with the battery effect); auto (default): pwm "
        "when the set has the battery effect, else rpm",
    )
    p.add_argument(
        "--format",
        choices=FORMATS,
        default=None,
        help="with --episodes > 1: the format of the files in the folder (default parquet); "
        "with one file, its suffix sets the format and --format may only repeat it",
    )


def run(args) -> int:
    from pathlib import Path

    check_seed_range(args.seed, args.episodes, "--seed", "--episodes")
    out = Path(args.log)
    check_outputs_apart([("--params", params_file(args.params))], [("--log", out)])
    fmt = args.format or FORMATS[0]
    if args.episodes == 1:
        if out.suffix.lower() not in tuple(f".{f}" for f in FORMATS):
            raise CLIError(f"--log {out}: give a .parquet or .csv file name")
        if args.format is not None and out.suffix.lower() != f".{args.format}":
            raise CLIError(
                f"--format {args.format} contradicts --log {out}: one log is written in the "
                "format of its suffix; leave out --format or name the file "
                f"{out.with_suffix('.' + args.format).name}"
            )
        writable_file(out, "--log")
    else:
        if out.suffix:
            raise CLIError(f"--log {out}: with --episodes > 1, give a folder")
        writable_folder(out, "--log")
    kwargs = {} if args.params is None else {"params": args.params}
    env = suite.load("crazyflie", args.task, task_kwargs=kwargs)  # the task and parameters, early
    if args.inputs == "pwm" and not env.physics.params.has("battery"):
        raise CLIError(
            f"--inputs pwm: parameter set {env.physics.params.name!r} has no battery effect (a "
            "PWM log carries vbat); give --inputs rpm or a set with [battery]"
        )
    landing = env.task.config  # the parameter set and control rate the agent flies with
    baselines.make_agent(args.agent, baselines.AgentContext(task=args.task, landing=landing))

    def target(seed: int) -> Path:
        if args.episodes == 1:
            return out
        return out / f"{args.agent}-{args.task}-seed{seed}.{fmt}"

    for seed in range(args.seed, args.seed + args.episodes):
        path = target(seed)
        ctx = baselines.AgentContext(task=args.task, seed=seed, landing=landing)
        agent = baselines.make_agent(args.agent, ctx)
        log = simulated.fly(
            agent, args.task, seed, agent_name=args.agent, params=args.params, inputs=args.inputs
        )
        flightlog.write(log, path)
        print(f"wrote {path} ({len(log)} samples, {log.t[-1]:.2f} s, {log.meta['outcome']})")
    return 0
