"""The landing reward, Eq. 8, against hand computations."""

from __future__ import annotations

import math

import pytest

from suite.rewards import landing_reward, terminal_reward


def test_far_from_the_target_only_r1():
    """Fails if R1 = -d^2/c^2 - 1 is wrong or R2 is paid outside c."""
    r = landing_reward([0.3, 0.4, 0.0], [0, 0, 0], 0.1, 0.2, [1000] * 4, c_m=0.2, p_max_rad_s=2000)
    assert r == pytest.approx(-(0.25 / 0.04) - 1)  # d = 0.5


def test_inside_c_adds_r2():
    """Fails if R2 = 1 - 0.5 (max(|pitch|,|roll|)/pi + max P / P_max) is wrong inside c."""
    r = landing_reward(
        [0.06, 0.08, 0.0], [0, 0, 0], -0.3, 0.1, [1000, 1200, 900, 1100], c_m=0.2, p_max_rad_s=2000
    )
    r1 = -(0.01 / 0.04) - 1
    r2 = 1 - 0.5 * (0.3 / math.pi + 1200 / 2000)
    assert r == pytest.approx(r1 + r2)


def test_boundary_d_equal_c_is_outside():
    """Fails if the d >= c branch of Eq. 8 is not taken at d == c."""
    r = landing_reward([0.2, 0.0, 0.0], [0, 0, 0], 0.0, 0.0, [0] * 4, c_m=0.2, p_max_rad_s=1)
    assert r == pytest.approx(-2.0)


def test_terminal_reward_completes_the_horizon():
    """Fails if a terminating step does not carry its reward for every remaining step."""
    assert terminal_reward(-2.0, 9) == -20.0
    assert terminal_reward(-2.0, 0) == -2.0
    with pytest.raises(ValueError):
        landing_reward([0, 0, 0], [0, 0, 0], 0, 0, [0] * 4, c_m=0.0)
