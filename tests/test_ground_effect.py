"""Ground effect (Shi et al. form): hand values, tilt switch, and the C plugin's force."""

from __future__ import annotations

import numpy as np
import pytest

from suite.crazyflie import make_physics
from suite.dynamics import ground_effect as ge

COEFF, RP = 11.36859, 2.31348e-2


def test_gain_by_hand(nominal):
    """Fails if the gain formula, the clip or its derived height are wrong."""
    clip = nominal.ge_h_clip_m
    assert ge.ground_effect_gain(0.1, COEFF, RP, clip) == pytest.approx(
        COEFF * (RP / 0.4) ** 2
    )  # 0.03803
    assert ge.ground_effect_gain(0.1, COEFF, RP, clip) == pytest.approx(0.0380293, rel=1e-5)
    assert ge.ground_effect_gain(0.01, COEFF, RP, clip) == pytest.approx(4 / 15)  # clipped
    assert ge.ground_effect_gain(clip, COEFF, RP, clip) == pytest.approx(4 / 15)


def test_no_ground_effect_when_tilted_past_the_limit():
    """Fails if ground effect is applied to a drone past |roll| or |pitch| = max tilt."""
    t = np.full(4, 0.07)
    h = np.full(4, 0.05)
    assert np.all(ge.ground_effect_thrust(t, h, COEFF, RP, 0.0378, roll_rad=0.3) > 0)
    assert np.all(ge.ground_effect_thrust(t, h, COEFF, RP, 0.0378, roll_rad=1.6) == 0)
    assert np.all(ge.ground_effect_thrust(t, h, COEFF, RP, 0.0378, pitch_rad=-1.6) == 0)


def test_plugin_ground_effect_near_the_floor(nominal):
    """Fails if the plugin's ground effect differs from the formula for a tilted drone a few
    centimetres up (per-rotor heights, along body z).
    """
    physics = make_physics(nominal)
    with physics.reset_context():
        physics.data.qpos[2] = 0.06
        physics.data.qpos[3:7] = [np.cos(0.1), np.sin(0.1), 0.0, 0.0]  # roll 0.2 rad
        physics.data.act[:4] = 1500.0
        physics.set_rotor_commands(1500.0)
    d = physics.data
    R = physics.rotation_matrix()
    heights = d.site_xpos[[physics.model.name2id(f"cf2_rotor_{i}", "site") for i in range(4)], 2]
    assert heights.max() - heights.min() > 0.005
    thrust = np.asarray(nominal.kf_n_s2_per_rad2) * 1500.0**2
    extra = ge.ground_effect_thrust(
        thrust, heights, nominal.ge_coeff, nominal.prop_radius_m, nominal.ge_h_clip_m, 0.2, 0.0
    )
    np.testing.assert_allclose(physics.ground_effect_force(), extra.sum() * R[:, 2], rtol=1e-10)
    assert physics.ground_effect_force()[2] > 0.01 * nominal.weight_n


def test_ground_effect_is_measured_from_the_floor(nominal):
    """Fails if the ground effect ignores a floor that is not at z = 0 (the parameter set's
    environment.floor_height_m), e.g. by using the world height of the rotors.
    """
    import dataclasses

    p = dataclasses.replace(nominal, floor_height_m=0.5)
    physics = make_physics(p)
    with physics.reset_context():
        physics.data.qpos[2] = 0.56  # rotors 6 cm above the raised floor
        physics.data.act[:4] = 1500.0
        physics.set_rotor_commands(1500.0)
    thrust = np.asarray(p.kf_n_s2_per_rad2) * 1500.0**2
    extra = ge.ground_effect_thrust(
        thrust, np.full(4, 0.06), p.ge_coeff, p.prop_radius_m, p.ge_h_clip_m
    )
    assert physics.ground_effect_force()[2] == pytest.approx(extra.sum(), rel=1e-9)
    assert physics.height_above_ground() == pytest.approx(0.56 - 0.5 - 0.02, abs=1e-9)


# ---- the Cheeseman & Bennett (1955) shape ------------------------------------------------


def test_cheeseman_gain_by_hand(nominal):
    """Fails if the Cheeseman-Bennett gain is not 1 / (1 - coeff (r_p / 4h)^2) - 1 (with
    coeff = 1 the classic form), keeps no clip, or an unknown shape is accepted."""
    clip = nominal.ge_h_clip_m
    q2 = (RP / 0.4) ** 2
    assert ge.ground_effect_gain(0.1, 1.0, RP, clip, "cheeseman") == pytest.approx(
        1 / (1 - q2) - 1, rel=1e-12
    )
    assert ge.ground_effect_gain(0.1, COEFF, RP, clip, "cheeseman") == pytest.approx(
        0.0380293 / (1 - 0.0380293), rel=1e-5
    )
    # at and below the clip: coeff q^2 = 4/15, so 1 / (1 - 4/15) - 1 = 4/11
    assert ge.ground_effect_gain(0.01, COEFF, RP, clip, "cheeseman") == pytest.approx(4 / 11)
    with pytest.raises(ValueError, match="unknown ground-effect shape"):
        ge.ground_effect_gain(0.1, COEFF, RP, clip, "hayden")


@pytest.mark.parametrize("shape", ["shi", "cheeseman"])
def test_plugin_force_equals_the_pure_function_for_each_shape(nominal, shape):
    """Fails if the C plugin's ground-effect force differs from the pure function's for the
    shape at rotor heights below the clip, near it and well above it (level drone)."""
    import dataclasses

    p = dataclasses.replace(nominal, ge_shape=shape)
    physics = make_physics(p)
    forces = []
    for rotor_height in (0.01, 0.03, 0.05, 0.1, 0.3):
        with physics.reset_context():
            physics.data.qpos[2] = rotor_height
            physics.data.act[:4] = 1500.0
            physics.set_rotor_commands(1500.0)
        sites = [physics.model.name2id(f"cf2_rotor_{i}", "site") for i in range(4)]
        heights = physics.data.site_xpos[sites, 2]
        thrust = np.asarray(p.kf_n_s2_per_rad2) * 1500.0**2
        extra = ge.ground_effect_thrust(
            thrust, heights, p.ge_coeff, p.prop_radius_m, p.ge_h_clip_m, shape=shape
        )
        got = physics.ground_effect_force()
        assert got[2] == pytest.approx(extra.sum(), rel=1e-12), rotor_height
        forces.append(got[2])
    assert forces[0] == forces[1]  # both below the clip
    assert forces[1] > forces[2] > forces[3] > forces[4] > 0


def test_cheeseman_pushes_harder_than_shi_with_the_same_coefficient(nominal):
    """Fails if the plugin flies the same force for both shapes (the shape is not passed)."""
    import dataclasses

    out = {}
    for shape in ("shi", "cheeseman"):
        physics = make_physics(dataclasses.replace(nominal, ge_shape=shape))
        with physics.reset_context():
            physics.data.qpos[2] = 0.05
            physics.data.act[:4] = 1500.0
            physics.set_rotor_commands(1500.0)
        out[shape] = physics.ground_effect_force()[2]
    g = out["shi"] / (np.asarray(nominal.kf_n_s2_per_rad2).sum() * 1500.0**2)
    assert out["cheeseman"] == pytest.approx(out["shi"] / (1 - g), rel=1e-9)


def _with_ground_effect(text: str, tmp_path, lines: str):
    from suite import params as params_lib

    path = tmp_path / "ge.toml"
    path.write_text(
        text.replace('name = "cf2x_pybullet"', 'name = "ge"').replace(
            "[ground_effect]\n", f"[ground_effect]\n{lines}\n"
        )
    )
    return params_lib.load(path)


def test_shape_field_is_checked(tmp_path):
    """Fails if a set without ``ground_effect.shape`` is not "shi", "cheeseman" is not read,
    an unknown shape loads or its error does not name the field, or a Cheeseman-Bennett
    set whose clip reaches the singularity (coeff (r_p / 4 h_clip)^2 >= 1) loads."""
    from suite import params as params_lib

    text = (params_lib.PARAMS_DIR / "cf2x_pybullet.toml").read_text()
    assert params_lib.load().ge_shape == "shi"
    assert _with_ground_effect(text, tmp_path, 'shape = "cheeseman"').ge_shape == "cheeseman"
    with pytest.raises(params_lib.ParameterError, match=r"field 'ground_effect\.shape'.*shi"):
        _with_ground_effect(text, tmp_path, 'shape = "bennett"')
    with pytest.raises(params_lib.ParameterError, match=r"field 'ground_effect\.shape'"):
        _with_ground_effect(text, tmp_path, "shape = 1")
    with pytest.raises(params_lib.ParameterError, match=r"'ground_effect\.shape'.*below 1"):
        _with_ground_effect(text, tmp_path, 'shape = "cheeseman"\nh_clip_m = 0.005')
