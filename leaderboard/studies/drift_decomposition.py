r"""Where a drift-task landing error comes from: what no agent sees, and the agent's own part.

Flies agents on a ``*_drift`` task through the dm_control environment, 10 episodes per airframe
(seeds ``10 * airframe`` .. ``10 * airframe + 9``, the airframes given), or with ``--protocol``
the current protocol's 100 episodes of the task (its airframes 100-109 and seeds), and splits
each landing's horizontal error at the end of the episode into

* the *residual*: truth minus the belief the agent flew on (for a ``+corr`` agent the belief
  plus its live correction), which no agent can observe, and
* the *controller's own error*: that belief minus the target, what the agent could reduce.

It prints per agent the mean radial error and the mean norms of both parts (mm, each with the
board's percentile-bootstrap 95 % interval over episodes), the count of episodes in which the
firmware never cut the motors (touchdowns before the cut-off, crashes and timeouts) and, for
the first two agents, the paired per-episode difference of their radial errors with its
standard error::

    python -m leaderboard.studies.drift_decomposition land_calm_drift \
        --agents sac+corr,pd_dob+corr --airframes 10 50 [--checkpoint DIR]
    python -m leaderboard.studies.drift_decomposition land_calm_drift \
        --agents oracle,dslpid,sac --protocol

An agent told the truth (the oracle) flies on it, so its residual is what the belief would
have missed along a true path flown almost straight to the target: the error of a landing
perfect in the belief's frame. ``--checkpoint`` is handed to the learned agents (a ``sac``
checkpoint folder, loaded once up front to check it; the others ignore it, and it is refused
when no agent listed loads one). docs/sac.md (rounds 5-7 and "What limits it on the
drift tasks") quotes its figures.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import suite
from baselines import AGENTS, AgentContext, make_agent
from baselines.sac.checkpoint import CheckpointError
from baselines.sac.policy import NumpyPolicy
from leaderboard import protocol as protocol_lib
from leaderboard.runner.episodes import make_environment
from leaderboard.studies import intrinsic
from suite.landing import TARGET_M
from suite.metrics import bootstrap_ci

EPISODES_PER_AIRFRAME = 10


def airframe_seeds(airframe: int) -> range:
    """The task seeds of an airframe's episodes in the drift-task studies:
    ``EPISODES_PER_AIRFRAME * airframe`` onwards.
    """
    first = EPISODES_PER_AIRFRAME * int(airframe)
    return range(first, first + EPISODES_PER_AIRFRAME)


def protocol_seeds(proto, task: str) -> dict[int, list[int]]:
    """The episodes of a drift task of protocol ``proto``: each airframe's task seeds."""
    out: dict[int, list[int]] = {}
    for e in proto.episodes(task):
        out.setdefault(int(e.airframe), []).append(int(e.seed))
    return out


def decompose(
    task: str,
    agent: str,
    airframes,
    checkpoint: str | None = None,
    seeds: dict[int, list[int]] | None = None,
) -> dict:
    """Per-episode radial error (m), the two horizontal parts (m, world frame) and whether the
    firmware cut the motors, of ``agent`` on ``seeds[airframe]`` (by default
    :func:`airframe_seeds`) of each airframe; a ``+corr`` agent calibrates with the protocol's
    default budget, ``checkpoint`` goes to the agent's context and the task gets the arguments
    the agent needs (an oracle's privileged observations).
    """
    radial, residual, own, cut = [], [], [], []
    for af in airframes:
        env = make_environment(task, int(af), agent)  # with an oracle's privileged observations
        ag = make_agent(agent, AgentContext(task=task, airframe=int(af), checkpoint=checkpoint))
        for seed in airframe_seeds(af) if seeds is None else seeds[int(af)]:
            rec = intrinsic.land(env, ag, seed)
            d = intrinsic.final_belief(env, ag) - TARGET_M
            radial.append(rec["radial_error_m"])
            residual.append(rec["belief_error_m"])
            own.append(math.hypot(d[0], d[1]))
            cut.append(bool(env.task.motors_cut))
    return {"radial_m": radial, "residual_m": residual, "own_m": own, "motors_cut": cut}


def _mm(values) -> str:
    """A mean in mm with its percentile-bootstrap 95 % interval (the board's)."""
    lo, hi = bootstrap_ci(np.asarray(values, dtype=float))
    return f"{1e3 * np.mean(values):.2f} [{1e3 * lo:.1f}, {1e3 * hi:.1f}] mm"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("task", help="a *_drift task")
    ap.add_argument("--agents", default="sac+corr,pd_dob+corr", help="comma-separated agents")
    ap.add_argument("--airframes", nargs=2, type=int, default=None, metavar=("FIRST", "END"))
    ap.add_argument(
        "--protocol",
        action="store_true",
        help="the current protocol's episodes of the task instead of --airframes (default 10 20)",
    )
    ap.add_argument("--checkpoint", default=None, help="policy folder for the learned agents")
    args = ap.parse_args(argv)
    tasks = [t for _, t in suite.ALL_TASKS]
    if args.task not in tasks:
        drift = ", ".join(t for t in tasks if t.endswith("_drift"))
        ap.error(f"task: unknown task {args.task!r}; the drift tasks: {drift}")
    if not args.task.endswith("_drift"):
        ap.error(f"task: {args.task!r} is not a drift task")
    agents = [a for a in args.agents.split(",") if a]
    unknown = [a for a in agents if a not in AGENTS]
    if not agents or unknown:
        ap.error(f"--agents: unknown or none: {unknown or args.agents!r}")
    if args.protocol and args.airframes is not None:
        ap.error("--protocol: flies the protocol's airframes; leave out --airframes")
    seeds = None
    if args.protocol:
        proto = protocol_lib.load(protocol_lib.CURRENT)
        try:
            seeds = protocol_seeds(proto, args.task)
        except protocol_lib.ProtocolError as e:
            ap.error(f"task: {e}")
        airframes = list(seeds)
    else:
        first, end = args.airframes or (10, 20)
        if not 0 <= first < end:
            ap.error(f"--airframes: need 0 <= FIRST < END, got {first} {end}")
        airframes = range(first, end)
    if args.checkpoint is not None:
        if not any(AGENTS[a].loads_checkpoint for a in agents):
            learned = ", ".join(a for a, spec in AGENTS.items() if spec.loads_checkpoint)
            ap.error(
                f"--checkpoint: no agent of --agents {args.agents} loads a checkpoint "
                f"(the learned agents: {learned})"
            )
        try:
            NumpyPolicy.load(args.checkpoint)
        except CheckpointError as e:
            ap.error(f"--checkpoint: {e}")
    out = {}
    for a in agents:
        d = out[a] = decompose(args.task, a, airframes, args.checkpoint, seeds)
        early = len(d["motors_cut"]) - sum(d["motors_cut"])
        print(
            f"{a}: radial {_mm(d['radial_m'])} | residual {_mm(d['residual_m'])} | own "
            f"{_mm(d['own_m'])} | no motor cut {early} of {len(d['motors_cut'])}",
            flush=True,
        )
    if len(agents) >= 2:
        diff = np.subtract(out[agents[0]]["radial_m"], out[agents[1]]["radial_m"])
        se = diff.std(ddof=1) / math.sqrt(len(diff))
        print(f"paired {agents[0]} - {agents[1]}: {1e3 * diff.mean():+.2f} +- {1e3 * se:.2f} mm")


if __name__ == "__main__":
    main()
