"""Many worlds of one model, stepped together on MuJoCo's thread pool (``mujoco.batch``).

The C plugin is part of the model, and its per-episode data (the vortex table, the steady wind)
and diagnostics live in ``plugin_state``, a part of MuJoCo's integration state: every world of
a batch carries its own wind, and a batch step runs the rotor forces, drag, wind and ground
effect of every substep in C, on ``nthread`` threads, without Python in the loop.
``mujoco.batch`` guarantees that a batch step equals a loop of ``mj_step`` over one MjData per
world, bit for bit, at any thread count; ``tests/test_batch.py`` checks that on this model.

Worlds are set up by writing state rows (``mjSTATE_INTEGRATION``): :func:`state_row` takes one
from a :class:`suite.physics.Physics` after the usual set-up (reset, qpos, controls, wind), so
the same code prepares a single environment and a world of a batch.
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from suite import model as model_lib
from suite.params import ParameterSet

STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


def state_row(physics) -> np.ndarray:
    """The integration state of a Physics (or any object with .model.ptr / .data.ptr)."""
    m, d = physics.model.ptr, physics.data.ptr
    row = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
    mujoco.mj_getState(m, d, row, STATE_SPEC)
    return row


class BatchPhysics:
    """``nworlds`` worlds of a parameter set's model (``variant`` as in :mod:`suite.model`).

    Attributes ``qpos``, ``qvel``, ``act``, ``ctrl``, ``plugin_state``, ``time`` are live
    (nworlds, ...) views of the state rows (writes take effect at the next step); ``ncon`` is
    the number of contacts of each world's last substep.
    """

    def __init__(
        self,
        params: ParameterSet,
        nworlds: int,
        nthread: int = 0,
        variant: str = "full",
        timestep_s: float = 0.002,
    ):
        if nworlds < 1:
            raise ValueError(f"nworlds must be at least 1, got {nworlds}")
        self.params = params
        self.variant = variant
        self.model = model_lib.build_model(params, timestep_s=timestep_s, variant=variant)
        self.batch = mj_batch.Batch(self.model, int(nworlds), nthread=int(nthread))
        self.nworlds = int(nworlds)
        b = self.batch
        self.state = b.state  # (nworlds, nstate) rows
        self.qpos, self.qvel, self.ctrl = b.bind("qpos"), b.bind("qvel"), b.bind("ctrl")
        self.time = b.bind("time")
        self.act = b.bind("act") if self.model.na else None
        self.plugin_state = b.bind("plugin_state") if self.model.nplugin else None
        self.ncon = b.bind("ncon")

    @property
    def nthread(self) -> int:
        return self.batch.nthread

    def set_rows(self, ids, rows) -> None:
        """Load integration-state rows into worlds ``ids``."""
        self.state[np.asarray(ids)] = rows

    def step(self, nstep: int = 1, ids=None) -> None:
        """Advance worlds (all, or ``ids``) by ``nstep`` substeps."""
        self.batch.step(ids=ids, nstep=int(nstep))

    def status(self) -> np.ndarray:
        """Per world, nonzero when its last call raised an error."""
        return np.asarray(self.batch.status)

    def warning_counts(self, warnings) -> np.ndarray:
        """(nworlds,) sum of the counters of the given mjtWarning values (mjWarningStat is
        (lastinfo, number) per warning)."""
        w = self.batch.warning
        return w[:, [int(k) for k in warnings], 1].sum(axis=1)
