"""How a landing episode ends: the outcome rules, their messages and the end-of-episode metrics.

Pure functions, no MuJoCo. The dm_control task (:class:`suite.landing.Landing`, one world:
numpy scalars and (3,) arrays) and the batched one (:class:`suite.batched.vector.VectorLanding`,
n worlds: (n,) and (n, 3) arrays) call the same functions: one world computes on Python
floats, n worlds on numpy arrays, with the same operations in the same order, so the two agree
bit for bit; :func:`end_cause` and :func:`end_causes` share one list of conditions.

After a control step, before the state is read: ``diverged`` when the action was not a finite
3-vector (:data:`BAD_ACTION`, nothing is flown) or the physics blew up (:data:`UNSTABLE`,
:data:`NON_FINITE`; the physics restores the last finite state). Otherwise the first of these
that holds ends the episode (``touching``: floor contact after the step):

==  ========  ====================================================  =============================
 1  crashed   touching, speed > ``touchdown_speed_max_m_s``         "touchdown at 1.73 m/s"
 2  crashed   touching, tilt > ``touchdown_tilt_max_rad``           "touchdown tilted 0.61 rad"
 3  landed    touching
 4  crashed   tilt > ``tilt_max_rad``                               "tilt 1.25 rad in flight"
 5  crashed   abs(x) or abs(y) > ``domain_half_width_m``, or        "left the flight domain"
              z > ``domain_height_m``
 6  timeout   control steps >= ``max_steps`` (truncation)
==  ========  ====================================================  =============================

Every outcome but ``timeout`` terminates (discount 0, :func:`terminates`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from suite.metrics import EpisodeMetrics

# outcomes (codes and names; RUNNING: the episode goes on)
RUNNING, LANDED, CRASHED, TIMEOUT, DIVERGED = range(5)
OUTCOME_NAMES = (None, "landed", "crashed", "timeout", "diverged")

# causes: which rule ended the episode (RUNNING: none); CAUSE_OUTCOME maps them to outcomes
(
    TOUCHDOWN_FAST,
    TOUCHDOWN_TILTED,
    TOUCHDOWN,
    TILTED_IN_FLIGHT,
    OUT_OF_DOMAIN,
    TIME_LIMIT,
    BAD_ACTION,
    UNSTABLE,
    NON_FINITE,
) = range(1, 10)
CAUSE_OUTCOME = np.array(
    [RUNNING, CRASHED, CRASHED, LANDED, CRASHED, CRASHED, TIMEOUT, DIVERGED, DIVERGED, DIVERGED]
)
_REASONS = (
    "",
    "touchdown at {speed:.2f} m/s",
    "touchdown tilted {tilt:.2f} rad",
    "",
    "tilt {tilt:.2f} rad in flight",
    "left the flight domain",
    "",
    "the action was not a finite 3-vector",
    "MuJoCo found the state unstable (bad position, velocity or acceleration)",
    "the state became non-finite",
)
_AFTER_STEP_CAUSES = (
    TOUCHDOWN_FAST,
    TOUCHDOWN_TILTED,
    TOUCHDOWN,
    TILTED_IN_FLIGHT,
    OUT_OF_DOMAIN,
    TIME_LIMIT,
)


def reason(cause: int, speed_m_s: float = math.nan, tilt_rad: float = math.nan) -> str:
    """Returns the message of a cause (empty for ``landed`` and ``timeout``): the touchdown
    speed (m/s) or tilt (rad) to two decimals where the cause names them.
    """
    return _REASONS[int(cause)].format(speed=float(speed_m_s), tilt=float(tilt_rad))


def finite_actions(actions: np.ndarray):
    """Whether each action ((3,) for one world: a bool; (n, 3) for n: an (n,) array) is
    finite: the sum of its three components is (an infinite or NaN component makes it NaN or
    infinite). Raises ValueError unless there are three components.
    """
    if actions.ndim == 1:
        a0, a1, a2 = actions.tolist()
        return math.isfinite(a0 + a1 + a2)
    a0, a1, a2 = actions.T
    return np.isfinite(a0 + a1 + a2)


def speed_m_s(velocity_m_s: np.ndarray):
    """Returns the norm of each velocity ((3,): a float; (n, 3): an (n,) array; m/s), the
    squares summed x, y, z in that order.
    """
    if velocity_m_s.ndim == 1:
        vx, vy, vz = velocity_m_s.tolist()
        return math.sqrt(vx * vx + vy * vy + vz * vz)
    vx, vy, vz = velocity_m_s.T
    return np.sqrt(vx * vx + vy * vy + vz * vz)


def _conditions(touching, speed, tilt, x, y, z, steps, cfg) -> tuple:
    """The after-step rules, in priority order (the causes of :data:`_AFTER_STEP_CAUSES`), on
    Python scalars (one world) or (n,) arrays (n worlds).
    """
    w = cfg.domain_half_width_m
    return (
        touching & (speed > cfg.touchdown_speed_max_m_s),
        touching & (tilt > cfg.touchdown_tilt_max_rad),
        touching,
        tilt > cfg.tilt_max_rad,
        (abs(x) > w) | (abs(y) > w) | (z > cfg.domain_height_m),
        steps >= cfg.max_steps,
    )


def end_cause(touching: bool, speed, tilt, position_m, steps: int, cfg) -> int:
    """Returns the cause that ends one world's episode after a control step, RUNNING if none.

    ``touching``: floor contact; ``speed`` (m/s, NaN without contact) and ``tilt`` (rad) of
    the true state; ``position_m`` (3,) its centre of mass (world frame); ``steps`` the control
    steps taken; ``cfg`` the :class:`suite.landing.LandingConfig`.
    """
    x, y, z = position_m.tolist()
    hits = _conditions(bool(touching), float(speed), float(tilt), x, y, z, int(steps), cfg)
    return _AFTER_STEP_CAUSES[hits.index(True)] if True in hits else RUNNING


def end_causes(touching, speed, tilt, position_m, steps, cfg) -> np.ndarray:
    """:func:`end_cause` for n worlds at once: (n,) arrays and (n, 3) positions in, (n,) causes
    out.
    """
    x, y, z = position_m.T
    return np.select(
        _conditions(touching, speed, tilt, x, y, z, steps, cfg), _AFTER_STEP_CAUSES, RUNNING
    )


def terminates(outcome):
    """Whether an outcome code (or an array of them) ends the episode with discount 0: every
    outcome but ``timeout`` (truncation) and RUNNING.
    """
    return (outcome != RUNNING) & (outcome != TIMEOUT)


def radial_error_m(position_m, target_m) -> float:
    """Returns the horizontal (xy) distance (m) between a (3,) position and the target."""
    dx, dy = position_m[0] - target_m[0], position_m[1] - target_m[1]
    return float(math.sqrt(dx * dx + dy * dy))


def at_end(
    running: EpisodeMetrics,
    outcome: int,
    reason: str,
    position_m,
    target_m,
    time_s: float,
    touchdown_speed_m_s: float | None,
    energy_j: float,
) -> EpisodeMetrics:
    """Returns the episode's metrics at its end: ``running`` (steps, max tilt and return so
    far) with the outcome, its reason, the final true position (world frame, m), the radial
    error from ``target_m``, the end time (s), the touchdown speed (m/s, None without floor
    contact) and the rotor energy (J).
    """
    ts = touchdown_speed_m_s
    return dataclasses.replace(
        running,
        outcome=OUTCOME_NAMES[int(outcome)],
        reason=reason,
        final_position_m=[float(x) for x in position_m],
        radial_error_m=radial_error_m(position_m, target_m),
        landing_time_s=float(time_s),
        touchdown_speed_m_s=None if ts is None or math.isnan(ts) else float(ts),
        energy_j=float(energy_j),
    )
