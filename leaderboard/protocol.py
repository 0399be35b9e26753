"""The benchmark protocol: one versioned data file that says what every agent is evaluated on.

``leaderboard/protocol/<name>.json`` (the current one is :data:`CURRENT`, ``crazyland-v1``)
fixes the tasks (each pinned to its task version), the evaluation seeds, the airframes of the
drift tasks, the calibration budget of the correcting agents, the score and its bootstrap, the
plausible range of every per-episode metric and the verification sample size. The code reads
everything from the file; nothing about the protocol is written in code. Changing the file
makes a new protocol (bump ``name`` and ``version``): results carry the protocol's name and the
sha256 of its bytes, and results of two protocols are never put in one table.

The episodes of a task (:meth:`Protocol.episodes`): episode ``i`` (0-based) has task seed
``seeds.first + i``; on a drift task it flies airframe
``drift.airframes[i // drift.episodes_per_airframe]``, on the others no airframe (``None``).
The same index is the same start point and vortex draw on every task, so the tasks pair up.

The reference agents of a shipped protocol (:data:`REFERENCE_AGENTS`; for crazyland-v1 the
classical reference ``pd``, its disturbance-observer variant ``pd_dob``, their ``+corr`` twins and
the unranked ``oracle``) are benched beside
the file's agents on the same episodes with the same score (:attr:`Protocol.bench_agents`):
they add rows to the board, not a new protocol, so the file, its sha256 and every result made
under it stay as they are (docs/benchmark.md, "Reference agents").
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

PROTOCOL_DIR = Path(__file__).resolve().parent / "protocol"
CURRENT = "crazyland-v1"

#: per shipped protocol (by name), the built-in reference agents benched on its episodes beside
#: the agents its file lists (they change no episode, score or result of the file's agents)
REFERENCE_AGENTS: dict[str, tuple[str, ...]] = {
    "crazyland-v1": ("pd", "pd+corr", "pd_dob", "pd_dob+corr", "oracle")
}


class ProtocolError(ValueError):
    """A protocol file that is malformed, or that does not match the registered tasks/agents."""


@dataclass(frozen=True)
class Episode:
    """One evaluation episode: what fixes its result (with the agent)."""

    task: str
    seed: int
    airframe: int | None
    index: int  # position within its task (0-based)


@dataclass(frozen=True)
class TaskSpec:
    task: str
    version: str
    w_max_per_s: float
    drift: bool


@dataclass(frozen=True)
class Protocol:
    name: str
    version: int
    raw: dict[str, Any]
    sha256: str
    path: str

    # ---- what the file says ----
    @property
    def tasks(self) -> tuple[TaskSpec, ...]:
        return tuple(
            TaskSpec(t["task"], t["version"], float(t["w_max_per_s"]), bool(t["drift"]))
            for t in self.raw["tasks"]
        )

    @property
    def task_names(self) -> tuple[str, ...]:
        return tuple(t.task for t in self.tasks)

    def task(self, name: str) -> TaskSpec:
        for t in self.tasks:
            if t.task == name:
                return t
        raise ProtocolError(
            f"protocol {self.name} has no task {name!r}; its tasks: {', '.join(self.task_names)}"
        )

    @property
    def agents(self) -> tuple[str, ...]:
        return tuple(self.raw["agents"])

    @property
    def bench_agents(self) -> tuple[str, ...]:
        """What ``crazyland bench`` runs: the file's agents, then the protocol's reference
        agents (:data:`REFERENCE_AGENTS`; none for a protocol not shipped here).
        """
        refs = REFERENCE_AGENTS.get(self.name, ())
        return self.agents + tuple(a for a in refs if a not in self.agents)

    @property
    def episodes_per_task(self) -> int:
        return int(self.raw["seeds"]["count"])

    @property
    def airframes(self) -> tuple[int, ...]:
        return tuple(int(a) for a in self.raw["drift"]["airframes"])

    @property
    def episodes_per_airframe(self) -> int:
        return int(self.raw["drift"]["episodes_per_airframe"])

    @property
    def calibration_flights(self) -> int:
        return int(self.raw["calibration"]["flights_per_airframe"])

    @property
    def limits(self) -> dict[str, tuple[float, float]]:
        return {k: (float(v[0]), float(v[1])) for k, v in self.raw["limits"].items()}

    @property
    def max_radial_error_m(self) -> float:
        return float(self.raw["score"]["max_radial_error_m"])

    @property
    def bootstrap(self) -> dict[str, Any]:
        return dict(self.raw["bootstrap"])

    @property
    def verification(self) -> dict[str, Any]:
        return dict(self.raw["verification"])

    @property
    def quick_episodes_per_task(self) -> int:
        return int(self.raw["quick"]["episodes_per_task"])

    # ---- the episodes ----
    def episodes(self, task: str, quick: bool = False) -> list[Episode]:
        """The evaluation episodes of ``task`` (all of them, or the quick subset)."""
        spec = self.task(task)
        first = int(self.raw["seeds"]["first"])
        indices = list(range(self.episodes_per_task))
        if quick:
            k = self.quick_episodes_per_task
            if spec.drift:  # the first episode of each of the first k airframes
                indices = [j * self.episodes_per_airframe for j in range(k)]
            else:
                indices = indices[:k]
        out = []
        for i in indices:
            airframe = self.airframes[i // self.episodes_per_airframe] if spec.drift else None
            out.append(Episode(task, first + i, airframe, i))
        return out

    def all_episodes(self, tasks=None, quick: bool = False) -> list[Episode]:
        return [e for t in (tasks or self.task_names) for e in self.episodes(t, quick)]

    def replay_episode(self, tasks=None) -> Episode:
        """The episode every agent's replay shows: the protocol's, or the first selected task's."""
        tasks = list(tasks or self.task_names)
        task = self.raw["replay"]["task"]
        if task not in tasks:
            task = tasks[0]
        eps = self.episodes(task)
        return eps[min(int(self.raw["replay"]["episode"]), len(eps) - 1)]

    def summary(self) -> dict[str, Any]:
        """What a results file records about the protocol it follows."""
        return {"name": self.name, "version": self.version, "sha256": self.sha256}

    # ---- against what is registered here ----
    def check_tasks(self, tasks=None) -> None:
        """Raise :class:`ProtocolError` naming every selected task that is not registered, or
        whose registered version differs from the one the protocol pins.
        """
        import suite
        from suite import crazyflie

        registered = {t for _, t in suite.ALL_TASKS}
        selected = list(tasks or self.task_names)
        missing = [t for t in selected if t not in registered]
        if missing:
            raise ProtocolError(
                f"protocol {self.name} names task(s) that are not registered: "
                f"{', '.join(missing)} (registered: {', '.join(sorted(registered))})"
            )
        for t in selected:
            if crazyflie.task_version(t) != self.task(t).version:
                raise ProtocolError(
                    f"protocol {self.name} pins {self.task(t).version} but the registered task is "
                    f"{crazyflie.task_version(t)}: a changed task needs a new protocol version"
                )

    def check_agents(self, agents=None) -> None:
        """Raise :class:`ProtocolError` naming every built-in agent of the protocol that is not
        registered.
        """
        import baselines

        selected = list(agents or self.agents)
        missing = [a for a in selected if a not in baselines.AGENTS]
        if missing:
            raise ProtocolError(
                f"protocol {self.name} names built-in agent(s) that are not registered: "
                f"{', '.join(missing)} (registered: {', '.join(baselines.AGENTS)})"
            )


_REQUIRED = {
    "name": str,
    "version": int,
    "domain": str,
    "results_format": str,
    "agents": list,
    "seeds": dict,
    "drift": dict,
    "calibration": dict,
    "tasks": list,
    "score": dict,
    "bootstrap": dict,
    "limits": dict,
    "verification": dict,
    "replay": dict,
    "quick": dict,
}


def _check(raw: Any, where: str) -> None:
    if not isinstance(raw, dict):
        raise ProtocolError(f"{where}: the protocol must be a JSON object")
    for key, typ in _REQUIRED.items():
        if key not in raw:
            raise ProtocolError(f"{where}: missing field {key!r}")
        if not isinstance(raw[key], typ) or isinstance(raw[key], bool):
            raise ProtocolError(f"{where}: field {key!r} must be a {typ.__name__}")
    if not raw["tasks"]:
        raise ProtocolError(f"{where}: field 'tasks' is empty")
    names = []
    for i, t in enumerate(raw["tasks"]):
        for k in ("task", "version", "w_max_per_s", "drift"):
            if not isinstance(t, dict) or k not in t:
                raise ProtocolError(f"{where}: tasks[{i}] lacks {k!r}")
        names.append(t["task"])
    if len(set(names)) != len(names):
        raise ProtocolError(f"{where}: a task is listed twice in 'tasks'")
    n = raw["seeds"].get("count")
    per = raw["drift"].get("episodes_per_airframe")
    frames = raw["drift"].get("airframes")
    if not isinstance(n, int) or n < 1:
        raise ProtocolError(f"{where}: seeds.count must be a whole number >= 1")
    if (
        not isinstance(per, int)
        or per < 1
        or not isinstance(frames, list)
        or len(frames) * per != n
    ):
        raise ProtocolError(
            f"{where}: drift.airframes x drift.episodes_per_airframe must equal seeds.count"
        )
    if len(set(frames)) != len(frames):
        raise ProtocolError(f"{where}: an airframe is listed twice in drift.airframes")


def resolve(name_or_path: str | Path) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".json" or p.exists():
        return p
    return PROTOCOL_DIR / f"{name_or_path}.json"


def available() -> list[str]:
    return sorted(p.stem for p in PROTOCOL_DIR.glob("*.json"))


def load(name_or_path: str | Path = CURRENT) -> Protocol:
    """Read and check a protocol file (a name under leaderboard/protocol/, or a path)."""
    path = resolve(name_or_path)
    if not path.is_file():
        raise ProtocolError(
            f"unknown protocol {str(name_or_path)!r}: no file {path}; shipped: "
            f"{', '.join(available())}"
        )
    data = path.read_bytes()
    try:
        raw = json.loads(data)
    except json.JSONDecodeError as e:
        raise ProtocolError(f"{path}: not valid JSON ({e})") from None
    _check(raw, str(path))
    return Protocol(
        raw["name"], int(raw["version"]), raw, hashlib.sha256(data).hexdigest(), str(path)
    )
