r"""crazyland replay: one episode as a rerun recording (.rrd) that opens laid out.

    crazyland replay --agent dslpid --task land_extreme_drift --seed 100000 --airframe 100 \
        -o replay.rrd [--spawn]

The episode is flown exactly as the benchmark flies it (same agent context, the protocol's
calibration budget), so a leaderboard episode replays with its recorded numbers. ``--spawn``
opens the file in the rerun viewer when one is installed (``rerun`` on PATH).
"""

from __future__ import annotations

import baselines
from leaderboard import protocol as protocol_lib
from leaderboard.cli.common import (
    CLIError,
    check_agent_options,
    check_outputs_apart,
    checkpoint_files,
    positive_int,
    seed_int,
    writable_file,
)
from leaderboard.replay import record_episode
from leaderboard.runner.episodes import AgentSpec, agent_context, make_environment

NAME = "replay"
HELP = "record one episode as a rerun replay (.rrd): pose, trajectories, wind, time series"


def add_arguments(p) -> None:

    p.add_argument("--agent", required=True, help="agent name (crazyland list)")
    p.add_argument("--task", required=True, help="task name (crazyland list)")
    p.add_argument("--seed", type=seed_int, required=True, help="the episode's task seed")
    p.add_argument(
        "--airframe",
        type=seed_int,
        default=None,
        help="airframe of a drifting task (default: the task's)",
    )
    p.add_argument("--checkpoint", default=None, help="policy checkpoint folder (learned agents)")
    p.add_argument("--correction", default=None, help="error-model JSON for the +corr agents")
    p.add_argument("-o", "--out", required=True, metavar="OUT.rrd", help="the replay file")
    p.add_argument(
        "--wind-every",
        type=positive_int,
        default=5,
        help="draw the wind grid every N control steps (default 5)",
    )
    p.add_argument("--spawn", action="store_true", help="open the replay in the rerun viewer")


def run(args) -> int:
    import os
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    out = Path(args.out)
    if out.suffix != ".rrd":
        raise CLIError(f"-o: {out} must end in .rrd")
    check_outputs_apart(
        [
            ("--correction", args.correction),
            *(("--checkpoint", f) for f in checkpoint_files(args.checkpoint)),
        ],
        [("-o", out)],
    )
    writable_file(out, "-o")
    check_agent_options(args.agent, checkpoint=args.checkpoint, correction=args.correction)
    viewer = None
    if args.spawn:
        viewer = shutil.which("rerun") or shutil.which(
            "rerun", path=os.path.dirname(sys.executable)
        )
        if viewer is None:
            raise CLIError(
                "--spawn: no rerun viewer found (the rerun-sdk package installs "
                f"`rerun`); leave out --spawn and open {out} with it yourself"
            )
    try:
        import rerun  # noqa: F401
    except ImportError:
        raise CLIError("rerun-sdk is not installed: pip install -e '.[viz]'") from None

    proto = protocol_lib.load()
    spec = AgentSpec(args.agent, checkpoint=args.checkpoint, correction=args.correction)
    env = make_environment(args.task, args.airframe, args.agent)
    agent = baselines.make_agent(args.agent, agent_context(proto, spec, args.task, args.airframe))
    title = (
        f"{args.agent} on {args.task} seed {args.seed}"
        f"{'' if args.airframe is None else f' airframe {args.airframe}'}"
    )
    rec = record_episode(env, agent, args.seed, out, title, wind_every=args.wind_every)
    err = rec["radial_error_m"]
    print(
        f"{title}: {rec['outcome']}, radial error "
        f"{'-' if err is None else f'{1000 * err:.1f} mm'}, {rec['steps']} steps; wrote {out}"
    )
    if viewer is not None:
        subprocess.Popen([viewer, str(out)], start_new_session=True)  # noqa: S603
        print(f"opened {out} in {viewer}")
    return 0
