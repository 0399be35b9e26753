"""crazyland fly: fly seeded episodes and write their flight logs (the flight-log schema)."""

from __future__ import annotations

import baselines
import suite
from leaderboard.cli.common import (
    CLIError,
    check_seed_range,
    episodes_int,
    seed_int,
    writable_file,
    writable_folder,
)
from suite import flightlog
from suite.flightlog import simulated

NAME = "fly"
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
        help="output .parquet or .csv file; with --episodes > 1 a folder",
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
        choices=("parquet", "csv"),
        default="parquet",
        help="file format inside a folder (default parquet)",
    )


def run(args) -> int:
    from pathlib import Path

    check_seed_range(args.seed, args.episodes, "--seed", "--episodes")
    out = Path(args.log)
    if args.episodes == 1:
        if out.suffix.lower() not in (".parquet", ".csv"):
            raise CLIError(f"--log {out}: give a .parquet or .csv file name")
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
        return out / f"{args.agent}-{args.task}-seed{seed}.{args.format}"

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
