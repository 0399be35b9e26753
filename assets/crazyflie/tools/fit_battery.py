"""Fits the battery model of a parameter set's [battery] section to NanoBench vbat traces.

Model, per flight f (t from the first sample with the motors running, load = the rotors'
thrust as a fraction of their maximum through the set's motor map)::

    vbat = a_f - drain_v_per_s * t - sag_v_per_load * load

with one start voltage a_f per flight and the two slopes shared. The start voltage written is
the median of the a_f; the intervals are 95 % bootstrap intervals over flights (flights are
resampled, not samples). Only samples where the logged voltage changes are used (the power
log runs at about 8 Hz on the 100 Hz grid) and samples the quality checks exclude are dropped.

Usage::

    python assets/crazyflie/tools/fit_battery.py NANOBENCH_FOLDER [--params nanobench-fitted]

Prints the [battery] section (TOML) with the figures and their provenance.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from suite import params as params_lib
from suite.flightlog import nanobench


def flight_samples(log, p: params_lib.ParameterSet):
    """(t_s, load, vbat_v) of one flight's airborne samples where vbat was logged anew."""
    mm = p.motor_map
    if not log.has("vbat") or log.pwm is None:
        return None
    pwm = log.pwm
    vbat = log["vbat"]
    running = np.all(pwm > 0, axis=1) & np.isfinite(vbat) & log.valid
    if running.sum() < 50:
        return None
    fresh = np.r_[True, np.diff(vbat) != 0]
    keep = running & fresh
    t0 = log.t[np.argmax(running)]
    rpm = mm["rpm_const"] + mm["rpm_per_pwm"] * np.clip(pwm, 0, 65535)
    rpm_max = p.max_rotor_speed_rad_s / params_lib.RPM_TO_RAD_S
    load = np.mean((rpm / rpm_max) ** 2, axis=1)
    return log.t[keep] - t0, load[keep], vbat[keep]


def fit(flights):
    """Shared (drain, sag) and per-flight intercepts by least squares; returns drain, sag, a."""
    n = len(flights)
    rows = sum(len(f[0]) for f in flights)
    A = np.zeros((rows, 2 + n))
    y = np.zeros(rows)
    i = 0
    for k, (t, load, v) in enumerate(flights):
        m = len(t)
        A[i : i + m, 0] = -t
        A[i : i + m, 1] = -load
        A[i : i + m, 2 + k] = 1.0
        y[i : i + m] = v
        i += m
    x, *_ = np.linalg.lstsq(A, y, rcond=None)
    resid = y - A @ x
    return float(x[0]), float(x[1]), x[2:], float(np.sqrt(np.mean(resid**2)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder")
    ap.add_argument("--params", default="nanobench-fitted")
    ap.add_argument("--bootstrap", type=int, default=200)
    args = ap.parse_args(argv)
    p = params_lib.load(args.params)
    if not p.motor_map:
        print(f"{args.params}: needs a [motor_map]", file=sys.stderr)
        return 2
    flights = []
    for path in nanobench.find_flights(args.folder):
        s = flight_samples(nanobench.read(path), p)
        if s is not None:
            flights.append(s)
    drain, sag, a, rms = fit(flights)
    rng = np.random.default_rng(0)
    boot = []
    for _ in range(args.bootstrap):
        pick = rng.integers(0, len(flights), len(flights))
        d, s, aa, _ = fit([flights[j] for j in pick])
        boot.append((d, s, float(np.median(aa))))
    lo, hi = np.percentile(np.array(boot), [2.5, 97.5], axis=0)
    n = sum(len(f[0]) for f in flights)
    print("[battery]")
    print(
        f"v_start_v = {float(np.median(a))!r}  # median start voltage of {len(flights)} "
        f"flights; 95 % interval over flights [{lo[2]:.4f}, {hi[2]:.4f}]"
    )
    print(f"drain_v_per_s = {drain!r}  # 95 % interval over flights [{lo[0]:.5f}, {hi[0]:.5f}]")
    print(f"sag_v_per_load = {sag!r}  # 95 % interval over flights [{lo[1]:.4f}, {hi[1]:.4f}]")
    print(
        f'fitted_from = "assets/crazyflie/tools/fit_battery.py on NanoBench ({len(flights)} '
        f'flights, {n} vbat samples, residual rms {rms * 1000:.1f} mV)"'
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
