"""The error model on real Crazyflie flights (NanoBench: Vicon truth, onboard EKF belief).

Each flight is read with :mod:`suite.flightlog` (its NanoBench importer and corrupt-sample
checks). The EKF is the drone's belief p_internal, Vicon the truth p_true; the metadata of the
basis (velocity, attitude) are the EKF's (``evx..evz`` world-frame velocity, ``eqw..eqz``
attitude): never Vicon's. Samples the quality checks reject (``FlightLog.valid``: PWM beyond
its range, extrapolated onboard tails, EKF divergence, gaps, ...) are excluded and counted per
reason and flight; the integrals step over them by the real time between kept samples.

A flight *landed* when its last kept sample sits on the floor (Vicon height within
``LANDED_HEIGHT_M`` of the floor marker height, speed below ``LANDED_SPEED_M_S``) after it
flew higher than ``FLEW_HEIGHT_M``: only landed flights calibrate and have an end-point error;
the others (whose landing fell in a corrupt tail) are counted and evaluated along the path only.

Evaluation is split by flight, never by sample: the landed flights are dealt into K folds
(sorted by id, flight i to fold i mod K, so every trajectory type is spread over the folds);
each fold's flights are corrected by models calibrated on the other folds' flights only, and
the flights that did not land by models calibrated on all landed flights. Per held-out flight:
the end-point error (true minus believed at the landing, horizontal) and the along-path RMS
error (horizontal), before and after correction.

Models compared: ``spherical`` (Eq. 2, N = 500, end points: the paper's protocol), ``body3``,
``rich`` (part 4's body-frame gain and yaw drift), and, because the along-path error of real
flights turns out to follow the believed velocity (an estimator latency, :func:`lag_analysis`),
``lag`` (e = tau v_m) and ``spherical+lag`` (Eq. 2 plus it), both calibrated on the calibration
flights' whole paths (every ``PATH_STRIDE_S``) instead of their end points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from baselines.error_model.basis import (
    Basis,
    ErrorModelError,
    Flight,
    LinearRate,
    elementary_path,
)
from baselines.error_model.fit import calibrate, required_flights, single_threaded_blas
from suite import flightlog
from suite.dynamics.rotations import quat_to_mat

LANDED_HEIGHT_M = 0.03
LANDED_SPEED_M_S = 0.1
FLEW_HEIGHT_M = 0.3
PATH_STRIDE_S = 0.1
DEFAULT_FOLDS = 5
#: the fewest landed flights the flight-wise split calibrates and evaluates on
MIN_LANDED_FLIGHTS = 2
MODELS = ("spherical", "body3", "rich", "lag", "spherical+lag")


@dataclass
class RealFlight:
    flight: Flight  # kept samples only; true_end_m set when landed
    landed: bool
    samples: int  # in the file
    excluded: dict  # reason -> samples (and "total")


def from_log(log) -> RealFlight:
    """One flight log (suite.flightlog.FlightLog with EKF columns) as an error-model flight."""
    fid = log.flight_id
    need = ("ex", "ey", "ez", "evx", "evy", "evz", "eqw", "eqx", "eqy", "eqz")
    missing = [c for c in need if not log.has(c)]
    if missing:
        raise ErrorModelError(
            f"flight {fid!r}: no onboard estimate column(s) "
            f"{', '.join(missing)}: the error model needs the EKF's belief"
        )
    keep = np.asarray(log.valid, dtype=bool).copy()
    excluded = dict(log.exclusion_counts())
    cols = np.concatenate([log.position_m, log.stack(*need)], axis=1)
    bad = ~np.isfinite(cols).all(axis=1) & keep
    if bad.any():  # not flagged by the checks but unusable here: counted, never used
        excluded["nonfinite_estimate"] = int(bad.sum())
        excluded["total"] = int(excluded.get("total", 0) + bad.sum())
        keep &= ~bad
    idx = np.flatnonzero(keep)
    if len(idx) < 2:
        raise ErrorModelError(f"flight {fid!r}: fewer than 2 samples pass the quality checks")
    t = np.asarray(log.t, dtype=float)[idx]
    truth = log.position_m[idx]
    q = log.stack("eqw", "eqx", "eqy", "eqz")[idx]
    q = q / np.linalg.norm(q, axis=1, keepdims=True)

    floor = float(log.meta.get("floor_marker_height_m", 0.0) or 0.0)
    vicon_v = log.velocity_m_s
    end_speed = float(np.linalg.norm(vicon_v[idx[-1]])) if vicon_v is not None else 0.0
    landed = bool(
        truth[-1, 2] < floor + LANDED_HEIGHT_M
        and end_speed < LANDED_SPEED_M_S
        and truth[:, 2].max() > floor + FLEW_HEIGHT_M
    )
    flight = Flight(
        fid,
        t - t[0],
        log.stack("evx", "evy", "evz")[idx],
        quat_to_mat(q),
        log.stack("ex", "ey", "ez")[idx],
        true_end_m=truth[-1] if landed else None,
        true_position_m=truth,
        meta={"source": log.meta.get("source")},
    )
    return RealFlight(flight, landed, len(log), excluded)


def load_flights(paths) -> list[RealFlight]:
    """Every flight under ``paths`` (files or folders), through suite.flightlog."""
    return [from_log(log) for log in flightlog.load_many(paths)]


# ---------------------------------------------------------------- models
@dataclass(frozen=True)
class PathModel:
    """A predicted error along a path: an integral rate plus an optional latency term."""

    rate: LinearRate
    lag_s: float = 0.0

    def predict_path(self, flight: Flight) -> np.ndarray:
        return self.rate.predict_path(flight) + self.lag_s * flight.velocity_m_s


def _fit_lag(flights, with_drift: bool) -> PathModel:
    """The latency model e = tau v_m, with Eq. 2 in its 3-parameter form when ``with_drift``.

    Least squares on the calibration flights' whole paths (one sample every PATH_STRIDE_S).
    """
    rows, rhs = [], []
    for f in flights:
        step = max(1, int(round(PATH_STRIDE_S / np.median(np.diff(f.time_s)))))
        v = f.velocity_m_s[::step]
        cols = [v[:, :, None]]
        if with_drift:
            cols.insert(0, elementary_path(f)[::step, :, 0:3])  # |v| R e_k integrals
        rows.append(np.concatenate(cols, axis=2).reshape(len(v) * 3, -1))
        rhs.append((f.true_position_m - f.internal_position_m)[::step].reshape(-1))
    with single_threaded_blas():
        theta, *_ = np.linalg.lstsq(np.concatenate(rows), np.concatenate(rhs), rcond=None)
    w = theta[:3].copy() if with_drift else np.zeros(3)
    return PathModel(LinearRate(w, np.zeros((3, 3)), 0.0), float(theta[-1]))


def fit_models(calibration: list[Flight], n_points: int = 500, alpha: float = 0.05) -> dict:
    """The models of :data:`MODELS` that these flights can determine (a basis with more
    unknowns than the flights' equations is left out: see ``skipped`` in :func:`evaluate`).
    """
    out = {}
    for name, basis in (
        ("spherical", Basis("spherical", n_points, alpha)),
        ("body3", Basis("body3", 3, alpha)),
        ("rich", Basis("rich", n_points, alpha)),
    ):
        if len(calibration) >= required_flights(basis):
            out[name] = PathModel(calibrate(calibration, basis).rate)
    out["lag"] = _fit_lag(calibration, with_drift=False)
    out["spherical+lag"] = _fit_lag(calibration, with_drift=True)
    return out


def _xy_norm(a) -> np.ndarray:
    a = np.asarray(a)
    return np.hypot(a[..., 0], a[..., 1])


def flight_errors(flight: Flight, models: dict) -> dict:
    """Before/after errors of one held-out flight (metres, horizontal)."""
    err = flight.true_position_m - flight.internal_position_m
    rec = {
        "path_rms_xy_m": {"before": float(np.sqrt(np.mean(_xy_norm(err) ** 2)))},
        "end_xy_m": {"before": float(_xy_norm(err[-1]))} if flight.true_end_m is not None else None,
    }
    for name, m in models.items():
        res = err - m.predict_path(flight)
        rec["path_rms_xy_m"][name] = float(np.sqrt(np.mean(_xy_norm(res) ** 2)))
        if rec["end_xy_m"] is not None:
            rec["end_xy_m"][name] = float(_xy_norm(res[-1]))
    return rec


def evaluate(
    flights: list[RealFlight], folds: int = DEFAULT_FOLDS, n_points: int = 500, alpha: float = 0.05
) -> dict:
    """Cross-validated by flight (module docstring): per-flight records and the means."""
    landed = sorted([f for f in flights if f.landed], key=lambda f: f.flight.flight_id)
    others = [f for f in flights if not f.landed]
    folds = min(folds, len(landed))
    if folds < MIN_LANDED_FLIGHTS:
        raise ErrorModelError(
            f"{len(landed)} landed flight(s): need at least 2 to calibrate on "
            "some and evaluate on others"
        )
    records = []
    for k in range(folds):
        test = [f for i, f in enumerate(landed) if i % folds == k]
        train = [f.flight for i, f in enumerate(landed) if i % folds != k]
        models = fit_models(train, n_points, alpha)
        for f in test:
            records.append(
                {
                    "flight": f.flight.flight_id,
                    "fold": k,
                    "landed": True,
                    "calibration_flights": len(train),
                    **flight_errors(f.flight, models),
                }
            )
    if others:
        models = fit_models([f.flight for f in landed], n_points, alpha)
        for f in others:
            records.append(
                {
                    "flight": f.flight.flight_id,
                    "fold": None,
                    "landed": False,
                    "calibration_flights": len(landed),
                    **flight_errors(f.flight, models),
                }
            )
    names = [n for n in ("before", *MODELS) if all(n in r["path_rms_xy_m"] for r in records)]
    skipped = [n for n in MODELS if n not in names]
    summary = {"end_xy_mean_m": {}, "end_xy_median_m": {}, "path_rms_xy_mean_m": {}}
    ends = [r["end_xy_m"] for r in records if r["end_xy_m"] is not None]
    for n in names:
        summary["end_xy_mean_m"][n] = float(np.mean([e[n] for e in ends]))
        summary["end_xy_median_m"][n] = float(np.median([e[n] for e in ends]))
        summary["path_rms_xy_mean_m"][n] = float(np.mean([r["path_rms_xy_m"][n] for r in records]))
    excluded: dict[str, int] = {}
    for f in flights:
        for reason, count in f.excluded.items():
            excluded[reason] = excluded.get(reason, 0) + int(count)
    return {
        "flights": len(flights),
        "landed_flights": len(landed),
        "not_landed_flights": sorted(f.flight.flight_id for f in others),
        "samples": int(sum(f.samples for f in flights)),
        "excluded_samples": excluded,
        "excluded_by_flight": {
            f.flight.flight_id: f.excluded for f in flights if f.excluded.get("total", 0)
        },
        "folds": folds,
        "N": n_points,
        "alpha": alpha,
        "summary": summary,
        "models_skipped": {n: "too few calibration flights for its unknowns" for n in skipped},
        "lag": lag_analysis([f.flight for f in flights]),
        "records": records,
    }


def lag_analysis(flights: list[Flight]) -> dict:
    """Does the along-path error follow the believed velocity? Per-flight least-squares
    latency tau (e ~ tau v_m) and the share of the horizontal error it explains.
    """
    taus, shares = [], []
    for f in flights:
        err = (f.true_position_m - f.internal_position_m)[:, :2]
        v = f.velocity_m_s[:, :2]
        den = float(np.sum(v * v))
        if den <= 0:
            continue
        tau = float(np.sum(err * v) / den)
        ss = float(np.sum(err * err))
        taus.append(tau)
        shares.append(1.0 - float(np.sum((err - tau * v) ** 2)) / ss if ss > 0 else 0.0)
    return {
        "tau_median_s": float(np.median(taus)),
        "tau_p10_p90_s": [float(np.quantile(taus, 0.1)), float(np.quantile(taus, 0.9))],
        "explained_share_median": float(np.median(shares)),
    }
