"""The drift-task error decomposition study (leaderboard.studies.drift_decomposition)."""

from __future__ import annotations

import numpy as np
import pytest

from leaderboard.studies import drift_decomposition as study


def test_parts_add_up_to_the_landing_error():
    """Fails if the two parts do not add up to the landing: the radial error (xy distance of the
    true landing point from the target) must lie between |residual - own| and residual + own
    for every episode, and an uncorrected agent's own part must be its belief's distance from
    the target (not zero: the drift moves the belief)."""
    d = study.decompose("land_calm_drift", "dslpid", airframes=[3])
    r, res, own = (np.asarray(d[k]) for k in ("radial_m", "residual_m", "own_m"))
    assert len(r) == study.EPISODES_PER_AIRFRAME
    assert np.all(r <= res + own + 1e-12) and np.all(r >= np.abs(res - own) - 1e-12)
    assert np.all(res > 0) and np.all(own > 0)


def test_a_drift_free_task_is_refused():
    """Fails if the study runs on a task without drift (its residual would be zero by
    construction) instead of exiting with a message naming the task."""
    with pytest.raises(SystemExit) as e:
        study.main(["land_calm"])
    assert e.value.code == 2
