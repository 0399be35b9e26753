"""crazyland perf: simulator speed (bare MuJoCo vs full physics vs environment) and hover."""

from __future__ import annotations

NAME = "perf"
HELP = (
    "measure in one run: bare MuJoCo steps/s, full-physics steps/s and their ratio, the "
    "DSLPID landing loop through the environment, and the DSLPID hover accuracy"
)


#: the physics steps, timed runs and batched worlds of a full run, and of --quick
STEPS, REPEATS, BATCH_WORLDS = 100_000, 5, 1024
QUICK_STEPS, QUICK_REPEATS, QUICK_WORLDS_MAX = 10_000, 1, 64


def add_arguments(p) -> None:
    from leaderboard.cli.common import MAX_THREADS, MAX_WORLDS, int_in, positive_int
    from suite import model as model_lib

    p.add_argument("--json", metavar="OUT", help="write the measurements as JSON")
    p.add_argument("--params", default="cf2x_pybullet", help="parameter set (default nominal)")
    p.add_argument(
        "--steps",
        type=positive_int,
        default=None,
        help=f"physics steps per timed run (default {STEPS}; not with --quick or --scaling)",
    )
    p.add_argument(
        "--repeats",
        type=positive_int,
        default=None,
        help=f"timed runs per measurement, the median is reported (default {REPEATS}; not "
        "with --quick or --scaling)",
    )
    p.add_argument("--quick", action="store_true", help="short runs (for a smoke test)")
    p.add_argument(
        "--batch-worlds",
        type=int_in(1, MAX_WORLDS, "each world holds its own MuJoCo data"),
        default=None,
        help=f"worlds of the batched-physics measurement (default {BATCH_WORLDS}; --quick: "
        f"at most {QUICK_WORLDS_MAX}, default {QUICK_WORLDS_MAX}; not with --scaling)",
    )
    p.add_argument(
        "--threads",
        type=int_in(1, MAX_THREADS),
        default=2,
        help="threads of mujoco.batch (default 2)",
    )
    p.add_argument(
        "--scaling",
        action="store_true",
        help="instead: throughput against batched worlds (1 to 4096) and workers, the torchrl "
        "and Gymnasium vector envs against the bare batched loop (64, 256, 1024 worlds) and "
        "SAC collection into its replay buffer (256 worlds), as JSON (--json) and an SVG plot "
        "(--plot)",
    )
    p.add_argument("--plot", metavar="SVG", help="with --scaling: write the plot here")
    p.add_argument(
        "--model",
        type=int,
        choices=model_lib.MODEL_VERSIONS,
        default=model_lib.DEFAULT_MODEL_VERSION,
        help="with --scaling: the model version the batched landings fly (default 1, the "
        "benchmark's; 2: the plugin applies the rotor wrench, see assets/crazyflie/CHANGELOG.md)",
    )


def _check_mode(args) -> None:
    """Refuses, before any measuring, the options the chosen mode does not use: --steps,
    --repeats and --batch-worlds size the default measurement (--batch-worlds up to
    :data:`QUICK_WORLDS_MAX` with --quick, which sets the steps and runs itself).
    """
    from leaderboard.cli.common import CLIError

    given = [
        flag
        for flag, value in (
            ("--steps", args.steps),
            ("--repeats", args.repeats),
            ("--batch-worlds", args.batch_worlds),
        )
        if value is not None
    ]
    if args.scaling and given:
        raise CLIError(
            f"{', '.join(given)}: not used by --scaling (it sets its own worlds and runs); "
            "leave them out"
        )
    if args.quick:
        unused = [f for f in given if f != "--batch-worlds"]
        if unused:
            raise CLIError(
                f"{', '.join(unused)}: not used with --quick ({QUICK_STEPS} steps, "
                f"{QUICK_REPEATS} run); leave them out or leave out --quick"
            )
        if args.batch_worlds is not None and args.batch_worlds > QUICK_WORLDS_MAX:
            raise CLIError(
                f"--batch-worlds {args.batch_worlds}: --quick measures at most "
                f"{QUICK_WORLDS_MAX} worlds; leave out --quick for more"
            )


def run(args) -> int:
    from leaderboard import perf
    from leaderboard.cli.common import (
        CLIError,
        check_outputs_apart,
        params_file,
        table,
        writable_file,
    )
    from suite import model as model_lib
    from suite import params as params_lib
    from suite.io import atomic_write_text, write_json

    if args.json:
        writable_file(args.json, "--json")
    if args.plot:
        if not args.scaling:
            raise CLIError("--plot applies to --scaling")
        writable_file(args.plot, "--plot")
    check_outputs_apart(
        [("--params", params_file(args.params))], [("--json", args.json), ("--plot", args.plot)]
    )
    p = params_lib.load(args.params)  # fail early, naming the file and field
    if args.model != model_lib.DEFAULT_MODEL_VERSION and not args.scaling:
        raise CLIError("--model applies to --scaling (perf times both model versions itself)")
    _check_mode(args)

    if args.scaling:
        worlds = (1, 4, 16) if args.quick else (1, 4, 16, 64, 256, 1024, 4096)
        r = perf.scaling(
            worlds=worlds,
            workers=(1, 2),
            nthread=args.threads,
            worker_episodes=8 if args.quick else 400,
            p=p,
            env_worlds=(16, 64) if args.quick else (64, 256, 1024),
            env_frames=2000 if args.quick else 40_000,
            env_repeats=1 if args.quick else 3,
            sac_worlds=16 if args.quick else 256,
            sac_batches=2 if args.quick else 8,
            model_version=args.model,
        )
        rows = [
            [
                str(x["worlds"]),
                f"{x['control_steps_per_s']:,.0f}",
                f"{x['episodes_per_s']:.1f}",
                f"{x['batch_full_steps_per_s']:,.0f}",
                f"{x['batch_full_v2_steps_per_s']:,.0f}",
            ]
            for x in r["by_worlds"]
        ]
        heads = ["worlds", "control steps/s", "episodes/s", "physics substeps/s", "model 2"]
        print(f"batched landings on model {r['model_version']}")
        print(table(rows, heads))
        print(
            table(
                [
                    [
                        str(x["workers"]),
                        f"{x['control_steps_per_s']:,.0f}",
                        f"{x['episodes_per_s']:.1f}",
                    ]
                    for x in r["by_workers"]
                ],
                ["workers", "control steps/s", "episodes/s"],
            )
        )
        print(
            table(
                [
                    [
                        str(x["worlds"]),
                        f"{x['bare_control_steps_per_s']:,.0f}",
                        f"{x['torchrl_frames_per_s']:,.0f} ({x['torchrl_to_bare']:.2f})",
                        f"{x['gymnasium_frames_per_s']:,.0f} ({x['gymnasium_to_bare']:.2f})",
                    ]
                    for x in r.get("env_kinds", [])
                ],
                ["worlds", "bare loop steps/s", "torchrl frames/s (x bare)", "Gymnasium (x bare)"],
            )
        )
        if "sac_collection" in r:
            c = r["sac_collection"]
            print(
                f"SAC collection into the replay buffer, {c['sac_collect_worlds']} worlds: "
                f"{c['sac_collect_frames_per_s']:,.0f} frames/s "
                f"(env step {100 * c['sac_collect_env_share']:.0f} % of the time)"
            )
        if args.json:
            write_json(args.json, r)
            print(f"wrote {args.json}")
        if args.plot:
            atomic_write_text(args.plot, perf.scaling_svg(r))
            print(f"wrote {args.plot}")
        return 0
    steps, repeats, episodes = args.steps or STEPS, args.repeats or REPEATS, 10
    worlds = args.batch_worlds or BATCH_WORLDS
    if args.quick:
        steps, repeats, episodes = QUICK_STEPS, QUICK_REPEATS, 2
        worlds = args.batch_worlds or QUICK_WORLDS_MAX
    r = perf.run(
        args.params,
        steps=steps,
        repeats=repeats,
        env_episodes=episodes,
        batch_worlds=worlds,
        batch_threads=args.threads,
    )
    rows = [
        ["bare MuJoCo step loop", f"{r['bare_steps_per_s']:,.0f} steps/s"],
        ["full physics (C plugin)", f"{r['full_steps_per_s']:,.0f} steps/s"],
        ["full / bare", f"{r['full_to_bare']:.3f}"],
        ["Python reference physics", f"{r['reference_steps_per_s']:,.0f} steps/s"],
        ["DSLPID landing via env", f"{r['env_steps_per_s']:,.0f} control steps/s"],
        ["real-time factor", f"{r['realtime_factor']:.0f}x"],
        ["hover RMS error after 3 s", f"{1000 * r['hover_rms_error_m']:.2f} mm"],
        ["hover thrust / weight", f"{r['hover_thrust_to_weight']:.4f}"],
        [
            f"batch, {r['batch_worlds']} worlds, {r['batch_threads']} threads: bare",
            f"{r['batch_bare_steps_per_s']:,.0f} steps/s",
        ],
        ["batch: full physics", f"{r['batch_full_steps_per_s']:,.0f} steps/s"],
        ["batch: full / bare", f"{r['batch_full_to_bare']:.3f}"],
        ["batch: full physics, model 2", f"{r['batch_full_v2_steps_per_s']:,.0f} steps/s"],
        [
            "batch: model 2 full / bare; / model 1 full",
            f"{r['batch_full_v2_to_bare']:.3f}; x{r['batch_full_v2_to_full']:.2f}",
        ],
        [
            "batch per CPU-second: bare / full",
            f"{r['batch_bare_steps_per_cpu_s']:,.0f} / {r['batch_full_steps_per_cpu_s']:,.0f}"
            f" (model 2: {r['batch_full_v2_steps_per_cpu_s']:,.0f})",
        ],
        [
            "batch: full before the exact savings",
            f"{r['batch_full_before_steps_per_s']:,.0f} steps/s "
            f"(now x{r['batch_full_speedup']:.2f}; per CPU-s x{r['batch_full_speedup_cpu']:.2f})",
        ],
        [
            "control step (fused; firmware in physics): physics / firmware / task / agent / "
            "wrapper",
            " / ".join(f"{100 * r['step_share'][k]:.0f}%" for k in r["step_share"]),
        ],
        [
            "control step (Python inner loop): physics / firmware / task / agent / wrapper",
            " / ".join(
                f"{100 * r['step_share_python_loop'][k]:.0f}%" for k in r["step_share_python_loop"]
            ),
        ],
    ]
    print(table(rows, ["measurement", "value"]))
    print(f"effects: {', '.join(r['params']['effects'])}")
    if args.json:
        write_json(args.json, r)
        print(f"wrote {args.json}")
    return 0
