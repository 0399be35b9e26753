"""The agent registry: agents by name.

An agent has ``reset(observation)`` and ``act(observation) -> action``; observations are the
task's dicts (single (k,) arrays, or batches (n, k)), actions the position difference (m).

Agents are registered with :func:`register` (name, factory, description; optionally the task
arguments the agent needs, e.g. ``{"privileged": True}`` for an oracle told the truth, and
whether it may be ranked: an agent that needs privileged observations never is); a factory takes an
:class:`AgentContext` (what the command line or a benchmark run knows: the task, the airframe,
a checkpoint, an error-model file, a seed) and returns a fresh agent. The built-in agents are
registered in :mod:`baselines` (its ``__init__``), in one place.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from suite.landing import LandingConfig


@dataclass(frozen=True)
class AgentContext:
    """What an agent factory may use.

    The task, the airframe, a checkpoint, an error-model file, a seed, agent-specific options
    and the task's configuration (``landing``, a :class:`suite.landing.LandingConfig`: its
    parameter set and control rate; None: the landing tasks' defaults).
    """

    task: str | None = None
    airframe: int | None = None
    checkpoint: str | None = None
    correction: str | None = None
    seed: int = 0
    options: dict[str, Any] = field(default_factory=dict)
    landing: LandingConfig | None = None

    def landing_config(self) -> LandingConfig:
        """The task's configuration (the landing tasks' defaults when none is given)."""
        return self.landing if self.landing is not None else LandingConfig()


@dataclass(frozen=True)
class AgentSpec:
    """A registered agent: its name, factory and description."""

    name: str
    factory: Callable[[AgentContext], object]
    description: str
    #: what a result file records about the agent in a context, beyond its name (optional)
    info: Callable[[AgentContext], dict] | None = None
    #: task arguments the agent needs (e.g. ``{"privileged": True}``: the true state and wind)
    task_kwargs: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    #: whether the leaderboard may rank it (False: a reference shown apart, e.g. an oracle)
    ranked: bool = True
    #: whether its factory loads ``AgentContext.checkpoint`` (a learned agent's policy)
    loads_checkpoint: bool = False


AGENTS: dict[str, AgentSpec] = {}


def register(
    name: str,
    factory: Callable[[AgentContext], object],
    description: str,
    info: Callable[[AgentContext], dict] | None = None,
    task_kwargs: Mapping[str, Any] | None = None,
    ranked: bool | None = None,
    loads_checkpoint: bool = False,
) -> None:
    """Registers an agent under ``name``; a name is registered once.

    An agent with privileged task arguments is unranked unless ``ranked`` says otherwise.
    """
    if name in AGENTS:
        raise ValueError(f"agent {name!r} is registered twice")
    kwargs = MappingProxyType(dict(task_kwargs or {}))
    if ranked is None:
        ranked = not kwargs.get("privileged", False)
    AGENTS[name] = AgentSpec(
        name, factory, description, info, kwargs, bool(ranked), bool(loads_checkpoint)
    )


class UnknownAgentError(ValueError):
    """An unknown agent name; the message lists the valid ones."""


def make_agent(name: str, context: AgentContext | None = None):
    """A fresh agent ``name`` built for ``context``."""
    if name not in AGENTS:
        raise UnknownAgentError(f"unknown agent {name!r}; valid: {', '.join(AGENTS)}")
    return AGENTS[name].factory(context or AgentContext())


def agent_info(name: str, context: AgentContext | None = None) -> dict:
    """What a result records about agent ``name`` in ``context``.

    For example a +corr agent's error model; empty for most agents.
    """
    if name not in AGENTS:
        raise UnknownAgentError(f"unknown agent {name!r}; valid: {', '.join(AGENTS)}")
    spec = AGENTS[name]
    return dict(spec.info(context or AgentContext())) if spec.info is not None else {}


def agent_task_kwargs(name: str) -> dict[str, Any]:
    """The task arguments agent ``name`` needs; unknown names need none.

    Empty for an agent that flies on what the drone believes.
    """
    spec = AGENTS.get(name)
    return dict(spec.task_kwargs) if spec is not None else {}


def is_ranked(name: str) -> bool:
    """Whether agent ``name`` may be ranked; a name not registered here is ranked.

    Every agent is, but the registered unranked ones (oracles told privileged information).
    """
    spec = AGENTS.get(name)
    return True if spec is None else spec.ranked


def describe(name: str) -> str:
    """The registered one-line description of agent ``name``."""
    return AGENTS[name].description
