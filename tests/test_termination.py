"""The end-of-episode rules (suite.termination) on plain arrays: no physics is stepped."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from suite import termination as T
from suite.landing import LandingConfig
from suite.metrics import EpisodeMetrics

CFG = LandingConfig()
ROOT = Path(__file__).resolve().parents[1]


def _one(touching=False, speed=math.nan, tilt=0.0, pos=(0.0, 0.0, 1.0), steps=1):
    cause = T.end_cause(touching, speed, tilt, np.array(pos), steps, CFG)
    return cause, T.OUTCOME_NAMES[T.CAUSE_OUTCOME[cause]], T.reason(cause, speed, tilt)


@pytest.mark.parametrize(
    "case, want",
    [
        (dict(), (T.RUNNING, None, "")),
        (
            dict(touching=True, speed=1.6, tilt=0.1),
            (T.TOUCHDOWN_FAST, "crashed", "touchdown at 1.60 m/s"),
        ),
        (
            dict(touching=True, speed=1.5, tilt=0.51),
            (T.TOUCHDOWN_TILTED, "crashed", "touchdown tilted 0.51 rad"),
        ),
        (dict(touching=True, speed=1.5, tilt=0.5), (T.TOUCHDOWN, "landed", "")),
        (dict(tilt=1.21), (T.TILTED_IN_FLIGHT, "crashed", "tilt 1.21 rad in flight")),
        (dict(pos=(-2.51, 0.0, 1.0)), (T.OUT_OF_DOMAIN, "crashed", "left the flight domain")),
        (dict(pos=(0.0, 2.51, 1.0)), (T.OUT_OF_DOMAIN, "crashed", "left the flight domain")),
        (dict(pos=(0.0, 0.0, 3.51)), (T.OUT_OF_DOMAIN, "crashed", "left the flight domain")),
        (dict(pos=(2.5, -2.5, 3.5)), (T.RUNNING, None, "")),
        (dict(steps=CFG.max_steps), (T.TIME_LIMIT, "timeout", "")),
        (dict(steps=CFG.max_steps - 1), (T.RUNNING, None, "")),
    ],
)
def test_each_rule(case, want):
    """Fails if a rule's threshold (strict or not), outcome or message changes."""
    assert _one(**case) == want


def test_rules_apply_in_priority_order():
    """Fails if touchdown does not come first (speed before tilt), then the tilt in flight,
    then the domain, then the time limit.
    """
    far, last = (3.0, 0.0, 4.0), CFG.max_steps
    assert _one(True, 2.0, 0.9, far, last)[0] == T.TOUCHDOWN_FAST
    assert _one(True, 0.2, 1.3, far, last)[0] == T.TOUCHDOWN_TILTED
    assert _one(True, 0.2, 0.1, far, last)[0] == T.TOUCHDOWN
    assert _one(False, 9.0, 1.3, far, last)[0] == T.TILTED_IN_FLIGHT
    assert _one(False, 9.0, 0.1, far, last)[0] == T.OUT_OF_DOMAIN


def test_one_world_and_n_worlds_agree_bit_for_bit():
    """Fails if the vector form of a rule (end_causes, speed_m_s, finite_actions) gives any
    world another cause or another bit than the one-world form.
    """
    rng = np.random.default_rng(0)
    n = 4000
    touching = rng.uniform(size=n) < 0.5
    vel = rng.normal(0.0, 1.0, (n, 3))
    tilt = rng.uniform(0.0, 1.4, n)
    pos = rng.uniform([-2.7, -2.7, 0.0], [2.7, 2.7, 3.7], (n, 3))
    steps = rng.integers(CFG.max_steps - 20, CFG.max_steps + 1, n)
    speed = T.speed_m_s(vel)
    for k in range(n):
        v = vel[k]
        assert speed[k] == math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        assert T.speed_m_s(v) == speed[k]
    causes = T.end_causes(touching, speed, tilt, pos, steps, CFG)
    one = [
        T.end_cause(touching[k], speed[k], tilt[k], pos[k], int(steps[k]), CFG) for k in range(n)
    ]
    np.testing.assert_array_equal(causes, one)
    assert set(causes) == set(range(7))  # every after-step cause occurs
    actions = rng.normal(size=(50, 3))
    actions[3, 1], actions[7, 0], actions[9] = np.nan, -np.inf, 1e308
    with np.errstate(over="ignore"):  # 3e308 overflows: not finite
        ok = T.finite_actions(actions)
        assert [bool(T.finite_actions(a)) for a in actions] == list(ok)
    assert list(np.flatnonzero(~ok)) == [3, 7, 9]


def test_terminates_all_but_timeout():
    """Fails if timeout or a running episode gets discount 0, or another outcome does not."""
    codes = np.array([T.RUNNING, T.LANDED, T.CRASHED, T.TIMEOUT, T.DIVERGED])
    assert list(T.terminates(codes)) == [False, True, True, False, True]
    assert [bool(T.terminates(int(c))) for c in codes] == [False, True, True, False, True]
    assert list(T.CAUSE_OUTCOME[[T.BAD_ACTION, T.UNSTABLE, T.NON_FINITE]]) == [T.DIVERGED] * 3


def test_end_metrics():
    """Fails if the end metrics do not take the outcome, reason, final position, xy error,
    time, touchdown speed (None without contact) and energy, keep the running ones, or
    change the running metrics in place.
    """
    running = EpisodeMetrics(max_tilt_rad=0.3, episode_return=-5.0, steps=42)
    m = T.at_end(running, T.CRASHED, "x", np.array([0.3, -0.4, 0.1]), np.zeros(3), 0.84, 1.7, 2.5)
    assert (m.outcome, m.reason, m.final_position_m) == ("crashed", "x", [0.3, -0.4, 0.1])
    assert m.radial_error_m == math.sqrt(0.3 * 0.3 + 0.4 * 0.4)
    assert (m.landing_time_s, m.touchdown_speed_m_s, m.energy_j) == (0.84, 1.7, 2.5)
    assert (m.max_tilt_rad, m.episode_return, m.steps) == (0.3, -5.0, 42)
    assert running == EpisodeMetrics(max_tilt_rad=0.3, episode_return=-5.0, steps=42)
    for none in (None, math.nan):
        m = T.at_end(running, T.TIMEOUT, "", np.ones(3), np.zeros(3), 10.0, none, 1.0)
        assert m.touchdown_speed_m_s is None and m.outcome == "timeout"


def test_divergence_messages_exist_once():
    """Fails if a divergence message is written anywhere in the packages but suite.termination."""
    messages = [T.reason(c) for c in (T.BAD_ACTION, T.UNSTABLE, T.NON_FINITE)]
    for pkg in ("suite", "baselines", "leaderboard"):
        for path in (ROOT / pkg).rglob("*.py"):
            if path == ROOT / "suite" / "termination.py":
                continue
            text = path.read_text()
            assert not any(msg in text for msg in messages), path


@pytest.mark.parametrize("module", ["termination", "stats"])
def test_rule_modules_need_no_mujoco(module):
    """Fails if suite.termination or suite.stats imports anything but numpy, the standard
    library and suite.metrics (MuJoCo, dm_control or the physics in particular).
    """
    tree = ast.parse((ROOT / "suite" / f"{module}.py").read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add(node.module)
    allowed = {"__future__", "collections.abc", "dataclasses", "math", "numpy", "suite.metrics"}
    assert names <= allowed, names - allowed
