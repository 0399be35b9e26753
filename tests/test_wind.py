"""Gaussian-vortex wind (Eq. 6-7): peak, direction, divergence, sampling, and the C plugin."""

from __future__ import annotations

import math

import numpy as np
import pytest

from suite.crazyflie import make_physics
from suite.dynamics import wind


def test_peak_of_one_vortex_is_at_r():
    """Fails if the vortex speed is not w_max r exp(-1/2) at distance r, or peaks elsewhere."""
    c, r, w = np.array([[0.5, -0.2, 1.0]]), np.array([0.8]), 1.5
    rho = np.linspace(0.01, 3.0, 3000)
    pts = c + np.stack([rho, np.zeros_like(rho), np.zeros_like(rho)], axis=1)
    speed = np.linalg.norm(wind.vortex_field(pts, c, r, [1.0], w), axis=1)
    assert rho[np.argmax(speed)] == pytest.approx(0.8, abs=2e-3)
    at_r = wind.vortex_field(c[0] + [0.8, 0, 0], c, r, [1.0], w)
    assert np.linalg.norm(at_r) == pytest.approx(w * 0.8 * math.exp(-0.5), rel=1e-12)
    assert wind.peak_speed_m_s(w, 0.8) == pytest.approx(w * 0.8 * math.exp(-0.5))


def test_direction_sign_and_no_vertical_wind():
    """Fails if sign +1 is not counter-clockwise seen from above, or the field has a z part."""
    v = wind.vortex_field([1.0, 0.0, 0.0], [[0, 0, 0]], [1.0], [1.0], 1.0)
    assert v[1] > 0 and abs(v[0]) < 1e-15 and v[2] == 0.0  # +y at +x: counter-clockwise
    v2 = wind.vortex_field([1.0, 0.0, 0.0], [[0, 0, 0]], [1.0], [-1.0], 1.0)
    np.testing.assert_allclose(v2, -v)


def test_field_is_divergence_free(rng):
    """Fails if the field has sources or sinks (central differences of several vortices)."""
    c = rng.uniform(-1, 1, (4, 3))
    r = rng.uniform(0.4, 1.5, 4)
    s = np.array([1.0, -1.0, 1.0, -1.0])
    pts = rng.uniform(-1.5, 1.5, (50, 3))
    h = 1e-5
    div = np.zeros(len(pts))
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        div += (
            wind.vortex_field(pts + e, c, r, s, 2.0)[:, k]
            - wind.vortex_field(pts - e, c, r, s, 2.0)[:, k]
        ) / (2 * h)
    scale = np.abs(wind.vortex_field(pts, c, r, s, 2.0)).max()
    assert np.abs(div).max() < 1e-7 * max(scale, 1.0)


def test_superposition_and_drift():
    """Fails if vortices do not add, or centres do not move as c0 + u t."""
    v = wind.Vortices(
        np.array([[0, 0, 1.0], [1, 0, 1.0]]),
        np.array([[0.1, 0, 0], [0, 0.2, 0]]),
        np.array([0.5, 0.7]),
        np.array([1.0, -1.0]),
        2.0,
    )
    p = np.array([0.4, 0.3, 1.1])
    t = 2.5
    single = [
        wind.vortex_field(p, v.centers(t)[k : k + 1], v.radii_m[k : k + 1], v.signs[k : k + 1], 2.0)
        for k in range(2)
    ]
    np.testing.assert_allclose(v.velocity(p, t), single[0] + single[1])
    np.testing.assert_allclose(v.centers(t), [[0.25, 0, 1.0], [1, 0.5, 1.0]])


def test_sampling_is_seeded_and_calm_draws_nothing():
    """Fails if sampling uses global random state, or calm air gets vortices."""
    a = wind.sample(np.random.RandomState(7), 1.5)
    b = wind.sample(np.random.RandomState(7), 1.5)
    np.testing.assert_array_equal(a.centers0_m, b.centers0_m)
    cfg = wind.VortexSampling()
    assert cfg.count_min <= a.count <= cfg.count_max
    assert np.all((a.radii_m >= cfg.radius_min_m) & (a.radii_m <= cfg.radius_max_m))
    assert wind.sample(np.random.RandomState(7), 0.0).count == 0
    with pytest.raises(ValueError):
        wind.sample(np.random.RandomState(7), -1.0)
    with pytest.raises(ValueError):
        wind.vortex_field([0, 0, 0], [[0, 0, 0]], [0.0], [1.0], 1.0)


def test_plugin_wind_matches_numpy_along_a_flight(nominal):
    """Fails if the wind the C plugin applies (at the CoM, at the substep's time) differs from
    the numpy field: vortex table layout, drift in time, signs.
    """
    physics = make_physics(nominal)
    vort = wind.sample(np.random.RandomState(11), 2.0)
    with physics.reset_context():
        physics.data.qpos[0:3] = (0.2, 0.1, 1.0)
        physics.data.qvel[0:3] = (0.5, -0.3, 0.0)
        physics.data.act[:4] = 1500.0
        physics.set_rotor_commands(1515.0)
        physics.set_wind(vort)
    back = physics.vortices()
    np.testing.assert_allclose(back.centers0_m, vort.centers0_m)
    np.testing.assert_allclose(back.signs, vort.signs)
    for _ in range(20):
        physics.step(7)
        physics.forward()  # the plugin's diagnostics of the current state
        com = physics.data.xipos[1]
        plugin_w = physics.data.plugin_state[3:6]
        np.testing.assert_allclose(
            plugin_w, vort.velocity(com, physics.time()), rtol=1e-10, atol=1e-14
        )
