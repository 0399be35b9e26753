"""The battery of a parameter set's ``[battery]`` section, fitted to the logged vbat traces.

Model, per flight f (t from the first sample with every motor running; load = the rotors'
thrust as a fraction of their maximum, sum_i omega_i^2 / (4 omega_max^2), with omega_i the
rotor speed the motor map gives the command held before the voltage sample, under which it
was measured, and omega_max the set's rotor-speed limit, as the simulator's battery computes
it)::

    vbat = a_f - drain_v_per_s * t - sag_v_per_load * load

with one start voltage a_f per flight and the two slopes shared by all flights. The slopes
are the within-flight least-squares solution (each flight's means removed, which is the same
as fitting the a_f jointly); the start voltage is the median of the a_f. Intervals are 95 %
bootstrap intervals over flights (whole flights resampled). Only samples where the logged
voltage changes are used (a power log slower than the sample grid repeats its last value) and
only samples the log's quality checks keep.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from suite.flightlog import FlightLog
from suite.params import MotorMap

#: fewer running samples than this and a flight's trace is not used
MIN_SAMPLES = 50


@dataclass(frozen=True)
class Trace:
    """One flight's fresh vbat samples with the motors running."""

    flight_id: str
    t_s: np.ndarray  # from the first running sample
    load: np.ndarray  # sum omega^2 / (4 omega_max^2)
    vbat_v: np.ndarray


def flight_trace(log: FlightLog, mm: MotorMap, omega_max_rad_s: float) -> Trace | None:
    """The flight's trace (see the module docstring), or None without PWM inputs and vbat or
    with fewer than :data:`MIN_SAMPLES` running samples.
    """
    if log.input_kind != "pwm" or not log.has("vbat"):
        return None
    pwm = log.pwm
    vbat = np.asarray(log["vbat"], dtype=float)
    running = np.all(pwm > 0, axis=1) & np.isfinite(vbat) & log.valid
    if running.sum() < MIN_SAMPLES:
        return None
    fresh = np.r_[True, np.diff(vbat) != 0]
    # a voltage sample is measured under the command held before it (sample k - 1's)
    keep = np.r_[False, running[1:] & running[:-1]] & fresh
    t0 = log.t[np.argmax(running)]
    omega = mm.rotor_speed_rad_s(pwm)
    load = np.mean((omega / omega_max_rad_s) ** 2, axis=1)
    load_before = np.r_[load[0], load[:-1]]
    return Trace(log.flight_id, log.t[keep] - t0, load_before[keep], vbat[keep])


@dataclass(frozen=True)
class _Stats:
    """Per-flight sufficient statistics of the within-flight regression."""

    n: np.ndarray  # (F,)
    mean: np.ndarray  # (F, 3): t, load, vbat
    sxx: np.ndarray  # (F, 2, 2) centred [-t, -load] products
    sxy: np.ndarray  # (F, 2) centred [-t, -load] times centred vbat
    syy: np.ndarray  # (F,)


def _stats(traces: list[Trace]) -> _Stats:
    n, mean, sxx, sxy, syy = [], [], [], [], []
    for tr in traces:
        x = np.column_stack([-tr.t_s, -tr.load])
        mx, my = x.mean(axis=0), float(tr.vbat_v.mean())
        xc, yc = x - mx, tr.vbat_v - my
        n.append(tr.t_s.size)
        mean.append([tr.t_s.mean(), tr.load.mean(), my])
        sxx.append(xc.T @ xc)
        sxy.append(xc.T @ yc)
        syy.append(float(yc @ yc))
    return _Stats(np.array(n), np.array(mean), np.array(sxx), np.array(sxy), np.array(syy))


def _solve(st: _Stats, counts: np.ndarray) -> tuple[float, float, np.ndarray, float]:
    """(drain, sag, start voltages of the drawn flights, residual rms) for flight weights."""
    theta = np.linalg.solve(
        np.einsum("f,fij->ij", counts, st.sxx), np.einsum("f,fi->i", counts, st.sxy)
    )
    starts = st.mean[:, 2] + theta[0] * st.mean[:, 0] + theta[1] * st.mean[:, 1]
    sse = counts @ (st.syy - 2.0 * st.sxy @ theta + np.einsum("i,fij,j->f", theta, st.sxx, theta))
    rms = float(np.sqrt(max(sse, 0.0) / float(counts @ st.n)))
    return float(theta[0]), float(theta[1]), np.repeat(starts, counts.astype(int)), rms


@dataclass(frozen=True)
class BatteryFit:
    """The fitted ``[battery]`` values, their intervals over flights and the data."""

    v_start_v: float
    drain_v_per_s: float
    sag_v_per_load: float
    ci95: dict[str, tuple[float, float]]
    flights: int
    samples: int
    residual_rms_v: float

    def as_dict(self) -> dict:
        """Plain data (the result document's ``battery``)."""
        return {
            "v_start_v": self.v_start_v,
            "drain_v_per_s": self.drain_v_per_s,
            "sag_v_per_load": self.sag_v_per_load,
            "ci95": {k: list(v) for k, v in self.ci95.items()},
            "flights": self.flights,
            "samples": self.samples,
            "residual_rms_v": self.residual_rms_v,
            "interval_method": "95 % bootstrap over flights (whole flights resampled)",
        }


def fit(traces: list[Trace], bootstrap: int, rng: np.random.Generator) -> BatteryFit:
    """Fits the model (module docstring) to flight traces; needs at least 2 flights."""
    if len(traces) < 2:
        raise ValueError(f"the battery fit needs at least 2 flights with vbat, got {len(traces)}")
    st = _stats(traces)
    f = len(traces)
    drain, sag, starts, rms = _solve(st, np.ones(f))
    draws = []
    for _ in range(bootstrap):
        counts = np.bincount(rng.integers(0, f, f), minlength=f).astype(float)
        d, s, a, _ = _solve(st, counts)
        draws.append((float(np.median(a)), d, s))
    lo, hi = np.percentile(np.array(draws), [2.5, 97.5], axis=0)
    names = ("v_start_v", "drain_v_per_s", "sag_v_per_load")
    return BatteryFit(
        float(np.median(starts)),
        drain,
        sag,
        {k: (float(a), float(b)) for k, a, b in zip(names, lo, hi, strict=True)},
        f,
        int(st.n.sum()),
        rms,
    )


def fit_logs(
    logs: list[FlightLog],
    mm: MotorMap,
    omega_max_rad_s: float,
    bootstrap: int,
    rng: np.random.Generator,
) -> BatteryFit | None:
    """The battery fitted to every log with PWM inputs and vbat; None with fewer than 2."""
    traces = [tr for log in logs if (tr := flight_trace(log, mm, omega_max_rad_s)) is not None]
    if len(traces) < 2:
        return None
    return fit(traces, bootstrap, rng)
