"""System identification: close the loop between flight logs and the simulator's model.

:func:`identify` fits the parameter set's declared model to flight logs
(:mod:`suite.flightlog`), measures what it leaves unexplained (per window of samples and over
short open-loop rollouts), ranks a library of candidate effects by how much of the residual
they explain on held-out flights, adds the best ones, and returns a :class:`SysidResult` (the
result document as plain data, and the fitted model); :mod:`suite.sysid.paramset` writes the
identified model as a new parameter set and :mod:`suite.sysid.report` the report.
``crazyland sysid`` runs it all. See ``docs/sysid.md``.
"""

from suite.sysid.data import SysidError
from suite.sysid.trace import CANDIDATES, SysidConfig, SysidResult, identify

__all__ = ["CANDIDATES", "SysidConfig", "SysidError", "SysidResult", "identify"]
