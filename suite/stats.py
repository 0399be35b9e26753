"""The percentile bootstrap behind every interval of the house (pure numpy, seeded, no MuJoCo).

One bootstrap (:func:`bootstrap`) is: one ``numpy.random.default_rng(seed)``; index arrays
drawn from it in a fixed order, one ``rng.integers(0, high, size=(resamples, *shape))`` per
``(high, shape)`` draw; a statistic of all resamples at once; the percentile interval of those
statistics (:func:`percentile_interval`). Its callers differ only in their draws, their
statistic and their quantiles:

==============================================  =================================================
caller                                          draws, in this order
==============================================  =================================================
:func:`suite.metrics.bootstrap_ci`              the n values: ``(n, (n,))``
``leaderboard.stats.iqm_with_ci``               per task (sorted names): ``(n_t, (n_t,))``
``leaderboard.stats.probability_of_improvement``  per task (sorted names): X's episodes, then Y's
``leaderboard.studies.intrinsic`` (two-level)   airframes ``(A, (A,))``, then landings
                                                ``(L, (A, L))``; quantiles (0.025, 0.975)
==============================================  =================================================

The quantiles are ``((1 - level) / 2, (1 + level) / 2)`` unless given (0.025 and the float
(1 - 0.95) / 2 differ in the last bit, and so can the interval).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np


def resample_indices(
    rng: np.random.Generator, resamples: int, draws: Sequence[tuple[int, tuple[int, ...]]]
) -> list[np.ndarray]:
    """Returns, for each ``(high, shape)`` in order, an int array ``(resamples, *shape)`` drawn
    uniformly from ``range(high)`` (with replacement) by ``rng``.
    """
    return [rng.integers(0, high, size=(resamples, *shape)) for high, shape in draws]


def percentile_interval(
    stats, level: float = 0.95, quantiles: tuple[float, float] | None = None
) -> tuple[float, float]:
    """Returns the percentile interval of bootstrap statistics: the ``quantiles`` of ``stats``,
    by default ``((1 - level) / 2, (1 + level) / 2)``.
    """
    q = [(1 - level) / 2, (1 + level) / 2] if quantiles is None else list(quantiles)
    lo, hi = np.quantile(stats, q)
    return (float(lo), float(hi))


def bootstrap(
    stat: Callable[..., np.ndarray],
    draws: Sequence[tuple[int, tuple[int, ...]]],
    resamples: int = 2000,
    seed: int = 0,
    level: float = 0.95,
    quantiles: tuple[float, float] | None = None,
) -> tuple[float, float]:
    """Returns the percentile-bootstrap interval of ``stat(*indices)``, a ``(resamples,)``
    array computed from the index arrays of :func:`resample_indices` (one per draw, in order)
    drawn by ``numpy.random.default_rng(seed)``.
    """
    rng = np.random.default_rng(seed)
    return percentile_interval(stat(*resample_indices(rng, resamples, draws)), level, quantiles)
