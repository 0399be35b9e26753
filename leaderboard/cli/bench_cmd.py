"""crazyland bench: every built-in agent on the whole protocol (the README's main job).

Reads the protocol (``leaderboard/protocol/crazyland-v1.json``), evaluates every built-in
agent it names and the reference agents (:attr:`leaderboard.protocol.Protocol.bench_agents`:
``pd``, ``pd_dob``, their ``+corr`` twins and the unranked ``oracle``) on every episode of
every task (one progress bar over the whole run), writes
``results/<agent>.json`` (status ``verified``: produced here), one rerun replay per agent
(``replays/<agent>.rrd``, the protocol's replay episode) and regenerates ``README.md`` and
``index.html`` of a leaderboard folder, under its file lock: ``bench-results/`` (untracked) by
default, the project's committed ``leaderboard/`` with ``--update-board``, or ``--out DIR``
(new, empty or a board: a README.md or index.html crazyland did not write is refused before
the run, :meth:`leaderboard.board.Board.check_pages`).

A protocol task or built-in agent that is not registered here is an error that names it, never
a silent skip. ``--quick`` and ``--tasks`` make partial runs: they are marked so and never go
into the project's leaderboard. A file that cannot be written (a full disk) ends the command
with exit code 2 and leaves no temporary file.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import baselines
from leaderboard import protocol as protocol_lib
from leaderboard import results
from leaderboard.board import DEFAULT_ROOT, PAGES, Board, LockTimeoutError
from leaderboard.cli.common import (
    CLIError,
    backend_options,
    check_outputs_apart,
    fmt_m,
    table,
    writable_folder,
)
from leaderboard.render.pages import ranked, split_rankable
from leaderboard.runner import episodes as runner
from leaderboard.runner.episodes import AgentSpec, agent_context, make_environment, run_episodes
from suite.progress import Progress

NAME = "bench"
HELP = "evaluate every built-in agent on the whole benchmark protocol; rebuild the leaderboard"

DEFAULT_OUT = "bench-results"


def add_arguments(p) -> None:
    from leaderboard.cli.common import add_backend_arguments

    p.add_argument(
        "--agents",
        default=None,
        help="comma-separated agents (default: the protocol's built-in agents and the reference "
        "agents pd, pd+corr, pd_dob, pd_dob+corr, oracle)",
    )
    p.add_argument(
        "--tasks",
        default=None,
        help="comma-separated protocol tasks (default: all; a subset is a partial run)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="a small run: the protocol's quick episodes (partial, under a minute)",
    )
    p.add_argument(
        "--out",
        default=None,
        help=f"leaderboard folder to write (default: {DEFAULT_OUT}/, untracked)",
    )
    p.add_argument(
        "--update-board",
        action="store_true",
        help="write the project's committed leaderboard/ (a full run only)",
    )
    p.add_argument(
        "--protocol",
        default=None,
        help="protocol name or JSON path (default: the current, crazyland-v1)",
    )
    p.add_argument("--no-replay", action="store_true", help="write no rerun replays")
    p.add_argument(
        "--pages",
        action="store_true",
        help="evaluate nothing: only regenerate README.md and index.html from the results files",
    )
    add_backend_arguments(p, "vector")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _split(text: str | None, flag: str) -> list[str] | None:
    """The names of a comma-separated option ``flag`` (None when not given)."""
    if text is None:
        return None
    items = [t.strip() for t in text.split(",") if t.strip()]
    if not items:
        raise CLIError(f"{flag} {text!r}: an empty list was given; name at least one")
    return items


def _not_written(e: OSError) -> str:
    """One line for a failed write: the file and the system's reason."""
    where = f"{e.filename}: " if e.filename else ""
    return f"{where}not written: {e.strerror or e}"


def _replay_ok() -> bool:
    try:
        import rerun  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass
class _Plan:
    """What a bench run flies and where it writes, checked before anything runs."""

    proto: protocol_lib.Protocol
    tasks: list[str]
    agents: list[str]
    partial: bool
    out: Path
    board: Board
    spread: dict
    replay: bool
    episodes: list = field(default_factory=list)


def _check_names(args, proto) -> tuple[list[str], list[str]]:
    """The tasks and agents of the run, each checked against the protocol and the registry."""
    tasks = _split(args.tasks, "--tasks") or list(proto.task_names)
    for t in tasks:
        if t not in proto.task_names:
            raise CLIError(
                f"--tasks: {t!r} is not a task of protocol {proto.name}; its tasks: "
                f"{', '.join(proto.task_names)}"
            )
    agents = _split(args.agents, "--agents") or list(proto.bench_agents)
    try:
        if not args.agents:
            proto.check_agents(agents)  # every built-in agent of the protocol, loudly
    except protocol_lib.ProtocolError as e:
        raise CLIError(str(e)) from None
    for a in agents:
        if a not in baselines.AGENTS:
            raise CLIError(
                f"--agents: unknown agent {a!r}; registered: {', '.join(baselines.AGENTS)}"
            )
    return tasks, agents


def _plan(args) -> _Plan:
    """Checks every argument and the output folder; builds each agent once."""
    spread = backend_options(args)
    if args.address and args.backend != "ray":
        raise CLIError("--address needs --backend ray")
    try:
        proto = protocol_lib.load(args.protocol or protocol_lib.CURRENT)
    except protocol_lib.ProtocolError as e:
        raise CLIError(str(e)) from None
    tasks, agents = _check_names(args, proto)
    partial = args.quick or set(tasks) != set(proto.task_names)
    if args.update_board and args.out:
        raise CLIError("--update-board writes the project's leaderboard/; leave out --out")
    out = DEFAULT_ROOT if args.update_board else Path(args.out or DEFAULT_OUT)
    if partial and out.resolve() == DEFAULT_ROOT.resolve():
        raise CLIError(
            "a partial run (--quick or --tasks) cannot be written into the "
            f"leaderboard ({DEFAULT_ROOT}); pick another --out"
        )
    flag = "--out" if args.out else "the board"
    writable_folder(out, flag)
    board = Board(out, proto)
    check_outputs_apart(
        [
            (
                "--protocol",
                args.protocol if args.protocol and Path(args.protocol).is_file() else None,
            )
        ],
        [(flag, out), *((flag, out / p) for p in PAGES), (flag, board.results_dir)]
        + [(flag, board.path_for(a)) for a in agents],
    )
    board.check_pages()  # README.md / index.html of another kind are never replaced
    plan = _Plan(proto, tasks, agents, partial, out, board, spread, not args.no_replay)
    if args.pages:
        return plan
    try:
        proto.check_tasks(tasks)
    except protocol_lib.ProtocolError as e:
        raise CLIError(str(e)) from None
    plan.episodes = proto.all_episodes(tasks, quick=args.quick)
    first = plan.episodes[0]
    for name in agents:  # fail before the run, not after the other agents' minutes
        try:
            baselines.make_agent(
                name, agent_context(proto, AgentSpec(name), first.task, first.airframe)
            )
        except (ValueError, OSError) as e:
            raise CLIError(f"agent {name!r} cannot be built: {e}") from None
    if plan.replay and not _replay_ok():
        raise CLIError("rerun-sdk is not installed (pip install -e '.[viz]'), or pass --no-replay")
    return plan


def _replay(plan: _Plan, name: str, records: list[dict], bar) -> dict:
    """Records agent ``name``'s replay episode and checks it reproduces its evaluated record."""
    from leaderboard.replay import record_episode

    proto = plan.proto
    ep = proto.replay_episode(plan.tasks)
    env = make_environment(ep.task, ep.airframe, name)
    spec = AgentSpec(name)
    agent = baselines.make_agent(name, agent_context(proto, spec, ep.task, ep.airframe))
    title = (
        f"{name} on {ep.task} seed {ep.seed}"
        f"{'' if ep.airframe is None else f' airframe {ep.airframe}'}"
    )
    try:
        rec = record_episode(env, agent, ep.seed, plan.board.replays_dir / f"{name}.rrd", title)
    except OSError as e:
        raise CLIError(_not_written(e)) from None
    same = [
        r
        for r in records
        if (r["task"], r["seed"], r["airframe"]) == (ep.task, ep.seed, ep.airframe)
    ]
    if same and runner.record(ep.task, ep.airframe, rec) != same[0]:  # determinism, live
        raise RuntimeError(
            f"the replay of {title} did not reproduce its evaluated "
            "record: the evaluation is not deterministic"
        )
    bar.update(note=f"{name}: replay {ep.task} seed {ep.seed}")
    return {
        "file": f"replays/{name}.rrd",
        "task": ep.task,
        "seed": ep.seed,
        "airframe": ep.airframe,
        "radial_error_m": rec["radial_error_m"],
    }


def _evaluate(plan: _Plan, name: str, bar, quick: bool) -> dict:
    """Agent ``name`` on every episode of the plan: its results document."""

    def on_chunk(chunk, recs):
        errs = [r["radial_error_m"] for r in recs if r["radial_error_m"] is not None]
        mean = f"{1000 * sum(errs) / len(errs):.0f} mm" if errs else "-"
        bar.update(len(recs), note=f"{name} {chunk.task}: mean {mean}")

    records = run_episodes(
        plan.proto, AgentSpec(name), plan.episodes, on_chunk=on_chunk, **plan.spread
    )
    info = {"name": name, "description": baselines.describe(name), "source": "builtin"}
    doc = results.build(plan.proto, info, records, plan.tasks, quick=quick)
    doc["leaderboard"] = {"status": "verified", "how": "crazyland bench (run here)"}
    if plan.replay:
        doc["leaderboard"]["replay"] = _replay(plan, name, records, bar)
    return doc


def _write(board: Board, docs: list[dict]) -> None:
    """Writes the results files and rebuilds the pages, under the board's lock."""
    try:
        with board.lock():
            board.rebuild(*docs)
    except LockTimeoutError as e:
        raise CLIError(f"results not written: {e}") from None
    except OSError as e:
        raise CLIError(_not_written(e)) from None


def _summary(docs: list[dict], wall: dict[str, float]) -> str:
    """The ranking table printed at the end (unranked agents last)."""
    rows = []
    ranked_docs, refs = split_rankable(ranked(docs))
    for d in ranked_docs + refs:
        a = d["aggregate"]
        lo, hi = a["iqm_radial_error_ci95_m"]
        rows.append(
            [
                d["agent"]["name"] + ("" if d in ranked_docs else " (unranked)"),
                str(a["episodes"]),
                f"{fmt_m(a['iqm_radial_error_m'])} [{fmt_m(lo)}, {fmt_m(hi)}]",
                fmt_m(a["mean_radial_error_m"]),
                f"{100 * a['success_rate']:.0f} %",
                f"{wall[d['agent']['name']]:.1f} s",
            ]
        )
    return table(
        rows, ["agent", "episodes", "IQM radial error [95 % CI]", "mean", "landed", "wall"]
    )


def run(args) -> int:
    t_start = time.perf_counter()
    plan = _plan(args)
    out = plan.out
    if args.pages:
        try:
            with plan.board.lock():
                plan.board.rebuild()
        except LockTimeoutError as e:
            raise CLIError(str(e)) from None
        except OSError as e:
            raise CLIError(_not_written(e)) from None
        print(f"rebuilt {out / 'README.md'} and {out / 'index.html'}")
        return 0
    total = len(plan.agents) * (len(plan.episodes) + (1 if plan.replay else 0))
    bar = Progress(
        total, f"bench {plan.proto.name}{' quick' if args.quick else ''}", enabled=not args.quiet
    )
    docs, wall = [], {}
    for name in plan.agents:
        t0 = time.perf_counter()
        docs.append(_evaluate(plan, name, bar, args.quick))
        wall[name] = time.perf_counter() - t0
    bar.close()
    _write(plan.board, docs)
    print(_summary(docs, wall))
    kind = "quick run" if args.quick else ("partial run" if plan.partial else "full protocol")
    print(
        f"{kind} {plan.proto.name}: {len(plan.agents)} agents x {len(plan.tasks)} tasks, "
        f"{len(plan.episodes)} episodes per agent; wrote {out / 'results'}/, {out / 'README.md'}, "
        f"{out / 'index.html'}{', ' + str(out / 'replays') + '/' if plan.replay else ''} in "
        f"{time.perf_counter() - t_start:.1f} s"
    )
    return 0
