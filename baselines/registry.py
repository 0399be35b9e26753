"""The agent registry: agents by name.

An agent has ``reset(observation)`` and ``act(observation) -> action``; observations are the
task's dicts (single (k,) arrays, or batches (n, k)), actions the position difference (m).

Agents are registered with :func:`register` (name, factory, description); a factory takes an
:class:`AgentContext` (what the command line or a benchmark run knows: the task, the airframe,
a checkpoint, an error-model file, a seed) and returns a fresh agent. The built-in agents are
registered in :mod:`baselines` (its ``__init__``), in one place.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class AgentContext:
    """What an agent factory may use: the task, the airframe, a checkpoint, an error-model
    file, a seed and agent-specific options."""

    task: str | None = None
    airframe: int | None = None
    checkpoint: str | None = None
    correction: str | None = None
    seed: int = 0
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class AgentSpec:
    """A registered agent: its name, factory and description."""

    name: str
    factory: Callable[[AgentContext], object]
    description: str
    #: what a result file records about the agent in a context, beyond its name (optional)
    info: Callable[[AgentContext], dict] | None = None


AGENTS: dict[str, AgentSpec] = {}


def register(
    name: str,
    factory: Callable[[AgentContext], object],
    description: str,
    info: Callable[[AgentContext], dict] | None = None,
) -> None:
    """Registers an agent under ``name``; a name is registered once."""
    if name in AGENTS:
        raise ValueError(f"agent {name!r} is registered twice")
    AGENTS[name] = AgentSpec(name, factory, description, info)


class UnknownAgentError(ValueError):
    """An unknown agent name; the message lists the valid ones."""


def make_agent(name: str, context: AgentContext | None = None):
    """A fresh agent ``name`` built for ``context``."""
    if name not in AGENTS:
        raise UnknownAgentError(f"unknown agent {name!r}; valid: {', '.join(AGENTS)}")
    return AGENTS[name].factory(context or AgentContext())


def agent_info(name: str, context: AgentContext | None = None) -> dict:
    """What a result records about agent ``name`` in ``context`` (e.g. a +corr agent's error
    model); empty for most agents."""
    if name not in AGENTS:
        raise UnknownAgentError(f"unknown agent {name!r}; valid: {', '.join(AGENTS)}")
    spec = AGENTS[name]
    return dict(spec.info(context or AgentContext())) if spec.info is not None else {}


def describe(name: str) -> str:
    """The registered one-line description of agent ``name``."""
    return AGENTS[name].description
