"""crazyland eval: evaluate an agent on a task over seeded episodes."""

from __future__ import annotations

import baselines
import suite
from leaderboard.cli.common import (
    MAX_EPISODES,
    SEED_MAX,
    add_backend_arguments,
    backend_options,
    check_agent_options,
    check_outputs_apart,
    check_seed_range,
    checkpoint_files,
    episodes_int,
    fmt_m,
    params_file,
    seed_int,
    table,
    writable_file,
)
from leaderboard.runner.evaluate import evaluate_named
from suite.io import write_json

NAME = "eval"
HELP = "evaluate an agent on a task over seeded episodes (summary table, optional JSON)"


def add_arguments(p) -> None:

    p.add_argument("--agent", required=True, help="agent name (crazyland list)")
    p.add_argument("--task", required=True, help="task name (crazyland list)")
    p.add_argument(
        "--episodes",
        type=episodes_int,
        default=50,
        help=f"episodes (default 50, at most {MAX_EPISODES})",
    )
    p.add_argument(
        "--seed",
        type=seed_int,
        default=0,
        help=f"episode i uses task seed SEED + i (default 0; seeds at most {SEED_MAX})",
    )
    p.add_argument("--json", metavar="OUT", help="write the results JSON here")
    p.add_argument(
        "--params",
        default=None,
        help="parameter set name or .toml path (default: the task's; any other "
        "makes the result a non-benchmark run)",
    )
    p.add_argument(
        "--airframe",
        type=seed_int,
        default=None,
        help="airframe seed of a drifting task (the *_drift tasks)",
    )
    p.add_argument("--checkpoint", default=None, help="policy checkpoint folder (learned agents)")
    p.add_argument("--correction", default=None, help="error-model JSON for the +corr agents")
    add_backend_arguments(p, "local")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def summary_table(result: dict) -> str:

    s = result["summary"]
    rows = [
        ["episodes", str(s["episodes"])],
        [
            "success rate",
            f"{100 * s['success_rate']:.1f} % "
            f"[{100 * s['success_rate_ci95'][0]:.1f}, "
            f"{100 * s['success_rate_ci95'][1]:.1f}]",
        ],
        [
            "radial error mean",
            f"{fmt_m(s['radial_error_mean_m'])} "
            f"[{fmt_m(s['radial_error_mean_ci95_m'][0])}, "
            f"{fmt_m(s['radial_error_mean_ci95_m'][1])}]",
        ],
        ["radial error median", fmt_m(s["radial_error_median_m"])],
        ["radial error p90", fmt_m(s["radial_error_p90_m"])],
        [
            "landing time mean",
            "-" if s["landing_time_mean_s"] is None else f"{s['landing_time_mean_s']:.2f} s",
        ],
        [
            "touchdown speed mean",
            "-"
            if s["touchdown_speed_mean_m_s"] is None
            else f"{s['touchdown_speed_mean_m_s']:.2f} m/s",
        ],
        ["outcomes", ", ".join(f"{k} {v}" for k, v in s["outcomes"].items() if v)],
    ]
    head = (
        f"{result['agent']['name']} on {result['task']['version']} "
        f"(w_max {result['task']['w_max_per_s']} 1/s, params {result['params']['name']}, "
        f"seeds {result['seed']}..{result['seed'] + result['episodes'] - 1})"
    )
    return head + "\n" + table(rows, ["metric", "value (95 % bootstrap interval)"])


def run(args) -> int:

    # every check before the first episode: flags, cluster, output, task, parameters, agent
    check_seed_range(args.seed, args.episodes, "--seed", "--episodes")
    spread = backend_options(args)  # flag combinations; a Ray address must answer
    check_outputs_apart(
        [
            ("--params", params_file(args.params)),
            ("--correction", args.correction),
            *(("--checkpoint", f) for f in checkpoint_files(args.checkpoint)),
        ],
        [("--json", args.json)],
    )
    if args.json:
        writable_file(args.json, "--json")
    check_agent_options(args.agent, checkpoint=args.checkpoint, correction=args.correction)
    kwargs = {}
    if args.airframe is not None:
        kwargs["airframe"] = args.airframe
    if args.params is not None:
        kwargs["params"] = args.params
    kwargs.update(baselines.agent_task_kwargs(args.agent))  # an oracle's privileged observations
    env = suite.load("crazyflie", args.task, task_kwargs=dict(kwargs))  # task, airframe, params
    ctx = baselines.AgentContext(
        task=args.task,
        airframe=args.airframe,
        checkpoint=args.checkpoint,
        correction=args.correction,
        seed=args.seed,
        landing=env.task.config,
    )
    baselines.make_agent(args.agent, ctx)  # the agent's name, checkpoint and error model
    result = evaluate_named(
        args.agent,
        args.task,
        args.episodes,
        args.seed,
        context=ctx,
        task_kwargs=kwargs,
        progress=not args.quiet,
        agent_info={"description": baselines.describe(args.agent)},
        **spread,
    )
    print(summary_table(result))
    if args.json:
        write_json(args.json, result)
        print(f"wrote {args.json}")
    return 0
