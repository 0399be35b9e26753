"""Corrupt-sample detection and unit sanity checks (pure numpy, no I/O).

Every check returns a boolean mask over the samples, keyed by a reason; a sample is excluded
when any reason holds. The reasons:

``nonfinite``
    a NaN or infinity in a required or input column.
``pwm_out_of_range`` / ``rpm_out_of_range``
    a motor command outside 0..65535, a rotor speed below 0 or above ``rpm_max``.
``vbat_out_of_range``
    a battery voltage outside ``vbat_range_v`` (a one-cell LiPo: 2.5-4.5 V).
``onboard_gap`` / ``onboard_extrapolated``
    the onboard channels (motor commands, accelerometer, gyroscope) run along exact straight
    lines for at least ``ramp_min_samples`` samples: a dropout of the onboard log that was
    filled by linear interpolation onto the common time grid. Real motor commands and IMU
    samples are noisy, so their second difference is never zero for long; a filled stretch's
    is zero to float32 rounding. A stretch that runs to the end (or from the start) of the log,
    or is longer than ``extrapolation_min_s``, is ``onboard_extrapolated``: there was no
    sample after it to interpolate to. (In NanoBench's corrupt files this is how the tail
    looks: PWM ramps past 65535 or below 0, the IMU and the EKF ramp with it while Vicon goes
    on.) A shorter interior stretch is ``onboard_gap``: the values are plausible but were
    never measured. Simulated logs (``origin = "simulated"``) skip this check.
``estimate_divergence``
    the onboard position estimate is more than ``estimate_divergence_m`` from the truth.
``estimate_jump`` / ``position_jump``
    the estimate or the truth moves faster than ``jump_speed_m_s`` between two samples.
``gap``
    the sample follows a gap in time longer than ``gap_factor`` nominal periods (a finite
    difference across it is meaningless).
``nonunit_quaternion``
    the attitude quaternion's norm is off 1 by more than ``quaternion_norm_tol``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from suite.flightlog import schema

REASONS = (
    "nonfinite",
    "pwm_out_of_range",
    "rpm_out_of_range",
    "vbat_out_of_range",
    "onboard_gap",
    "onboard_extrapolated",
    "estimate_divergence",
    "estimate_jump",
    "position_jump",
    "gap",
    "nonunit_quaternion",
)


@dataclass(frozen=True)
class QualityConfig:
    """Thresholds of the corrupt-sample checks (see the module docstring)."""

    rpm_max: float = 60000.0  # rev/min; far above any Crazyflie rotor (~25k)
    vbat_range_v: tuple[float, float] = (2.5, 4.5)
    estimate_divergence_m: float = 0.5  # NanoBench EKF-Vicon: 2-5 cm RMS, < 0.3 m at worst
    jump_speed_m_s: float = 20.0  # between two samples; the drone flies at <= ~3 m/s
    gap_factor: float = 1.5  # a step longer than this many nominal periods is a gap
    ramp_min_samples: int = 10  # 0 switches the onboard_gap/onboard_extrapolated check off
    ramp_rtol: float = 1e-3  # |second difference| <= rtol * |first difference| is "straight"
    extrapolation_min_s: float = 0.5  # a longer filled stretch is an extrapolation
    quaternion_norm_tol: float = 0.05


DEFAULT = QualityConfig()


@dataclass(frozen=True)
class Gap:
    index: int  # the first sample after the gap
    t_s: float  # its time
    duration_s: float  # the step that was too long


@dataclass(frozen=True)
class UnitFlag:
    """A column whose values look like another unit than the schema's."""

    column: str
    message: str

    def __str__(self) -> str:
        return f"{self.column}: {self.message}"


def nominal_period_s(t: np.ndarray) -> float:
    dt = np.diff(np.asarray(t, dtype=float))
    return float(np.median(dt)) if dt.size else 0.0


def find_gaps(t: np.ndarray, gap_factor: float = 1.5) -> tuple[np.ndarray, list[Gap]]:
    """Mask of samples that follow a gap, and the gaps themselves."""
    t = np.asarray(t, dtype=float)
    mask = np.zeros(t.size, dtype=bool)
    if t.size < 3:
        return mask, []
    dt = np.diff(t)
    period = float(np.median(dt))
    idx = np.flatnonzero(dt > gap_factor * period) + 1
    mask[idx] = True
    return mask, [Gap(int(i), float(t[i]), float(dt[i - 1])) for i in idx]


def straight_runs(x: np.ndarray, min_samples: int, rtol: float) -> np.ndarray:
    """Mask of samples in runs of at least ``min_samples`` that lie on one straight line.

    A sample k is "straight" when the second difference around it is zero to ``rtol`` of the
    first difference and float32 rounding of the values, with a non-zero slope (a constant
    signal, a saturated command, is not a ramp).
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    out = np.zeros(n, dtype=bool)
    if n < 3:
        return out
    d1 = np.diff(x)
    d2 = np.diff(d1)
    rounding = 4.0 * np.finfo(np.float32).eps * np.maximum(np.abs(x[1:-1]), 1.0)
    slope = np.maximum(np.abs(d1[:-1]), np.abs(d1[1:]))
    straight = (np.abs(d2) <= rtol * slope + rounding) & (slope > 2.0 * rounding)
    # straight[k] is about sample k+1 (with its neighbours k and k+2)
    flags = np.zeros(n, dtype=bool)
    flags[1:-1] = straight
    for s, e in _runs(flags):
        if e - s >= min_samples:
            out[max(s - 1, 0) : min(e + 1, n)] = True  # the neighbours lie on the line too
    return out


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) index pairs of the runs of True in a boolean mask (end exclusive)."""
    edges = np.diff(np.concatenate(([0], np.asarray(mask, dtype=np.int8), [0])))
    return list(
        zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True)
    )


def _stack(columns: Mapping[str, np.ndarray], names) -> np.ndarray | None:
    if all(n in columns for n in names):
        return np.stack([np.asarray(columns[n], dtype=float) for n in names], axis=1)
    return None


def detect(
    columns: Mapping[str, np.ndarray],
    config: QualityConfig = DEFAULT,
    onboard: Mapping[str, np.ndarray] | None = None,
) -> tuple[dict[str, np.ndarray], list[Gap]]:
    """Run every check on canonical ``columns``; returns {reason: mask} and the gaps.

    ``onboard`` adds channels that are logged onboard (for the extrapolation check) beyond
    the canonical ones present (``pwm*``, ``acc_*``, ``wx..wz`` are used when present).
    """
    t = np.asarray(columns["t"], dtype=float)
    n = t.size
    flags = {r: np.zeros(n, dtype=bool) for r in REASONS}

    required = [c for c in schema.names(schema.REQUIRED) if c in columns]
    inputs = [
        c for c in (*schema.names(schema.RPM), *schema.names(schema.PWM), "vbat") if c in columns
    ]
    for c in (*required, *inputs):
        flags["nonfinite"] |= ~np.isfinite(np.asarray(columns[c], dtype=float))

    pwm = _stack(columns, schema.names(schema.PWM))
    if pwm is not None:
        with np.errstate(invalid="ignore"):
            flags["pwm_out_of_range"] = ((pwm < 0) | (pwm > schema.PWM_MAX)).any(axis=1)
    rpm = _stack(columns, schema.names(schema.RPM))
    if rpm is not None:
        with np.errstate(invalid="ignore"):
            flags["rpm_out_of_range"] = ((rpm < 0) | (rpm > config.rpm_max)).any(axis=1)
    if "vbat" in columns:
        v = np.asarray(columns["vbat"], dtype=float)
        lo, hi = config.vbat_range_v
        with np.errstate(invalid="ignore"):
            flags["vbat_out_of_range"] = (v < lo) | (v > hi)

    groups = [
        [columns[c] for c in schema.names(g) if c in columns]
        for g in (schema.PWM, schema.ACCEL, schema.RATES)
    ]
    groups = [g for g in groups if g] + [[x] for x in (onboard or {}).values()]
    if len(groups) >= 2 and config.ramp_min_samples > 0:
        # the channels of one sensor are not independent (four motor commands of one mixer
        # ramp together when the flight is smooth): a group votes when most of its channels
        # are straight, and a fill needs two independent groups at once
        votes = np.zeros(n, dtype=np.int32)
        for g in groups:
            straight = sum(
                straight_runs(x, config.ramp_min_samples, config.ramp_rtol).astype(np.int32)
                for x in g
            )
            votes += straight * 2 > len(g)
        filled = votes >= 2
        period = nominal_period_s(t)
        for s, e in _runs(filled):
            tail = s == 0 or e == n
            long = (t[e - 1] - t[s]) > config.extrapolation_min_s - 0.5 * period
            flags["onboard_extrapolated" if tail or long else "onboard_gap"][s:e] = True

    pos = _stack(columns, schema.names(schema.POSITION))
    est = _stack(columns, schema.names(schema.ESTIMATE_POSITION))
    dt = np.diff(t)
    if est is not None:
        with np.errstate(invalid="ignore"):
            flags["estimate_divergence"] = (
                np.linalg.norm(est - pos, axis=1) > config.estimate_divergence_m
            )
            step = np.linalg.norm(np.diff(est, axis=0), axis=1)
            flags["estimate_jump"][1:] = step > config.jump_speed_m_s * np.maximum(dt, 1e-6)
    with np.errstate(invalid="ignore"):
        step = np.linalg.norm(np.diff(pos, axis=0), axis=1)
        flags["position_jump"][1:] = step > config.jump_speed_m_s * np.maximum(dt, 1e-6)

    q = _stack(columns, schema.names(schema.QUATERNION))
    with np.errstate(invalid="ignore"):
        flags["nonunit_quaternion"] = (
            np.abs(np.linalg.norm(q, axis=1) - 1.0) > config.quaternion_norm_tol
        )

    flags["gap"], gaps = find_gaps(t, config.gap_factor)
    return flags, gaps


def unit_flags(
    columns: Mapping[str, np.ndarray], valid: np.ndarray | None = None
) -> list[UnitFlag]:
    """Columns whose values look like the wrong unit (degrees in a radian column, ...).

    Only the ``valid`` samples are looked at (corrupt ones say nothing about units). These
    are flags for a person to read, not exclusions: the values may be right.
    """
    out: list[UnitFlag] = []

    def finite(name):
        x = np.asarray(columns[name], dtype=float)
        keep = np.isfinite(x) if valid is None else np.isfinite(x) & valid
        return x[keep]

    for name in ("roll", "pitch", "yaw"):  # optional Euler columns some logs carry
        if name in columns and finite(name).size and np.max(np.abs(finite(name))) > 2 * np.pi + 0.1:
            out.append(
                UnitFlag(
                    name,
                    f"|values| up to {np.max(np.abs(finite(name))):.1f}, "
                    "beyond 2 pi: degrees in a radian column?",
                )
            )
    for name in schema.names(schema.RATES):
        if name in columns and finite(name).size:
            p99 = float(np.percentile(np.abs(finite(name)), 99))
            if p99 > 35.0:  # 2000 deg/s, the gyroscope's full range, is 35 rad/s
                out.append(
                    UnitFlag(
                        name,
                        f"99th percentile |value| {p99:.1f} > 35 rad/s "
                        "(a gyroscope's full range): deg/s in a rad/s column?",
                    )
                )
    acc = [c for c in schema.names(schema.ACCEL) if c in columns]
    if len(acc) == 3:
        norm = np.linalg.norm(np.stack([finite(c) for c in acc], 1), axis=1)
        med = float(np.median(norm)) if norm.size else float("nan")
        if 0.5 < med < 2.0:
            out.append(
                UnitFlag(
                    "acc_x,acc_y,acc_z", f"median |specific force| {med:.2f}: in g, not m/s^2?"
                )
            )
    for group in (schema.POSITION, schema.ESTIMATE_POSITION):
        for c in schema.names(group):
            if c in columns and finite(c).size and np.max(np.abs(finite(c))) > 100.0:
                out.append(
                    UnitFlag(
                        c, f"|values| up to {np.max(np.abs(finite(c))):.0f}: mm in a metre column?"
                    )
                )
    if "vbat" in columns and finite("vbat").size:
        med = float(np.median(finite("vbat")))
        if med > 20.0:
            out.append(UnitFlag("vbat", f"median {med:.0f}: mV in a volt column?"))
    rpm = [c for c in schema.names(schema.RPM) if c in columns]
    if rpm:
        allr = np.concatenate([finite(c) for c in rpm])
        spinning = allr[allr > 0]
        if spinning.size and float(np.median(spinning)) < 4000.0:
            out.append(
                UnitFlag(
                    "rpm1..rpm4",
                    f"median spinning value {np.median(spinning):.0f}:"
                    " rad/s in a rev/min column? (Crazyflie hover is "
                    "~15,000-20,000 rev/min)",
                )
            )
    pwm = [c for c in schema.names(schema.PWM) if c in columns]
    if pwm:
        allp = np.concatenate([finite(c) for c in pwm])
        if allp.size and np.max(np.abs(allp)) <= 1.0:
            out.append(
                UnitFlag("pwm1..pwm4", "all values within [-1, 1]: a fraction, not 0-65535?")
            )
    return out
