"""crazyland eval: evaluate an agent on a task over seeded episodes."""

from __future__ import annotations

NAME = "eval"
HELP = "evaluate an agent on a task over seeded episodes (summary table, optional JSON)"


def add_arguments(p) -> None:
    from leaderboard.cli.common import add_backend_arguments, nonneg_int, positive_int

    p.add_argument("--agent", required=True, help="agent name (crazyland list)")
    p.add_argument("--task", required=True, help="task name (crazyland list)")
    p.add_argument("--episodes", type=positive_int, default=50, help="episodes (default 50)")
    p.add_argument(
        "--seed", type=nonneg_int, default=0, help="episode i uses task seed SEED + i (default 0)"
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
        type=nonneg_int,
        default=None,
        help="airframe seed of a drifting task (the *_drift tasks)",
    )
    p.add_argument("--checkpoint", default=None, help="policy checkpoint folder (learned agents)")
    p.add_argument("--correction", default=None, help="error-model JSON for the +corr agents")
    add_backend_arguments(p, "local")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def summary_table(result: dict) -> str:
    from leaderboard.cli.common import fmt_m, table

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
    import baselines
    import suite
    from leaderboard.cli.common import CLIError, backend_options
    from leaderboard.runner.evaluate import evaluate_named
    from suite.io import write_json

    spread = backend_options(args)

    if ("crazyflie", args.task) not in suite.ALL_TASKS:
        raise suite.UnknownTaskError(
            f"unknown task {args.task!r}; valid: {', '.join(t for _, t in suite.ALL_TASKS)}"
        )
    if args.agent not in baselines.AGENTS:
        raise baselines.UnknownAgentError(
            f"unknown agent {args.agent!r}; valid: {', '.join(baselines.AGENTS)}"
        )
    ctx = baselines.AgentContext(
        task=args.task,
        airframe=args.airframe,
        checkpoint=args.checkpoint,
        correction=args.correction,
        seed=args.seed,
    )
    kwargs = {}
    if args.airframe is not None:
        kwargs["airframe"] = args.airframe
    if args.params is not None:
        from suite import params

        params.load(args.params)  # fail early, naming the file and field
        kwargs["params"] = args.params
    if args.address and args.backend != "ray":
        raise CLIError("--address needs --backend ray")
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
