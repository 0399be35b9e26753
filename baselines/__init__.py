"""Agents for the landing tasks, by name, and the built-in ones registered in one place.

``dslpid`` (:mod:`baselines.dslpid`), ``sac`` (:mod:`baselines.sac`) and the classical
reference ``pd`` (:mod:`baselines.pd`) with its disturbance-observer variant ``pd_dob``
(:mod:`baselines.pd_dob`), and the ``+corr`` twin of each
(:mod:`baselines.correction`): the twins are registered explicitly here. ``oracle``
(:mod:`baselines.oracle`) is told the true state and wind (task argument ``privileged``): an
reference, registered unranked. The registry itself is :mod:`baselines.registry`.
"""

from __future__ import annotations

from baselines import correction, dslpid, oracle, pd, pd_dob, sac
from baselines.dslpid import StraightToTarget
from baselines.registry import (
    AGENTS,
    AgentContext,
    AgentSpec,
    UnknownAgentError,
    agent_info,
    agent_task_kwargs,
    describe,
    is_ranked,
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
    "agent_task_kwargs",
    "describe",
    "is_ranked",
    "make_agent",
    "register",
]

register("dslpid", dslpid.make, dslpid.StraightToTarget.description)
correction.register_corrected("dslpid")
register("sac", sac.make, sac.DESCRIPTION, loads_checkpoint=True)
correction.register_corrected("sac")
register("pd", pd.make, pd.DESCRIPTION)
correction.register_corrected("pd")
register("pd_dob", pd_dob.make, pd_dob.DESCRIPTION)
correction.register_corrected("pd_dob")
register("oracle", oracle.make, oracle.DESCRIPTION, task_kwargs={"privileged": True}, ranked=False)
