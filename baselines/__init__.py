"""Agents for the landing tasks, by name, and the built-in ones registered in one place.

``dslpid`` (:mod:`baselines.dslpid`) and ``sac`` (:mod:`baselines.sac`), and the ``+corr`` twin
of each (:mod:`baselines.correction`): the twins are registered explicitly here. The registry
itself is :mod:`baselines.registry`.
"""

from __future__ import annotations

from baselines import correction, dslpid, sac
from baselines.dslpid import StraightToTarget
from baselines.registry import (
    AGENTS,
    AgentContext,
    AgentSpec,
    UnknownAgentError,
    agent_info,
    describe,
    make_agent,
    register,
)

__all__ = [
    "AGENTS",
    "AgentContext",
    "AgentSpec",
    "StraightToTarget",
    "UnknownAgentError",
    "agent_info",
    "describe",
    "make_agent",
    "register",
]

register("dslpid", dslpid.make, dslpid.StraightToTarget.description)
correction.register_corrected("dslpid")
register("sac", sac.make, sac.DESCRIPTION)
correction.register_corrected("sac")
