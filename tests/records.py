"""Comparing re-flown protocol records with a committed results file, as the tests do."""

from __future__ import annotations

import functools
import json

from leaderboard import results as results_lib
from leaderboard.verify import mismatch

#: this machine's numerical platform, read once (it reads /proc/cpuinfo)
_numerics = functools.cache(results_lib.numerics)


def same_platform(doc: dict) -> bool:
    """Whether this machine is the numerical platform that recorded results ``doc``."""
    return doc["machine"].get("numerics") == _numerics()


def assert_reproduces(got: dict, want: dict, doc: dict, tol: float) -> None:
    """Asserts that re-flown record ``got`` is committed record ``want`` of results ``doc``:
    byte for byte on the recording platform, within the protocol's tolerance ``tol`` on another
    (numpy's and BLAS's kernels round differently per CPU; docs/benchmark.md).
    """
    if same_platform(doc):
        assert json.dumps(got, sort_keys=True) == json.dumps(want, sort_keys=True), got
    else:
        assert mismatch(want, got, tol) is None, (got, want)
