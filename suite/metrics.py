"""Per-episode landing metrics and their aggregates (pure functions, no MuJoCo).

Per episode (:class:`EpisodeMetrics`):

``outcome``               ``landed``, ``crashed``, ``timeout`` or ``diverged``
``radial_error_m``        xy distance (m) from the landing target to the true centre of mass at
                          touchdown, or at the end of the episode when there was no touchdown
``landing_time_s``        time of touchdown, or of the episode's end (s)
``touchdown_speed_m_s``   speed of the centre of mass at first floor contact (m/s), None if none
``max_tilt_rad``          largest angle between body z and world z during the episode (rad)
``energy_j``              rotor shaft energy, integral of sum_i km_i omega_i^3 dt (J)
``episode_return``        sum of the rewards
``steps``                 control steps taken

Aggregates (:func:`summarize`): mean, median and 90th percentile of the radial error over all
episodes, the same over landed episodes only, success rate (fraction ``landed``), and
percentile-bootstrap 95 % intervals, from a seeded generator so that the same records always
give the same summary.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from suite.stats import bootstrap

OUTCOMES = ("landed", "crashed", "timeout", "diverged")


@dataclass
class EpisodeMetrics:
    outcome: str = "timeout"
    reason: str = ""
    radial_error_m: float = math.nan
    landing_time_s: float = math.nan
    touchdown_speed_m_s: float | None = None
    max_tilt_rad: float = 0.0
    energy_j: float = 0.0
    episode_return: float = 0.0
    steps: int = 0
    final_position_m: list[float] = field(default_factory=lambda: [math.nan] * 3)

    def as_dict(self) -> dict:
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, float):
                d[k] = _clean(v)
        d["final_position_m"] = [_clean(x) for x in self.final_position_m]
        return d


def _clean(x: float, digits: int = 9):
    """JSON-stable float: correctly rounded (Python's round of a float; numpy's round of a
    np.float64 scales, rounds and unscales, which can differ in the last digit), None for
    NaN.
    """
    if x is None or not math.isfinite(x):
        return None
    return round(float(x), digits)


def bootstrap_ci(
    values,
    stat=np.mean,
    n_boot: int = 2000,
    seed: int = 0,
    level: float = 0.95,
    vectorized: bool = False,
) -> tuple[float, float]:
    """Percentile-bootstrap interval of ``stat`` over the finite ``values`` (seeded,
    deterministic; :func:`suite.stats.bootstrap` with one draw of all values).

    ``vectorized``: ``stat(matrix, axis=1)`` computes all resamples in one call (the same
    numbers as one call per resample).
    """
    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if len(x) == 0:
        return (math.nan, math.nan)
    if len(x) == 1:
        return (float(x[0]), float(x[0]))

    def of_resamples(idx: np.ndarray) -> np.ndarray:
        return stat(x[idx], axis=1) if vectorized else np.apply_along_axis(stat, 1, x[idx])

    return bootstrap(of_resamples, [(len(x), (len(x),))], n_boot, seed, level)


def _stats(prefix: str, values, seed: int) -> dict:
    x = [v for v in values if v is not None and math.isfinite(v)]
    out = {}
    if not x:
        for k in ("mean", "median", "p90"):
            out[f"{prefix}_{k}_m"] = None
            out[f"{prefix}_{k}_ci95_m"] = None
        return out
    arr = np.asarray(x)
    for k, fn in (
        ("mean", np.mean),
        ("median", np.median),
        ("p90", lambda a, axis=None: np.quantile(a, 0.9, axis=axis)),
    ):
        out[f"{prefix}_{k}_m"] = _clean(float(fn(arr)))
        out[f"{prefix}_{k}_ci95_m"] = [
            _clean(v) for v in bootstrap_ci(arr, fn, seed=seed, vectorized=True)
        ]
    return out


def summarize(records: list[dict], seed: int = 0) -> dict:
    """Aggregate per-episode metric dicts (as from :meth:`EpisodeMetrics.as_dict`)."""
    n = len(records)
    if n == 0:
        raise ValueError("no episodes to summarize")
    outcomes = [r["outcome"] for r in records]
    landed = [r for r in records if r["outcome"] == "landed"]
    out: dict = {"episodes": n}
    out.update(_stats("radial_error", [r["radial_error_m"] for r in records], seed))
    out.update(_stats("radial_error_landed", [r["radial_error_m"] for r in landed], seed))
    success = np.array([o == "landed" for o in outcomes], dtype=float)
    out["success_rate"] = _clean(float(success.mean()))
    out["success_rate_ci95"] = [
        _clean(v) for v in bootstrap_ci(success, np.mean, seed=seed, vectorized=True)
    ]
    out["outcomes"] = {o: outcomes.count(o) for o in OUTCOMES}
    times = [r["landing_time_s"] for r in landed]
    out["landing_time_mean_s"] = _clean(float(np.mean(times))) if times else None
    speeds = [r["touchdown_speed_m_s"] for r in landed if r["touchdown_speed_m_s"] is not None]
    out["touchdown_speed_mean_m_s"] = _clean(float(np.mean(speeds))) if speeds else None
    out["max_tilt_mean_rad"] = _clean(float(np.mean([r["max_tilt_rad"] for r in records])))
    out["energy_mean_j"] = _clean(float(np.mean([r["energy_j"] for r in records])))
    out["return_mean"] = _clean(float(np.mean([r["episode_return"] for r in records])))
    return out
