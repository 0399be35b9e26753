"""The motor-map candidate's maths (suite.sysid.rotor_speed) on synthetic flights, no MuJoCo."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from suite import params as params_lib
from suite.dynamics.rotations import quat_to_mat
from suite.params import MotorMap
from suite.sysid import fit as fit_lib
from suite.sysid import rotor_speed
from suite.sysid import terms as T
from suite.sysid.data import FlightData, make_windows

MAP = MotorMap(4070.3, 0.2685, 0.43, 3.7)


def _flight(rng: np.random.Generator, k: int) -> FlightData:
    """A 2 s flight at 100 Hz: smooth PWM commands about hover, a sagging battery, small
    tilts and rates, moving at up to ~0.5 m/s (the states need not obey any dynamics here).
    """
    t = np.arange(0.0, 2.0, 0.01)
    n = t.size
    phase = rng.uniform(0, 2 * np.pi, (1, 4))
    pwm = 40000 + 3000 * np.sin(2.0 * t[:, None] + phase) + 200 * rng.standard_normal((n, 4))
    vbat = 3.95 - 0.002 * t + 0.01 * rng.standard_normal(n)
    ang = 0.1 * np.sin(1.5 * t[:, None] + rng.uniform(0, 6, (1, 3)))
    half = 0.5 * ang
    q = np.column_stack([np.ones(n), half]) / np.sqrt(1 + (half**2).sum(axis=1))[:, None]
    p = np.column_stack([0.3 * np.sin(t), 0.2 * np.cos(t), 0.5 + 0.1 * t])
    v = np.gradient(p, t, axis=0)
    w = 0.5 * np.sin(3.0 * t[:, None] + rng.uniform(0, 6, (1, 3)))
    good = np.ones(n, dtype=bool)
    return FlightData(
        f"f{k}",
        t,
        p,
        v,
        q,
        quat_to_mat(q),
        w,
        MAP.rotor_speed_rad_s(pwm),
        vbat,
        "pwm",
        good,
        make_windows(t, good, 0.05),
        pwm=pwm,
        motor_map=MAP,
    )


def _spec(veh: T.Vehicle, tau_s: float = 0.0) -> fit_lib.ModelSpec:
    """The declared model of a set with drag: thrust, roll-pitch and yaw torques, drag; the
    torques and the drag held as the motor-map candidate holds them, the thrust scale free
    (no prior: a prior would pull it, and the slope with it, off the synthetic truth).
    """
    thrust = T.Thrust(veh)
    spec = fit_lib.ModelSpec(
        [thrust, T.RotorTorque(veh, thrust), T.YawTorque(veh), T.Drag(veh)], tau_s
    )
    spec.priors.update(rotor_speed.held_priors(spec))
    return spec


@pytest.fixture(scope="module")
def design():
    rng = np.random.default_rng(0)
    veh = T.Vehicle.from_params(params_lib.load())
    return fit_lib.Design([_flight(rng, k) for k in range(4)], veh)


BOTH = rotor_speed.SLOPE_AND_INTERCEPT


def _stacks(design, spec):
    flights = list(range(len(design.flights)))
    return rotor_speed.MapStacks.build(design, spec, flights, MAP, BOTH)


@pytest.mark.parametrize("tau_s", [0.0, 0.03])
def test_features_are_exactly_quadratic_in_the_line(design, tau_s):
    """Fails if the features interpolated from the six lines of the stacks differ from the
    features computed through the map at another line (intercept 3,700 rpm, slope 0.25:
    -9 % and -6.9 %), or the derivatives from finite differences of the interpolation:
    thrust, torques and drag through the battery factor, without and with a 30 ms motor lag
    (the candidate's fit rests on this).
    """
    spec = _spec(design.veh, tau_s)
    stacks = _stacks(design, spec)
    x = np.array([3700.0, 0.25])
    flights = list(range(len(design.flights)))
    direct, _, _ = design.stack(
        dataclasses.replace(spec, motor_map=rotor_speed.with_line(MAP, BOTH, x)), flights
    )
    scale = np.abs(direct).max(axis=(0, 1))
    assert np.max(np.abs(stacks.X(x) - direct).max(axis=(0, 1)) / scale) < 1e-9
    slope_only = stacks.only(rotor_speed.SLOPE)
    direct_s, _, _ = design.stack(
        dataclasses.replace(spec, motor_map=rotor_speed.with_line(MAP, ("rpm_per_pwm",), [0.25])),
        flights,
    )
    assert np.max(np.abs(slope_only.X([0.25]) - direct_s).max(axis=(0, 1)) / scale) < 1e-9
    for i, h in enumerate((0.01, 1e-6)):
        e = np.eye(2)[i] * h
        fd = (stacks.X(x + e) - stacks.X(x - e)) / (2 * h)
        assert np.max(np.abs(stacks.dX(x)[i] - fd).max(axis=(0, 1)) / (scale / x[i])) < 1e-6


def _slower_windows(design, x=(4070.3, 0.25)):
    """(spec, stacks about the declared line, the set's parameters, the stacks with the
    windows of the line ``x`` (intercept, slope) as targets, their channel scales).
    """
    spec = _spec(design.veh)
    stacks = _stacks(design, spec)
    nominal = np.concatenate([t.nominal for t in spec.terms])
    slower = dataclasses.replace(stacks, r0=np.einsum("mcp,p->mc", stacks.X(x), nominal))
    return spec, stacks, nominal, slower, fit_lib.channel_scales(slower.r0)


def test_slope_is_recovered_from_windows_of_a_slower_map(design):
    """Fails if Gauss-Newton on the slope, started at the declared 0.2685, does not recover
    the slope 0.25 that made the windows (to 1e-6 relative), with the thrust scale 1 and the
    held torque and drag terms at the set's values; if the slope and the intercept together
    do not recover a line of intercept 3,700 rpm and slope 0.25; or if windows of the
    declared map with the thrust alone scaled by 0.9 (a payload: torques and drag unchanged)
    give another line than the declared one.
    """
    spec, stacks, nominal, slower, scales = _slower_windows(design)
    slope_only = slower.only(rotor_speed.SLOPE)
    bounds = rotor_speed.line_bounds(MAP, rotor_speed.SLOPE)
    x, theta = rotor_speed.fit_line(slope_only, spec, scales, bounds)
    assert x[0] == pytest.approx(0.25, rel=1e-6)
    assert theta[0] == pytest.approx(1.0, rel=1e-6)
    assert theta[1:] == pytest.approx(nominal[1:], rel=1e-6)

    spec, stacks, nominal, other, scales = _slower_windows(design, (3700.0, 0.25))
    x, theta = rotor_speed.fit_line(other, spec, scales, rotor_speed.line_bounds(MAP, BOTH))
    assert x == pytest.approx([3700.0, 0.25], rel=1e-6)

    payload = nominal.copy()
    payload[0] = 0.9
    heavy = dataclasses.replace(stacks, r0=np.einsum("mcp,p->mc", stacks.X(stacks.x0), payload))
    scales = fit_lib.channel_scales(heavy.r0)
    x, theta = rotor_speed.fit_line(heavy, spec, scales, rotor_speed.line_bounds(MAP, BOTH))
    assert x == pytest.approx([4070.3, 0.2685], rel=1e-6)  # the torques and the drag pin it
    assert theta[0] == pytest.approx(0.9, rel=1e-6)


def test_line_interval_is_over_flights(design):
    """Fails if the interval over resampled flights of noise-free windows of slope 0.25 is
    not 0.25 at both ends (to 1e-9), or if fewer than 2 draws are accepted silently.
    """
    spec, _, _, slower, scales = _slower_windows(design)
    slope_only = slower.only(rotor_speed.SLOPE)
    bounds = rotor_speed.line_bounds(MAP, rotor_speed.SLOPE)
    rng = np.random.default_rng(0)
    ((lo, hi),) = rotor_speed.line_interval(slope_only, spec, scales, bounds, [0.25], 20, rng)
    assert lo == pytest.approx(0.25, rel=1e-9) and hi == pytest.approx(0.25, rel=1e-9)
    with pytest.raises(ValueError, match="at least 2"):
        rotor_speed.line_interval(slope_only, spec, scales, bounds, [0.25], 0, rng)
