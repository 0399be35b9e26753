"""What the spherical model leaves behind, and which feature of the flights it follows (part 4).

After Eq. 2's correction a residual r_k = e_k - X_k c remains at each landing. To find the
effect behind it, each candidate feature family (below) is added to the spherical basis and
the fit is cross-validated by flight (K folds over one airframe's calibration flights: fit on
the others, predict the held-out landings): a family that captures the missing effect explains
a large share of the held-out residual, one that does not explains nothing (or makes it worse
by fitting noise). Families, each a set of world-frame 3-vector features integrated over the
flight (believed metadata only):

=====================  ==  ==========================================================
family                 q   feature (integrand)
=====================  ==  ==========================================================
``body_gain``          9   R_m e_j (R_m^T v_m)_l: the body-frame velocity, axis by axis
``yaw_time``           1   t J v_m: a heading error growing linearly in time
``world_gain``         9   e_j (v_m)_l: the world-frame velocity, axis by axis
``world_per_metre``    3   |v_m| e_j: a drift per metre flown in a fixed world direction
``world_per_second``   3   e_j: a constant world-frame velocity bias (per second flown)
``body_speed2``        3   |v_m|^2 R_m e_j: a body drift growing with the speed squared
=====================  ==  ==========================================================

A second round adds each remaining family to the spherical basis plus the first round's best:
what is left once that effect is modelled. The correlation is also reported directly: the
residual, turned into the flight's mean-yaw heading frame, regressed on the body-frame
displacement int R_m^T v_m dt.
"""

from __future__ import annotations

import numpy as np

from baselines.error_model.basis import (
    GAIN,
    YAW,
    Basis,
    Flight,
    cumulative_trapezoid,
    elementary_end,
)
from baselines.error_model.fit import single_threaded_blas

FAMILIES = (
    "body_gain",
    "yaw_time",
    "world_gain",
    "world_per_metre",
    "world_per_second",
    "body_speed2",
)


def family_features(flight: Flight, family: str) -> np.ndarray:
    """(3, q) end-point features of one candidate family for one flight."""
    if family == "body_gain":
        return elementary_end(flight)[:, GAIN]
    if family == "yaw_time":
        return elementary_end(flight)[:, YAW : YAW + 1]
    v, R, t = flight.velocity_m_s, flight.rotation, flight.time_s
    T = len(t)
    speed = np.sqrt(np.einsum("ti,ti->t", v, v))
    if family == "world_gain":
        f = (np.eye(3)[None, :, :, None] * v[:, None, None, :]).reshape(T, 3, 9)
    elif family == "world_per_metre":
        f = speed[:, None, None] * np.eye(3)[None]
    elif family == "world_per_second":
        f = np.broadcast_to(np.eye(3), (T, 3, 3))
    elif family == "body_speed2":
        f = (speed * speed)[:, None, None] * R
    else:
        raise ValueError(f"unknown feature family {family!r}; valid: {', '.join(FAMILIES)}")
    return cumulative_trapezoid(f, t)[-1]


def _solve(X, e, rcond=1e-9):
    with single_threaded_blas():
        U, s, Vt = np.linalg.svd(X, full_matrices=False)
    keep = s > rcond * s[0]
    return Vt[keep].T @ ((U[:, keep].T @ e) / s[keep])


def cross_validated_residuals(flights, basis: Basis, families=(), folds: int = 5) -> np.ndarray:
    """(M, 3) held-out end-point residuals of ``basis`` plus the extra feature families,
    K-fold over the flights (contiguous folds of the given order).
    """
    flights = list(flights)
    m = len(flights)
    L = basis.elementary_map()
    blocks = []
    for f in flights:
        parts = [elementary_end(f) @ L] + [family_features(f, fam) for fam in families]
        blocks.append(np.concatenate(parts, axis=1))
    errors = np.array([f.end_error_m for f in flights])
    out = np.zeros((m, 3))
    bounds = np.linspace(0, m, folds + 1).round().astype(int)
    for i in range(folds):
        test = np.arange(bounds[i], bounds[i + 1])
        train = np.setdiff1d(np.arange(m), test)
        X = np.concatenate([blocks[k] for k in train])
        c = _solve(X, errors[train].reshape(-1))
        for k in test:
            out[k] = errors[k] - blocks[k] @ c
    return out


def heading_frame_residual_regression(flights, residuals) -> dict:
    """Regress the residual (in each flight's mean heading frame) on the body-frame
    displacement int R_m^T v_m dt: the share of the horizontal residual it explains.
    """
    D, r = [], []
    for f, res in zip(flights, residuals, strict=True):
        u = np.einsum("tij,ti->tj", f.rotation, f.velocity_m_s)
        D.append(cumulative_trapezoid(u, f.time_s)[-1])
        yaw = np.arctan2(f.rotation[:, 1, 0], f.rotation[:, 0, 0])
        psi = float(np.arctan2(np.sin(yaw).mean(), np.cos(yaw).mean()))
        c, s = np.cos(psi), np.sin(psi)
        r.append([c * res[0] + s * res[1], -s * res[0] + c * res[1]])
    D, r = np.array(D), np.array(r)
    X = np.concatenate([D, np.ones((len(D), 1))], axis=1)
    coef, *_ = np.linalg.lstsq(X, r, rcond=None)
    fitted = X @ coef
    ss = float(np.sum((r - r.mean(axis=0)) ** 2))
    return {
        "r2_horizontal": float(1 - np.sum((r - fitted) ** 2) / ss) if ss > 0 else 0.0,
        "slope_heading_from_body_displacement": coef[:3].T.tolist(),
    }


def analyse(flights, basis: Basis, folds: int = 5) -> dict:
    """The part-4 table for one airframe's flights: the held-out residual RMS of the spherical
    basis alone and with each family, and the share of it each family explains.
    """
    base = cross_validated_residuals(flights, basis, (), folds)
    rms = float(np.sqrt(np.mean(np.sum(base[:, :2] ** 2, axis=1))))
    out = {
        "spherical_rms_xy_m": rms,
        "families": {},
        "heading_regression": heading_frame_residual_regression(flights, base),
    }
    for fam in FAMILIES:
        res = cross_validated_residuals(flights, basis, (fam,), folds)
        r = float(np.sqrt(np.mean(np.sum(res[:, :2] ** 2, axis=1))))
        out["families"][fam] = {"rms_xy_m": r, "explained": 1.0 - (r / rms) ** 2}
    # second round: what is left once the first round's best family is in the basis
    best = max(out["families"], key=lambda f: out["families"][f]["explained"])
    res = cross_validated_residuals(flights, basis, (best,), folds)
    rms2 = float(np.sqrt(np.mean(np.sum(res[:, :2] ** 2, axis=1))))
    out["second_round"] = {"with": best, "rms_xy_m": rms2, "families": {}}
    for fam in FAMILIES:
        if fam == best:
            continue
        res = cross_validated_residuals(flights, basis, (best, fam), folds)
        r = float(np.sqrt(np.mean(np.sum(res[:, :2] ** 2, axis=1))))
        out["second_round"]["families"][fam] = {"rms_xy_m": r, "explained": 1.0 - (r / rms2) ** 2}
    return out
