"""Aggregates across tasks, in the spirit of rliable (pure numpy, seeded, deterministic).

Agarwal et al., "Deep Reinforcement Learning at the Edge of the Statistical Precipice"
(NeurIPS 2021) recommend, over a runs x tasks score matrix, the interquartile mean (IQM) and
the probability of improvement, each with a stratified bootstrap interval. Here one "run" is
one episode: the score is the episode's radial landing error (m, lower is better), and an
episode without a finite error (diverged) scores the protocol's ``max_radial_error_m``.

``iqm``            mean of the middle 50 % of the pooled episode scores of all tasks
                   (scipy.stats.trim_mean with proportiontocut 0.25, as rliable uses).
``P(X < Y)``       probability that agent X lands closer than agent Y on a random episode of a
                   random task: per task the Mann-Whitney statistic
                   P(x < y) + 1/2 P(x = y) over all pairs of X's and Y's episodes, averaged
                   over the tasks (rliable's probability of improvement, "improvement" meaning
                   a smaller error). 0.5 means no difference.
Intervals          percentile bootstrap, resampling episodes with replacement within each task
                   (stratified), each agent independently, from ``numpy.random.default_rng(seed)``
                   (:func:`suite.stats.bootstrap`; the draws are listed there).
"""

from __future__ import annotations

import math

import numpy as np

from suite.stats import bootstrap


def scores_by_task(records: list[dict], tasks, worst_m: float) -> dict[str, np.ndarray]:
    """Per task, the radial errors (m) of its episodes; a missing error scores ``worst_m``."""
    out = {}
    for t in tasks:
        x = [r["radial_error_m"] for r in records if r["task"] == t]
        out[t] = np.array(
            [worst_m if (v is None or not math.isfinite(v)) else v for v in x], dtype=float
        )
    return out


def iqm(x) -> float:
    """Interquartile mean: the mean after cutting int(0.25 n) scores off each end."""
    a = np.sort(np.asarray(x, dtype=float).ravel())
    n = len(a)
    if n == 0:
        raise ValueError("iqm of no scores")
    cut = int(0.25 * n)
    return float(a[cut : n - cut].mean())


def iqm_rows(m: np.ndarray) -> np.ndarray:
    """IQM of every row of an (r, n) matrix."""
    a = np.sort(m, axis=1)
    n = a.shape[1]
    cut = int(0.25 * n)
    return a[:, cut : n - cut].mean(axis=1)


def _draw(x: np.ndarray) -> tuple[int, tuple[int]]:
    """The bootstrap draw that resamples one task's scores within themselves."""
    return (len(x), (len(x),))


def iqm_with_ci(
    by_task: dict[str, np.ndarray], resamples: int = 2000, seed: int = 0, level: float = 0.95
) -> tuple[float, tuple[float, float]]:
    """IQM of the pooled scores and its stratified-bootstrap interval."""
    tasks = sorted(by_task)
    pooled = np.concatenate([by_task[t] for t in tasks])
    point = iqm(pooled)
    if len(pooled) < 2:
        return point, (point, point)

    def iqm_of_resamples(*idx: np.ndarray) -> np.ndarray:
        return iqm_rows(
            np.concatenate([by_task[t][i] for t, i in zip(tasks, idx, strict=True)], axis=1)
        )

    draws = [_draw(by_task[t]) for t in tasks]
    return point, bootstrap(iqm_of_resamples, draws, resamples, seed, level)


def less_prob(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(x < y) + 1/2 P(x = y) over the last axis pairs; x (..., n), y (..., m)."""
    less = (x[..., :, None] < y[..., None, :]).mean(axis=(-1, -2))
    ties = (x[..., :, None] == y[..., None, :]).mean(axis=(-1, -2))
    return less + 0.5 * ties


def probability_of_improvement(
    x_by_task: dict[str, np.ndarray],
    y_by_task: dict[str, np.ndarray],
    resamples: int = 2000,
    seed: int = 0,
    level: float = 0.95,
) -> tuple[float, tuple[float, float]]:
    """P(X < Y) averaged over the tasks both have, with its stratified-bootstrap interval."""
    tasks = sorted(set(x_by_task) & set(y_by_task))
    if not tasks:
        raise ValueError("the two agents share no task")
    point = float(np.mean([less_prob(x_by_task[t], y_by_task[t]) for t in tasks]))
    draws = [d for t in tasks for d in (_draw(x_by_task[t]), _draw(y_by_task[t]))]

    def mean_of_resamples(*idx: np.ndarray) -> np.ndarray:
        per_task = []
        for k, t in enumerate(tasks):
            bx, by = x_by_task[t][idx[2 * k]], y_by_task[t][idx[2 * k + 1]]
            per_task.append(
                np.concatenate(
                    [less_prob(bx[i : i + 250], by[i : i + 250]) for i in range(0, resamples, 250)]
                )
            )
        return np.mean(per_task, axis=0)

    return point, bootstrap(mean_of_resamples, draws, resamples, seed, level)
