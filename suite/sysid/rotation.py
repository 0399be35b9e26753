"""Tracing the rotational residual: do the logged motor commands predict the angular
accelerations?

For each flight, over its good airborne stretches, the roll and pitch torques the commands
imply (per rotor kf omega^2 through the motor map, times the rotor's arm, over the set's
inertia: the model's angular acceleration from the rotors) are compared with the measured
angular accelerations (the gyro's body rates, differentiated after a zero-phase low-pass).
:func:`trace` reports, pooled over flights:

- a latency scan: the least-squares scale and R^2 of measured on predicted with the
  prediction shifted by -100 .. +200 ms (a misalignment of the onboard log would show as a
  peak away from 0);
- the coherence of the two against frequency (Welch, 2.56 s Hann segments): how much of the
  measured angular acceleration is linearly predictable from the commands, band by band;
- the scale and R^2 on signals low-passed at several cut-offs (the noise of differentiated
  rates lives at high frequency);
- a first-order motor lag on the prediction (0 - 100 ms);
- every rotor order and roll / pitch sign (the 24 assignments of the four commands to the
  four arms): whether another layout predicts better.

A scale near 1 at a high R^2 would mean the set's inertia and rotor layout are right; a
scale far from 1 at a low R^2 means the commands do not carry the torques.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np

from suite import params as params_lib
from suite.flightlog import FlightLog
from suite.params import MotorMap
from suite.sysid.simreplay import _lagged


def lowpass(x: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    """Zero-phase low-pass: the spectrum cut with a raised-cosine edge (0.7-1.3 x cutoff)."""
    n = x.shape[0]
    f = np.fft.rfftfreq(n, dt)
    gain = np.clip((1.3 * cutoff_hz - f) / (0.6 * cutoff_hz), 0.0, 1.0)
    gain = 0.5 - 0.5 * np.cos(np.pi * gain)
    return np.fft.irfft(np.fft.rfft(x, axis=0) * gain.reshape((-1,) + (1,) * (x.ndim - 1)), n, 0)


def _segments(log: FlightLog, valid: np.ndarray, min_s: float) -> list[slice]:
    edges = np.diff(np.concatenate(([0], valid.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    dt = float(np.median(np.diff(log.t)))
    return [slice(a, b) for a, b in zip(starts, ends, strict=True) if (b - a) * dt >= min_s]


def _torque_alpha(p: params_lib.ParameterSet, thrust: np.ndarray, order, signs) -> np.ndarray:
    """(n, 2) roll and pitch angular accelerations of per-rotor thrusts (N), rad/s^2."""
    pos = np.asarray(p.rotor_positions_m)[list(order)]
    tau_x = thrust @ pos[:, 1] * signs[0]
    tau_y = -(thrust @ pos[:, 0]) * signs[1]
    inertia = np.asarray(p.inertia_kg_m2)
    return np.stack([tau_x / inertia[0], tau_y / inertia[1]], axis=1)


def _fit(pred: np.ndarray, meas: np.ndarray) -> tuple[float, float]:
    """(scale, R^2) of meas = scale * pred, both channels pooled."""
    pp, mm = pred.ravel(), meas.ravel()
    s = float(pp @ mm / (pp @ pp)) if pp @ pp > 0 else 0.0
    r2 = 1.0 - float(np.sum((mm - s * pp) ** 2) / np.sum(mm**2))
    return s, r2


def _coherence(pred: np.ndarray, meas: np.ndarray, dt: float, seg: int):
    """Welch magnitude-squared coherence over pooled segments; (freqs, coherence)."""
    win = np.hanning(seg)
    sxy = sxx = syy = 0.0
    for a, b in zip(pred, meas, strict=True):
        for k in range(0, a.shape[0] - seg + 1, seg // 2):
            for c in range(a.shape[1]):
                fa = np.fft.rfft(win * (a[k : k + seg, c] - a[k : k + seg, c].mean()))
                fb = np.fft.rfft(win * (b[k : k + seg, c] - b[k : k + seg, c].mean()))
                sxy = sxy + fa * np.conj(fb)
                sxx = sxx + np.abs(fa) ** 2
                syy = syy + np.abs(fb) ** 2
    f = np.fft.rfftfreq(seg, dt)
    if np.isscalar(sxx):
        return f, np.zeros_like(f), np.zeros_like(f, dtype=complex)
    return f, np.abs(sxy) ** 2 / (sxx * syy + 1e-300), np.conj(sxy) / (sxx + 1e-300)


def trace(
    logs: list[FlightLog],
    p: params_lib.ParameterSet,
    motor_map: MotorMap,
    kf_n_per_rpm2: float | None = None,
    min_height_m: float = 0.1,
    cutoff_hz: float = 5.0,
) -> dict[str, Any]:
    """The evidence on the roll and pitch residual (see the module docstring)."""
    kf = (kf_n_per_rpm2 or p.kf_n_per_rpm2) * (60.0 / (2.0 * np.pi)) ** 2  # N s^2 / rad^2
    segs_T, segs_u, segs_t = [], [], []
    dt = None
    for log in logs:
        if log.input_kind != "pwm" or not log.has("wx", "wy"):
            continue
        dt = float(np.median(np.diff(log.t)))
        omega = motor_map.rotor_speed_rad_s(log.pwm)
        gain = motor_map.thrust_gain(log["vbat"]) if log.has("vbat") else 1.0
        thrust = kf * omega**2 * np.reshape(gain, (-1, 1))
        pz = log["pz"]
        valid = log.valid & (pz - np.nanmin(pz) > min_height_m) & (log.pwm > 0).all(axis=1)
        for s in _segments(log, valid, 5.0):
            segs_T.append(thrust[s])
            segs_u.append(log.stack("wx", "wy")[s])
            segs_t.append(log.t[s])
    if not segs_T:
        return {"flights": 0, "note": "no PWM flights with gyro rates"}

    def meas_alpha(cut):
        return [np.gradient(lowpass(w, dt, cut), dt, axis=0) for w in segs_u]

    def pred_alpha(cut, order=(0, 1, 2, 3), signs=(1, 1), tau=0.0):
        out = []
        for T, t in zip(segs_T, segs_t, strict=True):
            a = _torque_alpha(p, _lagged(t, T, tau) if tau else T, order, signs)
            out.append(lowpass(a - a.mean(axis=0), dt, cut))
        return out

    meas = meas_alpha(cutoff_hz)
    meas_all = np.concatenate(meas)
    lags = np.arange(-10, 21)  # samples
    scan = []
    base = pred_alpha(cutoff_hz)
    for lag in lags:
        pp, mm = [], []
        for a, b in zip(base, meas, strict=True):
            if lag >= 0:
                pp.append(a[: a.shape[0] - lag])
                mm.append(b[lag:])
            else:
                pp.append(a[-lag:])
                mm.append(b[: b.shape[0] + lag])
        s, r2 = _fit(np.concatenate(pp), np.concatenate(mm))
        scan.append({"lag_s": float(lag * dt), "scale": s, "r2": r2})
    best = max(scan, key=lambda x: x["r2"])
    cutoffs = {}
    for cut in (1.0, 2.0, 5.0, 10.0, 20.0):
        s, r2 = _fit(np.concatenate(pred_alpha(cut)), np.concatenate(meas_alpha(cut)))
        cutoffs[f"{cut:g}"] = {"scale": s, "r2": r2}
    lag_fit = {}
    for tau in (0.0, 0.02, 0.05, 0.1):
        s, r2 = _fit(np.concatenate(pred_alpha(cutoff_hz, tau=tau)), meas_all)
        lag_fit[f"{tau:g}"] = {"scale": s, "r2": r2}
    layouts = []
    for order in itertools.permutations(range(4)):
        for signs in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            s, r2 = _fit(np.concatenate(pred_alpha(cutoff_hz, order, signs)), meas_all)
            layouts.append({"order": list(order), "signs": list(signs), "scale": s, "r2": r2})
    layouts.sort(key=lambda x: -x["r2"])
    nominal_layout = next(x for x in layouts if x["order"] == [0, 1, 2, 3] and x["signs"] == [1, 1])
    seg = int(round(2.56 / dt))
    f, coh, H = _coherence(pred_alpha(40.0), meas_alpha(40.0), dt, seg)
    bands = {}
    for lo, hi in ((0.1, 1), (1, 2), (2, 5), (5, 10), (10, 20), (20, 40)):
        sel = (f >= lo) & (f < hi)
        if not sel.any():
            continue
        h = np.mean(H[sel])
        fm = float(np.mean(f[sel]))
        phase = float(np.angle(h))
        bands[f"{lo:g}-{hi:g} Hz"] = {
            "coherence": float(np.mean(coh[sel])),
            "gain": float(np.abs(h)),
            "phase_deg": float(np.degrees(phase)),
            "delay_s": float(-phase / (2 * np.pi * fm)),
        }
    return {
        "flights_segments": len(segs_T),
        "samples": int(sum(x.shape[0] for x in segs_T)),
        "cutoff_hz": cutoff_hz,
        "latency_scan": scan,
        "best_latency": best,
        "lowpass": cutoffs,
        "motor_lag": lag_fit,
        "layout_nominal": nominal_layout,
        "layout_best": layouts[0],
        "coherence_bands": bands,
        "measured_alpha_rms_rad_s2": float(np.sqrt(np.mean(meas_all**2))),
        "predicted_alpha_rms_rad_s2": float(np.sqrt(np.mean(np.concatenate(base) ** 2))),
    }
