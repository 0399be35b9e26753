r"""Where a drift-task landing error comes from: what no agent sees, and the agent's own part.

Flies agents on a ``*_drift`` task, 10 episodes per airframe (seeds ``10 * airframe`` ..
``10 * airframe + 9``, the airframes given; the protocol's are 100-109), through the dm_control
environment, and splits each landing's horizontal error at the end of the episode into

* the *residual*: truth minus the belief the agent flew on (for a ``+corr`` agent the belief
  plus its live correction), which no agent can observe, and
* the *controller's own error*: that belief minus the target, what the agent could reduce.

It prints per agent the mean radial error (mm), the mean norms of both parts, the count of
episodes in which the firmware never cut the motors (touchdowns before the cut-off, crashes and
timeouts) and, for the first two agents, the
paired per-episode difference of their radial errors with its standard error::

    python -m leaderboard.studies.drift_decomposition land_calm_drift \
        --agents sac+corr,pd_dob+corr --airframes 10 50 [--checkpoint DIR]

``--checkpoint`` is handed to the learned agents (a ``sac`` checkpoint folder; the others
ignore it). docs/sac.md (rounds 5-7) quotes its figures.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import suite
from baselines import AGENTS, AgentContext, make_agent
from baselines.sac.checkpoint import CheckpointError, resolve
from leaderboard.studies import intrinsic
from suite.landing import TARGET_M

EPISODES_PER_AIRFRAME = 10


def airframe_seeds(airframe: int) -> range:
    """The task seeds of an airframe's episodes in the drift-task studies:
    ``EPISODES_PER_AIRFRAME * airframe`` onwards.
    """
    first = EPISODES_PER_AIRFRAME * int(airframe)
    return range(first, first + EPISODES_PER_AIRFRAME)


def decompose(task: str, agent: str, airframes, checkpoint: str | None = None) -> dict:
    """Per-episode radial error (m), the two horizontal parts (m, world frame) and whether the
    firmware cut the motors, of ``agent`` (a ``+corr`` agent calibrates with the protocol's
    default budget; ``checkpoint`` goes to the agent's context).
    """
    radial, residual, own, cut = [], [], [], []
    for af in airframes:
        env = suite.load("crazyflie", task, task_kwargs={"airframe": int(af)})
        ag = make_agent(agent, AgentContext(task=task, airframe=int(af), checkpoint=checkpoint))
        for seed in airframe_seeds(af):
            rec = intrinsic.land(env, ag, seed)
            d = intrinsic.final_belief(env, ag) - TARGET_M
            radial.append(rec["radial_error_m"])
            residual.append(rec["belief_error_m"])
            own.append(math.hypot(d[0], d[1]))
            cut.append(bool(env.task.motors_cut))
    return {"radial_m": radial, "residual_m": residual, "own_m": own, "motors_cut": cut}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("task", help="a *_drift task")
    ap.add_argument("--agents", default="sac+corr,pd_dob+corr", help="comma-separated agents")
    ap.add_argument("--airframes", nargs=2, type=int, default=(10, 20), metavar=("FIRST", "END"))
    ap.add_argument("--checkpoint", default=None, help="policy folder for the learned agents")
    args = ap.parse_args(argv)
    if not args.task.endswith("_drift"):
        ap.error(f"task: {args.task!r} is not a drift task")
    agents = [a for a in args.agents.split(",") if a]
    unknown = [a for a in agents if a not in AGENTS]
    if not agents or unknown:
        ap.error(f"--agents: unknown or none: {unknown or args.agents!r}")
    first, end = args.airframes
    if not 0 <= first < end:
        ap.error(f"--airframes: need 0 <= FIRST < END, got {first} {end}")
    if args.checkpoint is not None:
        try:
            resolve(args.checkpoint)
        except CheckpointError as e:
            ap.error(f"--checkpoint: {e}")
    airframes = range(first, end)
    out = {}
    for a in agents:
        d = out[a] = decompose(args.task, a, airframes, args.checkpoint)
        early = len(d["motors_cut"]) - sum(d["motors_cut"])
        print(
            f"{a}: radial {1e3 * np.mean(d['radial_m']):.2f} mm | residual "
            f"{1e3 * np.mean(d['residual_m']):.2f} mm | own {1e3 * np.mean(d['own_m']):.2f} mm"
            f" | no motor cut {early} of {len(d['motors_cut'])}",
            flush=True,
        )
    if len(agents) >= 2:
        diff = np.subtract(out[agents[0]]["radial_m"], out[agents[1]]["radial_m"])
        se = diff.std(ddof=1) / math.sqrt(len(diff))
        print(f"paired {agents[0]} - {agents[1]}: {1e3 * diff.mean():+.2f} +- {1e3 * se:.2f} mm")


if __name__ == "__main__":
    main()
