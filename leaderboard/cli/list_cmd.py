"""crazyland list: the tasks (with wind intensity and version) and the agents."""

from __future__ import annotations

import json

NAME = "list"
HELP = "list the tasks (wind intensity, version) and the agents"


def add_arguments(p) -> None:
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def catalogue() -> dict:
    import baselines
    import suite
    from suite import crazyflie, params

    tasks = []
    for domain, name in suite.ALL_TASKS:
        w_max, _ = crazyflie.TASKS[name]
        tasks.append(
            {
                "domain": domain,
                "task": name,
                "version": crazyflie.task_version(name),
                "w_max_per_s": w_max,
                "benchmarking": (domain, name) in suite.BENCHMARKING,
            }
        )
    agents = [
        {
            "agent": n,
            "description": s.description,
            "ranked": s.ranked,
            "task_kwargs": dict(s.task_kwargs),
        }
        for n, s in baselines.AGENTS.items()
    ]
    return {"tasks": tasks, "agents": agents, "parameter_sets": params.available()}


def run(args) -> int:
    from leaderboard.cli.common import table

    cat = catalogue()
    if args.json:
        print(json.dumps(cat, indent=2, sort_keys=True))
        return 0
    print(
        table(
            [
                [
                    t["task"],
                    t["version"],
                    f"{t['w_max_per_s']:.1f}",
                    "yes" if t["benchmarking"] else "no",
                ]
                for t in cat["tasks"]
            ],
            ["task", "version", "w_max (1/s)", "benchmark"],
        )
    )
    print()
    print(
        table(
            [
                [a["agent"], "yes" if a["ranked"] else "no (privileged)", a["description"]]
                for a in cat["agents"]
            ],
            ["agent", "ranked", "description"],
        )
    )
    print()
    print("parameter sets: " + ", ".join(cat["parameter_sets"]))
    return 0
