r"""The fixed batched workload behind the instruction counts per substep in docs/design.md.

64 worlds of :class:`suite.batched.batch.BatchPhysics` on one thread, in free flight at hover
in extreme vortices (the state of :func:`leaderboard.perf.batch_rates`), stepped 1 substep, set
back, then 4 x 50 + 1 substeps: 64 x 202 = 12,928 calls of ``mj_step``. Under callgrind the
count is deterministic, so two builds or two models compare exactly::

    valgrind --tool=callgrind --collect-atstart=no --toggle-collect=mj_step \
        --callgrind-out-file=OUT python -m leaderboard.studies.batch_callgrind full2
    callgrind_annotate --inclusive=yes OUT   # mj_step's inclusive count / 12,928

``KIND`` is ``full`` (model 1), ``full2`` (model 2) or ``bare`` (plain MuJoCo site actuators
holding the hover thrust, the same for both versions).
"""

from __future__ import annotations

import sys

import mujoco
import numpy as np

from leaderboard import perf
from suite import params as params_lib
from suite.batched.batch import STATE_SPEC, BatchPhysics

KINDS = {"full": ("full", 1), "full2": ("full", 2), "bare": ("bare", 1)}
WORLDS = 64
SUBSTEPS = 202  # per world: the warm-up substep and 4 x 50 + 1


def run(kind: str) -> int:
    """Steps the workload of ``kind``; returns the number of ``mj_step`` calls."""
    variant, version = KINDS[kind]
    p = params_lib.load(params_lib.NOMINAL)
    m, d, reset = perf._free_flight_setup(p, variant, model_version=version)
    reset()
    row = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
    mujoco.mj_getState(m, d, row, STATE_SPEC)
    b = BatchPhysics(p, WORLDS, nthread=1, variant=variant, model_version=version)
    b.state[:] = row
    b.step(1)
    b.state[:] = row
    for _ in range(4):
        b.step(50)
    b.step(1)
    return WORLDS * SUBSTEPS


if __name__ == "__main__":
    if len(sys.argv) != 2 or sys.argv[1] not in KINDS:
        print(f"usage: python -m leaderboard.studies.batch_callgrind {{{','.join(KINDS)}}}")
        sys.exit(2)
    run(sys.argv[1])
