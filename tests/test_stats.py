"""The one bootstrap (suite.stats) and its callers' draw sequences, without MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest

from leaderboard import stats as board_stats
from leaderboard.studies import intrinsic
from suite import metrics
from suite.stats import bootstrap, percentile_interval, resample_indices


def _sample(seed: int, *shape: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, 0.2, shape)


def test_draws_come_in_order_from_one_generator():
    """Fails if resample_indices does not draw rng.integers(0, high, (resamples, *shape)) per
    draw, in the given order, from the same generator.
    """
    got = resample_indices(np.random.default_rng(4), 7, [(5, (5,)), (3, (5, 3))])
    rng = np.random.default_rng(4)
    np.testing.assert_array_equal(got[0], rng.integers(0, 5, size=(7, 5)))
    np.testing.assert_array_equal(got[1], rng.integers(0, 3, size=(7, 5, 3)))


def test_interval_quantiles():
    """Fails if the default quantiles are not ((1 - level) / 2, (1 + level) / 2) or given
    quantiles are not used as they are.
    """
    s = np.linspace(0.0, 1.0, 2001)
    want = tuple(float(v) for v in np.quantile(s, [(1 - 0.9) / 2, (1 + 0.9) / 2]))
    assert percentile_interval(s, 0.9) == want
    assert percentile_interval(s, quantiles=(0.025, 0.975)) == (0.025, 0.975)
    assert percentile_interval(s)[0] != 0.025  # (1 - 0.95) / 2 is not the float 0.025
    assert bootstrap(lambda i: s[i].mean(axis=1), [(len(s), (len(s),))], 50, seed=1) == (
        bootstrap(lambda i: s[i].mean(axis=1), [(len(s), (len(s),))], 50, seed=1)
    )


def test_metrics_bootstrap_keeps_its_draws():
    """Fails if suite.metrics.bootstrap_ci stops being one (n_boot, n) draw from
    default_rng(seed) with the level's quantiles, in either of its evaluation modes.
    """
    x = _sample(0, 40)
    rng = np.random.default_rng(3)
    boot = np.median(x[rng.integers(0, 40, size=(300, 40))], axis=1)
    want = tuple(float(v) for v in np.quantile(boot, [(1 - 0.9) / 2, (1 + 0.9) / 2]))
    assert metrics.bootstrap_ci(x, np.median, 300, seed=3, level=0.9, vectorized=True) == want
    assert metrics.bootstrap_ci(list(x) + [None, np.nan], np.median, 300, seed=3, level=0.9) == want


def test_leaderboard_bootstraps_keep_their_draws():
    """Fails if the IQM interval stops drawing one resample per task in sorted order, or
    P(X < Y) stops drawing X's then Y's episodes per sorted task, from default_rng(seed).
    """
    by = {"b": _sample(1, 12), "a": _sample(2, 9)}
    other = {"b": _sample(3, 7), "a": _sample(4, 11)}
    rng = np.random.default_rng(5)
    cols = [by[t][rng.integers(0, len(by[t]), size=(400, len(by[t])))] for t in ("a", "b")]
    boot = board_stats.iqm_rows(np.concatenate(cols, axis=1))
    want = tuple(float(v) for v in np.quantile(boot, [(1 - 0.95) / 2, (1 + 0.95) / 2]))
    assert board_stats.iqm_with_ci(by, 400, 5)[1] == want

    rng = np.random.default_rng(6)
    per_task = []
    for t in ("a", "b"):
        bx = by[t][rng.integers(0, len(by[t]), size=(600, len(by[t])))]
        bo = other[t][rng.integers(0, len(other[t]), size=(600, len(other[t])))]
        per_task.append(board_stats.less_prob(bx, bo))
    boot = np.mean(per_task, axis=0)
    want = tuple(float(v) for v in np.quantile(boot, [(1 - 0.8) / 2, (1 + 0.8) / 2]))
    assert board_stats.probability_of_improvement(by, other, 600, 6, 0.8)[1] == want


def test_intrinsic_study_keeps_its_two_level_draws():
    """Fails if the study's intervals stop drawing airframes (boot, A) then landings
    (boot, A, L) from default_rng(seed), or stop using the quantiles 0.025 and 0.975.
    """
    base, corr = _sample(7, 4, 6), _sample(8, 4, 6)
    base[1, 2] = np.nan
    rng = np.random.default_rng(2)
    ia = rng.integers(0, 4, size=(300, 4))[:, :, None]
    il = rng.integers(0, 6, size=(300, 4, 6))
    m = np.nanmean(base[ia, il], axis=(1, 2))
    r = 1.0 - np.nanmean(corr[ia, il], axis=(1, 2)) / m
    assert intrinsic.mean_ci(base, 300, 2)["ci95_m"] == [
        float(v) for v in np.quantile(m, [0.025, 0.975])
    ]
    assert intrinsic.reduction_ci(base, corr, 300, 2)["ci95"] == [
        float(v) for v in np.quantile(r, [0.025, 0.975])
    ]


@pytest.mark.parametrize("values", [[], [None, np.nan], [0.3]])
def test_degenerate_samples(values):
    """Fails if no finite value does not give (nan, nan) or one value a zero-width interval."""
    lo, hi = metrics.bootstrap_ci(values)
    if values == [0.3]:
        assert (lo, hi) == (0.3, 0.3)
    else:
        assert np.isnan(lo) and np.isnan(hi)
